// SPDX-License-Identifier: MIT
// A run file written as whole records (a trace row, a pcapng block, an event line): buffered,
// flushed with write(2) only at record boundaries, so a process killed between flushes leaves
// only whole records on disk. The first write error (ENOSPC, EIO, …) is kept and named; the file
// then takes no more records, and `complete_until()` says up to when it is whole.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace hil::emulator {

class RecordFile final {
 public:
  /// Creates (truncates) `path`. Throws std::runtime_error naming the path and the error.
  explicit RecordFile(const std::filesystem::path& path);
  ~RecordFile();  ///< flushes
  RecordFile(const RecordFile&) = delete;
  RecordFile& operator=(const RecordFile&) = delete;

  /// One whole record with the engine time (s) it describes.
  void append(std::string_view record, double time_s);
  /// Writes every buffered record. Never throws.
  void flush();

  [[nodiscard]] const std::filesystem::path& path() const { return path_; }
  /// "" or what went wrong, e.g. "write trace.csv: No space left on device (ENOSPC)".
  [[nodiscard]] const std::string& error() const { return error_; }
  /// Records now on disk, and the time of the last of them (-1 if none).
  [[nodiscard]] std::uint64_t records_written() const { return written_; }
  [[nodiscard]] double complete_until() const { return written_until_s_; }
  /// Records given but not written because of the error.
  [[nodiscard]] std::uint64_t records_lost() const { return lost_; }

 private:
  /// Writes `bytes` (the buffered records, or one big record) and accounts for them.
  void write_out(std::string_view bytes);
  std::filesystem::path path_;
  int fd_ = -1;
  std::string buffer_;
  std::uint64_t buffered_ = 0, written_ = 0, lost_ = 0;
  double buffered_until_s_ = -1.0, written_until_s_ = -1.0;
  std::string error_;
};

/// "No space left on device (ENOSPC)".
std::string describe_errno(int error);

}  // namespace hil::emulator
