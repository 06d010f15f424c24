// SPDX-License-Identifier: MIT
#include "apps/hil/provenance.hpp"

#include <elf.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <sys/utsname.h>
#include <sys/xattr.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <mutex>
#include <thread>
#include <tuple>

#include <fmt/format.h>
#include <openssl/evp.h>

namespace hil::app {

namespace fs = std::filesystem;

std::string version_line() { return fmt::format("hil-bridge {} (commit {})", kVersion, kCommit); }

namespace {

std::string hex(const unsigned char* d, unsigned n) {
  std::string out;
  for (unsigned i = 0; i < n; ++i) out += fmt::format("{:02x}", d[i]);
  return out;
}

/// Feeds `read(chunk)` into SHA-256 until it returns 0 bytes.
template <typename Read>
std::string sha256(Read&& read) {
  EVP_MD_CTX* ctx = EVP_MD_CTX_new();
  if (ctx == nullptr || EVP_DigestInit_ex(ctx, EVP_sha256(), nullptr) != 1) {
    EVP_MD_CTX_free(ctx);
    return "";
  }
  char buf[1 << 16];
  for (std::size_t n; (n = read(buf, sizeof buf)) > 0;) EVP_DigestUpdate(ctx, buf, n);
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned len = 0;
  EVP_DigestFinal_ex(ctx, digest, &len);
  EVP_MD_CTX_free(ctx);
  return hex(digest, len);
}

}  // namespace

namespace {

using FileIdentity =
    std::tuple<dev_t, ino_t, off_t, std::int64_t, std::int64_t, std::int64_t, std::int64_t>;
std::mutex g_hashes_mutex;
std::map<FileIdentity, std::string> g_hashes;  // guarded by g_hashes_mutex

}  // namespace

std::string sha256_file(const fs::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return "";
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return "";
  }
  const FileIdentity id{st.st_dev,          st.st_ino,         st.st_size,        st.st_mtim.tv_sec,
                        st.st_mtim.tv_nsec, st.st_ctim.tv_sec, st.st_ctim.tv_nsec};
  {
    const std::lock_guard<std::mutex> lock(g_hashes_mutex);
    if (const auto it = g_hashes.find(id); it != g_hashes.end()) {
      ::close(fd);
      return it->second;
    }
  }
  bool failed = false;
  std::string digest = sha256([&](char* buf, std::size_t n) -> std::size_t {
    for (;;) {
      const ssize_t got = ::read(fd, buf, n);
      if (got >= 0) return static_cast<std::size_t>(got);
      if (errno != EINTR) {
        failed = true;
        return 0;
      }
    }
  });
  ::close(fd);
  if (failed) return "";
  // Remembered only once the file has been still for 2 s: file times come from a coarse clock
  // (a jiffy on many kernels), so a file hashed just after a write could be rewritten at the
  // same size within the same tick and keep its identity (git's "racily clean" case).
  timespec now{};
  ::clock_gettime(CLOCK_REALTIME, &now);
  const bool settled = st.st_ctim.tv_sec + 2 < now.tv_sec && st.st_mtim.tv_sec + 2 < now.tv_sec;
  const std::lock_guard<std::mutex> lock(g_hashes_mutex);
  if (settled && g_hashes.size() < 256) g_hashes.emplace(id, digest);  // a campaign's inputs
  return digest;
}

std::size_t sha256_files_remembered() {
  const std::lock_guard<std::mutex> lock(g_hashes_mutex);
  return g_hashes.size();
}

std::string sha256_text(const std::string& text) {
  std::size_t at = 0;
  return sha256([&](char* buf, std::size_t n) {
    const std::size_t k = std::min(n, text.size() - at);
    std::memcpy(buf, text.data() + at, k);
    at += k;
    return k;
  });
}

nlohmann::json host_json() {
  static std::mutex mutex;
  static std::optional<nlohmann::json> known;  // the machine does not change under a process
  const std::lock_guard<std::mutex> lock(mutex);
  if (known) return *known;
  utsname u{};
  ::uname(&u);
  std::string cpu;
  std::ifstream info("/proc/cpuinfo");
  for (std::string line; std::getline(info, line);)
    if (line.rfind("model name", 0) == 0) {
      cpu = line.substr(line.find(':') + 2);
      break;
    }
  known = nlohmann::json{{"hostname", u.nodename},
                         {"kernel", fmt::format("{} {}", u.sysname, u.release)},
                         {"machine", u.machine},
                         {"cpus", std::thread::hardware_concurrency()},
                         {"cpu", cpu}};
  return *known;
}

fs::path controller_dir(const fs::path& hil_dir) {
  std::error_code ec;
  const fs::path installed = hil_dir / HIL_REL_CONTROLLERDIR;
  if (fs::is_directory(installed, ec)) return fs::weakly_canonical(installed, ec);
  return hil_dir;
}

std::optional<fs::path> installed_share_dir(const fs::path& hil_dir) {
  std::error_code ec;
  const fs::path installed = hil_dir / HIL_REL_SHAREDIR;
  if (fs::is_directory(installed / "scenarios", ec)) return fs::weakly_canonical(installed, ec);
  return std::nullopt;
}

std::optional<fs::path> find_controller(const std::string& name, const fs::path& bin_dir) {
  std::error_code ec;
  if (!name.empty() && name.find('/') == std::string::npos && fs::exists(bin_dir / name, ec))
    return find_program((bin_dir / name).string());
  return find_program(name);
}

