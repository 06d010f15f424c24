// SPDX-License-Identifier: MIT
#include "apps/hil/margin.hpp"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "apps/hil/run_dir.hpp"
#include "apps/hil/verdict.hpp"
#include "emulator/controller_model.hpp"
#include "emulator/plant_model.hpp"
#include "emulator/scenario.hpp"

namespace hil::app {
namespace fs = std::filesystem;

namespace {

/// The plant signals on one side of the plant that a wire carries: inputs fed by a wire
/// (actuators) or outputs read by one (sensors).
std::vector<std::string> wired(const emulator::Scenario& s, bool actuator) {
  std::vector<std::string> out;
  for (const emulator::WireSpec& w : s.wires) {
    const bool plant_end = actuator ? w.sink.plant : w.source.plant;
    const std::string& end = actuator ? w.to : w.from;
    if (plant_end && std::find(out.begin(), out.end(), end) == out.end()) out.push_back(end);
  }
  return out;
}

/// Runs `argv` with stdout and stderr into `log`; its exit status (128 + signal if killed).
int run_quietly(const std::vector<std::string>& argv, const fs::path& log) {
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    std::FILE* f = std::freopen(log.c_str(), "w", stdout);
    if (f == nullptr) ::_exit(127);
    ::dup2(STDOUT_FILENO, STDERR_FILENO);
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

struct Probe {
  double delay_ms = 0.0;
  Stability result;
  fs::path dir;
};

/// The linear prediction of the delay margin for margin.json ("available": false and why when
/// there is none); it never takes part in the measurement.
nlohmann::json prediction_json(const emulator::Scenario& s, const std::vector<std::string>& signals,
                               bool actuator, double max_ms) {
  if (!s.controller_model)
    return {{"available", false},
            {"why", "the scenario declares no [controller_model] (docs/scenarios.md)"}};
  emulator::DelayPrediction p;
  try {
    p = emulator::predict_delay_margin(s, max_ms / 1e3);
  } catch (const std::exception& e) {
    return {{"available", false}, {"why", e.what()}};
  }
  nlohmann::json j{{"available", false},
                   {"sample_ms", p.sample_s * 1e3},
                   {"actuator_path", p.actuator_path},
                   {"actuator_gain", p.actuator_gain},
                   {"sensor_path", p.sensor_path},
                   {"sensor_gain", p.sensor_gain},
                   {"closed_loop_spectral_radius", p.loop.spectral_radius}};
  nlohmann::json crossovers = nlohmann::json::array();
  for (const auto& c : p.loop.crossovers)
    crossovers.push_back({{"wc_radps", c.wc_radps},
                          {"phase_margin_deg", c.phase_margin_deg},
                          {"margin_ms", c.margin_s * 1e3}});
  j["crossovers"] = crossovers;
  const std::string& loop_signal = actuator ? p.plant_input : p.plant_output;
  if (p.loop.spectral_radius >= 1.0) {
    j["why"] = fmt::format(
        "the declared loop is unstable without delay (closed-loop spectral radius {:.4f})",
        p.loop.spectral_radius);
  } else if (!p.loop.limiting) {
    j["why"] = "|L| never crosses 1 on (0, pi/T): no finite delay margin";
  } else if (signals.size() != 1 || signals[0] != loop_signal) {
    j["why"] = fmt::format("the declared loop runs through {}, the delay here is on {}",
                           loop_signal, emulator::name_list(signals));
  } else {
    j["available"] = true;
    j["margin_ms"] = p.loop.limiting->margin_s * 1e3;
    j["phase_margin_deg"] = p.loop.limiting->phase_margin_deg;
    j["wc_radps"] = p.loop.limiting->wc_radps;
    if (p.loop.eigenvalue_margin_s) j["eigenvalue_margin_ms"] = *p.loop.eigenvalue_margin_s * 1e3;
  }
  return j;
}

std::string prediction_text(const nlohmann::json& j) {
  if (!j["available"].get<bool>())
    return fmt::format("linear prediction: none ({})\n", j["why"].get<std::string>());
  std::string out = fmt::format(
      "linear prediction: {:.4f} ms (phase margin {:.2f} deg at crossover {:.3f} rad/s of the "
      "discrete loop L(z) = C(z) G(z), T = {} ms",
      j["margin_ms"].get<double>(), j["phase_margin_deg"].get<double>(),
      j["wc_radps"].get<double>(), j["sample_ms"].get<double>());
  if (j.contains("relative_error"))
    out +=
        fmt::format("); measured {:+.2f} % from it\n", 100.0 * j["relative_error"].get<double>());
  else
    out += ")\n";
  out += fmt::format(
      "  loop: {} (gain {:.6g}), {} (gain {:.6g}); the same for a delay on either side\n",
      j["actuator_path"].get<std::string>(), j["actuator_gain"].get<double>(),
      j["sensor_path"].get<std::string>(), j["sensor_gain"].get<double>());
  if (j.contains("eigenvalue_margin_ms"))
    out += fmt::format(
        "  check: the sampled loop's closed-loop eigenvalues reach the unit circle at a delay "
        "of {:.4f} ms\n",
        j["eigenvalue_margin_ms"].get<double>());
  return out;
}

std::string tail_of(const fs::path& log) {
  std::ifstream in(log);
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  return last;
}

}  // namespace

Stability judge_run(const fs::path& dir, const std::string& column) {
  Stability s;
  std::ifstream trace(dir / "trace.csv");
  std::string header;
  if (!trace || !std::getline(trace, header))
    throw std::runtime_error(fmt::format("{}: no trace.csv", dir.string()));
  std::vector<std::string> names;
  {
    std::stringstream ss(header);
    for (std::string n; std::getline(ss, n, ',');) names.push_back(n);
  }
  const auto col = std::find(names.begin(), names.end(), column);
  if (col == names.end())
    throw std::runtime_error(
        fmt::format("{}: trace.csv has no column \"{}\"", dir.string(), column));
  const auto index = static_cast<std::size_t>(col - names.begin());
  std::vector<double> t, v;
  for (std::string line; std::getline(trace, line);) {
    std::stringstream ss(line);
    std::string cell;
    double tt = 0.0, x = 0.0;
    for (std::size_t i = 0; std::getline(ss, cell, ','); ++i) {
      if (i == 0) tt = std::strtod(cell.c_str(), nullptr);
      if (i == index) x = std::strtod(cell.c_str(), nullptr);
    }
    t.push_back(tt);
    v.push_back(x);
  }
  if (v.size() < 16)
    throw std::runtime_error(fmt::format("{}: trace.csv is too short", dir.string()));
  for (std::size_t i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i])) {
      s.stable = false;
      s.why = fmt::format("{} is not finite at t = {:.4f} s", column, t[i]);
      return s;
    }
  // Peak-to-peak of the third and of the fourth quarter of the run: growing means unstable.
  const std::size_t n = v.size(), q3 = n / 2, q4 = 3 * n / 4;
  auto p2p = [&](std::size_t a, std::size_t b) {
    const auto [lo, hi] = std::minmax_element(v.begin() + static_cast<std::ptrdiff_t>(a),
                                              v.begin() + static_cast<std::ptrdiff_t>(b));
    return *hi - *lo;
  };
  double scale = 0.0;
  for (const double x : v) scale = std::max(scale, std::abs(x));
  const double a3 = p2p(q3, q4), a4 = p2p(q4, n);
  // Below 1 % of the signal's largest excursion an oscillation is the converters' quantisation
  // (a 1-LSB limit cycle), not instability.
  const double floor = 1e-2 * scale;
  // Oscillation frequency: crossings of the second half's mean, their instants interpolated; the
  // span between the first and the last is (crossings - 1) half periods.
  {
    double mean = 0.0;
    for (std::size_t i = q3; i < n; ++i) mean += v[i];
    mean /= static_cast<double>(n - q3);
    std::size_t crossings = 0;
    double first = 0.0, last = 0.0;
    for (std::size_t i = q3 + 1; i < n; ++i) {
      const double a = v[i - 1] - mean, b = v[i] - mean;
      if (a * b >= 0.0) continue;
      const double at = t[i - 1] + (t[i] - t[i - 1]) * a / (a - b);
      if (crossings++ == 0) first = at;
      last = at;
    }
    if (crossings >= 3 && last > first)
      s.oscillation_hz = static_cast<double>(crossings - 1) / 2.0 / (last - first);
  }
  // A constraint the plant hit (fell, lost, end_stop) ends the question.
  std::ifstream events(dir / "events.jsonl");
  if (!events) throw std::runtime_error(fmt::format("{}: no events.jsonl", dir.string()));
  for (std::string line; std::getline(events, line);) {
    const auto e = nlohmann::json::parse(line, nullptr, false);
    if (e.is_object() && e.value("source", "") == "plant") {
      s.stable = false;
      s.why = fmt::format("the plant emitted \"{}\" at t = {:.4f} s", e.value("kind", "?"),
                          e.value("t", 0.0));
      return s;
    }
  }
  // Unstable means growing by more than 5 % from the third quarter to the fourth, or a large
  // oscillation that does not decay (at least half the signal's whole range over the run: a loop
  // held only by an actuator's saturation). A small bounded limit cycle (quantisation, a motor
  // driver's deadband) is not instability; the amplitudes are in `why`.
  const auto [vmin, vmax] = std::minmax_element(v.begin(), v.end());
  const double range = *vmax - *vmin;
  const bool grows = a4 > a3 * 1.05 && a4 > floor;
  const bool sustained = a4 >= a3 * 0.95 && a4 >= 0.5 * range && a4 > floor;
  if (grows || sustained) {
    s.stable = false;
    s.why = fmt::format(
        "{} {}: peak-to-peak {:.4g} in the run's third quarter, {:.4g} in its "
        "fourth (range {:.4g})",
        column, grows ? "grows" : "keeps a large oscillation", a3, a4, range);
  } else {
    s.why = fmt::format("{} settles: peak-to-peak {:.4g}, then {:.4g} (range {:.4g})", column, a3,
                        a4, range);
  }
  return s;
}

