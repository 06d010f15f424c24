// SPDX-License-Identifier: MIT
#include "apps/hil/campaign_report.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <set>

#include <fmt/format.h>

#include "apps/hil/campaign_plan.hpp"

namespace hil::app {

namespace fs = std::filesystem;

Interval wilson_interval(std::size_t k, std::size_t n, double z) {
  if (n == 0) return {0.0, 1.0};
  const double nn = static_cast<double>(n);
  const double p = static_cast<double>(k) / nn;
  const double z2 = z * z;
  const double denom = 1.0 + z2 / nn;
  const double center = (p + z2 / (2.0 * nn)) / denom;
  const double half = z / denom * std::sqrt(p * (1.0 - p) / nn + z2 / (4.0 * nn * nn));
  return {std::max(0.0, center - half), std::min(1.0, center + half)};
}

double quantile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return std::numeric_limits<double>::quiet_NaN();
  const double h = (static_cast<double>(sorted.size()) - 1.0) * std::clamp(q, 0.0, 1.0);
  const auto lo = static_cast<std::size_t>(std::floor(h));
  const std::size_t hi = std::min(sorted.size() - 1, lo + 1);
  return sorted[lo] + (h - static_cast<double>(lo)) * (sorted[hi] - sorted[lo]);
}

namespace {

/// Metrics whose worst value is the smallest (a time to failure); every other metric's worst is
/// its largest (an error, an excursion, a peak).
bool smaller_is_worse(const std::string& metric) { return metric.rfind("time_to_", 0) == 0; }

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (const char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

std::string cell(const nlohmann::json& v) {
  if (v.is_null()) return "";
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number_float()) return fmt::format("{}", v.get<double>());
  return v.dump();
}

std::string short_value(const nlohmann::json& v) {
  if (v.is_number_float()) return fmt::format("{:.6g}", v.get<double>());
  return cell(v);
}

std::string percent(double x) { return fmt::format("{:.1f}%", 100.0 * x); }

}  // namespace

