// SPDX-License-Identifier: MIT
#include "apps/hil/verdict.hpp"

#include <signal.h>
#include <string.h>

#include <algorithm>

#include <fmt/format.h>

namespace hil::app {

std::string signal_name(int sig) {
  const char* abbrev = ::sigabbrev_np(sig);
  return abbrev != nullptr ? fmt::format("SIG{}", abbrev) : fmt::format("signal {}", sig);
}

nlohmann::json Verdict::to_json() const {
  nlohmann::json j{{"result", result}, {"exit_code", exit_code}, {"causes", causes}};
  if (!how.empty()) j["how"] = how;
  j["why"] = why;
  return j;
}

namespace {

/// Severity of a cause class: the headline is the most severe, then the first found.
int rank(const std::string& cls) {
  if (cls == "interrupted") return 4;
  if (cls == "error") return 3;
  if (cls == "invalid") return 2;
  return 1;  // fail
}

std::string at_time(double t, double duration) {
  return t >= 0 ? fmt::format(" at t = {:.6f} s of {} s", t, duration) : std::string();
}

}  // namespace

Verdict decide(const Inputs& in) {
  const emulator::Scenario& s = *in.scenario;
  Verdict v;
  auto cause = [&](const char* cls, const char* how, std::string why) {
    v.causes.push_back({{"class", cls}, {"how", how}, {"why", std::move(why)}});
  };
  const ControllerEnd& c = in.controller;

  if (in.interrupted)
    cause("interrupted", "interrupted", "the run was interrupted (Ctrl-C or SIGTERM to hil)");
  if (c.runner_killed)
    cause("error", "runner_killed",
          "hil run was killed before the end of the run; its guardian stopped the controller (exit "
          "status unknown)");

  // The in-process engine could not start (the bridge says why): infrastructure, not the
  // controller's failure, although the controller then fails at its first device call.
  if (in.bridge.is_object() && in.bridge.contains("engine_error") &&
      in.bridge["engine_error"].is_string())
    cause("error", "engine_failed",
          "the in-process engine could not start: " + in.bridge["engine_error"].get<std::string>());
  // The seccomp bridge's supervisor failed (docs/seccomp.md): calls it should have served did not
  // reach the engine, so the run did not test what was asked.
  if (in.bridge.is_object() && in.bridge.contains("bridge_error") &&
      in.bridge["bridge_error"].is_string())
    cause("error", "bridge_failed",
          "the seccomp bridge failed: " + in.bridge["bridge_error"].get<std::string>());
  // What the bridge refused to do: the run cannot be evaluated as asked.
  if (in.bridge.is_object() && in.bridge.contains("refused") && in.bridge["refused"].is_string())
    cause("invalid", "refused",
          "the bridge refused a call: " + in.bridge["refused"].get<std::string>());

  // The engine and its files.
  if (in.engine.is_object() && in.engine.contains("write_error"))
    cause("error", "write_failed",
          fmt::format("a run file could not be written: {}",
                      in.engine["write_error"].get<std::string>()));
  for (const std::string& p : in.file_problems) cause("error", "write_failed", p);
  const bool have_results = in.engine.is_object() && in.engine.contains("assertions");
  if (!have_results && in.disk_free >= 0)
    cause("error", "write_failed",
          fmt::format("the disk holding the run directory is full ({} bytes free): the engine's "
                      "results could not be "
                      "written",
                      in.disk_free));

  // The controller's end against the scenario's rule.
  const bool reached_end =
      !c.stop_signals.empty() || (in.end_s >= 0 && in.end_s >= s.duration_s - 1e-9);
  const double t = in.end_s;
  // No results, but the run's files say how far it got, and nobody stopped it: it ended there by
  // itself (e.g. the exit_group system call, which skips the C library's exit and the bridge's
  // end of run). Its missing results are then its own doing, not the engine's.
  const bool ended_short_by_itself = !have_results && in.engine_started && c.started &&
                                     c.status_known && c.exited && c.stop_signals.empty() &&
                                     in.end_s >= 0 && in.end_s < s.duration_s - 1e-3;
  if (c.started && c.status_known && !c.runner_killed) {
    const bool ours =
        std::find(c.stop_signals.begin(), c.stop_signals.end(), c.signal) != c.stop_signals.end();
    const std::string status = c.exited ? fmt::format("exited with status {}", c.exit_code)
                                        : fmt::format("was killed by {}", signal_name(c.signal));
    if (c.watchdog) {
      cause("fail", "hung",
            fmt::format("the controller stopped making bridge calls{} and was stopped by hil's "
                        "wall-clock watchdog (a "
                        "busy loop, or blocked on real I/O)",
                        at_time(t, s.duration_s)));
    } else if (s.ends == emulator::RunEnds::kAtDuration) {
      if (!reached_end && !have_results && in.engine_started && c.exited &&
          c.exit_code == s.expect_exit && !ended_short_by_itself) {
        // The engine ran but left no results and no file says how far the run got: the missing
        // results are the cause (engine_failed below). A controller that never started the
        // engine, or whose files end early with nobody having stopped it, ended early for certain.
      } else if (!reached_end && in.interrupted) {
        // Interrupted: it ended early because it was asked to (the interrupted cause says so).
      } else if (!reached_end) {
        if (c.exited && c.exit_code == s.expect_exit)
          cause("fail", "ended_early",
                fmt::format("the controller {}{}: it must run until duration_s (or set [run] ends "
                            "= \"by_itself\")",
                            status, at_time(t, s.duration_s)));
        else if (c.exited)
          cause("fail", "controller_failed",
                fmt::format("the controller {}{}", status, at_time(t, s.duration_s)));
        else
          cause("fail", "controller_killed",
                fmt::format("the controller {}{}", status, at_time(t, s.duration_s)));
      } else if (c.exited && c.exit_code != s.expect_exit) {
        cause("fail", "controller_failed",
              fmt::format("stopped at the end of the run, the controller {} (expected {})", status,
                          s.expect_exit));
      } else if (!c.exited && !ours) {
        cause("fail", "controller_killed",
              fmt::format("at the end of the run the controller {}", status));
      } else if (!c.exited && c.signal == SIGKILL) {
        cause("fail", "did_not_stop",
              "the controller ignored SIGINT and SIGTERM at the end of the run and was killed "
              "(SIGKILL): its shutdown "
              "path never ran");
      }
      if (have_results && !in.interrupted && !c.stop_signals.empty() && t >= 0 &&
          t < s.duration_s - 1e-3) {
        // Stopped at the end, but the emulation stopped long before: the process that hosted the
        // in-process engine (the first of the run to use a device) ended early, and the
        // controller ran on without devices.
        cause("fail", "ended_early",
              fmt::format("the emulation ended at t = {:.6f} s of {} s, although the controller "
                          "ran until it was "
                          "stopped: the process that hosted the in-process engine (the first of "
                          "the run to use a "
                          "device, e.g. a probe in a wrapper script) ended early",
                          t, s.duration_s));
      }
    } else {  // by_itself
      if (reached_end && c.stop_signals.size() > 0)
        cause("fail", "did_not_end",
              fmt::format(
                  "the controller was still running at duration_s = {} s and was stopped with {}",
                  s.duration_s, signal_name(c.stop_signals.front())));
      else if (c.exited && c.exit_code != s.expect_exit)
        cause("fail", "controller_failed",
              fmt::format("the controller {}{} (expected {})", status, at_time(t, s.duration_s),
                          s.expect_exit));
      else if (!c.exited)
        cause("fail", "controller_killed",
              fmt::format("the controller {}{}", status, at_time(t, s.duration_s)));
    }
  }

  if (in.no_client)
    cause("fail", "no_client",
          "no client made a device or time request during the run (a connection that only watched "
          "a program, such as "
          "hil exec's, does not count): nothing was tested");
  // Served runs: how each program `hil exec` ran ended, judged like hil run's controller.
  if (!c.started && in.engine.is_object() && in.engine.contains("client_exits"))
    for (const auto& e : in.engine["client_exits"]) {
      const double te = e.value("t_s", -1.0);
      const std::string who =
          fmt::format("the client {} (pid {})", e.value("program", std::string("?")),
                      e.value("pid", std::uint64_t{0}));
      const bool at_end = te >= s.duration_s - 1e-9;
      if (e.contains("exit_code")) {
        const int code = e["exit_code"].get<int>();
        if (code != s.expect_exit)
          cause("fail", "controller_failed",
                fmt::format("{} exited with status {}{} (expected {})", who, code,
                            at_time(te, s.duration_s), s.expect_exit));
      } else {
        const std::string sig = e.value("signal", std::string("?"));
        if (at_end && sig == "SIGKILL")
          cause("fail", "did_not_stop",
                who +
                    " ignored SIGINT and SIGTERM at the end of the run and was killed (SIGKILL): "
                    "its shutdown path "
                    "never ran");
        else if (!(at_end && (sig == "SIGINT" || sig == "SIGTERM")))
          cause("fail", "controller_killed",
                fmt::format("{} was killed by {}{}", who, sig, at_time(te, s.duration_s)));
      }
    }
  // Served runs (hil serve --run-dir): no controller process of ours, but clients that left
  // before the run's duration ended it early.
  if (!c.started && !in.interrupted && !in.no_client && s.ends == emulator::RunEnds::kAtDuration &&
      in.end_s >= 0 && in.end_s < s.duration_s - 1e-9)
    cause("fail", "ended_early",
          fmt::format("the clients left at t = {:.3f} s, before duration_s = {} s", in.end_s,
                      s.duration_s));

  // The engine's results: missing although it ran is the engine's failure, unless the controller
  // was killed (then the loss is a consequence, already a cause).
  if (!have_results && in.engine_started && !c.runner_killed && in.disk_free < 0) {
    const bool killed = c.started && c.status_known && !c.exited;
    if (!killed && !ended_short_by_itself)
      cause("error", "engine_failed",
            "the engine wrote no results (engine.json missing): assertions could not be evaluated");
  }
  // A controller that never used an emulated device tested nothing: by the engine's request
  // counts, or because it never made a bridge call at all (the in-process engine never started).
  // A transfer that failed (an address NACK: a wrong address) tested no device either.
  long long i2c = 0, daq = 0, i2c_failed = 0;
  if (have_results && in.engine.contains("requests")) {
    i2c = in.engine["requests"].value("i2c", 0LL);
    daq = in.engine["requests"].value("daq", 0LL);
    if (in.engine.contains("failures") && in.engine["failures"].is_object())
      for (const auto& [what, n] : in.engine["failures"].items())
        if (what.starts_with("i2c-") && n.is_number_integer()) i2c_failed += n.get<long long>();
  }
  const bool no_requests = have_results && in.engine.contains("requests") && i2c + daq == 0;
  const bool none_answered =
      have_results && in.engine.contains("requests") && i2c > 0 && daq == 0 && i2c_failed >= i2c;
  const bool never_called = !have_results && !in.engine_started;
  if (c.started && s.require_device_use && (no_requests || never_called || none_answered))
    cause(
        "fail", "idle",
        never_called ? "the controller made no bridge call (no emulated device opened): nothing "
                       "was tested ([run] "
                       "require_device_use = false allows it)"
        : none_answered
            ? fmt::format(
                  "no device answered: each of the controller's {} I2C transfer(s) failed (a wrong "
                  "address?) and it made no DAQmx request: nothing was tested",
                  i2c)
            : "the controller made no I2C transfer and no DAQmx request: nothing was tested ([run] "
              "require_device_use = false allows it)");
  if (have_results) {
    std::vector<std::string> failed;
    for (const auto& a : in.engine["assertions"])
      if (!a.value("passed", false))
        failed.push_back(
            a.value("name", std::string("?")) +
            (a.contains("detail") ? " (" + a["detail"].get<std::string>() + ")" : std::string()));
    if (!failed.empty()) {
      std::string list;
      for (const auto& f : failed) list += (list.empty() ? "" : "; ") + f;
      cause("fail", "assertion_failed",
            fmt::format("{} of {} assertion(s) failed: {}", failed.size(),
                        in.engine["assertions"].size(), list));
    }
  } else if (!s.assertions.empty()) {
    cause("fail", "not_evaluated",
          in.engine_started ? "the assertions were not evaluated (no engine results)"
                            : "the controller made no bridge call, so nothing was emulated and no "
                              "assertion evaluated");
  }

  // A replay that left its log: the run is not the one it claims to repeat.
  // (First: a replay that diverged is why its faults may not have taken effect.) Without engine
  // results nothing was replayed.
  if (in.replay_faults) {
    const nlohmann::json* r = nullptr;
    if (in.engine.contains("faults") && in.engine["faults"].is_object() &&
        in.engine["faults"].contains("replay") && in.engine["faults"]["replay"].is_object())
      r = &in.engine["faults"]["replay"];
    if (r == nullptr)
      cause("invalid", "fault_replay_diverged",
            "the run was to replay a faults.jsonl but the engine did not report replaying it");
    else if (r->contains("diverged") && (*r)["diverged"].is_string())
      cause("invalid", "fault_replay_diverged",
            fmt::format("the run did not replay its log: {}", (*r)["diverged"].get<std::string>()));
  }

  // A fault that was asked for and never took effect: the run did not test what it claims
  // (docs/faults.md). Unless the fault is marked optional. Without engine results (no bridge
  // call, or the engine failed) none took effect.
  const bool every_fault_optional =
      std::all_of(s.faults.begin(), s.faults.end(), [](const auto& f) { return f.optional; });
  if (!have_results && !every_fault_optional)
    cause("invalid", "fault_not_applied",
          c.started && c.status_known && !c.exited
              ? fmt::format("the scenario declares faults, but the engine's results were lost "
                            "(the controller was killed by {} before it reported them): whether "
                            "they took effect is unknown",
                            signal_name(c.signal))
              : std::string("the scenario declares faults, but the engine reported no results: "
                            "none of them took effect"));
  if (have_results && !s.faults.empty()) {
    const bool reported = in.engine.contains("faults") && in.engine["faults"].is_object() &&
                          in.engine["faults"].contains("declared") &&
                          in.engine["faults"]["declared"].is_array() &&
                          in.engine["faults"]["declared"].size() == s.faults.size();
    if (!reported)
      cause("invalid", "fault_not_applied",
            "the engine did not report how often each declared fault took effect");
    else
      for (const auto& f : in.engine["faults"]["declared"]) {
        if (f.value("applied", std::uint64_t{0}) > 0 || f.value("optional", false)) continue;
        const double from = f.value("from_s", 0.0);
        std::string window = f.contains("for_s") && f["for_s"].is_number()
                                 ? fmt::format("[{}, {}) s", from, from + f["for_s"].get<double>())
                                 : fmt::format("from {} s on", from);
        if (f.contains("after_event") && f["after_event"].is_string())
          window =
              f.contains("opened_s") && f["opened_s"].is_number()
                  ? fmt::format("{} after its \"{}\" event at {} s", window,
                                f["after_event"].get<std::string>(), f["opened_s"].get<double>())
                  : fmt::format("{} after a \"{}\" event, which never came,", window,
                                f["after_event"].get<std::string>());
        cause("invalid", "fault_not_applied",
              fmt::format("fault \"{}\" ({} on {}) never took effect in its window {} of a {} s "
                          "run: the run did not test what the scenario asks (optional = true "
                          "allows it)",
                          f.value("name", std::string("?")), f.value("kind", std::string("?")),
                          f.value("target", std::string("?")), window, s.duration_s));
      }
  }

  if (v.causes.empty()) {
    v.result = "PASS";
    v.exit_code = kExitPass;
    v.why = s.assertions.empty()
                ? "the controller ran as the scenario expects (no assertions)"
                : fmt::format("every assertion held ({}) and the controller ended as expected",
                              s.assertions.size());
    return v;
  }
  const nlohmann::json* head = &v.causes[0];
  for (const auto& c2 : v.causes)
    if (rank(c2["class"]) > rank((*head)["class"])) head = &c2;
  const std::string cls = (*head)["class"];
  v.how = (*head)["how"];
  v.why = (*head)["why"];
  if (cls == "interrupted") {
    v.result = "INTERRUPTED";
    v.exit_code = kExitInterrupted;
  } else if (cls == "error") {
    v.result = "ERROR";
    v.exit_code = kExitError;
  } else if (cls == "invalid") {
    v.result = "INVALID";
    v.exit_code = kExitInvalid;
  } else {
    v.result = "FAIL";
    v.exit_code = kExitFail;
  }
  return v;
}

}  // namespace hil::app
