// SPDX-License-Identifier: MIT
// An MCAP writer (the MCAP specification, foxglove/mcap docs/specification: magic, records as
// <u8 opcode><u64 length><content>, little-endian integers, u32-prefixed strings and maps),
// written here from the specification: Header; Schema, Channel and Message records in
// uncompressed Chunks, each followed by its Message Index records; Data End; a summary section
// (Schema, Channel, Chunk Index, Metadata Index, Statistics records, grouped by opcode) with its
// Summary Offset
// records; Footer; magic. Chunks carry their CRC-32; the data and summary CRCs are 0 ("not
// available"). Readers that index (Foxglove, Lichtblick, PlotJuggler's MCAP loader) seek through
// the summary; a file cut short still streams up to its last whole chunk.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace hil::protocol::mcap {

inline constexpr std::string_view kMagic{"\x89MCAP0\r\n", 8};

enum Opcode : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

/// Writes one MCAP file through `sink` (called with consecutive pieces of the file, in order).
class Writer {
 public:
  using Sink = std::function<void(std::string_view bytes)>;
  /// Writes the magic and the Header. A chunk is closed once its records reach `chunk_bytes`.
  Writer(Sink sink, std::string_view profile, std::string_view library,
         std::size_t chunk_bytes = 64 * 1024);
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;
  /// Finishes the file if finish() was not called.
  ~Writer();

  /// A schema (id from 1); its record goes into the current chunk and the summary.
  std::uint16_t add_schema(std::string_view name, std::string_view encoding, std::string_view data);
  /// A channel (id from 0) on `schema_id`.
  std::uint16_t add_channel(std::uint16_t schema_id, std::string_view topic,
                            std::string_view message_encoding,
                            const std::map<std::string, std::string>& metadata = {});
  /// A Metadata record (outside chunks, in the data section).
  void add_metadata(std::string_view name, const std::map<std::string, std::string>& metadata);
  /// One message; `log_time_ns` is also its publish time; sequence numbers count per channel.
  void message(std::uint16_t channel, std::uint64_t log_time_ns, std::string_view data);
  /// Closes the last chunk and writes Data End, the summary, the summary offsets and the Footer.
  void finish();
  [[nodiscard]] std::uint64_t messages() const { return message_count_; }

 private:
  struct ChunkIndexEntry {
    std::uint64_t start_time, end_time, offset, length, index_length, size;
    std::vector<std::pair<std::uint16_t, std::uint64_t>> index_offsets;
  };
  void emit(std::string_view bytes);
  void close_chunk();

  Sink sink_;
  std::size_t chunk_bytes_;
  std::uint64_t offset_ = 0;  // bytes written so far
  bool finished_ = false;
  // The open chunk's record: its head (kChunkHead bytes, filled in when it closes), then its
  // records. Written out from here as it is: no copy of a chunk's bytes, no new pages for each.
  std::string chunk_;
  std::string message_;  // reused buffer
  std::uint64_t chunk_start_ = 0, chunk_end_ = 0;
  bool chunk_has_messages_ = false;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_;
  std::vector<std::string> schema_records_, channel_records_, metadata_indexes_;
  std::vector<std::uint32_t> sequence_;
  std::map<std::uint16_t, std::uint64_t> channel_counts_;
  std::vector<ChunkIndexEntry> chunks_;
  std::uint64_t message_count_ = 0, first_time_ = 0, last_time_ = 0;
  std::uint32_t metadata_count_ = 0;
};

/// One message as read back: its channel's topic and message encoding, its times, its data
/// (a view into the file's bytes).
struct MessageView {
  std::uint16_t channel = 0;
  std::string_view topic, encoding;
  std::uint32_t sequence = 0;
  std::uint64_t log_time_ns = 0, publish_time_ns = 0;
  std::string_view data;
};

/// What read_messages() found.
struct ReadResult {
  std::uint64_t messages = 0;      ///< every message seen (before any error)
  bool footer = false;             ///< the file ended with a Footer and the closing magic
  std::size_t skipped_chunks = 0;  ///< compressed chunks (not read: no decompressor here)
  /// Chunks whose CRC-32 does not match, whose lengths do not add up, or (without a CRC) whose
  /// records do not parse: skipped (a CRC-checked one whole; one without, after the messages
  /// read from it before the damage).
  std::size_t damaged_chunks = 0;
  std::string damage;  ///< where the first damaged chunk is ("at byte N")
  std::string error;   ///< "" if the file was whole; else what stopped it, at which byte
};

/// Reads an MCAP file (all of it in `file`) record by record from the start: Channel records
/// (in chunks or not) name the topics, and each Message record is passed to `on_message` in file
/// order, inside uncompressed chunks too (a chunk's CRC-32 is checked when it is not 0; a chunk
/// that fails it is skipped and counted, the records after it are read on). Every
/// length is checked against what is there; a file cut short stops at its last whole record with
/// error() saying so. A message on a channel no Channel record named before it is an error.
ReadResult read_messages(std::string_view file,
                         const std::function<void(const MessageView&)>& on_message);

}  // namespace hil::protocol::mcap