std::optional<nlohmann::json> read_json_file(const fs::path& path) {
  std::ifstream in(path);
  if (!in) return std::nullopt;
  try {
    return nlohmann::json::parse(in);
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

std::string recorded_verdict(const fs::path& run_dir, const nlohmann::json& manifest,
                             const std::string& plan_sha256) {
  if (!manifest.is_object() || manifest.value("plan_sha256", "") != plan_sha256 ||
      !manifest.contains("verdict") || !manifest["files"].is_object())
    return "";
  const auto summary = read_json_file(run_dir / "summary.json");
  if (!summary || !(*summary)["verdict"].is_object()) return "";
  const std::string v = (*summary)["verdict"].value("result", "");
  if (v != "PASS" && v != "FAIL" && v != "INVALID") return "";
  if (v != manifest.value("verdict", "")) return "";
  for (const auto& [name, f] : manifest["files"].items()) {
    std::error_code ec;
    const auto size = fs::file_size(run_dir / name, ec);
    if (ec || size != f.value("bytes", std::uintmax_t{0})) return "";
  }
  return v;
}

nlohmann::json campaign_report(const fs::path& dir, double fail_below) {
  const auto campaign = read_json_file(dir / "campaign.json");
  if (!campaign || campaign->value("format", "") != "hil-campaign 1")
    throw std::runtime_error(fmt::format(
        "{}: not a campaign directory (no readable campaign.json; `hil campaign run` writes it)",
        dir.string()));
  const std::size_t n = (*campaign)["runs"].get<std::size_t>();
  const std::size_t ngroups = (*campaign)["groups"].get<std::size_t>();
  const std::size_t width = std::max<std::size_t>(5, std::to_string(n == 0 ? 0 : n - 1).size());

  nlohmann::json report;
  report["campaign"] = (*campaign)["name"];
  report["plan"] = (*campaign)["plan"];
  report["plan_sha256"] = (*campaign)["plan_sha256"];
  report["runs_planned"] = n;
  nlohmann::json runs = nlohmann::json::array();
  struct Group {
    nlohmann::json params = nlohmann::json::object();
    std::size_t case_index = 0;
    std::vector<std::size_t> point;
    std::size_t pass = 0, fail = 0, invalid = 0, refused = 0, missing = 0;
  };
  std::vector<Group> groups(ngroups);
  // Each group's place and parameters from the campaign's axes, so that a group none of whose
  // runs has started is still named.
  {
    const auto& sweeps = (*campaign)["sweeps"];
    const auto& cases = (*campaign)["cases"];
    for (std::size_t g = 0; g < ngroups; ++g) {
      Group& x = groups[g];
      std::size_t rest = g;
      x.point.assign(sweeps.size(), 0);
      for (std::size_t a = sweeps.size(); a-- > 0;) {
        x.point[a] = rest % sweeps[a]["points"].size();
        rest /= sweeps[a]["points"].size();
      }
      x.case_index = rest;
      if (cases.size() > 1 && rest < cases.size()) {
        x.params["case.scenario"] = cases[rest]["scenario_name"];
        const auto& cmd = cases[rest]["command"];
        x.params["case.command"] = cmd.empty() ? std::string("(scenario's)")
                                               : shell_join(cmd.get<std::vector<std::string>>());
      }
      for (std::size_t a = 0; a < sweeps.size(); ++a)
        for (std::size_t k = 0; k < sweeps[a]["keys"].size(); ++k)
          x.params[sweeps[a]["keys"][k].get<std::string>()] = sweeps[a]["points"][x.point[a]][k];
    }
  }
  std::map<std::string, std::vector<std::pair<double, std::size_t>>> metric_values;
  std::set<std::string> param_names, metric_names;
  std::size_t pass = 0, fail = 0, invalid = 0, refused = 0, missing = 0;
  std::vector<std::size_t> missing_runs, refused_runs;
  std::size_t foreign = 0;  // run directories of another plan's campaign
  std::map<std::pair<std::size_t, std::string>, std::pair<nlohmann::json, std::size_t>>
      case_inputs;  // per case and program: the first run's inputs
  std::vector<std::string> mixed;
  const std::size_t per_group = std::max<std::size_t>(1, (*campaign).value("monte_carlo_n", 0));
  for (std::size_t i = 0; i < n; ++i) {
    const fs::path rd = dir / "runs" / fmt::format("{:0{}}", i, width);
    const auto manifest = read_json_file(rd / "manifest.json");
    const auto summary = read_json_file(rd / "summary.json");
    nlohmann::json row;
    row["index"] = i;
    row["run_directory"] = rd.string();
    const std::string plan_sha = (*campaign).value("plan_sha256", "");
    std::string result = manifest ? recorded_verdict(rd, *manifest, plan_sha) : "";
    bool final = !result.empty();
    if (manifest && (manifest->value("plan_sha256", "") != plan_sha ||
                     manifest->value("index", std::size_t{0}) != i)) {
      row["foreign"] = manifest->value("plan_sha256", "") != plan_sha
                           ? "its manifest is of another plan (sha256 " +
                                 manifest->value("plan_sha256", "").substr(0, 12) + "…)"
                           : fmt::format("its manifest is of run {}, not {}",
                                         manifest->value("index", std::size_t{0}), i);
      ++foreign;
      result.clear();
      final = false;
    } else if (!final && manifest && manifest->contains("refused")) {
      result = "REFUSED";
      row["refused"] = (*manifest)["refused"];
    }
    const bool ours = manifest && !row.contains("foreign");
    if (ours) {
      row["params"] = (*manifest)["params"];
      row["replay"] = (*manifest).value("replay_command", "");
      for (const auto& [k, v] : (*manifest)["params"].items()) param_names.insert(k);
      // The inputs of a case are one set of files: a scenario or controller changed between
      // runs (a resume after an edit) makes a campaign of two rigs.
      if (final) {
        const std::size_t c = manifest->value("case", std::size_t{0});
        const nlohmann::json ctl = manifest->value("controller", nlohmann::json::object());
        // One program path is one binary, and one case one set of scenario files (a swept
        // command may run several programs: each is compared with itself).
        nlohmann::json in{{"scenario_files", manifest->value("scenario_files", nlohmann::json())},
                          {"controller_sha256", ctl.is_object() ? ctl.value("sha256", "") : ""}};
        const std::string program = ctl.is_object() ? ctl.value("path", "") : "";
        auto [it, fresh] = case_inputs.emplace(std::make_pair(c, program), std::make_pair(in, i));
        if (!fresh && it->second.first != in && mixed.size() < 20)
          mixed.push_back(
              fmt::format("run {} and run {} (case {}) ran from different files: {} "
                          "vs {}",
                          it->second.second, i, c, it->second.first.dump(), in.dump()));
      }
    }
    row["group"] = i / per_group;
    row["result"] = final || result == "REFUSED" ? result : "MISSING";
    if (final && ours) {
      nlohmann::json causes = nlohmann::json::array();
      for (const auto& c : (*summary)["verdict"].value("causes", nlohmann::json::array()))
        causes.push_back(c.is_object() ? nlohmann::json(c.value("how", c.dump())) : c);
      row["causes"] = causes;
      nlohmann::json metrics = nlohmann::json::object();
      if ((*summary)["metrics"].is_object())
        for (const auto& [k, v] : (*summary)["metrics"].items())
          // settle_s is the scenario's own setting echoed beside the metrics, not a result.
          if ((v.is_number() || v.is_null()) && k != "settle_s") {
            metrics[k] = v;
            metric_names.insert(k);
            // The figures are of judged runs: an INVALID run could not be evaluated as asked.
            if (v.is_number() && std::isfinite(v.get<double>()) && result != "INVALID")
              metric_values[k].emplace_back(v.get<double>(), i);
          }
      row["metrics"] = metrics;
    }
    Group* g = i / per_group < groups.size() ? &groups[i / per_group] : nullptr;
    auto count = [&](std::size_t Group::*field, std::size_t& overall) {
      ++overall;
      if (g != nullptr) ++(g->*field);
    };
    if (result == "PASS") {
      count(&Group::pass, pass);
    } else if (result == "FAIL") {
      count(&Group::fail, fail);
    } else if (result == "INVALID") {
      count(&Group::invalid, invalid);
    } else if (result == "REFUSED") {
      count(&Group::refused, refused);
      if (refused_runs.size() < 20) refused_runs.push_back(i);
    } else {
      count(&Group::missing, missing);
      if (missing_runs.size() < 20) missing_runs.push_back(i);
    }
    runs.push_back(std::move(row));
  }
  report["complete"] = missing == 0 && refused == 0 && mixed.empty();
  report["foreign_runs"] = foreign;
  report["mixed_inputs"] = mixed;
  report["counts"] = {{"pass", pass},
                      {"fail", fail},
                      {"invalid", invalid},
                      {"refused", refused},
                      {"missing", missing}};
  report["missing_runs_first"] = missing_runs;
  report["refused_runs_first"] = refused_runs;
  const Interval all = wilson_interval(pass, pass + fail);
  report["pass_rate"] = {{"pass", pass},
                         {"judged", pass + fail},
                         {"rate", pass + fail > 0 ? nlohmann::json(static_cast<double>(pass) /
                                                                   static_cast<double>(pass + fail))
                                                  : nlohmann::json()},
                         {"wilson95", nlohmann::json::array({all.lo, all.hi})}};
  // Parameters in plan order: the case, the sweeps' keys, then the rest.
  std::vector<std::string> ordered;
  auto take = [&](const std::string& k) {
    if (param_names.erase(k) != 0) ordered.push_back(k);
  };
  take("case.scenario");
  take("case.command");
  for (const auto& s : (*campaign)["sweeps"])
    for (const auto& k : s["keys"]) take(k.get<std::string>());
  ordered.insert(ordered.end(), param_names.begin(), param_names.end());
  report["param_names"] = ordered;
  report["fail_below"] = fail_below;
  report["metric_names"] = metric_names;

  nlohmann::json gj = nlohmann::json::array();
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const Group& x = groups[g];
    const Interval w = wilson_interval(x.pass, x.pass + x.fail);
    gj.push_back(
        {{"group", g},
         {"params", x.params},
         {"runs", x.pass + x.fail + x.invalid + x.refused + x.missing},
         {"pass", x.pass},
         {"fail", x.fail},
         {"invalid", x.invalid},
         {"refused", x.refused},
         {"missing", x.missing},
         {"pass_rate", x.pass + x.fail > 0 ? nlohmann::json(static_cast<double>(x.pass) /
                                                            static_cast<double>(x.pass + x.fail))
                                           : nlohmann::json()},
         {"wilson95", nlohmann::json::array({w.lo, w.hi})}});
  }
  report["groups"] = gj;

  nlohmann::json mj = nlohmann::json::object();
  for (auto& [name, values] : metric_values) {
    std::vector<double> sorted;
    sorted.reserve(values.size());
    for (const auto& [v, i] : values) sorted.push_back(v);
    std::sort(sorted.begin(), sorted.end());
    const bool smaller = smaller_is_worse(name);
    // The worst run: the extreme value, the lowest index among equals (stable).
    std::pair<double, std::size_t> worst = values.front();
    for (const auto& e : values)
      if (smaller ? e.first < worst.first : e.first > worst.first) worst = e;
    double sum = 0;
    for (const double v : sorted) sum += v;
    mj[name] = {{"n", sorted.size()},
                {"min", sorted.front()},
                {"p05", quantile(sorted, 0.05)},
                {"p50", quantile(sorted, 0.50)},
                {"p95", quantile(sorted, 0.95)},
                {"max", sorted.back()},
                {"mean", sum / static_cast<double>(sorted.size())},
                {"worst",
                 {{"value", worst.first},
                  {"index", worst.second},
                  {"direction", smaller ? "smallest" : "largest"},
                  {"replay", runs[worst.second].value("replay", "")}}}};
  }
  report["metrics"] = mj;

  // The first failing point along each swept axis, the other axes (and the case) held.
  nlohmann::json ff = nlohmann::json::array();
  const auto& sweeps = (*campaign)["sweeps"];
  const std::size_t ncases = (*campaign)["cases"].size();
  for (std::size_t a = 0; a < sweeps.size(); ++a) {
    std::map<std::pair<std::size_t, std::vector<std::size_t>>, std::vector<std::size_t>> lines;
    for (std::size_t g = 0; g < groups.size(); ++g) {
      std::vector<std::size_t> others = groups[g].point;
      others.erase(others.begin() + static_cast<std::ptrdiff_t>(a));
      lines[{groups[g].case_index, others}].push_back(g);
    }
    for (auto& [key, gs] : lines) {
      std::sort(gs.begin(), gs.end(), [&](std::size_t x, std::size_t y) {
        return groups[x].point[a] < groups[y].point[a];
      });
      nlohmann::json held = nlohmann::json::object();
      for (const auto& [k, v] : groups[gs.front()].params.items()) {
        bool on_axis = false;
        for (const auto& ak : sweeps[a]["keys"]) on_axis = on_axis || ak.get<std::string>() == k;
        if (!on_axis && (ncases > 1 || k.rfind("case.", 0) != 0)) held[k] = v;
      }
      nlohmann::json entry{{"axis", sweeps[a]["keys"]}, {"held", held}};
      nlohmann::json first = nullptr, last_pass = nullptr;
      bool incomplete = false;
      for (const std::size_t g : gs) {
        const auto& pt = sweeps[a]["points"][groups[g].point[a]];
        const nlohmann::json value = pt.size() == 1 ? pt[0] : pt;
        const std::size_t judged = groups[g].pass + groups[g].fail;
        if (groups[g].missing > 0 || groups[g].refused > 0 || judged == 0) {
          incomplete = true;
          break;
        }
        // A point fails when its pass rate is below the threshold (default 1: any failure).
        if (static_cast<double>(groups[g].pass) < fail_below * static_cast<double>(judged)) {
          first = value;
          break;
        }
        last_pass = value;
      }
      entry["first_failing"] = first;
      entry["last_passing"] = last_pass;
      if (incomplete) entry["undecided"] = "a point without a pass or fail comes first";
      ff.push_back(entry);
    }
  }
  report["first_failing"] = ff;
  report["runs"] = runs;
  return report;
}

std::string report_runs_csv(const nlohmann::json& report) {
  std::vector<std::string> params = report["param_names"], metrics = report["metric_names"];
  std::string out = "index,group";
  for (const auto& p : params) out += "," + csv_field(p);
  out += ",result,causes";
  for (const auto& m : metrics) out += "," + csv_field(m);
  out += ",replay\n";
  for (const auto& r : report["runs"]) {
    out += fmt::format("{},{}", r["index"].get<std::size_t>(),
                       cell(r.value("group", nlohmann::json())));
    const auto p = r.value("params", nlohmann::json::object());
    for (const auto& k : params) out += "," + csv_field(p.contains(k) ? cell(p[k]) : "");
    std::string causes;
    for (const auto& c : r.value("causes", nlohmann::json::array()))
      causes += (causes.empty() ? "" : " ") + cell(c);
    out += "," + r["result"].get<std::string>() + "," + csv_field(causes);
    const auto m = r.value("metrics", nlohmann::json::object());
    for (const auto& k : metrics) out += "," + (m.contains(k) ? cell(m[k]) : "");
    out += "," + csv_field(r.value("replay", "")) + "\n";
  }
  return out;
}

std::string report_groups_csv(const nlohmann::json& report) {
  std::set<std::string> keys;
  for (const auto& g : report["groups"])
    for (const auto& [k, v] : g["params"].items()) keys.insert(k);
  std::string out = "group";
  for (const auto& k : keys) out += "," + csv_field(k);
  out += ",runs,pass,fail,invalid,refused,missing,pass_rate,wilson95_lo,wilson95_hi\n";
  for (const auto& g : report["groups"]) {
    out += std::to_string(g["group"].get<std::size_t>());
    for (const auto& k : keys)
      out += "," + csv_field(g["params"].contains(k) ? cell(g["params"][k]) : "");
    out += fmt::format(",{},{},{},{},{},{},{},{},{}\n", g["runs"].get<std::size_t>(),
                       g["pass"].get<std::size_t>(), g["fail"].get<std::size_t>(),
                       g["invalid"].get<std::size_t>(), g["refused"].get<std::size_t>(),
                       g["missing"].get<std::size_t>(), cell(g["pass_rate"]),
                       g["wilson95"][0].get<double>(), g["wilson95"][1].get<double>());
  }
  return out;
}

std::string report_text(const nlohmann::json& report) {
  std::string out;
  const auto& c = report["counts"];
  const std::size_t planned = report["runs_planned"];
  out += fmt::format(
      "campaign {}: {} runs planned; {} pass, {} fail, {} invalid, {} refused, {} without a "
      "verdict\n",
      report["campaign"].get<std::string>(), planned, c["pass"].get<std::size_t>(),
      c["fail"].get<std::size_t>(), c["invalid"].get<std::size_t>(),
      c["refused"].get<std::size_t>(), c["missing"].get<std::size_t>());
  if (c["refused"].get<std::size_t>() > 0)
    out += fmt::format(
        "REFUSED: {} runs were refused by hil run as invalid for their parameters "
        "(first: {}; each run's hil.log says why)\n",
        c["refused"].get<std::size_t>(), report["refused_runs_first"].dump());
  for (const auto& m : report.value("mixed_inputs", nlohmann::json::array()))
    out += "MIXED INPUTS: " + m.get<std::string>() + "\n";
  if (report.value("foreign_runs", 0) > 0)
    out += fmt::format(
        "FOREIGN: {} run directories hold another plan's or another run's files (counted as "
        "without a "
        "verdict)\n",
        report["foreign_runs"].get<std::size_t>());
  if (c["missing"].get<std::size_t>() > 0)
    out += fmt::format(
        "INCOMPLETE: {} of {} runs have no verdict (first: {}); every figure below "
        "is of the runs that have one\n",
        c["missing"].get<std::size_t>(), planned, report["missing_runs_first"].dump());
  if (c["invalid"].get<std::size_t>() > 0)
    out +=
        "INVALID runs are neither passes nor failures (a fault that did not apply, a refused "
        "call): they are left out of every pass rate\n";
  const auto& pr = report["pass_rate"];
  if (pr["judged"].get<std::size_t>() > 0)
    out += fmt::format("pass rate {} of {} = {} (95% Wilson interval {} .. {})\n",
                       pr["pass"].get<std::size_t>(), pr["judged"].get<std::size_t>(),
                       percent(pr["rate"].get<double>()), percent(pr["wilson95"][0].get<double>()),
                       percent(pr["wilson95"][1].get<double>()));
  // Groups, as a table (the first 60; report_groups.csv has all).
  std::set<std::string> keys;
  for (const auto& g : report["groups"])
    for (const auto& [k, v] : g["params"].items()) keys.insert(k);
  if (report["groups"].size() > 1 || !keys.empty()) {
    std::vector<std::vector<std::string>> rows;
    std::vector<std::string> head{"group"};
    head.insert(head.end(), keys.begin(), keys.end());
    for (const char* h : {"runs", "pass", "fail", "inv", "ref", "rate", "95% interval"})
      head.emplace_back(h);
    rows.push_back(head);
    std::size_t shown = 0;
    for (const auto& g : report["groups"]) {
      if (++shown > 60) break;
      std::vector<std::string> row{std::to_string(g["group"].get<std::size_t>())};
      for (const auto& k : keys)
        row.push_back(g["params"].contains(k) ? short_value(g["params"][k]) : "");
      row.push_back(std::to_string(g["runs"].get<std::size_t>()));
      row.push_back(std::to_string(g["pass"].get<std::size_t>()));
      row.push_back(std::to_string(g["fail"].get<std::size_t>()));
      row.push_back(std::to_string(g["invalid"].get<std::size_t>()));
      row.push_back(std::to_string(g["refused"].get<std::size_t>()));
      row.push_back(g["pass_rate"].is_null() ? "-" : percent(g["pass_rate"].get<double>()));
      row.push_back(fmt::format("{} .. {}", percent(g["wilson95"][0].get<double>()),
                                percent(g["wilson95"][1].get<double>())));
      rows.push_back(row);
    }
    std::vector<std::size_t> w(head.size(), 0);
    for (const auto& r : rows)
      for (std::size_t i = 0; i < r.size(); ++i) w[i] = std::max(w[i], r[i].size());
    out += "\n";
    for (const auto& r : rows) {
      std::string line;
      for (std::size_t i = 0; i < r.size(); ++i) line += fmt::format("{:<{}}  ", r[i], w[i]);
      while (!line.empty() && line.back() == ' ') line.pop_back();
      out += line + "\n";
    }
    if (report["groups"].size() > 60)
      out += fmt::format("… {} groups in all: report_groups.csv\n", report["groups"].size());
  }
  if (!report["metrics"].empty()) {
    out += "\nmetric (PASS and FAIL runs)         min        p5       p50       p95       max\n";
    for (const auto& [name, m] : report["metrics"].items())
      out += fmt::format("{:<32} {:>9.4g} {:>9.4g} {:>9.4g} {:>9.4g} {:>9.4g}\n", name,
                         m["min"].get<double>(), m["p05"].get<double>(), m["p50"].get<double>(),
                         m["p95"].get<double>(), m["max"].get<double>());
    out += "\nworst run per metric, and the command that replays it alone:\n";
    for (const auto& [name, m] : report["metrics"].items())
      out += fmt::format(
          "  {} = {:.6g} ({}) in run {}:\n    {}\n", name, m["worst"]["value"].get<double>(),
          m["worst"]["direction"].get<std::string>(), m["worst"]["index"].get<std::size_t>(),
          m["worst"]["replay"].get<std::string>());
  }
  if (!report["first_failing"].empty()) {
    out += report.value("fail_below", 1.0) >= 1.0
               ? "\nfirst failing point along each swept axis (a point with any failing run):\n"
               : fmt::format(
                     "\nfirst failing point along each swept axis (a pass rate below "
                     "{}):\n",
                     percent(report["fail_below"].get<double>()));
    std::size_t shown = 0;
    for (const auto& f : report["first_failing"]) {
      if (++shown > 40) {
        out += fmt::format("  … {} lines in all: report.json \"first_failing\"\n",
                           report["first_failing"].size());
        break;
      }
      std::string held;
      for (const auto& [k, v] : f["held"].items())
        held += (held.empty() ? "" : ", ") + k + "=" + short_value(v);
      std::string axis;
      for (const auto& k : f["axis"]) axis += (axis.empty() ? "" : "+") + k.get<std::string>();
      out += fmt::format(
          "  {}{}: {}\n", axis, held.empty() ? "" : " (" + held + ")",
          f.contains("undecided") ? "undecided (" + f["undecided"].get<std::string>() + ")"
          : f["first_failing"].is_null()
              ? "no failure on this axis"
              : fmt::format("first fails at {}{}", short_value(f["first_failing"]),
                            f["last_passing"].is_null()
                                ? " (the first point)"
                                : ", last passes at " + short_value(f["last_passing"])));
    }
  }
  return out;
}

}  // namespace hil::app
