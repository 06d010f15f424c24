// SPDX-License-Identifier: MIT
#include "protocol/mcap.hpp"

#include <zlib.h>

#include <algorithm>
#include <string>
#include <unordered_map>

namespace hil::protocol::mcap {

namespace {

void u8(std::string& out, std::uint8_t v) { out.push_back(static_cast<char>(v)); }
template <int N, typename T>
void little_endian(std::string& out, T v) {
  char b[N];
  for (int i = 0; i < N; ++i) b[i] = static_cast<char>(v >> (8 * i));
  out.append(b, N);
}
void u16(std::string& out, std::uint16_t v) { little_endian<2>(out, v); }
void u32(std::string& out, std::uint32_t v) { little_endian<4>(out, v); }
void u64(std::string& out, std::uint64_t v) { little_endian<8>(out, v); }
void str(std::string& out, std::string_view s) {
  u32(out, static_cast<std::uint32_t>(s.size()));
  out.append(s);
}
void string_map(std::string& out, const std::map<std::string, std::string>& m) {
  std::string body;
  for (const auto& [k, v] : m) {
    str(body, k);
    str(body, v);
  }
  str(out, body);  // a map is its u32 byte length, then the pairs
}
/// <opcode><u64 length><content>.
std::string record(std::uint8_t opcode, std::string_view content) {
  std::string out;
  out.reserve(9 + content.size());
  u8(out, opcode);
  u64(out, content.size());
  out.append(content);
  return out;
}

// A Chunk record up to its records: opcode, record length, message start and end time,
// uncompressed size, uncompressed CRC, compression (an empty string), records length.
constexpr std::size_t kChunkHead = 1 + 8 + 8 + 8 + 8 + 4 + 4 + 8;

}  // namespace

Writer::Writer(Sink sink, std::string_view profile, std::string_view library,
               std::size_t chunk_bytes)
    : sink_(std::move(sink)), chunk_bytes_(chunk_bytes) {
  chunk_.reserve(kChunkHead + chunk_bytes_ + 16 * 1024);  // (a chunk closes past chunk_bytes)
  chunk_.assign(kChunkHead, '\0');
  emit(kMagic);
  std::string header;
  str(header, profile);
  str(header, library);
  emit(record(kHeader, header));
}

Writer::~Writer() {
  if (!finished_) finish();
}

void Writer::emit(std::string_view bytes) {
  sink_(bytes);
  offset_ += bytes.size();
}

std::uint16_t Writer::add_schema(std::string_view name, std::string_view encoding,
                                 std::string_view data) {
  const auto id = static_cast<std::uint16_t>(schema_records_.size() + 1);
  std::string c;
  u16(c, id);
  str(c, name);
  str(c, encoding);
  str(c, data);
  schema_records_.push_back(record(kSchema, c));
  chunk_ += schema_records_.back();
  return id;
}

std::uint16_t Writer::add_channel(std::uint16_t schema_id, std::string_view topic,
                                  std::string_view message_encoding,
                                  const std::map<std::string, std::string>& metadata) {
  const auto id = static_cast<std::uint16_t>(channel_records_.size());
  std::string c;
  u16(c, id);
  u16(c, schema_id);
  str(c, topic);
  str(c, message_encoding);
  string_map(c, metadata);
  channel_records_.push_back(record(kChannel, c));
  chunk_ += channel_records_.back();
  sequence_.push_back(0);
  return id;
}

void Writer::add_metadata(std::string_view name,
                          const std::map<std::string, std::string>& metadata) {
  close_chunk();  // Metadata records stand outside chunks
  std::string c;
  str(c, name);
  string_map(c, metadata);
  const std::string r = record(kMetadata, c);
  std::string index;  // the summary's Metadata Index: where it is, how long, its name
  u64(index, offset_);
  u64(index, r.size());
  str(index, name);
  metadata_indexes_.push_back(record(kMetadataIndex, index));
  emit(r);
  ++metadata_count_;
}

void Writer::message(std::uint16_t channel, std::uint64_t log_time_ns, std::string_view data) {
  std::string& m = message_;
  m.clear();
  u8(m, kMessage);
  u64(m, 22 + data.size());
  u16(m, channel);
  u32(m, sequence_.at(channel)++);
  u64(m, log_time_ns);
  u64(m, log_time_ns);
  m.append(data);
  if (!chunk_has_messages_) {
    chunk_start_ = chunk_end_ = log_time_ns;
    chunk_has_messages_ = true;
  }
  chunk_start_ = std::min(chunk_start_, log_time_ns);
  chunk_end_ = std::max(chunk_end_, log_time_ns);
  chunk_index_[channel].emplace_back(log_time_ns, chunk_.size() - kChunkHead);
  chunk_ += m;
  if (message_count_ == 0) first_time_ = last_time_ = log_time_ns;
  first_time_ = std::min(first_time_, log_time_ns);
  last_time_ = std::max(last_time_, log_time_ns);
  ++message_count_;
  ++channel_counts_[channel];
  if (chunk_.size() - kChunkHead >= chunk_bytes_) close_chunk();
}

void Writer::close_chunk() {
  const std::size_t records = chunk_.size() - kChunkHead;
  if (records == 0) return;
  ChunkIndexEntry entry{};
  entry.start_time = chunk_has_messages_ ? chunk_start_ : 0;
  entry.end_time = chunk_has_messages_ ? chunk_end_ : 0;
  entry.offset = offset_;
  entry.size = records;
  std::string head;
  u8(head, kChunk);
  u64(head, 8 + 8 + 8 + 4 + 4 + 8 + records);
  u64(head, entry.start_time);
  u64(head, entry.end_time);
  u64(head, records);
  // zlib's CRC-32 is the one MCAP names (ISO-HDLC, as in gzip and PNG).
  auto crc = static_cast<std::uint32_t>(::crc32(
      0L, reinterpret_cast<const Bytef*>(chunk_.data() + kChunkHead), static_cast<uInt>(records)));
  u32(head, crc);
  str(head, "");  // no compression
  u64(head, records);
  chunk_.replace(0, kChunkHead, head);  // (head is kChunkHead bytes: nothing moves)
  entry.length = chunk_.size();
  emit(chunk_);
  const std::uint64_t index_start = offset_;
  for (const auto& [channel, entries] : chunk_index_) {
    std::string m;
    u16(m, channel);
    u32(m, static_cast<std::uint32_t>(entries.size() * 16));
    for (const auto& [t, at] : entries) {
      u64(m, t);
      u64(m, at);
    }
    entry.index_offsets.emplace_back(channel, offset_);
    emit(record(kMessageIndex, m));
  }
  entry.index_length = offset_ - index_start;
  chunks_.push_back(std::move(entry));
  chunk_.resize(kChunkHead);
  chunk_index_.clear();
  chunk_has_messages_ = false;
}

void Writer::finish() {
  if (finished_) return;
  finished_ = true;
  close_chunk();
  std::string end;
  u32(end, 0);  // data section CRC: not available
  emit(record(kDataEnd, end));
  const std::uint64_t summary_start = offset_;
  std::vector<std::pair<std::uint8_t, std::pair<std::uint64_t, std::uint64_t>>> groups;
  auto group = [&](std::uint8_t opcode, const std::vector<std::string>& records) {
    if (records.empty()) return;
    const std::uint64_t start = offset_;
    for (const std::string& r : records) emit(r);
    groups.push_back({opcode, {start, offset_ - start}});
  };
  group(kSchema, schema_records_);
  group(kChannel, channel_records_);
  std::vector<std::string> indexes;
  for (const ChunkIndexEntry& e : chunks_) {
    std::string c;
    u64(c, e.start_time);
    u64(c, e.end_time);
    u64(c, e.offset);
    u64(c, e.length);
    std::string offsets;
    for (const auto& [channel, at] : e.index_offsets) {
      u16(offsets, channel);
      u64(offsets, at);
    }
    str(c, offsets);
    u64(c, e.index_length);
    str(c, "");
    u64(c, e.size);  // compressed size = uncompressed size: no compression
    u64(c, e.size);
    indexes.push_back(record(kChunkIndex, c));
  }
  group(kChunkIndex, indexes);
  std::string s;
  u64(s, message_count_);
  u16(s, static_cast<std::uint16_t>(schema_records_.size()));
  u32(s, static_cast<std::uint32_t>(channel_records_.size()));
  u32(s, 0);  // attachments
  u32(s, metadata_count_);
  u32(s, static_cast<std::uint32_t>(chunks_.size()));
  u64(s, message_count_ > 0 ? first_time_ : 0);
  u64(s, message_count_ > 0 ? last_time_ : 0);
  std::string counts;
  for (const auto& [channel, n] : channel_counts_) {
    u16(counts, channel);
    u64(counts, n);
  }
  str(s, counts);
  group(kMetadataIndex, metadata_indexes_);
  group(kStatistics, {record(kStatistics, s)});
  const std::uint64_t offsets_start = offset_;
  for (const auto& [opcode, where] : groups) {
    std::string o;
    u8(o, opcode);
    u64(o, where.first);
    u64(o, where.second);
    emit(record(kSummaryOffset, o));
  }
  std::string footer;
  u64(footer, summary_start);
  u64(footer, offsets_start);
  u32(footer, 0);  // summary CRC: not available
  emit(record(kFooter, footer));
  emit(kMagic);
}

}  // namespace hil::protocol::mcap

