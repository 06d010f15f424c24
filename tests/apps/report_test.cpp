// SPDX-License-Identifier: MIT
// What `hil report` reads from a run directory (apps/hil/report.hpp), on a directory written
// here: the plant type's own plots with their scale, one step-response plot per signal with the
// reference and the measured overshoot and settling, the controller's commands found through the
// wiring, columns asked for by name; a cut trace, a missing run.mcap and bad lines are said, never
// silently dropped; a column the trace lacks is an error naming it; the page cannot be closed
// early by what the data holds.
#include "apps/hil/report.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace hil::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

void write(const fs::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f << text;
}

class ReportData : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("hil-report-test-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "-" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    fs::copy_file(fs::path(HIL_SOURCE_DIR) / "scenarios" / "maglev.toml", dir_ / "scenario.toml");
    // The maglev's assertions: the ball is never lost, then steps at 0.1, 0.6 and 1.1 s.
    write(dir_ / "summary.json", R"({"verdict": {"result": "FAIL", "why": "an assertion failed"},
      "engine_time_s": 1.6,
      "assertions": [{"name": "lost", "passed": true},
        {"name": "s1", "passed": false, "overshoot_pct": 7.5, "settling_s": 0.2},
        {"name": "s2", "passed": true, "overshoot_pct": 1.0, "settling_s": 0.05},
        {"name": "s3", "passed": true, "overshoot_pct": 0.5, "settling_s": 0.04}]})");
    // No x.current_a column; y.gap_m beside x.gap_m; the last line cut short.
    write(dir_ / "trace.csv",
          "t_s,x.gap_m,y.gap_m,u.coil_v,sensor.volts,Dev1.ao0\n"
          "0.000000,0.008,0.0081,21.0,5.0,5.2\n"
          "0.500000,0.007,0.0071,20.0,6.0,nan\n"
          "1.000000,0.0065,0.0066,19.0,7.0,5.0\n"
          "1.500000,0.0085,0.0086,22.0,4.0,5.5\n"
          "1.60000");
    write(dir_ / "events.jsonl",
          "{\"t\":0.25,\"kind\":\"lost\",\"source\":\"plant\",\"detail\":\"</script><!--\"}\n"
          "not json\n");
  }
  void TearDown() override { fs::remove_all(dir_); }

  static bool has_note(const std::vector<std::string>& notes, const std::string& part) {
    for (const std::string& n : notes)
      if (n.find(part) != std::string::npos) return true;
    return false;
  }
  static const json& plot(const json& data, const std::string& title) {
    for (const json& p : data["plots"])
      if (p["title"] == title) return p;
    throw std::runtime_error("no plot " + title);
  }
  static std::string column(const json& data, const json& series) {
    return data["trace"]["columns"][series["column"].get<std::size_t>()];
  }

  fs::path dir_;
};

TEST_F(ReportData, PlantPlotsStepsAndCommands) {
  ReportOptions o;
  o.run_dir = dir_;
  std::vector<std::string> notes;
  const json data = report_data(o, notes);
  const json& gap = plot(data, "Gap");
  EXPECT_EQ(gap["unit"], "mm");
  EXPECT_DOUBLE_EQ(gap["scale"].get<double>(), 1e3);
  EXPECT_EQ(column(data, gap["series"][0]), "x.gap_m");
  EXPECT_EQ(column(data, plot(data, "Coil volts")["series"][0]), "u.coil_v");
  // x.current_a is not traced: no empty plot, and the report says so.
  EXPECT_THROW(plot(data, "Coil current"), std::runtime_error);
  EXPECT_TRUE(has_note(notes, "not in trace.csv, so not plotted: x.current_a"));
  const json& step = plot(data, "Step response of sensor.volts");
  EXPECT_EQ(step["reference"], json::parse("[5.0, 6.0, 7.0, 4.0]"));
  ASSERT_EQ(step["steps"].size(), 3u);
  EXPECT_EQ(step["steps"][0]["overshoot_pct"], 7.5);
  EXPECT_EQ(step["steps"][0]["settling_s"], 0.2);
  EXPECT_EQ(step["steps"][0]["passed"], false);
  EXPECT_DOUBLE_EQ(step["steps"][2]["from_s"].get<double>(), 1.1);
  EXPECT_DOUBLE_EQ(step["steps"][2]["settle_band"].get<double>(), 0.02);
  // Dev1.ao0 feeds the amplifier that drives the plant's coil.
  const json& commands = plot(data, "Controller's commands");
  ASSERT_EQ(commands["series"].size(), 1u);
  EXPECT_EQ(column(data, commands["series"][0]), "Dev1.ao0");
  EXPECT_TRUE(std::isnan(data["trace"]["values"][5][1].get<double>()));  // nan: null in the page
  EXPECT_EQ(data["trace"]["values"][0].size(), 4u);                      // the cut line is left out
  EXPECT_TRUE(has_note(notes, "trace.csv ends inside line 6"));
  EXPECT_TRUE(has_note(notes, "run.mcap is not there although the scenario asks for it"));
  EXPECT_TRUE(has_note(notes, "bus.pcapng"));
  EXPECT_TRUE(has_note(notes, "1 lines of events.jsonl are not JSON objects"));
  ASSERT_EQ(data["markers"]["events"].size(), 1u);
  EXPECT_EQ(data["markers"]["events"][0]["t"], 0.25);
  EXPECT_TRUE(data["loop"].is_null());
  EXPECT_EQ(data["summary"]["verdict"]["result"], "FAIL");
}

