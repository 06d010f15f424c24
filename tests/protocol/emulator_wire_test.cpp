// SPDX-License-Identifier: MIT
#include "protocol/emulator_wire.hpp"

#include <gtest/gtest.h>

#include <limits>

namespace hil::protocol::wire {
namespace {

template <typename T>
void round_trip(const T& body) {
  const Frame f{42, body};
  const auto bytes = encode(f);
  std::string error;
  const auto back = decode_frame(bytes, error);
  ASSERT_TRUE(back.has_value()) << error;
  EXPECT_EQ(*back, f);
}

std::string rejection(std::vector<std::uint8_t> bytes) {
  std::string error;
  return decode_frame(bytes, error) ? "accepted" : error;
}

TEST(EmulatorWireTest, EveryMessageTypeRoundTrips) {
  round_trip(Hello{1234, "balance_pid", {}});
  round_trip(Hello{1234, "balance_pid", "0123456789abcdef0123456789abcdef"});
  round_trip(HelloReply{"md25_bench",
                        {BusInfo{1, {AdapterKind::kBcm2835, 100'000}, "bcm2835 (i2c@7e804000)"},
                         BusInfo{3, {AdapterKind::kGeneric, 400'000}, "other"}},
                        {BoardInfo{"Dev1", "PCI-6221", 0x1234}, BoardInfo{"Dev2", "PCI-6221", 7}},
                        {}});
  round_trip(
      HelloReply{"maglev",
                 {},
                 {BoardInfo{"Dev1", "PCI-6221", 1}},
                 TimeConfig{TimeConfig::kVirtual, 5'000, 1'767'225'600'000'000'000, 100'000'000'000,
                            1'600'000'000, TimeConfig::kFixedCost, 2'000, 2.5, 0.5}});
  I2cTransfer t{1, {{0x68, 0, {0x3B}}, {0x68, msg_flags::kRead, std::vector<std::uint8_t>(14)}}};
  round_trip(t);
  t.time_ns = 123'456'789;
  round_trip(t);
  round_trip(Sync{1'600'000'000});
  round_trip(SyncReply{1'600'000'000});
  round_trip(Note{1'600'000'000, "daqmx_error",
                  "DAQmxCreateAIVoltageChan: -200220 (Device identifier is invalid)"});
  round_trip(I2cReply{I2cStatus::kOk, 1'560'000, 1'560'000, {{1, 2, 3}}});
  round_trip(I2cReply{I2cStatus::kAddressNack, 100'000, 0, {}});
  round_trip(ErrorReply{19, "no emulated bus 4"});
  round_trip(Ping{{9, 8, 7}});
  round_trip(Pong{{}});
  DaqRequest q;
  q.op = DaqOp::kStartClock;
  q.board = "Dev2";
  q.id = 3;
  q.period_ns = 5'000'000;
  q.count = 100;
  q.buffer = 1000;
  q.counter = DaqCounterSetup{.mode = daq::CounterMode::kX2,
                              .a_pfi = 3,
                              .b_pfi = 11,
                              .z_pfi = 4,
                              .z_enable = 1,
                              .z_phase = daq::IndexPhase::kALowBHigh,
                              .direction = daq::CountDirection::kUp,
                              .falling = 1,
                              .z_value = 0xFFFFFFFF,
                              .initial = 12};
  q.channels = {{daq::ChannelKind::kAi, 15, daq::AiTerminal::kDiff, 3, 0},
                {daq::ChannelKind::kCounter, 1, daq::AiTerminal::kRse, 0, 0xDEADBEEF}};
  round_trip(q);
  q.time_ns = 2'000'000;
  q.after_wait = 1;
  round_trip(q);
  round_trip(DaqReply{-200279,
                      123456789,
                      4'500'000,
                      9,
                      77,
                      1,
                      {0, 0xFFFFFFFF, 3277},
                      "Dev1/ai0: samples overwritten"});
}

TEST(EmulatorWireTest, NoteLayoutIsTimeKindDetail) {
  const auto bytes = encode(Frame{7, Note{0x0102030405060708ull, "refused", "x"}});
  ASSERT_EQ(bytes.size(), kHeaderSize + 8 + 2 + 7 + 2 + 1);
  EXPECT_EQ(bytes[5], 12);     // message type Note
  EXPECT_EQ(bytes[16], 0x08);  // u64 time_ns, little-endian
  EXPECT_EQ(bytes[24], 7);     // u16 length of "refused"
  EXPECT_EQ(bytes[26], 'r');
  EXPECT_EQ(bytes[33], 1);  // u16 length of "x"
  EXPECT_EQ(bytes[35], 'x');
}

TEST(EmulatorWireTest, DaqRequestRejectsUnknownOperations) {
  auto bytes = encode(Frame{1, DaqRequest{}});
  bytes[kHeaderSize + 9] = 0;  // after u64 time_ns, u8 after_wait
  std::string error;
  EXPECT_FALSE(decode_frame(bytes, error));
  EXPECT_EQ(error, "unknown DAQ operation 0");
}

TEST(EmulatorWireTest, AfterWaitIsAFlagAndAnythingElseIsRefused) {
  for (const bool daq : {false, true}) {
    auto bytes = daq ? encode(Frame{1, DaqRequest{}})
                     : encode(Frame{1, I2cTransfer{1, {{0x68, msg_flags::kRead, {0}}}}});
    bytes[kHeaderSize + 8] = 2;  // u8 after_wait, after u64 time_ns
    std::string error;
    EXPECT_FALSE(decode_frame(bytes, error)) << daq;
    EXPECT_EQ(error, "after_wait 2 is not 0 or 1");
    bytes[kHeaderSize + 8] = 1;
    const auto frame = decode_frame(bytes, error);
    ASSERT_TRUE(frame) << error;
    EXPECT_EQ(daq ? std::get<DaqRequest>(frame->body).after_wait
                  : std::get<I2cTransfer>(frame->body).after_wait,
              1);
  }
}

TEST(EmulatorWireTest, HeaderLayoutIsMagicVersionTypeSeqLength) {
  const auto bytes = encode(Frame{0x01020304, Ping{{0xAA}}});
  ASSERT_EQ(bytes.size(), 17u);
  EXPECT_EQ(std::vector<std::uint8_t>(bytes.begin(), bytes.begin() + 8),
            (std::vector<std::uint8_t>{'H', 'I', 'L', 'B', 4, 6, 0, 0}));
  EXPECT_EQ(std::vector<std::uint8_t>(bytes.begin() + 8, bytes.begin() + 16),
            (std::vector<std::uint8_t>{4, 3, 2, 1, 1, 0, 0, 0}));  // little-endian seq, length 1
}

TEST(EmulatorWireTest, ReadMessagesTravelAsLengthsOnly) {
  const auto bytes =
      encode(Frame{1, I2cTransfer{1, {{0x68, msg_flags::kRead, std::vector<std::uint8_t>(200)}}}});
  EXPECT_EQ(bytes.size(), kHeaderSize + 8 + 1 + 2 + 6);
}

TEST(EmulatorWireTest, RequestTimeLeadsThePayloadAndDefaultsToTheServerClock) {
  const auto bytes = encode(Frame{1, I2cTransfer{1, {{0x58, 0, {0}}}, 0x0102030405060708}});
  EXPECT_EQ(std::vector<std::uint8_t>(bytes.begin() + kHeaderSize, bytes.begin() + kHeaderSize + 8),
            (std::vector<std::uint8_t>{8, 7, 6, 5, 4, 3, 2, 1}));
  EXPECT_EQ(I2cTransfer{}.time_ns, kServerClock);
  EXPECT_EQ(DaqRequest{}.time_ns, kServerClock);
}

TEST(EmulatorWireTest, DaqBytesThatNameNothingStillDecode) {
  // The decoder keeps any byte of the DAQ vocabulary; the DAQ service refuses what daq::valid()
  // does not name (DaqServiceTest.BytesThatNameNothingAreRefused).
  DaqRequest q;
  q.counter.mode = static_cast<daq::CounterMode>(3);
  q.counter.z_phase = static_cast<daq::IndexPhase>(4);
  q.counter.direction = static_cast<daq::CountDirection>(0xFF);
  q.channels = {{static_cast<daq::ChannelKind>(0), 0, static_cast<daq::AiTerminal>(3), 0, 0},
                {static_cast<daq::ChannelKind>(5), 0, daq::AiTerminal::kRse, 0, 0}};
  round_trip(q);
  EXPECT_FALSE(daq::valid(q.counter.mode));
  EXPECT_FALSE(daq::valid(q.counter.z_phase));
  EXPECT_FALSE(daq::valid(q.counter.direction));
  EXPECT_FALSE(daq::valid(q.channels[0].kind));
  EXPECT_FALSE(daq::valid(q.channels[0].terminal));
  EXPECT_FALSE(daq::valid(q.channels[1].kind));
  const DaqCounterSetup defaults;
  EXPECT_TRUE(daq::valid(defaults.mode) && daq::valid(defaults.z_phase) &&
              daq::valid(defaults.direction));
}

TEST(EmulatorWireTest, HelloReplyRejectsUnknownTimeModesAndBadScales) {
  HelloReply h;
  h.time.mode = static_cast<TimeConfig::Mode>(2);
  EXPECT_EQ(rejection(encode(Frame{1, h})), "unknown time mode");
  h.time.mode = TimeConfig::kWallClock;
  h.time.cpu_time = static_cast<TimeConfig::CpuTime>(2);
  EXPECT_EQ(rejection(encode(Frame{1, h})), "unknown time mode");
  h.time.cpu_time = TimeConfig::kMeasured;
  h.time.mode = TimeConfig::kVirtual;
  h.time.cpu_scale = -1.0;
  EXPECT_EQ(rejection(encode(Frame{1, h})), "cpu_scale out of range");
  h.time.cpu_scale = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(rejection(encode(Frame{1, h})), "cpu_scale out of range");
  h.time.cpu_scale = 1.0;
  for (const double pace : {-1.0, 2e6, std::numeric_limits<double>::quiet_NaN()}) {
    h.time.pace = pace;
    EXPECT_EQ(rejection(encode(Frame{1, h})), "pace out of range") << pace;
  }
}

TEST(EmulatorWireTest, MalformedFramesAreRejectedWithAReason) {
  auto good = encode(Frame{1, I2cTransfer{1, {{0x58, 0, {0, 1}}}}});
  auto bad = good;
  bad[0] = 'X';
  EXPECT_EQ(rejection(bad), "bad magic");
  bad = good;
  bad[4] = 9;
  EXPECT_EQ(rejection(bad), "unsupported wire version 9");
  bad = good;
  bad[5] = 99;
  EXPECT_EQ(rejection(bad), "unknown message type 99");
  bad = good;
  bad[6] = 1;
  EXPECT_EQ(rejection(bad), "reserved header bits set");
  bad = good;
  bad.pop_back();
  EXPECT_EQ(rejection(bad), "frame length mismatch");
  EXPECT_EQ(rejection(std::vector<std::uint8_t>(good.begin(), good.begin() + 10)), "short header");
  auto huge = good;
  huge.at(14) = 0xFF;  // length field, bytes 12..15
  EXPECT_NE(rejection(huge).find("exceeds limit"), std::string::npos);
}

TEST(EmulatorWireTest, TransferCountsAndLengthsAreBounded) {
  I2cTransfer none{1, {}};
  EXPECT_NE(rejection(encode(Frame{1, none})).find("outside 1..42"), std::string::npos);
  I2cTransfer many{1, std::vector<I2cMessage>(43, I2cMessage{0x58, 0, {1}})};
  EXPECT_NE(rejection(encode(Frame{1, many})).find("outside 1..42"), std::string::npos);
  I2cTransfer big{1, {{0x58, msg_flags::kRead, std::vector<std::uint8_t>(8193)}}};
  EXPECT_NE(rejection(encode(Frame{1, big})).find("exceeds 8192"), std::string::npos);
  I2cTransfer max{
      1, std::vector<I2cMessage>(42, I2cMessage{0x58, 0, std::vector<std::uint8_t>(8192)})};
  EXPECT_EQ(rejection(encode(Frame{1, max})), "accepted");
}

TEST(EmulatorWireTest, TruncatedAndTrailingPayloadsAreRejected) {
  auto bytes = encode(Frame{1, ErrorReply{7, "abc"}});
  // Claim a shorter string than present: trailing bytes.
  bytes[kHeaderSize + 2] = 2;
  EXPECT_EQ(rejection(bytes), "trailing bytes in payload");
  bytes[kHeaderSize + 2] = 9;
  EXPECT_EQ(rejection(bytes), "truncated payload");
  // A Hello's token is optional, but a token cut short is truncated.
  auto hello = encode(Frame{1, Hello{7, "abc", "a-token-of-some-length"}});
  hello[kHeaderSize + 4 + 2 + 3] = 200;  // the token's length (low byte of the u16)
  EXPECT_EQ(rejection(hello), "truncated payload");
}

TEST(EmulatorWireTest, AHelloWithoutATokenDecodesAsBefore) {
  // The bytes of a Hello from before tokens: u32 pid, str client, nothing after.
  const auto with = encode(Frame{1, Hello{7, "abc", {}}});
  std::string error;
  const auto frame = decode_frame(with, error);
  ASSERT_TRUE(frame) << error;
  EXPECT_TRUE(std::get<Hello>(frame->body).token.empty());
  EXPECT_EQ(with.size(), kHeaderSize + 4 + 2 + 3);
}

}  // namespace
}  // namespace hil::protocol::wire