namespace hil::protocol::mcap {

namespace {

/// A bounds-checked little-endian cursor over one record's content.
class Cursor {
 public:
  explicit Cursor(std::string_view bytes) : bytes_(bytes) {}
  bool u16(std::uint16_t& v) { return take(v); }
  bool u32(std::uint32_t& v) { return take(v); }
  bool u64(std::uint64_t& v) { return take(v); }
  bool str(std::string_view& s) {
    std::uint32_t n = 0;
    if (!u32(n) || n > bytes_.size() - at_) return false;
    s = bytes_.substr(at_, n);
    at_ += n;
    return true;
  }
  [[nodiscard]] std::string_view rest() const { return bytes_.substr(at_); }

 private:
  template <typename T>
  bool take(T& v) {
    if (bytes_.size() - at_ < sizeof(T)) return false;
    v = 0;
    for (std::size_t i = 0; i < sizeof(T); ++i)
      v |= static_cast<T>(static_cast<T>(static_cast<unsigned char>(bytes_[at_ + i])) << (8 * i));
    at_ += sizeof(T);
    return true;
  }
  std::string_view bytes_;
  std::size_t at_ = 0;
};

struct ChannelInfo {
  std::string topic, encoding;
};

/// Reads the records of `data` (the file after its magic, or a chunk's records) starting at file
/// offset `base`; false with `error` set at the first bad record.
class RecordReader {
 public:
  RecordReader(const std::function<void(const MessageView&)>& on_message, ReadResult& result)
      : on_message_(on_message), result_(result) {}