TEST_F(ReportData, ColumnsAskedForAndPlantSignalNames) {
  ReportOptions o;
  o.run_dir = dir_;
  o.plots = plot_columns({"plant.gap_m,sensor.volts", "u.coil_v"});
  std::vector<std::string> notes;
  const json data = report_data(o, notes);
  // "plant.gap_m" is the plant's output first, as the World resolves it.
  const json& asked = plot(data, "plant.gap_m, sensor.volts");
  EXPECT_EQ(column(data, asked["series"][0]), "y.gap_m");
  EXPECT_EQ(column(data, asked["series"][1]), "sensor.volts");
  EXPECT_EQ(plot(data, "u.coil_v")["kind"], "requested");
  o.plots = plot_columns({"u.coil_v,x.no_such"});
  try {
    (void)report_data(o, notes);
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no column \"x.no_such\""), std::string::npos) << e.what();
  }
  fs::remove(dir_ / "trace.csv");  // nothing to plot a column from: an error too
  EXPECT_THROW((void)report_data(o, notes), std::runtime_error);
  EXPECT_THROW((void)plot_columns({"a,,b"}), std::invalid_argument);
  EXPECT_THROW((void)plot_columns({""}), std::invalid_argument);
}

TEST_F(ReportData, OddCellsAndLinesAreSaidNotHidden) {
  // A UTF-8 BOM, CRLF line ends, spaces and '+' around numbers, time going back, a word, an
  // out-of-range value, then a row with too many cells: the trace ends before it, and no "cut
  // short" is claimed.
  write(dir_ / "trace.csv",
        "\xEF\xBB\xBFt_s,x.gap_m,sensor.volts\r\n"
        "0.1, 0.008 ,+5.0\r\n"
        "0.0,abc,1e400\r\n"
        "0.2,0.007,6.0,9\r\n"
        "0.3,0.007,6.0\r\n");
  write(dir_ / "events.jsonl",
        "{\"t\":0.1,\"kind\":5,\"detail\":{\"a\":1}}\n{\"t\":\"1\",\"kind\":\"x\"}\n");
  ReportOptions o;
  o.run_dir = dir_;
  std::vector<std::string> notes;
  const json data = report_data(o, notes);
  EXPECT_EQ(data["trace"]["columns"], json::parse(R"(["t_s", "x.gap_m", "sensor.volts"])"));
  EXPECT_EQ(data["trace"]["values"][1][0], 0.008);
  EXPECT_EQ(data["trace"]["values"][2][0], 5.0);
  EXPECT_EQ(data["trace"]["values"][0].size(), 2u);
  EXPECT_TRUE(has_note(notes, "trace.csv line 4 has more cells where the header has 3"));
  EXPECT_FALSE(has_note(notes, "cut short"));
  EXPECT_TRUE(has_note(notes, "cells that are not numbers, shown as gaps: x.gap_m (1)"));
  EXPECT_TRUE(has_note(notes, "not finite (nan, inf), shown as gaps: sensor.volts (1)"));
  EXPECT_TRUE(has_note(notes, "trace.csv's time goes backwards at row 2 (0 after 0.1)"));
  // A field of the wrong type is shown as its JSON; a line without a numeric t is left out, said.
  ASSERT_EQ(data["markers"]["events"].size(), 1u);
  EXPECT_EQ(data["markers"]["events"][0]["kind"], "5");
  EXPECT_EQ(data["markers"]["events"][0]["detail"], "{\"a\":1}");
  EXPECT_TRUE(has_note(notes, "1 lines of events.jsonl have no numeric \"t\""));
  EXPECT_EQ(data["read"]["trace_rows"], 2);
}