std::optional<fs::path> find_program(const std::string& name) {
  if (name.find('/') != std::string::npos) {
    if (::access(name.c_str(), X_OK) == 0) return fs::path(name);
    return std::nullopt;
  }
  const char* path = std::getenv("PATH");
  std::string dirs = path != nullptr ? path : "/usr/local/bin:/usr/bin:/bin";
  for (std::size_t start = 0; start <= dirs.size();) {
    const std::size_t end = std::min(dirs.find(':', start), dirs.size());
    const std::string dir = end > start ? dirs.substr(start, end - start) : ".";
    const fs::path candidate = fs::path(dir) / name;
    struct stat st {};
    if (::stat(candidate.c_str(), &st) == 0 && S_ISREG(st.st_mode) &&
        ::access(candidate.c_str(), X_OK) == 0)
      return candidate;
    start = end + 1;
  }
  return std::nullopt;
}

namespace {

/// For an ELF file: true if it has a PT_INTERP (dynamically linked), and whether it holds a Go
/// build-info section. nullopt: not an ELF file (or unreadable).
struct ElfFacts {
  bool dynamic = false;
  bool go = false;
};
std::optional<ElfFacts> elf_facts(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  Elf64_Ehdr eh{};
  if (!in.read(reinterpret_cast<char*>(&eh), sizeof eh)) return std::nullopt;
  if (std::memcmp(eh.e_ident, ELFMAG, SELFMAG) != 0) return std::nullopt;
  ElfFacts f;
  if (eh.e_ident[EI_CLASS] != ELFCLASS64) {  // 32-bit: read its program headers the same way
    Elf32_Ehdr e32{};
    in.seekg(0);
    in.read(reinterpret_cast<char*>(&e32), sizeof e32);
    for (unsigned i = 0; i < e32.e_phnum; ++i) {
      Elf32_Phdr ph{};
      in.seekg(static_cast<std::streamoff>(e32.e_phoff + i * e32.e_phentsize));
      if (!in.read(reinterpret_cast<char*>(&ph), sizeof ph)) break;
      if (ph.p_type == PT_INTERP) f.dynamic = true;
    }
    return f;
  }
  for (unsigned i = 0; i < eh.e_phnum; ++i) {
    Elf64_Phdr ph{};
    in.seekg(static_cast<std::streamoff>(eh.e_phoff + i * eh.e_phentsize));
    if (!in.read(reinterpret_cast<char*>(&ph), sizeof ph)) break;
    if (ph.p_type == PT_INTERP) f.dynamic = true;
  }
  // Section names: a Go toolchain writes .go.buildinfo (and .note.go.buildid).
  if (eh.e_shoff != 0 && eh.e_shstrndx < eh.e_shnum) {
    Elf64_Shdr names{};
    in.seekg(static_cast<std::streamoff>(eh.e_shoff + eh.e_shstrndx * eh.e_shentsize));
    if (in.read(reinterpret_cast<char*>(&names), sizeof names) && names.sh_size < (1u << 20)) {
      std::string table(names.sh_size, '\0');
      in.seekg(static_cast<std::streamoff>(names.sh_offset));
      in.read(table.data(), static_cast<std::streamsize>(table.size()));
      f.go = table.find(".go.buildinfo") != std::string::npos ||
             table.find(".note.go.buildid") != std::string::npos;
    }
  }
  return f;
}

}  // namespace

bool statically_linked(const fs::path& program) {
  const auto elf = elf_facts(program);
  return elf && !elf->dynamic;
}

std::optional<std::string> unreachable_reason(const fs::path& program, std::string& warning) {
  struct stat st {};
  if (::stat(program.c_str(), &st) != 0) return std::nullopt;  // exec reports it
  if ((st.st_mode & S_ISUID) != 0 && st.st_uid != ::geteuid())
    return fmt::format(
        "{} is set-user-ID (owner uid {}): the dynamic loader ignores LD_PRELOAD for it",
        program.string(), st.st_uid);
  if ((st.st_mode & S_ISGID) != 0 && st.st_gid != ::getegid())
    return fmt::format("{} is set-group-ID (gid {}): the dynamic loader ignores LD_PRELOAD for it",
                       program.string(), st.st_gid);
  if (::getxattr(program.c_str(), "security.capability", nullptr, 0) > 0)
    return fmt::format("{} has file capabilities: the dynamic loader ignores LD_PRELOAD for it",
                       program.string());
  std::ifstream in(program, std::ios::binary);
  char head[2] = {};
  in.read(head, 2);
  if (head[0] == '#' && head[1] == '!') {
    std::string line;
    std::getline(in, line);
    const auto start = line.find_first_not_of(" \t");
    if (start == std::string::npos) return std::nullopt;
    const std::string interpreter = line.substr(start, line.find_first_of(" \t", start) - start);
    return unreachable_reason(interpreter, warning);
  }
  const auto elf = elf_facts(program);
  if (!elf) return std::nullopt;  // not ELF: exec says what it is
  if (!elf->dynamic)
    return fmt::format(
        "{} is statically linked (no ELF interpreter): LD_PRELOAD cannot reach it, so its "
        "/dev/i2c-N, DAQmx and clock calls would go to the real system. Link it dynamically",
        program.string());
  if (elf->go)
    warning = fmt::format(
        "{} is a Go program: Go makes most system calls itself, bypassing libc, so the bridge may "
        "not see its device or clock calls",
        program.string());
  return std::nullopt;
}

}  // namespace hil::app