  /// `in_chunk`: the records of a chunk (no chunks, no footer inside).
  bool records(std::string_view data, std::uint64_t base, bool in_chunk) {
    std::size_t at = 0;
    while (at < data.size()) {
      if (data.size() - at < 9) return fail(base + at, "a record header cut short", !in_chunk);
      const auto opcode = static_cast<std::uint8_t>(data[at]);
      std::uint64_t length = 0;
      for (int i = 0; i < 8; ++i)
        length |= static_cast<std::uint64_t>(static_cast<unsigned char>(data[at + 1 + i]))
                  << (8 * i);
      if (length > data.size() - at - 9)
        return fail(base + at, "record 0x" + hex(opcode) + " longer than what follows it",
                    !in_chunk);
      const std::string_view content = data.substr(at + 9, length);
      if (!record(opcode, content, base + at + 9, in_chunk)) return false;
      at += 9 + length;
      if (opcode == kFooter && !in_chunk) {
        const std::string_view rest = data.substr(at);
        if (rest.size() < kMagic.size() && kMagic.substr(0, rest.size()) == rest)
          return fail(base + at, "the file ends inside the closing magic", true);
        if (rest != kMagic) return fail(base + at, "no closing magic after the Footer");
        result_.footer = true;
        return true;
      }
    }
    if (!in_chunk) return fail(base + at, "the file ends without a Footer", true);
    return true;
  }

