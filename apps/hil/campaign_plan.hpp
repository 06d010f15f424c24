// SPDX-License-Identifier: MIT
// A campaign plan (campaign.toml, docs/campaigns.md): base scenario(s), a matrix of scenarios x
// controllers, a grid of sweeps and Monte Carlo samples, expanded to a fixed, numbered list of
// runs. Run i is computed from i alone (mixed radix), so nothing grows with the number of runs.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace hil::app {

/// One value of a swept or sampled key: its TOML text (what `--set` gets) and its JSON form
/// (what the report's table shows).
struct PlanValue {
  std::string toml;
  nlohmann::json json;
};

/// A `[[sweep]]`: one axis of the grid. `keys` has one key, or several zipped together (each
/// point sets all of them).
struct SweepAxis {
  std::vector<std::string> keys;
  std::vector<std::vector<PlanValue>> points;  ///< points[p][k]: key k's value at point p
  std::string where;                           ///< PLAN:LINE:COL of the [[sweep]]
};

/// A `[monte_carlo.vary]` entry: a key and the distribution its value is drawn from.
struct Distribution {
  std::string key;
  enum class Kind { kUniform, kNormal, kLogUniform, kInteger, kChoice } kind = Kind::kUniform;
  double a = 0, b = 0;             ///< uniform/loguniform/integer: min, max; normal: mean, sd
  std::int64_t ia = 0, ib = 0;     ///< integer: min, max exactly
  std::optional<double> min, max;  ///< normal: truncated to [min, max] (redrawn)
  std::vector<PlanValue> choices;  ///< choice
};

/// One case of the matrix: a scenario and (optionally) the controller command.
struct PlanCase {
  std::filesystem::path scenario;    ///< absolute
  std::vector<std::string> command;  ///< empty: the scenario's [run] command
  std::vector<std::string> sets;     ///< the case's own `set` (KEY=VALUE), applied first
};

struct Plan {
  std::filesystem::path file;  ///< absolute
  std::string text;            ///< as read
  std::string sha256;          ///< of text
  std::string name;
  std::uint64_t seed = 1;  ///< each run's run.seed derives from it and the run's index
  std::vector<PlanCase> cases;
  std::vector<SweepAxis> sweeps;
  std::size_t mc_n = 0;  ///< 0: no Monte Carlo
  std::uint64_t mc_seed = 1;
  std::vector<Distribution> vary;
  std::vector<std::string> sets;  ///< [campaign] set: applied to every run, after the seed
  bool seed_is_set = false;       ///< the plan sets, sweeps or samples run.seed itself
  /// Each key the plan assigns (canonical_key) and "PLAN:LINE:COL: key '...'" of where.
  std::vector<std::pair<std::string, std::string>> key_where;

  [[nodiscard]] std::size_t size() const;
  /// Number of distinct groups (case x sweep point); the Monte Carlo samples of a group share it.
  [[nodiscard]] std::size_t groups() const;
};

/// One run of the expanded plan.
struct PlannedRun {
  std::size_t index = 0;
  std::size_t group = 0;   ///< case x sweep point (Monte Carlo samples of one point share it)
  std::size_t sample = 0;  ///< Monte Carlo sample (0 without)
  std::size_t case_index = 0;
  std::vector<std::size_t> point;  ///< per sweep axis, the point's position on it
  std::uint64_t seed = 0;          ///< run.seed
  std::vector<std::string> sets;   ///< every --set of the run, in order
  /// The run's parameters for the report: "case.scenario", "case.command" (when the matrix has
  /// more than one case), each swept and sampled key, "run.seed".
  nlohmann::json params = nlohmann::json::object();
};

/// Reads and checks a plan; throws emulator::ScenarioError naming PLAN:LINE:COL and the key.
Plan load_plan(const std::filesystem::path& file);
/// A plan from its text (`file` names it in errors; relative scenario paths are taken from
/// `file`'s folder). `check_scenarios`: each scenario must be a regular file (the fuzzer does
/// without).
Plan parse_plan(const std::string& text, const std::filesystem::path& file,
                bool check_scenarios = true);

/// The files each case's runs are made of, hashed: every scenario file read (bases included)
/// and the controller binary ({scenario_files: [{path, sha256}], controller: {path, sha256}} per
/// case). The first run of each case is loaded as `hil run` loads it, so a key the scenario does
/// not have (a typo in a sweep) is a ScenarioError here, located in the plan. `bin_dir`: where
/// hil finds a controller named without a path.
nlohmann::json check_plan_inputs(const Plan& plan, const std::filesystem::path& bin_dir);

/// Run `index` (< plan.size()) of the plan.
PlannedRun plan_run(const Plan& plan, std::size_t index);

/// The seed of run `index` of a campaign seeded `campaign_seed` (SplitMix64 of both; < 2^63).
std::uint64_t derive_seed(std::uint64_t campaign_seed, std::uint64_t index);

/// The name of run `index`'s directory under the campaign's runs/ ("00042"; width from size).
std::string run_dir_name(const Plan& plan, std::size_t index);

/// `hil run` arguments (after the hil executable) that replay run `r` alone into `out` (empty:
/// hil run's default new directory).
std::vector<std::string> replay_args(const Plan& plan, const PlannedRun& r,
                                     const std::filesystem::path& out);

/// A shell command line of `argv`, each word quoted when it needs to be.
std::string shell_join(const std::vector<std::string>& argv);

}  // namespace hil::app