int margin_delay(const MarginOptions& o) {
  if (!(o.resolution_ms > 0.0) || !(o.max_ms > o.resolution_ms)) {
    std::cerr << "hil margin: --resolution-ms must be positive and below --max-ms\n";
    return kExitInvalid;
  }
  emulator::Scenario s;
  try {
    emulator::ScenarioOverrides overrides;
    overrides.sets = o.sets;
    s = emulator::load_scenario(o.scenario, overrides);
  } catch (const emulator::ScenarioError& e) {
    std::cerr << "hil margin: " << e.what() << "\n";
    return kExitInvalid;
  }
  const bool actuator = o.at == "actuator";
  const std::vector<std::string> choices = wired(s, actuator);
  // The delayed signals: one, or every wired one on that side ("all": a delay of the whole loop
  // on that side, e.g. both wheels' motor volts).
  std::vector<std::string> signals;
  std::string signal = o.signal;
  if (signal == "all") {
    signals = choices;
  } else {
    if (!signal.empty() && !signal.starts_with("plant.")) signal = "plant." + signal;
    if (signal.empty() && choices.size() == 1) signal = choices[0];
    if (!signal.empty() && std::find(choices.begin(), choices.end(), signal) != choices.end())
      signals = {signal};
  }
  if (signals.empty()) {
    std::cerr << fmt::format(
        "hil margin: {}: {} {}; the plant's wired {}: {} (or --signal all)\n", o.scenario.string(),
        o.signal.empty() ? "give --signal"
                         : fmt::format("\"{}\" is not a wired plant signal", signal),
        o.signal.empty() ? "(more than one is wired)" : "on that side",
        actuator ? "inputs (actuators)" : "outputs (sensors)",
        choices.empty() ? "none" : emulator::name_list(choices));
    return kExitInvalid;
  }
  signal = emulator::name_list(signals);  // for people
  const std::string column =
      !o.judge.empty() ? o.judge
                       : (actuator ? "u." : "y.") + signals[0].substr(signals[0].find('.') + 1);

  const fs::path out = !o.out.empty()
                           ? o.out
                           : fs::path("runs") / fmt::format("margin-{}-{}", s.name,
                                                            format_now("%Y%m%d-%H%M%S", false));
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) {
    std::cerr << fmt::format("hil margin: cannot create {}: {}\n", out.string(), ec.message());
    return kExitError;
  }
  const fs::path source = fs::absolute(o.scenario);
  // Computed from the declared model and the plant before any probe; the probes never see it.
  nlohmann::json prediction = prediction_json(s, signals, actuator, o.max_ms);

  std::vector<Probe> probes;
  // One probe: a scenario extending the user's with one delay fault, run in virtual time.
  auto probe = [&](double delay_ms) -> std::optional<Probe> {
    Probe p;
    p.delay_ms = delay_ms;
    const std::size_t k = probes.size() + 1;
    p.dir = out / fmt::format("probe-{:02}-{:.4f}ms", k, delay_ms);
    const fs::path file = out / fmt::format("probe-{:02}.toml", k);
    {
      std::ofstream f(file);
      f << fmt::format("extends = \"{}\"\nname = \"{}-margin-probe\"\n", source.string(), s.name);
      for (std::size_t i = 0; i < signals.size() && delay_ms > 0.0; ++i)
        f << fmt::format(
            "[[fault]]\nname = \"margin-delay-{}\"\ntarget = \"{}\"\nkind = \"delay\"\n"
            "delay_ms = {}\n",
            i + 1, signals[i], delay_ms);
    }
    std::vector<std::string> argv{o.self.string(), "--log-level", "warn",         "run",
                                  file.string(),   "--out",       p.dir.string(), "--force",
                                  "--time",        "virtual"};
    for (const std::string& set : o.sets) {
      argv.emplace_back("--set");
      argv.push_back(set);
    }
    if (!o.command.empty()) {
      argv.emplace_back("--");
      argv.insert(argv.end(), o.command.begin(), o.command.end());
    }
    std::cerr << fmt::format("hil margin: probe {}: {} delay {:.4f} ms on {} ... ", k,
                             actuator ? "actuator" : "sensor", delay_ms, signal)
              << std::flush;
    const int rc = run_quietly(argv, out / fmt::format("probe-{:02}.log", k));
    if (rc == kExitInterrupted || rc == 128 + SIGINT) {
      std::cerr << "interrupted\n";
      return std::nullopt;
    }
    if (rc != kExitPass && rc != kExitFail) {
      std::cerr << fmt::format("the run failed (exit {}): {}\n", rc,
                               tail_of(out / fmt::format("probe-{:02}.log", k)));
      return std::nullopt;
    }
    try {
      p.result = judge_run(p.dir, column);
    } catch (const std::exception& e) {
      std::cerr << e.what() << "\n";
      return std::nullopt;
    }
    std::cerr << (p.result.stable ? "stable" : "unstable") << " (" << p.result.why << ")\n";
    probes.push_back(p);
    return p;
  };

  auto write_result = [&](const char* status, double lo, double hi) {
    nlohmann::json j{{"scenario", o.scenario.string()},
                     {"at", o.at},
                     {"signal", signal},
                     {"judged", column},
                     {"status", status},
                     {"resolution_ms", o.resolution_ms},
                     {"runs", probes.size()}};
    if (std::string(status) == "found") {
      j["margin_ms"] = lo;
      j["bracket_ms"] = {lo, hi};
      // The loop rings at its crossover near the margin: the frequency of the last stable probe.
      for (const Probe& p : probes)
        if (p.result.stable && p.delay_ms == lo) j["oscillation_hz"] = p.result.oscillation_hz;
      if (prediction["available"].get<bool>())
        prediction["relative_error"] =
            (lo - prediction["margin_ms"].get<double>()) / prediction["margin_ms"].get<double>();
    }
    j["prediction"] = prediction;
    nlohmann::json list = nlohmann::json::array();
    for (const Probe& p : probes)
      list.push_back({{"delay_ms", p.delay_ms},
                      {"stable", p.result.stable},
                      {"why", p.result.why},
                      {"run_directory", p.dir.string()}});
    j["probes"] = list;
    std::ofstream(out / "margin.json") << j.dump(2) << "\n";
    return j;
  };

  const auto base = probe(0.0);
  if (!base) return kExitError;
  if (!base->result.stable) {
    std::cerr << "hil margin: the loop is unstable without any added delay\n";
    if (!o.json) std::cerr << prediction_text(prediction);
    write_result("unstable_at_zero", 0.0, 0.0);
    return kExitFail;
  }
  // Grow until unstable, then bisect the bracket down to the resolution.
  double lo = 0.0, hi = std::min(o.max_ms, std::max(1.0, 16.0 * o.resolution_ms));
  for (;;) {
    const auto p = probe(hi);
    if (!p) return kExitError;
    if (!p->result.stable) break;
    lo = hi;
    if (hi >= o.max_ms) {
      const auto j = write_result("stable_to_max", lo, lo);
      std::cout << (o.json ? j.dump(2) + "\n"
                           : fmt::format("delay margin: more than {} ms (stable at "
                                         "the largest delay tried, --max-ms)\n",
                                         o.max_ms) +
                                 prediction_text(prediction));
      return kExitPass;
    }
    hi = std::min(o.max_ms, 2.0 * hi);
  }
  while (hi - lo > o.resolution_ms) {
    const double mid = 0.5 * (lo + hi);
    const auto p = probe(mid);
    if (!p) return kExitError;
    (p->result.stable ? lo : hi) = mid;
  }
  const auto j = write_result("found", lo, hi);
  if (o.json) {
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << fmt::format(
        "delay margin: {:.4f} ms ({} delay on {}; stable at {:.4f} ms, "
        "unstable at {:.4f} ms)\n",
        lo, actuator ? "actuator" : "sensor", signal, lo, hi);
    if (j.contains("oscillation_hz"))
      std::cout << fmt::format("oscillation at the margin: {:.3f} Hz ({:.3f} rad/s)\n",
                               j["oscillation_hz"].get<double>(),
                               2.0 * M_PI * j["oscillation_hz"].get<double>());
    std::cout << prediction_text(j["prediction"]);
    std::cout << fmt::format("{} runs; {}\n", probes.size(), (out / "margin.json").string());
  }
  return kExitPass;
}

}  // namespace hil::app
