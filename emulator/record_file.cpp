// SPDX-License-Identifier: MIT
#include "emulator/record_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include <fmt/format.h>

namespace hil::emulator {

namespace {
constexpr std::size_t kFlushAt = 64 * 1024;
}

std::string describe_errno(int error) {
  const char* name = ::strerrorname_np(error);
  return fmt::format("{} ({})", std::strerror(error), name != nullptr ? name : "?");
}

RecordFile::RecordFile(const std::filesystem::path& path) : path_(path) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0)
    throw std::runtime_error(
        fmt::format("cannot create {}: {}", path.string(), describe_errno(errno)));
  buffer_.reserve(kFlushAt + 4096);
}

RecordFile::~RecordFile() {
  flush();
  if (fd_ >= 0) ::close(fd_);
}

void RecordFile::append(std::string_view record, double time_s) {
  if (!error_.empty()) {
    ++lost_;
    return;
  }
  if (record.size() >= kFlushAt) {
    // A record as big as the buffer (an MCAP chunk) is written from where it is, after what the
    // buffer holds: no copy of it, and the buffer does not grow (no new pages for it).
    flush();
    if (!error_.empty()) {
      ++lost_;
      return;
    }
    ++buffered_;
    buffered_until_s_ = time_s;
    write_out(record);
    return;
  }
  buffer_.append(record);
  ++buffered_;
  buffered_until_s_ = time_s;
  if (buffer_.size() >= kFlushAt) flush();
}

void RecordFile::flush() {
  if (buffer_.empty()) return;
  write_out(buffer_);
  buffer_.clear();
}

void RecordFile::write_out(std::string_view bytes) {
  if (fd_ < 0) return;
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    error_ = fmt::format("write {}: {}", path_.filename().string(),
                         describe_errno(n < 0 ? errno : ENOSPC));
    lost_ += buffered_;
    // What reached the disk may end in a partial record; the reader cuts it (hil run does).
    buffered_ = 0;
    return;
  }
  written_ += buffered_;
  buffered_ = 0;
  written_until_s_ = buffered_until_s_;
}

}  // namespace hil::emulator
