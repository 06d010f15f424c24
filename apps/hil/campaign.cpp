// SPDX-License-Identifier: MIT
#include "apps/hil/campaign.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sched.h>
#include <sys/file.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <deque>
#include <fstream>
#include <iostream>
#include <optional>

#include <fmt/format.h>

#include "apps/hil/campaign_plan.hpp"
#include "apps/hil/campaign_report.hpp"
#include "apps/hil/campaign_worker.hpp"
#include "apps/hil/provenance.hpp"
#include "apps/hil/report.hpp"
#include "apps/hil/run.hpp"
#include "apps/hil/run_dir.hpp"
#include "emulator/scenario.hpp"
#include "emulator/scenario_set.hpp"

namespace hil::app {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

volatile std::sig_atomic_t g_stop_signal = 0;
extern "C" void on_stop_signal(int sig) { g_stop_signal = sig; }

/// The verdict a run directory's summary.json holds, "" if none (missing, cut, placeholder).
std::string verdict_of(const fs::path& run_dir) {
  const auto s = read_json_file(run_dir / "summary.json");
  if (!s || !s->contains("verdict") || !(*s)["verdict"].is_object()) return "";
  return (*s)["verdict"].value("result", "");
}

bool is_final(const std::string& verdict) {
  return verdict == "PASS" || verdict == "FAIL" || verdict == "INVALID";
}

/// The chunk of the plan this invocation runs.
struct Shard {
  std::size_t lo = 0, hi = 0;
  bool sharded = false;
  std::size_t index = 0, chunks = 1, chunk = 0;
  std::string index_from;  ///< "--index" or the environment variable it came from
};

std::optional<long long> env_index(const char* name, long long offset) {
  const char* v = std::getenv(name);
  if (v == nullptr || *v == '\0') return std::nullopt;
  char* end = nullptr;
  errno = 0;
  const long long x = std::strtoll(v, &end, 10);
  if (errno != 0 || end == v || *end != '\0' || x + offset < 0)
    throw std::invalid_argument(fmt::format("{}=\"{}\": not an index", name, v));
  return x + offset;
}

Shard resolve_shard(const CampaignOptions& o, std::size_t total) {
  Shard s;
  s.hi = total;
  s.sharded = o.index || o.count || o.chunk;
  if (!s.sharded) return s;
  if (o.chunk && *o.chunk < 1) throw std::invalid_argument("--chunk: at least 1 run per chunk");
  // At most 10^9 chunks of at most 10^8 runs: index x total stays within 64 bits.
  if (o.count && (*o.count < 1 || *o.count > 1'000'000'000))
    throw std::invalid_argument("--count: 1 to 1000000000 chunks");
  if (o.count && o.chunk)
    throw std::invalid_argument("give --chunk (runs per chunk) or --count (chunks), not both");
  // --chunk K: chunks of K consecutive runs (the last may be shorter). --count N: exactly N
  // chunks, run i in chunk floor(i N / total) (sizes differ by at most one; with more chunks
  // than runs some are empty).
  if (o.chunk) {
    s.chunk = static_cast<std::size_t>(*o.chunk);
    s.chunks = (total + s.chunk - 1) / s.chunk;
  } else if (o.count) {
    s.chunks = static_cast<std::size_t>(*o.count);
  } else {
    s.chunk = 1;
    s.chunks = total;
  }
  std::optional<long long> idx = o.index;
  s.index_from = "--index";
  if (!idx) {
    // One engine's variable. Two (GNU parallel inside a Slurm job) are ambiguous: the exported
    // scripts pass --index themselves.
    std::vector<std::string> found;
    for (const auto& [name, offset] : {std::pair<const char*, long long>{"SLURM_ARRAY_TASK_ID", 0},
                                       {"JOB_COMPLETION_INDEX", 0},
                                       {"PARALLEL_SEQ", -1}}) {
      if (const auto v = env_index(name, offset)) {
        if (!idx) {
          idx = v;
          s.index_from = name;
        }
        found.push_back(fmt::format("{}={}", name, std::getenv(name)));
      }
    }
    if (found.size() > 1)
      throw std::invalid_argument(fmt::format(
          "--chunk/--count without --index, and {} are all set: which engine's index is this "
          "chunk's? Give --index",
          fmt::join(found, ", ")));
  }
  if (!idx)
    throw std::invalid_argument(
        "--chunk/--count without --index: give --index, or run under a Slurm array "
        "(SLURM_ARRAY_TASK_ID), a Kubernetes Indexed Job (JOB_COMPLETION_INDEX) or GNU parallel "
        "(PARALLEL_SEQ)");
  if (*idx < 0 || static_cast<std::size_t>(*idx) >= std::max<std::size_t>(s.chunks, 1))
    throw std::invalid_argument(fmt::format(
        "index {} (from {}) is outside the plan's chunks 0..{} ({} runs{})", *idx, s.index_from,
        std::max<std::size_t>(s.chunks, 1) - 1, total,
        o.chunk ? fmt::format(", {} per chunk", s.chunk) : fmt::format(" in {} chunks", s.chunks)));
  s.index = static_cast<std::size_t>(*idx);
  if (o.count) {
    s.lo = s.index * total / s.chunks;
    s.hi = (s.index + 1) * total / s.chunks;
  } else {
    s.lo = std::min(total, s.index * s.chunk);
    s.hi = std::min(total, s.lo + s.chunk);
  }
  return s;
}

nlohmann::json campaign_json(const Plan& plan) {
  nlohmann::json j;
  j["format"] = "hil-campaign 1";
  j["name"] = plan.name;
  j["plan"] = plan.file.string();
  j["plan_sha256"] = plan.sha256;
  j["runs"] = plan.size();
  j["groups"] = plan.groups();
  j["monte_carlo_n"] = plan.mc_n;
  j["seed"] = plan.seed;
  j["cases"] = nlohmann::json::array();
  for (const auto& c : plan.cases)
    j["cases"].push_back({{"scenario", c.scenario.string()},
                          {"scenario_name", c.scenario.stem().string()},
                          {"command", c.command},
                          {"set", c.sets}});
  j["sweeps"] = nlohmann::json::array();
  for (const auto& s : plan.sweeps) {
    nlohmann::json points = nlohmann::json::array();
    for (const auto& p : s.points) {
      nlohmann::json v = nlohmann::json::array();
      for (const auto& x : p) v.push_back(x.json);
      points.push_back(v);
    }
    j["sweeps"].push_back({{"keys", s.keys}, {"points", points}});
  }
  j["hil_version"] = kVersion;
  return j;
}

/// Creates the campaign directory, or checks that the one there holds this plan's campaign.
void open_campaign_dir(const fs::path& dir, const Plan& plan, const nlohmann::json& inputs) {
  fs::create_directories(dir / "runs");
  const fs::path file = dir / "campaign.json";
  nlohmann::json mine = campaign_json(plan);
  mine["inputs"] = inputs;
  if (!fs::exists(file)) {
    // Written to a file of this process and linked into place: of campaigns starting at once (a
    // Slurm array on a shared filesystem), one creates it and the others compare.
    const fs::path tmp = dir / fmt::format(".campaign.json.{}", ::getpid());
    write_atomically(tmp, mine.dump(2) + "\n");
    const int rc = ::link(tmp.c_str(), file.c_str());
    const int err = errno;
    fs::remove(tmp);
    if (rc != 0 && err != EEXIST)
      throw std::runtime_error(fmt::format("{}: {}", file.string(), std::strerror(err)));
    if (rc == 0) write_atomically(dir / "plan.toml", plan.text);  // by the one that created it
  }
  const auto there = read_json_file(file);
  if (!there) throw std::runtime_error(fmt::format("{}: unreadable", file.string()));
  if (there->value("plan_sha256", "") != plan.sha256)
    throw std::invalid_argument(fmt::format(
        "{} holds the campaign of another plan ({}, sha256 {}…; this plan {}, sha256 {}…): its "
        "runs would not be this plan's. Give another --out, or remove that directory",
        dir.string(), there->value("plan", "?"), there->value("plan_sha256", "").substr(0, 12),
        plan.file.string(), plan.sha256.substr(0, 12)));
  // The same text elsewhere (another folder's scenarios), or a scenario or controller changed
  // since the campaign began: its runs would mix two rigs.
  if ((*there)["cases"] != mine["cases"])
    throw std::invalid_argument(fmt::format(
        "{} holds a campaign of this plan's text with other scenarios or commands ({} there): "
        "give another --out",
        dir.string(), there->value("plan", "?")));
  if ((*there)["inputs"] != inputs) {
    std::string what;
    const auto& a = (*there)["inputs"];
    for (std::size_t c = 0; c < inputs.size() && c < a.size(); ++c) {
      if (a[c]["controller"] != inputs[c]["controller"])
        what = fmt::format("the controller {} (sha256 {}… then, {}… now)",
                           inputs[c]["controller"]["path"].get<std::string>(),
                           a[c]["controller"].value("sha256", "").substr(0, 12),
                           inputs[c]["controller"].value("sha256", "").substr(0, 12));
      else if (a[c]["scenario_files"] != inputs[c]["scenario_files"]) {
        what = fmt::format("case {}'s scenario files", c);
        const auto& then = a[c]["scenario_files"];
        const auto& now = inputs[c]["scenario_files"];
        for (std::size_t f = 0; f < std::max(then.size(), now.size()); ++f)
          if (f >= then.size() || f >= now.size() || then[f] != now[f]) {
            what =
                fmt::format("case {}'s scenario file {} (sha256 {}… then, {}… now)", c,
                            f < now.size() ? now[f].value("path", "?") : then[f].value("path", "?"),
                            f < then.size() ? then[f].value("sha256", "").substr(0, 12) : "none",
                            f < now.size() ? now[f].value("sha256", "").substr(0, 12) : "none");
            break;
          }
      }
      if (!what.empty()) break;
    }
    throw std::invalid_argument(fmt::format(
        "{}: {} changed since this campaign began: its runs would mix two rigs. Restore it, or "
        "give another --out",
        dir.string(), what.empty() ? "an input" : what));
  }
}

nlohmann::json manifest_of(const Plan& plan, const PlannedRun& r, const fs::path& self,
                           const fs::path& run_dir) {
  std::vector<std::string> replay{self.string()};
  const auto args = replay_args(plan, r, {});
  replay.insert(replay.end(), args.begin(), args.end());
  const PlanCase& c = plan.cases[r.case_index];
  return {{"campaign", plan.name},
          {"plan", plan.file.string()},
          {"plan_sha256", plan.sha256},
          {"index", r.index},
          {"group", r.group},
          {"sample", r.sample},
          {"case", r.case_index},
          {"point", r.point},
          {"params", r.params},
          {"seed", r.seed},
          {"sets", r.sets},
          {"scenario", c.scenario.string()},
          {"command", c.command},
          {"hil_version", kVersion},
          {"hil_commit", kCommit},
          {"run_directory", run_dir.string()},
          {"replay", replay},
          {"replay_command", shell_join(replay)}};
}

/// Complete: a final verdict, and the manifest of this very run (plan and overrides).
/// The run files a complete run keeps (their sizes are in its manifest).
constexpr const char* kKeptFiles[] = {"summary.json", "scenario.toml", "trace.csv",
                                      "bus.pcapng",   "events.jsonl",  "faults.jsonl",
                                      "bridge.json",  "engine.json",   "run.mcap"};

/// Complete: a final verdict, recorded in the manifest of this very run (plan and overrides)
/// after the run ended, and every file it then had still there at its size. A run whose files
/// were damaged or deleted since, or whose manifest the executor could not finish (killed as
/// the run ended), is run again.
bool run_complete(const fs::path& run_dir, const Plan& plan, const PlannedRun& r) {
  const auto m = read_json_file(run_dir / "manifest.json");
  // The same rule as the report's (recorded_verdict), and this very run's index and --sets.
  return m && (*m)["sets"] == nlohmann::json(r.sets) &&
         m->value("index", std::size_t{0}) == r.index &&
         !recorded_verdict(run_dir, *m, plan.sha256).empty();
}

/// The data streams of a run: their size grows with its length, and hashing them would be a
/// large part of a campaign's work (SHA-256 of a 10 s robot run's 2 MB: ~1 ms, the executor's
/// largest cost; docs/campaigns.md "Performance"). hil run checks they are whole (summary.json
/// "files"); the manifest records their size.
bool is_data_stream(std::string_view name) {
  return name == "trace.csv" || name == "bus.pcapng" || name == "run.mcap";
}

/// {file: {bytes[, sha256]}} of the run files in `run_dir` (no sha256 for the data streams).
nlohmann::json kept_files(const fs::path& run_dir) {
  nlohmann::json files = nlohmann::json::object();
  for (const char* name : kKeptFiles) {
    std::error_code ec;
    const auto size = fs::file_size(run_dir / name, ec);
    if (ec) continue;
    files[name] = {{"bytes", size}};
    if (!is_data_stream(name)) files[name]["sha256"] = sha256_file(run_dir / name);
  }
  return files;
}

/// Whether a `hil run` holds `run_dir` (its RunDir lock): one of a killed executor may still be
/// writing its files.
bool run_dir_in_use(const fs::path& run_dir) {
  const int fd = ::open(run_dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return false;
  const bool busy = ::flock(fd, LOCK_EX | LOCK_NB) != 0;
  ::close(fd);
  return busy;
}

/// The executors' lock of one run (read-only is enough for flock: a complete campaign on a
/// read-only filesystem is still checked). -1 with errno if it cannot be opened.
int open_run_lock(const fs::path& run_dir) {
  const fs::path f = run_dir / ".campaign.lock";
  int fd = ::open(f.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0 && errno == ENOENT) fd = ::open(f.c_str(), O_RDONLY | O_CREAT | O_CLOEXEC, 0644);
  return fd;
}

std::string log_tail(const fs::path& log, std::size_t lines) {
  std::ifstream in(log);
  std::vector<std::string> all;
  for (std::string l; std::getline(in, l);) all.push_back(l);
  std::string out;
  for (std::size_t i = all.size() > lines ? all.size() - lines : 0; i < all.size(); ++i)
    out += "    " + all[i] + "\n";
  return out;
}

int cores() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (::sched_getaffinity(0, sizeof set, &set) == 0) return std::max(1, CPU_COUNT(&set));
  return std::max(1L, ::sysconf(_SC_NPROCESSORS_ONLN)) > 0
             ? static_cast<int>(::sysconf(_SC_NPROCESSORS_ONLN))
             : 1;
}

struct Running {
  std::size_t index;
  fs::path dir;
  int lock_fd;
};

/// A worker as the executor sees it: its process, and the runs it has been given.
struct Worker : WorkerProcess {
  explicit Worker(const WorkerProcess& p) : WorkerProcess(p) {}
  std::string heard;
  std::deque<Running> runs;  // the run it has now, then the one it has been given next
  int controller = -1;       // pidfd of that run's controller, once told
  pid_t controller_pid = -1;
};

std::string format_duration(double s) {
  if (!(s >= 0) || s > 1e7) return "?";
  if (s < 60) return fmt::format("{:.0f} s", s);
  if (s < 3600) return fmt::format("{}m{:02}s", static_cast<int>(s) / 60, static_cast<int>(s) % 60);
  return fmt::format("{}h{:02}m", static_cast<int>(s) / 3600, (static_cast<int>(s) / 60) % 60);
}

}  // namespace

fs::path campaign_directory(const CampaignOptions& o, const std::string& plan_name) {
  return o.out.empty() ? fs::path("campaigns") / plan_name : o.out;
}

int campaign_list(const CampaignOptions& o) {
  const Plan plan = load_plan(o.plan);
  (void)check_plan_inputs(
      plan,
      controller_dir(o.self.parent_path()));  // a key the scenario does not have: an error
  const std::size_t n = plan.size();
  if (!o.json) {
    std::string shape = fmt::format("{} case(s)", plan.cases.size());
    for (const auto& s : plan.sweeps)
      shape += fmt::format(" x {} ({})", s.points.size(), fmt::join(s.keys, ", "));
    if (plan.mc_n > 0) shape += fmt::format(" x {} Monte Carlo sample(s)", plan.mc_n);
    std::cout << fmt::format("{}: {} run(s) = {}; plan sha256 {}\n", plan.name, n, shape,
                             plan.sha256.substr(0, 16));
  }
  for (std::size_t i = 0; i < n; ++i) {
    const PlannedRun r = plan_run(plan, i);
    if (o.json) {
      nlohmann::json j{{"index", i},
                       {"run", run_dir_name(plan, i)},
                       {"group", r.group},
                       {"params", r.params},
                       {"sets", r.sets},
                       {"scenario", plan.cases[r.case_index].scenario.string()},
                       {"command", plan.cases[r.case_index].command}};
      std::cout << j.dump() << "\n";
      continue;
    }
    std::string line = fmt::format("{}  group {}", run_dir_name(plan, i), r.group);
    for (const auto& [k, v] : r.params.items()) line += fmt::format("  {}={}", k, v.dump());
    std::cout << line << "\n";
  }
  return 0;
}

int campaign_run(const CampaignOptions& o) {
  Plan plan;
  Shard shard;
  fs::path dir;
  try {
    plan = load_plan(o.plan);
    shard = resolve_shard(o, plan.size());
    dir = fs::absolute(campaign_directory(o, plan.name)).lexically_normal();
    open_campaign_dir(dir, plan, check_plan_inputs(plan, controller_dir(o.self.parent_path())));
  } catch (const emulator::ScenarioError& e) {
    std::cerr << "hil campaign: " << e.what() << "\n";
    return kCampaignInvalid;
  } catch (const std::invalid_argument& e) {
    std::cerr << "hil campaign: " << e.what() << "\n";
    return kCampaignInvalid;
  } catch (const std::exception& e) {
    std::cerr << "hil campaign: " << e.what() << "\n";
    return kCampaignInfraError;
  }
  const int jobs = o.jobs > 0 ? o.jobs : cores();
  const std::size_t total = shard.hi - shard.lo;
  std::cerr << fmt::format("hil campaign: {}: {} of {}{} into {}, {} at a time\n", plan.name,
                           shard.hi > shard.lo ? fmt::format("runs {}..{}", shard.lo, shard.hi - 1)
                                               : std::string("no runs (an empty chunk)"),
                           plan.size(),
                           shard.sharded ? fmt::format(" (chunk {} of {}, index from {})",
                                                       shard.index, shard.chunks, shard.index_from)
                                         : "",
                           dir.string(), jobs);

  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  struct sigaction old_int {
  }, old_term{};
  ::sigaction(SIGINT, &sa, &old_int);
  ::sigaction(SIGTERM, &sa, &old_term);
  // Blocked but while the executor waits (ppoll): a stop signal cannot slip in between the look
  // at g_stop_signal and the wait.
  sigset_t stop_signals, wait_mask;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  ::sigprocmask(SIG_BLOCK, &stop_signals, &wait_mask);
  sigdelset(&wait_mask, SIGINT);
  sigdelset(&wait_mask, SIGTERM);

  // Up to `jobs` workers, each running one run at a time (docs/campaigns.md "Performance").
  std::vector<Worker> workers;
  std::size_t in_flight = 0;
  long worker_peak_kb = 0;
  // Runs another process holds (an executor on the same chunk, or the dying hil run of a killed
  // one): taken up again once free, so that exit 0 means every run of the chunk has a verdict.
  std::deque<std::size_t> busy;
  std::size_t next = shard.lo, skipped = 0, done = 0, pass = 0, fail = 0, invalid = 0, errors = 0,
              refused = 0;
  std::vector<std::size_t> refused_runs;  // the first few, for the closing message
  const auto start = Clock::now();
  auto last_print = start - std::chrono::hours(1);
  const bool tty = ::isatty(2) != 0;
  auto progress = [&](bool final) {
    const auto now = Clock::now();
    if (!final && now - last_print < std::chrono::milliseconds(tty ? 200 : 5000)) return;
    last_print = now;
    const double el = std::chrono::duration<double>(now - start).count();
    const double rate = el > 0 ? static_cast<double>(done) / el : 0;
    const std::size_t accounted = skipped + done + refused + errors;
    const std::size_t left = accounted < total ? total - accounted : 0;
    const std::string line = fmt::format(
        "{}/{} done{} · {} pass, {} fail, {} invalid{}, {} error · {:.1f} runs/s · ETA {}",
        skipped + done, total, skipped > 0 ? fmt::format(" ({} already)", skipped) : "", pass, fail,
        invalid, refused > 0 ? fmt::format(", {} refused", refused) : "", errors, rate,
        left == 0  ? "0 s"
        : rate > 0 ? format_duration(static_cast<double>(left) / rate)
                   : "?");
    std::cerr << (tty ? "\r\033[K" : "") << "hil campaign: " << line << (tty && !final ? "" : "\n")
              << std::flush;
  };

  auto reap = [&](const Running& r, int code) {
    const std::string verdict = verdict_of(r.dir);
    if (is_final(verdict)) {
      // The manifest gains what the run recorded (scenario, controller and version hashes, its
      // files' sizes and hashes): only then is the run complete.
      bool recorded = false;
      if (auto m = read_json_file(r.dir / "manifest.json")) {
        if (const auto s = read_json_file(r.dir / "summary.json"); s && s->contains("provenance")) {
          const auto& p = (*s)["provenance"];
          (*m)["scenario_sha256"] = p.value("scenario_sha256", "");
          (*m)["scenario_files"] = p.value("scenario_files", nlohmann::json::array());
          if (p.contains("controller")) (*m)["controller"] = p["controller"];
          (*m)["seeds"] = p.value("seeds", nlohmann::json::object());
          (*m)["overrides"] = p.value("overrides", nlohmann::json::object());
        }
        (*m)["files"] = kept_files(r.dir);
        (*m)["verdict"] = verdict;
        try {
          write_atomically(r.dir / "manifest.json", m->dump(2) + "\n");
          recorded = true;
        } catch (const std::exception& e) {
          std::cerr << "\nhil campaign: run " << r.index << ": " << e.what() << "\n";
        }
      }
      if (recorded) {
        ++done;
        (verdict == "PASS" ? pass : verdict == "FAIL" ? fail : invalid) += 1;
      } else {
        ++errors;
      }
    } else if (g_stop_signal != 0) {
      // Stopped with the campaign: incomplete, run again by the next invocation.
    } else if (code == 2 && verdict.empty()) {
      // hil run refused it before it began: the scenario, a value of this run or the command is
      // invalid. Recorded (the report shows it REFUSED); the other runs go on.
      ++refused;
      if (refused_runs.size() < 10) refused_runs.push_back(r.index);
      const std::string why = log_tail(r.dir / "hil.log", 6);
      if (refused <= 3)
        std::cerr << fmt::format(
            "\nhil campaign: run {} is invalid (hil run exit 2); its log {}:\n{}", r.index,
            (r.dir / "hil.log").string(), why);
      if (auto m = read_json_file(r.dir / "manifest.json")) {
        (*m)["refused"] = why;
        try {
          write_atomically(r.dir / "manifest.json", m->dump(2) + "\n");
        } catch (const std::exception&) {
        }
      }
    } else {
      ++errors;
      std::cerr << fmt::format(
          "\nhil campaign: run {} did not complete (exit {}, verdict {}); its "
          "log {}:\n{}",
          r.index, code, verdict.empty() ? "none" : verdict, (r.dir / "hil.log").string(),
          log_tail(r.dir / "hil.log", 6));
    }
    ::close(r.lock_fd);
  };

  // A worker's run ended ("end RC") or the worker itself did (status): the run is reaped.
  auto finish = [&](Worker& w, int code) {
    if (w.controller >= 0) ::close(w.controller);
    w.controller = -1;
    w.controller_pid = -1;
    if (w.runs.empty()) return;
    const Running r = w.runs.front();
    w.runs.pop_front();
    --in_flight;
    reap(r, code);
  };
  auto hear = [&](Worker& w) {  // what the worker said; false at EOF
    char buf[512];
    const ssize_t n = ::read(w.replies, buf, sizeof buf);
    if (n < 0 && (errno == EINTR || errno == EAGAIN)) return true;
    if (n <= 0) return false;
    w.heard.append(buf, static_cast<std::size_t>(n));
    for (std::size_t eol; (eol = w.heard.find('\n')) != std::string::npos;) {
      const std::string line = w.heard.substr(0, eol);
      w.heard.erase(0, eol + 1);
      if (line.starts_with("pid ")) {
        w.controller_pid = static_cast<pid_t>(std::atol(line.c_str() + 4));
        if (w.controller >= 0) ::close(w.controller);
        w.controller = w.controller_pid > 0 ? pidfd_open(w.controller_pid) : -1;
      } else if (line.starts_with("end ")) {
        int rc = kCampaignInfraError;
        long kb = 0;
        if (std::sscanf(line.c_str() + 4, "%d %ld", &rc, &kb) >= 1) {
          worker_peak_kb = std::max(worker_peak_kb, kb);
          finish(w, rc);
        }
      }
    }
    return true;
  };
  // A worker that ended: what it said last is read, its run (if it had one) is reaped as one whose
  // `hil run` ended so, and its controller is stopped (the guardian's part: the run, left
  // INCOMPLETE, is run again by the next invocation).
  auto bury = [&](Worker& w) {
    int status = 0;
    ::waitpid(w.pid, &status, 0);
    while (hear(w)) {
    }
    if (!w.runs.empty() && w.controller >= 0) {
      ::syscall(SYS_pidfd_send_signal, w.controller, SIGKILL, nullptr, 0);
      ::kill(-w.controller_pid, SIGKILL);
    }
    finish(w, WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status));
    // The run it had been given next never began: another worker takes it (or, stopping, the
    // next invocation).
    for (const Running& r : w.runs) {
      ::close(r.lock_fd);
      --in_flight;
      if (g_stop_signal == 0) busy.push_front(r.index);
    }
    w.runs.clear();
    for (const int fd : {w.pidfd, w.tasks, w.replies})
      if (fd >= 0) ::close(fd);
    w.pid = -1;
  };
  // Each worker is given its next run while it still runs one (it starts that one at once, not
  // after the executor has heard of its end and reaped it): at most two each.
  constexpr std::size_t kQueued = 2;
  auto pick_worker = [&]() -> Worker& {
    Worker* best = nullptr;
    for (auto& w : workers)
      if (best == nullptr || w.runs.size() < best->runs.size()) best = &w;
    if (best == nullptr ||
        (!best->runs.empty() && workers.size() < static_cast<std::size_t>(jobs))) {
      workers.emplace_back(start_worker(o.run_here));
      return workers.back();
    }
    return *best;
  };

  bool forwarded = false;
  while (true) {
    if (g_stop_signal != 0 && !forwarded) {
      forwarded = true;
      for (const auto& w : workers) ::kill(w.pid, SIGTERM);
    }
    std::size_t busy_tries = busy.size();  // each deferred run tried once per pass
    while (g_stop_signal == 0 && in_flight < kQueued * static_cast<std::size_t>(jobs) &&
           (next < shard.hi || busy_tries > 0)) {
      std::size_t i = 0;
      if (next < shard.hi) {
        i = next++;
      } else {
        i = busy.front();
        busy.pop_front();
        --busy_tries;
      }
      const PlannedRun r = plan_run(plan, i);
      const fs::path run_dir = dir / "runs" / run_dir_name(plan, i);
      int lock = -1;
      try {
        if (run_complete(run_dir, plan, r)) {  // read only: no lock needed to skip
          ++skipped;
          continue;
        }
        fs::create_directories(run_dir);
        lock = open_run_lock(run_dir);
        if (lock < 0)
          throw std::runtime_error(
              fmt::format("{}: {}", (run_dir / ".campaign.lock").string(), std::strerror(errno)));
        if (::flock(lock, LOCK_EX | LOCK_NB) != 0 || run_dir_in_use(run_dir)) {
          ::close(lock);
          busy.push_back(i);
          continue;
        }
        if (run_complete(run_dir, plan, r)) {  // finished by the other one meanwhile
          ::close(lock);
          ++skipped;
          continue;
        }
        write_atomically(run_dir / "manifest.json",
                         manifest_of(plan, r, o.self, run_dir).dump(2) + "\n");
        // A summary.json left from an earlier attempt must not pass for this one's verdict if
        // this hil run ends before it replaces the run files.
        fs::remove(run_dir / "summary.json");
        std::vector<std::string> args = replay_args(plan, r, run_dir);
        // The run directory holds the manifest (and maybe an interrupted run): replaced.
        args.insert(std::find(args.begin(), args.end(), "--out"), "--force");
        const fs::path log = run_dir / "hil.log";
        if (const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
            fd >= 0)
          ::close(fd);
        else
          throw std::runtime_error(fmt::format("{}: {}", log.string(), std::strerror(errno)));
        std::vector<std::string> task{log.string(), o.self.string(), "--log-level", "warn"};
        task.insert(task.end(), args.begin(), args.end());
        Worker& w = pick_worker();
        if (!send_task(w.tasks, task))
          throw std::runtime_error(fmt::format("its worker (pid {}) has ended", w.pid));
        w.runs.push_back(Running{i, run_dir, lock});
        ++in_flight;
      } catch (const std::exception& e) {
        if (lock >= 0) ::close(lock);
        std::cerr << fmt::format("\nhil campaign: run {}: {}\n", i, e.what());
        ++errors;
      }
    }
    progress(false);
    if (in_flight == 0 && (g_stop_signal != 0 || (next >= shard.hi && busy.empty()))) break;
    // Wait for a worker's word or end; with only runs another process holds left, look again
    // shortly (their state is re-read, not assumed).
    std::vector<pollfd> fds;
    for (const auto& w : workers) {
      fds.push_back({w.replies, POLLIN, 0});
      fds.push_back({w.pidfd, POLLIN, 0});
    }
    timespec shortly{0, 20'000'000};
    const int n = ::ppoll(fds.data(), fds.size(), in_flight == 0 ? &shortly : nullptr, &wait_mask);
    if (n <= 0) continue;
    for (std::size_t k = 0; k < workers.size(); ++k) {
      if (fds[2 * k].revents != 0 && !hear(workers[k])) fds[2 * k + 1].revents |= POLLIN;
      if (fds[2 * k + 1].revents != 0) bury(workers[k]);
    }
    std::erase_if(workers, [](const Worker& w) { return w.pid < 0; });
  }
  // The workers end when their task pipes close (or have, on a stop signal).
  for (auto& w : workers) {
    ::close(w.tasks);
    w.tasks = -1;
  }
  for (auto& w : workers) bury(w);
  workers.clear();
  ::sigprocmask(SIG_UNBLOCK, &stop_signals, nullptr);
  progress(true);
  ::sigaction(SIGINT, &old_int, nullptr);
  ::sigaction(SIGTERM, &old_term, nullptr);
  std::cerr << fmt::format("hil campaign: executor peak memory {} kB, its workers' {} kB\n",
                           max_rss_kb(), worker_peak_kb);
  if (g_stop_signal != 0) {
    std::cerr << fmt::format(
        "hil campaign: stopped by signal {}; {} run(s) of this chunk have no verdict: run the "
        "same command again to finish them\n",
        static_cast<int>(g_stop_signal), total - std::min(total, skipped + done));
    return kCampaignInterrupted;
  }
  if (refused > 0)
    std::cerr << fmt::format(
        "hil campaign: {} run(s) refused by hil run as invalid (their logs say why; first: {}): "
        "fix the plan or the scenario\n",
        refused, fmt::join(refused_runs, ", "));
  // Infrastructure errors first: a retry may complete those runs (a refused run stays refused).
  if (errors > 0) {
    std::cerr << fmt::format(
        "hil campaign: {} run(s) did not complete (infrastructure): run the same command again "
        "to retry them\n",
        errors);
    return kCampaignInfraError;
  }
  if (refused > 0) return kCampaignInvalid;
  std::cerr << fmt::format("hil campaign: done; `hil campaign report {}` aggregates it\n",
                           dir.string());
  return kCampaignExecuted;
}

int campaign_report_command(const fs::path& dir, bool json, double fail_below, bool html) {
  nlohmann::json report;
  try {
    report = campaign_report(dir, fail_below);
  } catch (const std::exception& e) {
    std::cerr << "hil campaign report: " << e.what() << "\n";
    return 3;
  }
  // Printed first: a directory that cannot be written (read-only) still gets its report read.
  if (json)
    std::cout << report.dump(2) << "\n";
  else
    std::cout << report_text(report);
  std::cout << std::flush;
  try {
    write_atomically(dir / "report.json", report.dump(2) + "\n");
    write_atomically(dir / "report.csv", report_runs_csv(report));
    write_atomically(dir / "report_groups.csv", report_groups_csv(report));
  } catch (const std::exception& e) {
    std::cerr << "hil campaign report: the report files were not written: " << e.what() << "\n";
    return 3;
  }
  if (!json) std::cout << "\nwritten: report.csv (every run), report_groups.csv, report.json\n";
  if (html) {
    if (const std::string problem = write_campaign_html(dir, report, built_in_report_assets());
        !problem.empty()) {
      std::cerr << "hil campaign report: --html: " << problem << "\n";
      return 3;
    }
  }
  return report.value("complete", false) ? 0 : 1;
}

}  // namespace hil::app
