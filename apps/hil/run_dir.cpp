// SPDX-License-Identifier: MIT
#include "apps/hil/run_dir.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <fstream>
#include <stdexcept>

#include <fmt/format.h>

#include "emulator/record_file.hpp"
#include "protocol/mcap.hpp"
#include "protocol/pcap.hpp"

namespace hil::app {

namespace fs = std::filesystem;
using emulator::describe_errno;

namespace {

/// mkdir(2) of the last component: true if this call created it.
bool make_dir(const fs::path& p) {
  if (::mkdir(p.c_str(), 0755) == 0) return true;
  if (errno == EEXIST) return false;
  throw std::runtime_error(
      fmt::format("cannot create run directory {}: {}", p.string(), describe_errno(errno)));
}

}  // namespace

std::string format_now(const char* format, bool utc) {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  if (utc)
    gmtime_r(&t, &tm);
  else
    localtime_r(&t, &tm);
  char buf[64];
  std::strftime(buf, sizeof buf, format, &tm);
  return buf;
}

RunDir::RunDir(const fs::path& out, const std::string& scenario_name, bool force) {
  if (out.empty()) {
    const fs::path parent = fs::absolute("runs");
    std::error_code ec;
    fs::create_directories(parent, ec);
    if (ec)
      throw std::runtime_error(fmt::format("cannot create {}: {}", parent.string(), ec.message()));
    const std::string base = scenario_name + "-" + format_now("%Y%m%d-%H%M%S", false);
    // mkdir is atomic: of several runs started in the same second each gets its own directory.
    for (int n = 1; n < 10000 && path_.empty(); ++n) {
      const fs::path candidate = parent / (n == 1 ? base : fmt::format("{}-{}", base, n));
      if (make_dir(candidate)) path_ = candidate;
    }
    if (path_.empty())
      throw std::runtime_error(
          fmt::format("no free run directory name for {} in {}", base, parent.string()));
  } else {
    path_ = fs::absolute(out);
    std::error_code ec;
    fs::create_directories(path_, ec);
    if (ec == std::errc::not_a_directory || ec == std::errc::file_exists ||
        ec == std::errc::read_only_file_system || ec == std::errc::permission_denied)
      throw std::invalid_argument(
          fmt::format("cannot create run directory {}: {}", path_.string(), ec.message()));
    if (ec)
      throw std::runtime_error(
          fmt::format("cannot create run directory {}: {}", path_.string(), ec.message()));
    if (!fs::is_directory(path_))
      throw std::invalid_argument(fmt::format("--out {} is not a directory", path_.string()));
  }
  lock_fd_ = ::open(path_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (lock_fd_ < 0 || ::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0)
    throw std::invalid_argument(
        fmt::format("run directory {} is in use by another hil run", path_.string()));
  if (!out.empty() && !fs::is_empty(path_)) {
    if (!force)
      throw std::invalid_argument(
          fmt::format("run directory {} is not empty (a previous run?); choose another --out, "
                      "or add --force to replace its run files",
                      path_.string()));
    for (const char* name : kRunFiles) {
      std::error_code ec;
      fs::remove(path_ / name, ec);
    }
    // A report killed while it wrote left its temporary file (apps/hil/report.cpp).
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(path_, ec))
      if (e.path().filename().string().rfind("report.html.tmp-", 0) == 0) fs::remove(e.path(), ec);
  }
}

RunDir::~RunDir() {
  if (lock_fd_ >= 0) ::close(lock_fd_);
}

void reserve_space(const fs::path& file, std::size_t bytes) {
  const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return;  // no reserve: the run still goes ahead
  if (::posix_fallocate(fd, 0, static_cast<off_t>(bytes)) != 0) {
    const std::string zeros(bytes, '\0');
    if (::write(fd, zeros.data(), zeros.size()) < 0) {
    }
  }
  ::close(fd);
}

void write_atomically(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0)
    throw std::runtime_error(
        fmt::format("cannot write {}: {}", tmp.string(), describe_errno(errno)));
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int e = n < 0 ? errno : ENOSPC;
      ::close(fd);
      ::unlink(tmp.c_str());
      throw std::runtime_error(
          fmt::format("cannot write {}: {}", path.string(), describe_errno(e)));
    }
    done += static_cast<std::size_t>(n);
  }
  // No fsync: the rename makes the file whole or absent for any reader, even if this process is
  // killed; surviving a power cut is not this file's job (and fsync costs milliseconds a run).
  if (::close(fd) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    throw std::runtime_error(fmt::format("cannot write {}: {}", path.string(), describe_errno(e)));
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    throw std::runtime_error(fmt::format("cannot write {}: {}", path.string(), describe_errno(e)));
  }
}

