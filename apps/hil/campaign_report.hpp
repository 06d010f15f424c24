// SPDX-License-Identifier: MIT
// `hil campaign report DIR`: every run's parameters, verdict and metrics in one table (CSV and
// JSON), pass rates with their 95 % Wilson interval per group, percentiles and the worst run of
// each metric with the command that replays it, the first failing point along each swept axis.
#pragma once

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace hil::app {

/// The Wilson score interval of `k` successes in `n` trials at `z` standard deviations (1.96 for
/// 95 %). {0, 1} for n = 0.
struct Interval {
  double lo = 0, hi = 1;
};
Interval wilson_interval(std::size_t k, std::size_t n, double z = 1.959963984540054);

/// The q-quantile (0 <= q <= 1) of sorted values, interpolated linearly between order
/// statistics (Hyndman and Fan type 7, numpy's default). NaN if empty.
double quantile(const std::vector<double>& sorted, double q);

/// A JSON file's contents; nullopt if it is missing or not whole JSON (a cut or placeholder file
/// is "not there" to a campaign).
std::optional<nlohmann::json> read_json_file(const std::filesystem::path& path);

/// The final verdict (PASS, FAIL, INVALID) of a run directory of a campaign, or "" if it has
/// none that counts: its summary.json holds that verdict, its manifest (`manifest`, as read from
/// the directory) is of the plan `plan_sha256`, recorded the verdict once the run ended, and
/// every file it then listed is still there at its size. A run whose files were damaged since,
/// or whose manifest the executor could not finish (killed as the run ended), has none.
std::string recorded_verdict(const std::filesystem::path& run_dir, const nlohmann::json& manifest,
                             const std::string& plan_sha256);

/// Reads the campaign directory (campaign.json, each run's manifest.json and summary.json).
/// Along each swept axis, a point fails when its pass rate is below `fail_below` (1: when any
/// of its runs fails). Throws std::runtime_error if it is not a campaign directory.
nlohmann::json campaign_report(const std::filesystem::path& dir, double fail_below = 1.0);

/// The runs table as CSV (one row per run, a column per parameter and metric).
std::string report_runs_csv(const nlohmann::json& report);
/// The groups table as CSV.
std::string report_groups_csv(const nlohmann::json& report);
/// What a person reads on the terminal.
std::string report_text(const nlohmann::json& report);

}  // namespace hil::app
