// SPDX-License-Identifier: MIT
// The run verdict's rules (docs/verdict.md), one case per rule: what happened -> result, exit code
// and the headline cause. The integration tests (test_verdict.py) reach the same function
// through real controllers; here every branch is reached, including the ones no shipped
// controller provokes (an engine that leaves no results, a watchdog stop, a controller that
// never makes a bridge call).
#include <signal.h>

#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "apps/hil/verdict.hpp"

namespace hil::app {
namespace {

using nlohmann::json;

emulator::Scenario scenario(bool with_assertion = true) {
  emulator::Scenario s;
  s.duration_s = 10.0;
  if (with_assertion) {
    emulator::AssertionSpec a;
    a.name = "upright";
    a.signal = "plant.tilt_deg";
    s.assertions.push_back(a);
  }
  return s;
}

/// The engine's summary of a run that reached `end_s` with every assertion as given.
json engine(double end_s, bool passed = true, int i2c = 500) {
  return json{{"engine_time_s", end_s},
              {"requests", {{"i2c", i2c}, {"daq", 0}}},
              {"assertions", json::array({{{"name", "upright"}, {"passed", passed}}})}};
}

/// A controller stopped by the run at the end with SIGINT, as a clean run ends.
ControllerEnd stopped_by_sigint() {
  ControllerEnd c;
  c.stop_signals = {SIGINT};
  c.signal = SIGINT;
  return c;
}

ControllerEnd exited(int code) {
  ControllerEnd c;
  c.exited = true;
  c.exit_code = code;
  return c;
}

ControllerEnd killed(int sig) {
  ControllerEnd c;
  c.signal = sig;
  return c;
}

struct Case {
  const char* name;
  emulator::Scenario s;
  Inputs in;
  const char* result;
  int exit_code;
  const char* how;  ///< headline cause, "" for PASS
};

Inputs inputs(ControllerEnd c, json eng, double end_s) {
  Inputs in;
  in.controller = std::move(c);
  in.engine = std::move(eng);
  in.end_s = end_s;
  return in;
}

std::vector<Case> cases() {
  std::vector<Case> v;
  const auto add = [&](const char* name, emulator::Scenario s, Inputs in, const char* result,
                       int code, const char* how) {
    v.push_back({name, std::move(s), std::move(in), result, code, how});
  };
  add("clean run stopped by SIGINT", scenario(), inputs(stopped_by_sigint(), engine(10), 10),
      "PASS", 0, "");
  {
    ControllerEnd c = stopped_by_sigint();
    c.exited = true;
    c.exit_code = 0;
    c.signal = 0;
    add("exits 0 after the stop signal", scenario(), inputs(c, engine(10), 10), "PASS", 0, "");
  }
  add("an assertion failed", scenario(), inputs(stopped_by_sigint(), engine(10, false), 10), "FAIL",
      1, "assertion_failed");
  add("exit 3 at 1.1 s", scenario(), inputs(exited(3), engine(1.1), 1.1), "FAIL", 1,
      "controller_failed");
  add("exit 0 at 1.1 s", scenario(), inputs(exited(0), engine(1.1), 1.1), "FAIL", 1, "ended_early");
  add("SIGSEGV at 2.5 s", scenario(), inputs(killed(SIGSEGV), engine(2.5), 2.5), "FAIL", 1,
      "controller_killed");
  add("SIGKILL from outside at 2.5 s, no results", scenario(), inputs(killed(SIGKILL), json(), 2.5),
      "FAIL", 1, "controller_killed");
  {
    ControllerEnd c = stopped_by_sigint();
    c.exited = true;
    c.exit_code = 4;
    c.signal = 0;
    add("exit 4 after the stop signal", scenario(), inputs(c, engine(10), 10), "FAIL", 1,
        "controller_failed");
  }
  {
    ControllerEnd c;
    c.stop_signals = {SIGINT, SIGTERM, SIGKILL};
    c.signal = SIGKILL;
    add("ignored SIGINT and SIGTERM", scenario(), inputs(c, engine(10), 10), "FAIL", 1,
        "did_not_stop");
  }
  {
    ControllerEnd c = stopped_by_sigint();
    c.watchdog = true;
    add("stopped by the watchdog", scenario(), inputs(c, engine(3), 3), "FAIL", 1, "hung");
  }
  add("no I2C and no DAQ request", scenario(), inputs(stopped_by_sigint(), engine(10, true, 0), 10),
      "FAIL", 1, "idle");
  {
    emulator::Scenario s = scenario();
    s.require_device_use = false;
    add("no request, allowed", s, inputs(stopped_by_sigint(), engine(10, true, 0), 10), "PASS", 0,
        "");
  }
  {
    Inputs in = inputs(exited(0), json(), -1);
    add("the engine left no results", scenario(), in, "ERROR", 3, "engine_failed");
  }
  {
    // exit_group() at 0.14 s: no results, the trace ends there, nobody stopped it.
    Inputs in = inputs(exited(0), json(), 0.14);
    add("ended by itself without results, files to 0.14 s", scenario(), in, "FAIL", 1,
        "ended_early");
    in = inputs(exited(9), json(), 0.14);
    add("exit 9 by itself without results, files to 0.14 s", scenario(), in, "FAIL", 1,
        "controller_failed");
  }
  // A wrapper's probe hosted the in-process engine and exited at 0.033 s; the controller ran on
  // without devices until it was stopped at the end.
  add("stopped at the end, emulation ended at 0.033 s", scenario(),
      inputs(stopped_by_sigint(), engine(0.033), 0.033), "FAIL", 1, "ended_early");
  {
    json nacked = engine(10, true, 500);
    nacked["failures"] = {{"i2c-1: address NACK at 0x50", 500}};
    add("every I2C transfer NACKed", scenario(), inputs(stopped_by_sigint(), nacked, 10), "FAIL", 1,
        "idle");
    nacked["failures"] = {{"i2c-1: address NACK at 0x50", 499}};
    add("one I2C transfer answered", scenario(), inputs(stopped_by_sigint(), nacked, 10), "PASS", 0,
        "");
    nacked["failures"] = {{"i2c-1: address NACK at 0x50", 500}};
    nacked["requests"]["daq"] = 3;
    add("I2C NACKed but DAQ used", scenario(), inputs(stopped_by_sigint(), nacked, 10), "PASS", 0,
        "");
  }
  {
    // The false PASS this test was written for: no bridge call, no engine, no assertion.
    Inputs in = inputs(exited(0), json(), -1);
    in.engine_started = false;
    add("never called the bridge, exits 0 at once, no assertions", scenario(false), in, "FAIL", 1,
        "ended_early");
  }
  {
    Inputs in = inputs(stopped_by_sigint(), json(), -1);
    in.engine_started = false;
    add("never called the bridge, stopped at the end, no assertions", scenario(false), in, "FAIL",
        1, "idle");
  }
  {
    Inputs in = inputs(stopped_by_sigint(), json(), -1);
    in.engine_started = false;
    add("never called the bridge, with assertions", scenario(), in, "FAIL", 1, "idle");
  }
  {
    emulator::Scenario s = scenario(false);
    s.ends = emulator::RunEnds::kByItself;
    s.require_device_use = false;
    Inputs in = inputs(exited(0), json(), -1);
    in.engine_started = false;
    add("a one-shot program of time alone, no bridge call", s, in, "PASS", 0, "");
  }
  {
    emulator::Scenario s = scenario();
    s.ends = emulator::RunEnds::kByItself;
    add("one-shot exits 0 early", s, inputs(exited(0), engine(0.4), 0.4), "PASS", 0, "");
    add("one-shot exits 1", s, inputs(exited(1), engine(0.4), 0.4), "FAIL", 1, "controller_failed");
    add("one-shot still running at the end", s, inputs(stopped_by_sigint(), engine(10), 10), "FAIL",
        1, "did_not_end");
    add("one-shot killed", s, inputs(killed(SIGABRT), engine(0.4), 0.4), "FAIL", 1,
        "controller_killed");
    s.expect_exit = 2;
    add("one-shot expected to exit 2 exits 0", s, inputs(exited(0), engine(0.4), 0.4), "FAIL", 1,
        "controller_failed");
  }
  {
    Inputs in = inputs(stopped_by_sigint(), engine(10), 10);
    in.bridge = json{{"refused", "futex wait without timeout in thread 2"}};
    add("the bridge refused a call", scenario(), in, "INVALID", 2, "refused");
  }
  {
    Inputs in = inputs(stopped_by_sigint(), engine(10), 10);
    in.engine["write_error"] = "trace.csv: No space left on device (ENOSPC)";
    add("a run file failed", scenario(), in, "ERROR", 3, "write_failed");
  }
  {
    Inputs in = inputs(killed(SIGKILL), json(), -1);
    in.disk_free = 4096;
    add("the disk is full and no results", scenario(), in, "ERROR", 3, "write_failed");
  }
  {
    Inputs in = inputs(stopped_by_sigint(), engine(10, false), 10);
    in.file_problems = {"bus.pcapng: cut at t = 9.2 s"};
    add("error outranks fail", scenario(), in, "ERROR", 3, "write_failed");
  }
  {
    Inputs in = inputs(stopped_by_sigint(), engine(4, false), 4);
    in.interrupted = true;
    add("Ctrl-C outranks everything", scenario(), in, "INTERRUPTED", 130, "interrupted");
  }
  {
    ControllerEnd c = stopped_by_sigint();
    c.runner_killed = true;
    c.status_known = false;
    add("hil run was killed", scenario(), inputs(c, json(), 3), "ERROR", 3, "runner_killed");
  }
  // Served runs: no controller of ours; each client hil exec ran is judged by its end.
  {
    ControllerEnd none;
    none.started = false;
    json eng = engine(10);
    eng["client_exits"] =
        json::array({{{"pid", 7}, {"program", "ctl"}, {"t_s", 10.0}, {"signal", "SIGINT"}}});
    add("served: the client stopped at the end", scenario(), inputs(none, eng, 10), "PASS", 0, "");
    eng["client_exits"] =
        json::array({{{"pid", 7}, {"program", "ctl"}, {"t_s", 1.5}, {"exit_code", 3}}});
    add("served: a client exited 3", scenario(), inputs(none, eng, 10), "FAIL", 1,
        "controller_failed");
    eng["client_exits"] =
        json::array({{{"pid", 7}, {"program", "ctl"}, {"t_s", 2.0}, {"signal", "SIGSEGV"}}});
    add("served: a client crashed", scenario(), inputs(none, eng, 10), "FAIL", 1,
        "controller_killed");
    eng["client_exits"] =
        json::array({{{"pid", 7}, {"program", "ctl"}, {"t_s", 10.0}, {"signal", "SIGKILL"}}});
    add("served: a client had to be killed", scenario(), inputs(none, eng, 10), "FAIL", 1,
        "did_not_stop");
    eng.erase("client_exits");
    add("served: the clients left early", scenario(), inputs(none, engine(6), 6), "FAIL", 1,
        "ended_early");
    Inputs in = inputs(none, engine(10), 10);
    in.no_client = true;
    add("served: nobody connected", scenario(), in, "FAIL", 1, "no_client");
  }
  {
    // The in-process engine could not start; the controller then failed at its first device call.
    Inputs in = inputs(exited(1), json(), 0);
    in.bridge = json{{"engine_error", "scenario.toml:3: key 'x': unknown key"}};
    add("the in-process engine could not start", scenario(), in, "ERROR", 3, "engine_failed");
  }
  {
    // Faults declared, and the engine reported nothing (no bridge call was made): none acted.
    emulator::Scenario s = scenario(false);
    s.faults.emplace_back().name = "f";
    s.require_device_use = false;
    s.ends = emulator::RunEnds::kByItself;
    add("faults, but no engine results", s, inputs(exited(0), json(), 0), "INVALID", 2,
        "fault_not_applied");
    s.faults[0].optional = true;
    add("optional faults, no engine results", s, inputs(exited(0), json(), 0), "PASS", 0, "");
  }
  {
    // A replay without engine results replayed nothing.
    emulator::Scenario s = scenario();
    Inputs in = inputs(stopped_by_sigint(), engine(10), 10);
    in.replay_faults = true;
    add("a replay the engine did not report", s, in, "INVALID", 2, "fault_replay_diverged");
  }
  return v;
}

TEST(VerdictTest, EveryRuleOfDocsVerdict) {
  for (Case& c : cases()) {
    SCOPED_TRACE(c.name);
    c.in.scenario = &c.s;
    const Verdict v = decide(c.in);
    EXPECT_EQ(v.result, c.result);
    EXPECT_EQ(v.exit_code, c.exit_code);
    EXPECT_EQ(v.how, c.how);
    EXPECT_FALSE(v.why.empty());
    // PASS has no cause; anything else lists its headline among the causes.
    if (std::string(c.result) == "PASS") {
      EXPECT_TRUE(v.causes.empty()) << v.causes.dump();
    } else {
      bool listed = false;
      for (const auto& k : v.causes) listed = listed || k["how"] == c.how;
      EXPECT_TRUE(listed) << v.causes.dump();
    }
  }
}

TEST(VerdictTest, EveryFailureIsListedNotOnlyTheHeadline) {
  // A controller that crashes early also leaves its assertion failing: both are causes.
  emulator::Scenario s = scenario();
  Inputs in = inputs(killed(SIGSEGV), engine(2.5, false), 2.5);
  in.scenario = &s;
  const Verdict v = decide(in);
  ASSERT_EQ(v.causes.size(), 2u) << v.causes.dump();
  EXPECT_EQ(v.causes[0]["how"], "controller_killed");
  EXPECT_EQ(v.causes[1]["how"], "assertion_failed");
  EXPECT_NE(v.why.find("SIGSEGV"), std::string::npos) << v.why;
  EXPECT_NE(v.why.find("2.5"), std::string::npos) << v.why;
}

TEST(VerdictTest, SignalNames) {
  EXPECT_EQ(signal_name(SIGSEGV), "SIGSEGV");
  EXPECT_EQ(signal_name(SIGKILL), "SIGKILL");
  EXPECT_EQ(signal_name(1000), "signal 1000");
}

}  // namespace
}  // namespace hil::app