namespace {

std::vector<std::uint8_t> read_all(const fs::path& p) {
  std::vector<std::uint8_t> bytes;
  const int fd = ::open(p.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return bytes;
  struct stat st {};
  if (::fstat(fd, &st) == 0 && st.st_size > 0) bytes.reserve(static_cast<std::size_t>(st.st_size));
  std::uint8_t buf[1 << 16];
  for (;;) {
    const ssize_t got = ::read(fd, buf, sizeof buf);
    if (got < 0 && errno == EINTR) continue;
    if (got <= 0) break;
    bytes.insert(bytes.end(), buf, buf + got);
  }
  ::close(fd);
  return bytes;
}

void cut_to(const fs::path& p, std::size_t size, nlohmann::json& j, std::size_t had) {
  if (size == had) return;
  j["cut_bytes"] = had - size;
  if (::truncate(p.c_str(), static_cast<off_t>(size)) != 0) j["cut_error"] = describe_errno(errno);
}

/// Lines files (trace.csv, events.jsonl): whole lines only; the time of the last one.
nlohmann::json check_lines(const fs::path& p, bool csv) {
  nlohmann::json j{{"exists", fs::exists(p)}};
  if (!j["exists"]) return j;
  const auto bytes = read_all(p);
  std::size_t end = bytes.size();
  while (end > 0 && bytes[end - 1] != '\n') --end;  // a partial last line
  cut_to(p, end, j, bytes.size());
  const auto stop = bytes.begin() + static_cast<std::ptrdiff_t>(end);
  const auto lines = static_cast<std::size_t>(std::count(bytes.begin(), stop, '\n'));
  // The last whole line starts after the newline before the final one (or at the start).
  std::size_t prev_start = 0;
  if (end >= 2)
    for (std::size_t i = end - 1; i-- > 0;)
      if (bytes[i] == '\n') {
        prev_start = i + 1;
        break;
      }
  const std::string last(bytes.begin() + static_cast<std::ptrdiff_t>(prev_start),
                         bytes.begin() + static_cast<std::ptrdiff_t>(end));
  double t = -1;
  if (csv) {
    j["records"] = lines > 0 ? lines - 1 : 0;  // the header
    if (lines > 1) t = std::strtod(last.c_str(), nullptr);
  } else {
    j["records"] = lines;
    const auto parsed = nlohmann::json::parse(last, nullptr, false);
    if (lines > 0 && parsed.is_object() && parsed.contains("t")) t = parsed["t"].get<double>();
  }
  if (t >= 0) j["until_s"] = t;
  return j;
}

nlohmann::json check_pcapng(const fs::path& p) {
  nlohmann::json j{{"exists", fs::exists(p)}};
  if (!j["exists"]) return j;
  const auto bytes = read_all(p);
  const std::string comment = protocol::pcap::section_comment(bytes);
  const auto epoch_at = comment.find("epoch_ns=");
  const std::uint64_t epoch_ns = epoch_at == std::string::npos
                                     ? 0
                                     : std::strtoull(comment.c_str() + epoch_at + 9, nullptr, 10);
  const std::size_t whole = protocol::pcap::complete_prefix(bytes);
  cut_to(p, whole, j, bytes.size());
  // The last Enhanced Packet Block's timestamp, and how many there are.
  std::size_t at = 0, records = 0;
  std::uint64_t last_ts = 0;
  auto u32 = [&](std::size_t i) {
    return static_cast<std::uint32_t>(bytes[i]) | static_cast<std::uint32_t>(bytes[i + 1]) << 8 |
           static_cast<std::uint32_t>(bytes[i + 2]) << 16 |
           static_cast<std::uint32_t>(bytes[i + 3]) << 24;
  };
  while (at + 12 <= whole) {
    const std::uint32_t type = u32(at), total = u32(at + 4);
    if (type == protocol::pcap::kEnhancedPacketBlock && total >= 28) {
      ++records;
      last_ts = (static_cast<std::uint64_t>(u32(at + 12)) << 32) | u32(at + 16);
    }
    at += total;
  }
  j["records"] = records;
  if (records > 0 && epoch_ns > 0 && last_ts >= epoch_ns)
    j["until_s"] = static_cast<double>(last_ts - epoch_ns) * 1e-9;
  return j;
}

/// run.mcap: whole when it ends in its Footer record (opcode 0x02, 29 bytes) and the magic.
nlohmann::json check_mcap(const fs::path& p) {
  nlohmann::json j{{"exists", true}};
  std::error_code ec;
  const auto size = fs::file_size(p, ec);
  j["bytes"] = ec ? 0 : size;
  const std::string_view magic = protocol::mcap::kMagic;
  bool ended = false;
  if (!ec && size >= 8 + 9 + 20 + 8) {
    std::ifstream in(p, std::ios::binary);
    std::string head(8, '\0'), tail(37, '\0');
    in.read(head.data(), 8);
    in.seekg(static_cast<std::streamoff>(size - 37));
    in.read(tail.data(), 37);
    ended = in && head == magic && tail.substr(29) == magic && tail[0] == protocol::mcap::kFooter;
  }
  j["footer"] = ended;
  return j;
}

}  // namespace

nlohmann::json check_run_files(const fs::path& dir) {
  nlohmann::json out = nlohmann::json::object();
  out["trace.csv"] = check_lines(dir / "trace.csv", true);
  out["events.jsonl"] = check_lines(dir / "events.jsonl", false);
  out["bus.pcapng"] = check_pcapng(dir / "bus.pcapng");
  if (fs::exists(dir / "faults.jsonl"))
    out["faults.jsonl"] = check_lines(dir / "faults.jsonl", false);
  if (fs::exists(dir / "run.mcap")) out["run.mcap"] = check_mcap(dir / "run.mcap");
  return out;
}

}  // namespace hil::app
