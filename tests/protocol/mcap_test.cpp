// SPDX-License-Identifier: MIT
// The MCAP reader (protocol/mcap.hpp) on files the writer makes: every message back in order
// with its topic, times and bytes, across chunks; a flipped byte inside a chunk fails its
// CRC-32; a file cut anywhere gives the messages of its whole chunks and says it was cut;
// framing that does not add up is an error naming the byte.
#include "protocol/mcap.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace hil::protocol::mcap {
namespace {

struct Seen {
  std::string topic;
  std::uint64_t log_time;
  std::string data;
};

std::string sample_file(std::size_t chunk_bytes, std::size_t messages) {
  std::string file;
  Writer w([&](std::string_view b) { file.append(b); }, "", "test", chunk_bytes);
  const auto schema = w.add_schema("s", "jsonschema", "{}");
  const auto a = w.add_channel(schema, "/a", "json");
  const auto b = w.add_channel(schema, "/b", "json");
  for (std::size_t i = 0; i < messages; ++i)
    w.message(i % 3 == 0 ? b : a, 1000 + i * 10, "{\"i\":" + std::to_string(i) + "}");
  w.finish();
  return file;
}

std::vector<Seen> read_all(const std::string& file, ReadResult& r) {
  std::vector<Seen> seen;
  r = read_messages(file, [&](const MessageView& m) {
    seen.push_back({std::string(m.topic), m.log_time_ns, std::string(m.data)});
  });
  return seen;
}

TEST(McapReader, ReadsBackEveryMessageAcrossChunks) {
  const std::string file = sample_file(256, 100);
  ReadResult r;
  const auto seen = read_all(file, r);
  EXPECT_EQ(r.error, "");
  EXPECT_TRUE(r.footer);
  ASSERT_EQ(seen.size(), 100u);
  EXPECT_EQ(r.messages, 100u);
  for (std::size_t i = 0; i < seen.size(); ++i) {
    EXPECT_EQ(seen[i].topic, i % 3 == 0 ? "/b" : "/a");
    EXPECT_EQ(seen[i].log_time, 1000 + i * 10);
    EXPECT_EQ(seen[i].data, "{\"i\":" + std::to_string(i) + "}");
  }
}

TEST(McapReader, AChunkThatFailsItsCrcIsSkippedAndTheRestRead) {
  std::string file = sample_file(256, 100);
  ReadResult whole;
  const std::size_t total = read_all(file, whole).size();
  const std::size_t at = file.find("{\"i\":7}");
  ASSERT_NE(at, std::string::npos);
  file[at + 5] = '8';
  ReadResult r;
  const auto seen = read_all(file, r);
  EXPECT_EQ(r.error, "");
  EXPECT_TRUE(r.footer);
  EXPECT_EQ(r.damaged_chunks, 1u);
  EXPECT_EQ(r.damage.rfind("at byte ", 0), 0u) << r.damage;
  EXPECT_LT(seen.size(), total);  // the damaged chunk's messages are left out
  EXPECT_GT(seen.size(), 0u);     // the other chunks are read
  for (const Seen& m : seen) EXPECT_NE(m.data, "{\"i\":8}");  // the message as damaged is not
}

TEST(McapReader, AChunkWhoseLengthsDoNotAddUpIsSkipped) {
  std::string file = sample_file(256, 100);
  ReadResult whole;
  const std::size_t total = read_all(file, whole).size();
  // The second Chunk record (the first names the channels). Its uncompressed_size (after opcode,
  // length, start and end times) is not covered by the CRC.
  std::size_t at = kMagic.size(), chunks = 0;
  for (;;) {
    ASSERT_LT(at + 9, file.size());
    if (file[at] == '\x06' && ++chunks == 2) break;
    std::uint64_t length = 0;
    for (int i = 0; i < 8; ++i)
      length |= static_cast<std::uint64_t>(static_cast<unsigned char>(file[at + 1 + i])) << (8 * i);
    at += 9 + length;
  }
  file[at + 9 + 16 + 7] = '\x7f';  // uncompressed_size's top byte
  ReadResult r;
  const auto seen = read_all(file, r);
  EXPECT_EQ(r.error, "");
  EXPECT_TRUE(r.footer);
  EXPECT_EQ(r.damaged_chunks, 1u);
  EXPECT_LT(seen.size(), total);
  EXPECT_GT(seen.size(), 0u);
}

TEST(McapReader, AFileCutAnywhereGivesItsWholeChunksAndSaysSo) {
  const std::string file = sample_file(256, 60);
  ReadResult whole;
  const std::size_t total = read_all(file, whole).size();
  std::size_t previous = 0;
  for (std::size_t cut = 0; cut + 1 < file.size(); cut += 7) {
    ReadResult r;
    const auto seen = read_all(file.substr(0, cut), r);
    EXPECT_FALSE(r.footer) << cut;
    EXPECT_NE(r.error.find("cut short"), std::string::npos) << cut << ": " << r.error;
    EXPECT_GE(seen.size(), previous) << cut;  // never fewer for a longer prefix
    EXPECT_LE(seen.size(), total);
    previous = seen.size();
  }
  EXPECT_EQ(previous, total);  // the summary's bytes hold no messages
}

TEST(McapReader, NotMcapAndBadFramingAreNamed) {
  ReadResult r = read_messages("PK\x03\x04 not mcap", [](const MessageView&) {});
  EXPECT_EQ(r.error, "not an MCAP file (no magic at byte 0)");
  std::string file(kMagic);
  file += '\x05';  // a Message record of 30 bytes, with no Channel before it
  file += std::string("\x1e\0\0\0\0\0\0\0", 8);
  file += std::string(30, '\0');
  file += kMagic;
  r = read_messages(file, [](const MessageView&) {});
  EXPECT_EQ(r.error, "a message on channel 0 that no Channel record named before it at byte 17");
  std::string too_long(kMagic);
  too_long += '\x01';
  too_long += std::string("\xff\xff\xff\xff\xff\xff\xff\x7f", 8);
  r = read_messages(too_long, [](const MessageView&) {});
  EXPECT_EQ(r.error, "record 0x01 longer than what follows it at byte 8 (cut short)");
}

}  // namespace
}  // namespace hil::protocol::mcap
