// SPDX-License-Identifier: MIT
// `hil report RUN_DIR`: one self-contained report.html of a run (docs/see-a-run.md). The data
// comes from the run's own files: summary.json (verdict, assertions, metrics, faults, pacing),
// scenario.toml (the plant and its default plots, the step assertions, the wiring), trace.csv
// (every column), events.jsonl and faults.jsonl (markers), run.mcap's /loop topic (every loop
// period) and bus.pcapng (per-address statistics). The page is the data as JSON plus the
// plotting library (uPlot, from npm at build time) and the page's own script, all inlined: it
// opens offline and its Content-Security-Policy forbids every network request.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace hil::app {

/// The scripts and styles report.html inlines (the build generates them: apps/hil/web/): the
/// plotting library and its styles, the run page's script, the pages' styles, the campaign
/// page's script, and what both pages' scripts share (inlined before either).
struct ReportAssets {
  std::string_view plot_js, plot_css, page_js, page_css, campaign_js, common_js;
};
/// The ones built into this hil (report_assets.cpp, generated).
const ReportAssets& built_in_report_assets();

struct ReportOptions {
  std::filesystem::path run_dir;
  /// Extra plots, each a list of trace columns ("x.tilt_rad", "plant.tilt_deg", "sensor.volts").
  std::vector<std::vector<std::string>> plots;
  std::filesystem::path out;  ///< default RUN_DIR/report.html; else a name ending in .html
  /// The caller holds the run directory's lock (hil run --report); else the report takes it.
  bool dir_locked = false;
};

/// The first --plot column `columns` (a trace's, or a World's signals as the trace names them)
/// lacks, as an error message; "" if there is none.
std::string plot_column_error(const std::vector<std::string>& columns,
                              const std::vector<std::vector<std::string>>& plots);

/// --plot values ("a,b", "c") as plots ({a, b}, {c}); throws std::invalid_argument for an empty
/// column name.
std::vector<std::vector<std::string>> plot_columns(const std::vector<std::string>& values);

/// Everything the page shows, read from the run directory (the JSON report.html embeds). Throws
/// std::runtime_error naming the file (and line) for a directory that is not a run directory, a
/// summary.json or scenario.toml that does not read, or a --plot column the trace lacks.
/// `notes` collects what the report could not show and why (a cut trace, no run.mcap).
nlohmann::json report_data(const ReportOptions& options, std::vector<std::string>& notes);

/// The HTML page of `data` with `assets` inlined.
std::string report_html(const nlohmann::json& data, const ReportAssets& assets);

/// The campaign page's data: `report` (campaign_report()) with the campaign's axes and cases
/// from DIR/campaign.json and each run's link relative to DIR (its report.html if it has one,
/// else its directory). Integers a browser cannot hold exactly (seeds) become strings.
nlohmann::json campaign_page_data(const std::filesystem::path& dir, const nlohmann::json& report);
/// The campaign page of `data` with `assets` inlined.
std::string campaign_html(const nlohmann::json& data, const ReportAssets& assets);

/// `hil campaign report DIR --html`: writes each worst run's report.html (one per metric), then
/// DIR/report.html, and prints its path. Returns "" or what went wrong.
std::string write_campaign_html(const std::filesystem::path& dir, const nlohmann::json& report,
                                const ReportAssets& assets);

/// Writes the report with `assets` (atomically: a whole new file or the old one), holding the
/// run directory's lock; returns where. Throws std::runtime_error with the reason.
std::filesystem::path write_run_report(const ReportOptions& options, const ReportAssets& assets,
                                       std::vector<std::string>& notes);

/// write_run_report(), its notes and path printed. Exit 0, or 2 with the error on stderr.
int report_command(const ReportOptions& options, const ReportAssets& assets);

}  // namespace hil::app