TEST_F(ReportData, PlotColumnsAreCheckedBeforeARun) {
  const std::vector<std::string> columns{"t_s", "x.gap_m", "y.gap_m", "sensor.volts"};
  EXPECT_EQ(plot_column_error(columns, plot_columns({"plant.gap_m,sensor.volts"})), "");
  EXPECT_EQ(plot_column_error(columns, plot_columns({"x.gap_m", "sensor.nope"})),
            "--plot sensor.nope: trace.csv has no column \"sensor.nope\" (it has: t_s x.gap_m "
            "y.gap_m sensor.volts)");
}

TEST_F(ReportData, OutIsAnHtmlFileAndTheDirectoryIsLocked) {
  const ReportAssets assets{"/*plot*/", "", "", "", "", ""};
  ReportOptions o;
  o.run_dir = dir_;
  std::vector<std::string> notes;
  o.out = dir_ / "summary.json";  // never a run's own file
  EXPECT_THROW((void)write_run_report(o, assets, notes), std::runtime_error);
  EXPECT_NE(std::ifstream(dir_ / "summary.json").get(), '<');
  o.out = dir_ / "elsewhere.html";
  EXPECT_EQ(write_run_report(o, assets, notes), dir_ / "elsewhere.html");
  // While a run holds the directory's lock, no report is written.
  const int fd = ::open(dir_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::flock(fd, LOCK_EX | LOCK_NB), 0);
  o.out.clear();
  try {
    (void)write_run_report(o, assets, notes);
    FAIL() << "written while locked";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("is in use by a hil run"), std::string::npos);
  }
  EXPECT_FALSE(fs::exists(dir_ / "report.html"));
  o.dir_locked = true;  // hil run --report: the caller holds it
  EXPECT_EQ(write_run_report(o, assets, notes), dir_ / "report.html");
  ::close(fd);
}

TEST_F(ReportData, NotARunDirectoryIsNamed) {
  ReportOptions o;
  o.run_dir = dir_ / "missing";
  std::vector<std::string> notes;
  EXPECT_THROW((void)report_data(o, notes), std::runtime_error);
  fs::remove(dir_ / "summary.json");
  o.run_dir = dir_;
  try {
    (void)report_data(o, notes);
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("has no summary.json"), std::string::npos);
  }
  write(dir_ / "summary.json", "{\"verdict\": 3}");
  EXPECT_THROW((void)report_data(o, notes), std::runtime_error);
  write(dir_ / "summary.json", "{\"verdict\": {}}");
  write(dir_ / "scenario.toml", "name = ");
  try {
    (void)report_data(o, notes);
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("scenario.toml"), std::string::npos) << e.what();
  }
}

TEST_F(ReportData, TheDataCannotEndThePageEarly) {
  ReportOptions o;
  o.run_dir = dir_;
  std::vector<std::string> notes;
  const std::string html = report_html(report_data(o, notes),
                                       ReportAssets{"/*plot*/", "/*css*/", "/*page*/", "", "", ""});
  std::size_t closes = 0;
  for (std::size_t at = html.find("</script>"); at != std::string::npos;
       at = html.find("</script>", at + 1))
    ++closes;
  EXPECT_EQ(closes, 3u);  // the data's, the plotting library's, the page's
  EXPECT_EQ(html.find("<!--"), std::string::npos);
  EXPECT_NE(html.find("\\u003c/script>\\u003c!--"), std::string::npos);
  EXPECT_NE(html.find("Content-Security-Policy\" content=\"default-src 'none'"), std::string::npos);
}

}  // namespace
}  // namespace hil::app
