// SPDX-License-Identifier: MIT
// The live view's protocol (emulator/server/foxglove.hpp) byte for byte as foxglove/ws-protocol's
// specification (spec.md) lays it out, the client messages it reads and refuses, and the server
// (live_server.hpp) against a WebSocket client: a viewer that does not read loses messages, not
// the run, and is told how many; the run's clock arrives; closing says why and closes normally.
#include "emulator/server/live_server.hpp"

#include <gtest/gtest.h>

#include <string>
#include <thread>
#include <utility>  // Boost 1.74 Asio uses std::exchange without including it
#include <vector>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include "emulator/server/foxglove.hpp"

namespace hil::emulator {
namespace {

namespace fg = foxglove;
namespace asio = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;

TEST(Foxglove, MessageDataIsOpcodeSubscriptionTimestampPayloadLittleEndian) {
  std::vector<std::uint8_t> out;
  fg::message_data(out, 0x01020304u, 0x1122334455667788ull, "{}");
  const std::vector<std::uint8_t> want{0x01, 0x04, 0x03, 0x02, 0x01, 0x88, 0x77, 0x66,
                                       0x55, 0x44, 0x33, 0x22, 0x11, '{',  '}'};
  EXPECT_EQ(out, want);
  out.clear();
  fg::time(out, 1'000'000'000ull);
  const std::vector<std::uint8_t> t{0x02, 0x00, 0xCA, 0x9A, 0x3B, 0, 0, 0, 0};
  EXPECT_EQ(out, t);
}

TEST(Foxglove, ServerInfoAdvertiseAndStatusCarryTheSpecsFields) {
  const std::string_view caps[] = {"time"};
  const std::pair<std::string, std::string> meta[] = {{"k", "v"}};
  const auto info = nlohmann::json::parse(fg::server_info("srv", caps, meta, "42"));
  EXPECT_EQ(info["op"], "serverInfo");
  EXPECT_EQ(info["name"], "srv");
  EXPECT_EQ(info["capabilities"], nlohmann::json::array({"time"}));
  EXPECT_EQ(info["metadata"]["k"], "v");
  EXPECT_EQ(info["sessionId"], "42");
  const fg::Channel ch[] = {{3, "/a", "json", "hil.a", "{\"type\":\"object\"}", "jsonschema"}};
  const auto adv = nlohmann::json::parse(fg::advertise(ch));
  EXPECT_EQ(adv["op"], "advertise");
  EXPECT_EQ(adv["channels"][0], (nlohmann::json{{"id", 3},
                                                {"topic", "/a"},
                                                {"encoding", "json"},
                                                {"schemaName", "hil.a"},
                                                {"schema", "{\"type\":\"object\"}"},
                                                {"schemaEncoding", "jsonschema"}}));
  const auto st = nlohmann::json::parse(fg::status(fg::Level::kWarning, "w"));
  EXPECT_EQ(st, (nlohmann::json{{"op", "status"}, {"level", 1}, {"message", "w"}}));
}

TEST(Foxglove, ClientMessagesAreReadOrRefusedByName) {
  auto sub = fg::parse_client(
      R"({"op":"subscribe","subscriptions":[{"id":0,"channelId":3},{"id":1.0,"channelId":4294967295}]})");
  ASSERT_TRUE(std::holds_alternative<fg::Subscribe>(sub));
  const auto& s = std::get<fg::Subscribe>(sub).subscriptions;
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].channel, 3u);
  EXPECT_EQ(s[1].id, 1u);
  EXPECT_EQ(s[1].channel, 4294967295u);
  auto un = fg::parse_client(R"({"op":"unsubscribe","subscriptionIds":[5,6]})");
  ASSERT_TRUE(std::holds_alternative<fg::Unsubscribe>(un));
  EXPECT_EQ(std::get<fg::Unsubscribe>(un).ids, (std::vector<std::uint32_t>{5, 6}));
  EXPECT_EQ(std::get<fg::Unsupported>(fg::parse_client(R"({"op":"getParameters"})")).op,
            "getParameters");
  const std::pair<const char*, const char*> bad[] = {
      {"", "not JSON"},
      {"[1]", "not a JSON object"},
      {R"({"op":1})", "no string field"},
      {R"({"op":"subscribe"})", "must be an array"},
      {R"({"op":"subscribe","subscriptions":[{"id":-1,"channelId":0}]})", "subscriptions[0]"},
      {R"({"op":"subscribe","subscriptions":[{"id":1.5,"channelId":0}]})", "subscriptions[0]"},
      {R"({"op":"subscribe","subscriptions":[{"id":4294967296,"channelId":0}]})",
       "subscriptions[0]"},
      {R"({"op":"subscribe","subscriptions":[{"id":1}]})", "subscriptions[0]"},
      {R"({"op":"unsubscribe","subscriptionIds":["1"]})", "subscriptionIds[0]"},
  };
  for (const auto& [text, says] : bad) {
    const auto m = fg::parse_client(text);
    ASSERT_TRUE(std::holds_alternative<fg::Malformed>(m)) << text;
    EXPECT_NE(std::get<fg::Malformed>(m).why.find(says), std::string::npos)
        << text << ": " << std::get<fg::Malformed>(m).why;
  }
}

/// A viewer written with Beast's client: connects with the subprotocol.
struct Viewer {
  asio::io_context io;
  websocket::stream<asio::ip::tcp::socket> ws{io};
  explicit Viewer(const std::string& endpoint) {
    const auto colon = endpoint.rfind(':');
    asio::ip::tcp::resolver r(io);
    asio::connect(ws.next_layer(),
                  r.resolve(endpoint.substr(0, colon), endpoint.substr(colon + 1)));
    ws.set_option(websocket::stream_base::decorator([](websocket::request_type& req) {
      req.set(beast::http::field::sec_websocket_protocol, "foxglove.websocket.v1");
    }));
    ws.handshake(endpoint, "/");
  }
  std::pair<bool, std::string> read() {
    beast::flat_buffer b;
    ws.read(b);
    return {ws.got_text(), beast::buffers_to_string(b.data())};
  }
  nlohmann::json read_json(std::string_view op) {
    for (;;) {
      auto [text, data] = read();
      if (!text) continue;
      auto j = nlohmann::json::parse(data);
      if (j["op"] == op) return j;
    }
  }
};

template <typename F>
void wait_until(F done) {  // a condition, polled; fails after 10 s
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (!done()) {
    ASSERT_LT(std::chrono::steady_clock::now(), until);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

TEST(LiveServer, AViewerThatDoesNotReadLosesMessagesNotTheRunAndIsToldHowMany) {
  LiveServer live(LiveOptions{"127.0.0.1:0", "test", 4, 4096, std::chrono::milliseconds(20)});
  live.channel(0, "/a", "hil.a", "{}");
  Viewer v(live.endpoint());
  EXPECT_EQ(v.read_json("serverInfo")["capabilities"], nlohmann::json::array({"time"}));
  EXPECT_EQ(v.read_json("advertise")["channels"][0]["topic"], "/a");
  v.ws.text(true);
  v.ws.write(
      asio::buffer(std::string(R"({"op":"subscribe","subscriptions":[{"id":7,"channelId":0}]})")));
  wait_until([&] { return live.stats().subscriptions == 1; });
  const std::string payload(1000, 'x');
  constexpr int kMessages = 20000;  // 20 MB: far more than the socket and a 4 KiB queue hold
  for (int i = 0; i < kMessages; ++i) live.message(0, 1000 + i, payload);
  live.time(5555);
  wait_until([&] {
    const auto s = live.stats();
    return s.messages_sent + s.messages_dropped == kMessages;
  });
  EXPECT_GT(live.stats().messages_dropped, 0u);
  // What arrives is in order, framed as the spec says, and the viewer hears what it missed.
  std::uint64_t last = 0;
  bool told = false, clock = false;
  while (!told || !clock) {
    auto [text, data] = v.read();
    if (text) {
      const auto j = nlohmann::json::parse(data);
      if (j["op"] == "status" && j["level"] == 1 &&
          j["message"].get<std::string>().find("dropped") != std::string::npos)
        told = true;
      continue;
    }
    ASSERT_GE(data.size(), 9u);
    if (data[0] == 0x02) {
      std::uint64_t t = 0;
      for (int i = 0; i < 8; ++i) t |= std::uint64_t(std::uint8_t(data[1 + i])) << (8 * i);
      EXPECT_EQ(t, 5555u);
      clock = true;
      continue;
    }
    ASSERT_EQ(data[0], 0x01);
    ASSERT_EQ(data.size(), 13 + payload.size());
    EXPECT_EQ(std::uint8_t(data[1]), 7);
    std::uint64_t t = 0;
    for (int i = 0; i < 8; ++i) t |= std::uint64_t(std::uint8_t(data[5 + i])) << (8 * i);
    EXPECT_GT(t, last);
    last = t;
  }
  // Closing: the reason, then a normal close.
  std::thread closer([&] { live.close("bye", std::chrono::seconds(5)); });
  bool bye = false;
  beast::error_code ec;
  for (;;) {
    beast::flat_buffer b;
    v.ws.read(b, ec);
    if (ec) break;
    if (v.ws.got_text() && beast::buffers_to_string(b.data()).find("\"bye\"") != std::string::npos)
      bye = true;
  }
  closer.join();
  EXPECT_TRUE(bye);
  EXPECT_EQ(ec, websocket::error::closed);
  EXPECT_EQ(v.ws.reason().code, websocket::close_code::normal);
}

TEST(LiveServer, AtTheEndAViewerThatIsBehindIsToldWhatItMissedAndClosedNormally) {
  LiveServer live(LiveOptions{"127.0.0.1:0", "test", 4, 1 << 20, std::chrono::milliseconds(20)});
  live.channel(0, "/a", "hil.a", "{}");
  Viewer v(live.endpoint());
  v.read_json("advertise");
  v.ws.text(true);
  v.ws.write(
      asio::buffer(std::string(R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":0}]})")));
  wait_until([&] { return live.stats().subscriptions == 1; });
  const std::string payload(1000, 'y');
  constexpr std::uint64_t kMessages = 30000;  // 30 MB, not read until the end
  for (std::uint64_t i = 0; i < kMessages; ++i) live.message(0, 1 + i, payload);
  live.time(kMessages);
  // The viewer read nothing while the run made them; it reads during the close, which gives it
  // 200 ms to take what is queued. What it gets: data in order, then how much it missed, then
  // the reason. (Drops are said as they happen too; a warning the viewer's full socket could
  // not take then is in the queue behind the data.)
  std::uint64_t data = 0, at = 0, last_data = 0, last_warning = 0, bye = 0;
  std::string missed;
  std::thread reader([&] {
    beast::error_code ec;
    for (;;) {
      beast::flat_buffer b;
      v.ws.read(b, ec);
      if (ec) break;
      ++at;
      const std::string m = beast::buffers_to_string(b.data());
      if (!v.ws.got_text()) {
        if (m[0] == 0x01) {
          ++data;
          last_data = at;
        }
        continue;
      }
      const auto j = nlohmann::json::parse(m);
      if (j["op"] != "status") continue;
      if (j["level"] == 1) {
        missed = j["message"];
        last_warning = at;
      }
      if (j["message"] == "bye") bye = at;
    }
  });
  live.close("bye", std::chrono::milliseconds(200));
  reader.join();
  const LiveStats s = live.stats();
  EXPECT_EQ(s.messages_sent + s.messages_dropped, kMessages);
  EXPECT_GT(s.messages_dropped, 0u);
  // The last warning counts every message the viewer missed, and the reason comes last. (Whether
  // a warning follows the last data depends on whether anything was still queued at the close:
  // if the socket had taken it all, the last warning is one said during the run.)
  EXPECT_NE(missed.find("dropped"), std::string::npos) << missed;
  EXPECT_GT(bye, 0u) << "the viewer read during the close, so the reason reached it";
  EXPECT_GT(bye, last_warning);
  EXPECT_GT(bye, last_data);
  EXPECT_NE(missed.find("(" + std::to_string(s.messages_dropped) + " in all)"), std::string::npos)
      << missed << " / " << s.messages_dropped << " dropped";
  EXPECT_EQ(data, s.messages_sent);
}

TEST(LiveServer, RefusesABadListenAddressByName) {
  EXPECT_THROW(LiveServer(LiveOptions{"127.0.0.1:70000", "t"}), std::invalid_argument);
  EXPECT_THROW(LiveServer(LiveOptions{"x:", "t"}), std::invalid_argument);
  LiveServer a(LiveOptions{"127.0.0.1:0", "t"});
  try {
    LiveServer b(LiveOptions{a.endpoint(), "t"});
    FAIL() << "a taken port was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot listen there"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace hil::emulator