 private:
  static std::string hex(std::uint8_t v) {
    static constexpr char kDigits[] = "0123456789abcdef";
    return {kDigits[v >> 4], kDigits[v & 15]};
  }
  bool fail(std::uint64_t offset, const std::string& what, bool cut = false) {
    result_.error = what + " at byte " + std::to_string(offset) + (cut ? " (cut short)" : "");
    return false;
  }
  bool record(std::uint8_t opcode, std::string_view content, std::uint64_t offset, bool in_chunk) {
    Cursor c(content);
    if (opcode == kChannel) {
      std::uint16_t id = 0, schema = 0;
      std::string_view topic, encoding;
      if (!c.u16(id) || !c.u16(schema) || !c.str(topic) || !c.str(encoding))
        return fail(offset, "a Channel record cut short");
      channels_[id] = ChannelInfo{std::string(topic), std::string(encoding)};
      return true;
    }
    if (opcode == kMessage) {
      MessageView m;
      if (!c.u16(m.channel) || !c.u32(m.sequence) || !c.u64(m.log_time_ns) ||
          !c.u64(m.publish_time_ns))
        return fail(offset, "a Message record cut short");
      const auto it = channels_.find(m.channel);
      if (it == channels_.end())
        return fail(offset, "a message on channel " + std::to_string(m.channel) +
                                " that no Channel record named before it");
      m.topic = it->second.topic;
      m.encoding = it->second.encoding;
      m.data = c.rest();
      ++result_.messages;
      on_message_(m);
      return true;
    }
    if (opcode == kChunk) {
      if (in_chunk) return fail(offset, "a Chunk inside a Chunk");
      std::uint64_t start = 0, end = 0, size = 0, records_length = 0;
      std::uint32_t crc = 0;
      std::string_view compression;
      // The record's own length is the framing; a chunk whose inner lengths do not add up is
      // damaged like one that fails its CRC-32: skipped, the records after it read on.
      auto damaged = [&] {
        if (result_.damaged_chunks++ == 0) result_.damage = "at byte " + std::to_string(offset);
        return true;
      };
      if (!c.u64(start) || !c.u64(end) || !c.u64(size) || !c.u32(crc) || !c.str(compression) ||
          !c.u64(records_length) || records_length != c.rest().size())
        return damaged();
      if (!compression.empty()) {
        ++result_.skipped_chunks;
        return true;
      }
      const std::string_view inner = c.rest();
      if (size != inner.size()) return damaged();
      if (crc != 0) {
        const auto actual = static_cast<std::uint32_t>(::crc32(
            0L, reinterpret_cast<const Bytef*>(inner.data()), static_cast<uInt>(inner.size())));
        if (actual != crc) return damaged();
        return records(inner, offset + (content.size() - inner.size()), true);
      }
      // No CRC to check: records that do not parse make the chunk damaged, not the file.
      const std::string before = result_.error;
      if (records(inner, offset + (content.size() - inner.size()), true)) return true;
      result_.error = before;
      return damaged();
    }
    if (opcode == kFooter && in_chunk) return fail(offset, "a Footer inside a Chunk");
    return true;  // Header, Schema, indexes, summary records: nothing a message needs
  }

  const std::function<void(const MessageView&)>& on_message_;
  ReadResult& result_;
  std::unordered_map<std::uint16_t, ChannelInfo> channels_;
};

}  // namespace

ReadResult read_messages(std::string_view file,
                         const std::function<void(const MessageView&)>& on_message) {
  ReadResult result;
  if (file.substr(0, kMagic.size()) != kMagic) {
    result.error = file.size() < kMagic.size() && kMagic.substr(0, file.size()) == file
                       ? "the file ends inside the magic at byte 0 (cut short)"
                       : "not an MCAP file (no magic at byte 0)";
    return result;
  }
  RecordReader(on_message, result).records(file.substr(kMagic.size()), kMagic.size(), false);
  return result;
}

}  // namespace hil::protocol::mcap
