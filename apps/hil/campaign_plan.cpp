// SPDX-License-Identifier: MIT
#include "apps/hil/campaign_plan.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "apps/hil/provenance.hpp"
#include "emulator/scenario.hpp"
#include "emulator/scenario_set.hpp"

namespace hil::app {

namespace fs = std::filesystem;
using emulator::ScenarioError;

namespace {

constexpr std::size_t kMaxRuns = 100'000'000;  // a plan larger than this is a mistake

/// Errors that name the plan file, the line and column, and the key.
struct PlanReader {
  std::string file;
  std::string at(const toml::node* n) const {
    if (n == nullptr || n->source().begin.line == 0) return file + ":1:1";
    return fmt::format("{}:{}:{}", file, n->source().begin.line, n->source().begin.column);
  }
  [[noreturn]] void fail(const toml::node* n, const std::string& key,
                         const std::string& why) const {
    throw ScenarioError(fmt::format("{}: key '{}': {}", at(n), key, why));
  }
  /// Rejects keys of `t` not in `known`.
  void only(const toml::table& t, const std::string& prefix,
            const std::vector<std::string>& known) const {
    for (auto&& [k, v] : t) {
      const std::string key(k.str());
      if (std::find(known.begin(), known.end(), key) == known.end())
        fail(&v, prefix + key,
             "unknown key" + emulator::did_you_mean(key, known) + " (expected one of " +
                 emulator::name_list(known) + ")");
    }
  }
};

std::string toml_string(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20)
          out += fmt::format("\\u{:04x}", static_cast<unsigned char>(c));
        else
          out += c;
    }
  }
  return out + "\"";
}

std::string toml_double(double d) {
  if (std::isnan(d)) return "nan";
  if (std::isinf(d)) return d > 0 ? "inf" : "-inf";
  std::string s = fmt::format("{}", d);
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

/// A plan's TOML value as --set text and as JSON.
PlanValue value_of(const toml::node& n) {
  PlanValue v;
  if (const auto* s = n.as_string()) {
    v.toml = toml_string(s->get());
    v.json = s->get();
  } else if (const auto* i = n.as_integer()) {
    v.toml = std::to_string(i->get());
    v.json = i->get();
  } else if (const auto* d = n.as_floating_point()) {
    v.toml = toml_double(d->get());
    v.json = std::isfinite(d->get()) ? nlohmann::json(d->get()) : nlohmann::json(v.toml);
  } else if (const auto* b = n.as_boolean()) {
    v.toml = b->get() ? "true" : "false";
    v.json = b->get();
  } else if (const auto* a = n.as_array()) {
    v.toml = "[";
    v.json = nlohmann::json::array();
    for (std::size_t k = 0; k < a->size(); ++k) {
      const PlanValue e = value_of((*a)[k]);
      v.toml += (k == 0 ? "" : ", ") + e.toml;
      v.json.push_back(e.json);
    }
    v.toml += "]";
  } else if (const auto* t = n.as_table()) {
    v.toml = "{";
    v.json = nlohmann::json::object();
    bool first = true;
    for (auto&& [k, e] : *t) {
      const PlanValue ev = value_of(e);
      v.toml += (first ? "" : ", ") + toml_string(std::string(k.str())) + " = " + ev.toml;
      v.json[std::string(k.str())] = ev.json;
      first = false;
    }
    v.toml += "}";
  } else {
    throw ScenarioError(fmt::format("{}:{}:{}: a date or time cannot be a swept value",
                                    n.source().path ? *n.source().path : "plan",
                                    n.source().begin.line, n.source().begin.column));
  }
  return v;
}

PlanValue integer_value(std::int64_t i) {
  PlanValue v;
  v.toml = std::to_string(i);
  v.json = i;
  return v;
}

/// A number as drawn or computed, written in its shortest exact form.
PlanValue double_value(double d) {
  PlanValue v;
  v.toml = toml_double(d);
  v.json = d;
  return v;
}

/// A float grid point from + k * step: 0.1 * 3 is written 0.3, not 0.30000000000000004, when
/// the 12-digit form is within 1e-9 steps of it (it always is for a step of a few digits).
PlanValue grid_value(double exact, double step) {
  const double r = std::stod(fmt::format("{:.12g}", exact));
  return double_value(std::abs(r - exact) <= 1e-9 * std::abs(step) ? r : exact);
}

/// The keys and values of a `set` table, flattened: `{"a.b" = 1}` and `{a = {b = 1}}` are the
/// same assignment "a.b=1".
void flatten_sets(const PlanReader& r, const toml::table& t, const std::string& prefix,
                  const std::string& at, std::vector<std::pair<std::string, PlanValue>>& out) {
  for (auto&& [k, v] : t) {
    const std::string key = prefix + std::string(k.str());
    if (const auto* sub = v.as_table()) {
      if (sub->empty()) r.fail(&v, at + "." + key, "an empty table sets nothing");
      flatten_sets(r, *sub, key + ".", at, out);
    } else {
      out.emplace_back(key, value_of(v));
    }
  }
}

std::vector<std::string> read_sets(const PlanReader& r, const toml::node* n,
                                   const std::string& key) {
  std::vector<std::string> sets;
  if (n == nullptr) return sets;
  const auto* t = n->as_table();
  if (t == nullptr)
    r.fail(n, key,
           "expected a table of scenario keys and values, e.g. { \"time.call_cost_us\" = 5.0 }");
  std::vector<std::pair<std::string, PlanValue>> flat;
  flatten_sets(r, *t, "", key, flat);
  for (const auto& [k, v] : flat) sets.push_back(k + "=" + v.toml);
  return sets;
}

double number_at(const PlanReader& r, const toml::table& t, const std::string& prefix,
                 const char* key, bool& integral) {
  const toml::node* n = t.get(key);
  if (n == nullptr) r.fail(&t, prefix + key, "missing");
  if (const auto* i = n->as_integer()) return static_cast<double>(i->get());
  integral = false;
  if (const auto* d = n->as_floating_point(); d != nullptr && std::isfinite(d->get()))
    return d->get();
  r.fail(n, prefix + key, "expected a finite number");
}

std::uint64_t seed_at(const PlanReader& r, const toml::table& t, const std::string& prefix,
                      const char* key, std::uint64_t fallback) {
  const toml::node* n = t.get(key);
  if (n == nullptr) return fallback;
  const auto* i = n->as_integer();
  if (i == nullptr || i->get() < 0)
    r.fail(n, prefix + key, "expected an integer from 0 to 9223372036854775807");
  return static_cast<std::uint64_t>(i->get());
}

fs::path scenario_path(const PlanReader& r, const toml::node* n, const std::string& key,
                       const fs::path& base, bool check) {
  const auto* s = n != nullptr ? n->as_string() : nullptr;
  if (s == nullptr || s->get().empty())
    r.fail(n, key, "expected the path of a scenario file (relative to the plan)");
  fs::path p = s->get();
  if (p.is_relative()) p = base / p;
  p = p.lexically_normal();
  std::error_code ec;
  if (check && !fs::is_regular_file(p, ec))
    r.fail(n, key, fmt::format("{}: no such scenario file", p.string()));
  return p;
}

std::vector<std::string> command_of(const PlanReader& r, const toml::node& n,
                                    const std::string& key) {
  const auto* a = n.as_array();
  std::vector<std::string> c;
  if (a != nullptr)
    for (const auto& e : *a) {
      if (!e.is_string()) {
        c.clear();
        break;
      }
      c.push_back(e.as_string()->get());
    }
  if (c.empty() || c[0].empty())
    r.fail(&n, key, "expected a command: an array of strings, the program first");
  return c;
}

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (const char c : s) h = (h ^ static_cast<unsigned char>(c)) * 0x100000001b3ull;
  return h;
}

/// The c-th uniform draw in [0, 1) of key `key` in Monte Carlo sample `sample`: counter based,
/// so a sample's values depend on nothing but the seed, the sample and the key.
double uniform01(std::uint64_t seed, std::size_t sample, const std::string& key, std::uint64_t c) {
  const std::uint64_t base = splitmix64(splitmix64(seed ^ fnv1a(key)) + sample);
  return static_cast<double>(splitmix64(base + c * 0x9e3779b97f4a7c15ull) >> 11) * 0x1.0p-53;
}

double std_normal(std::uint64_t seed, std::size_t sample, const std::string& key,
                  std::uint64_t& c) {
  const double u1 = 1.0 - uniform01(seed, sample, key, c++);  // (0, 1]
  const double u2 = uniform01(seed, sample, key, c++);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

Distribution read_distribution(const PlanReader& r, const toml::table& t, const std::string& key,
                               const std::string& prefix) {
  Distribution d;
  d.key = key;
  const toml::node* kind = t.get("distribution");
  const std::string k = kind != nullptr && kind->is_string() ? kind->as_string()->get() : "";
  static const std::vector<std::string> kinds{"uniform", "normal", "loguniform", "integer",
                                              "choice"};
  if (std::find(kinds.begin(), kinds.end(), k) == kinds.end())
    r.fail(kind != nullptr ? kind : &t, prefix + "distribution",
           fmt::format("\"{}\": expected one of {}{}", k, emulator::name_list(kinds),
                       emulator::did_you_mean(k, kinds)));
  bool integral = true;
  if (k == "uniform" || k == "loguniform" || k == "integer") {
    r.only(t, prefix, {"distribution", "min", "max"});
    d.kind = k == "uniform"      ? Distribution::Kind::kUniform
             : k == "loguniform" ? Distribution::Kind::kLogUniform
                                 : Distribution::Kind::kInteger;
    d.a = number_at(r, t, prefix, "min", integral);
    d.b = number_at(r, t, prefix, "max", integral);
    if (k == "integer" && integral) {
      d.ia = t.get("min")->as_integer()->get();
      d.ib = t.get("max")->as_integer()->get();
    }
    if (k == "integer" && integral) {
      d.ia = t.get("min")->as_integer()->get();
      d.ib = t.get("max")->as_integer()->get();
      if (d.ib < d.ia)
        r.fail(t.get("max"), prefix + "max", fmt::format("must be at least min ({})", d.ia));
    }
    if (!(d.a < d.b) && !(k == "integer" && d.a == d.b))
      r.fail(t.get("max"), prefix + "max", fmt::format("must be above min ({})", d.a));
    if (k == "loguniform" && d.a <= 0)
      r.fail(t.get("min"), prefix + "min", "a log-uniform range must be positive");
    if (k == "integer" && !integral)
      r.fail(&t, prefix + "min", "an integer distribution takes integer min and max");
  } else if (k == "normal") {
    r.only(t, prefix, {"distribution", "mean", "sd", "min", "max"});
    d.kind = Distribution::Kind::kNormal;
    d.a = number_at(r, t, prefix, "mean", integral);
    d.b = number_at(r, t, prefix, "sd", integral);
    if (!(d.b > 0)) r.fail(t.get("sd"), prefix + "sd", "must be positive");
    if (t.contains("min")) d.min = number_at(r, t, prefix, "min", integral);
    if (t.contains("max")) d.max = number_at(r, t, prefix, "max", integral);
    // Truncation by redrawing: the interval must hold enough of the distribution to end.
    const double lo = d.min ? (*d.min - d.a) / d.b : -INFINITY;
    const double hi = d.max ? (*d.max - d.a) / d.b : INFINITY;
    const double mass = 0.5 * (std::erfc(-hi / M_SQRT2) - std::erfc(-lo / M_SQRT2));
    if (!(mass >= 0.01))
      r.fail(&t, prefix + "min",
             fmt::format("[min, max] holds {:.2g} of the normal distribution; at least 1% is "
                         "needed (values outside are drawn again)",
                         mass));
  } else {
    r.only(t, prefix, {"distribution", "values"});
    d.kind = Distribution::Kind::kChoice;
    const auto* a = t.get("values") != nullptr ? t.get("values")->as_array() : nullptr;
    if (a == nullptr || a->empty())
      r.fail(t.get("values") != nullptr ? t.get("values") : &t, prefix + "values",
             "expected a non-empty array of values");
    for (const auto& e : *a) d.choices.push_back(value_of(e));
  }
  return d;
}

/// `[monte_carlo.vary]`: each entry is a distribution table; a table without `distribution` is
/// a level of a dotted key written unquoted.
void read_vary(const PlanReader& r, const toml::table& t, const std::string& key_prefix,
               std::vector<Distribution>& out, std::vector<const toml::node*>& nodes) {
  for (auto&& [k, v] : t) {
    const std::string key = key_prefix + std::string(k.str());
    const auto* sub = v.as_table();
    if (sub == nullptr)
      r.fail(&v, "monte_carlo.vary." + key,
             "expected a distribution, e.g. { distribution = \"uniform\", min = 1, max = 2 }");
    if (sub->contains("distribution")) {
      out.push_back(read_distribution(r, *sub, key, "monte_carlo.vary.\"" + key + "\"."));
      nodes.push_back(&v);
    } else {
      read_vary(r, *sub, key + ".", out, nodes);
    }
  }
}

/// The set key of an assignment "KEY=VALUE".
std::string key_of(const std::string& assignment) {
  return assignment.substr(0, assignment.find('='));
}

}  // namespace

std::size_t Plan::size() const { return groups() * std::max<std::size_t>(1, mc_n); }

std::size_t Plan::groups() const {
  std::size_t n = cases.size();
  for (const auto& s : sweeps) n *= s.points.size();
  return n;
}

std::uint64_t derive_seed(std::uint64_t campaign_seed, std::uint64_t index) {
  return splitmix64(splitmix64(campaign_seed) ^ (index * 0xd1b54a32d192ed03ull)) >> 1;
}

Plan load_plan(const fs::path& file) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec))
    throw ScenarioError(
        fmt::format("{}: no such campaign plan (not a regular file)", file.string()));
  if (fs::file_size(file, ec) > 4u * 1024 * 1024)
    throw ScenarioError(fmt::format("{}: larger than 4 MiB: not a campaign plan", file.string()));
  std::ifstream in(file, std::ios::binary);
  if (!in) throw ScenarioError(fmt::format("{}: cannot read the plan", file.string()));
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return parse_plan(text, file);
}

Plan parse_plan(const std::string& text, const fs::path& file, bool check_scenarios) {
  Plan p;
  p.file = fs::absolute(file).lexically_normal();
  p.text = text;
  p.sha256 = sha256_text(p.text);
  const PlanReader r{file.string()};
  toml::table root;
  emulator::check_non_ascii_placement(p.text, file.string());
  try {
    root = toml::parse(std::string_view(p.text), std::string_view(file.string()));
  } catch (const toml::parse_error& e) {
    throw ScenarioError(fmt::format("{}:{}:{}: {}", file.string(), e.source().begin.line,
                                    e.source().begin.column, e.description()));
  }
  r.only(root, "", {"campaign", "matrix", "sweep", "monte_carlo"});
  const fs::path base = p.file.parent_path();

  const toml::table* campaign = root["campaign"].as_table();
  if (campaign == nullptr)
    r.fail(root.get("campaign"), "campaign",
           "a plan needs a [campaign] table (its scenario, seed and name)");
  r.only(*campaign, "campaign.", {"name", "scenario", "seed", "set"});
  {
    // A name from the file's stem is made safe (`my plan.toml` → `my_plan`); a written one must be.
    p.name = p.file.stem().string();
    for (char& c : p.name)
      if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-' && c != '.') c = '_';
    if (p.name.empty() || p.name[0] == '.') p.name = "campaign" + p.name;
    if (p.name.size() > 100) p.name.resize(100);
    if (const toml::node* n = campaign->get("name")) {
      if (!n->is_string()) r.fail(n, "campaign.name", "expected a string");
      p.name = n->as_string()->get();
    }
    const bool ok =
        !p.name.empty() && p.name.size() <= 100 && p.name[0] != '.' &&
        std::all_of(p.name.begin(), p.name.end(), [](char c) {
          return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
        });
    if (!ok)
      r.fail(campaign->get("name"), "campaign.name",
             "1 to 100 letters, digits, '_', '-' or '.', not starting with '.' (it names the "
             "campaign's directory)");
  }
  p.seed = seed_at(r, *campaign, "campaign.", "seed", 1);
  p.sets = read_sets(r, campaign->get("set"), "campaign.set");
  // Every key the plan assigns, in one spelling, with where it is written: a key assigned in
  // two places (or a table and a key inside it) would leave one of them silently unapplied.
  struct Assigned {
    std::string key, at, where;
    int matrix = -1;  ///< a [[matrix]] entry's set: entries are alternatives, not rivals
  };
  std::vector<Assigned> assigned;
  auto claim = [&](const std::string& key, const toml::node* n, const std::string& at,
                   int matrix = -1) {
    if (key.empty() || key.find('=') != std::string::npos)
      r.fail(n, at,
             fmt::format("\"{}\": expected a scenario key such as "
                         "plant.params.initial_tilt_deg",
                         key));
    std::string canon;
    try {
      canon = emulator::canonical_key(key);
    } catch (const ScenarioError& e) {
      r.fail(n, at, e.what());
    }
    for (const Assigned& a : assigned) {
      if (matrix >= 0 && a.matrix >= 0 && matrix != a.matrix) continue;
      const bool same = a.key == canon;
      const bool nested = canon.rfind(a.key + ".", 0) == 0 || canon.rfind(a.key + "[", 0) == 0 ||
                          a.key.rfind(canon + ".", 0) == 0 || a.key.rfind(canon + "[", 0) == 0;
      if (same || nested)
        r.fail(n, at,
               fmt::format("\"{}\" {} \"{}\", assigned at {} ({}): each key in one place (zip "
                           "keys that move together with keys = [...])",
                           key, same ? "is" : "overlaps", a.key, a.where, a.at));
    }
    assigned.push_back({canon, at, r.at(n), matrix});
    p.key_where.emplace_back(canon, fmt::format("{}: key '{}'", r.at(n), at));
  };
  for (const auto& s : p.sets) claim(key_of(s), campaign->get("set"), "campaign.set");
  std::optional<fs::path> default_scenario;
  if (const toml::node* n = campaign->get("scenario"))
    default_scenario = scenario_path(r, n, "campaign.scenario", base, check_scenarios);

  // --- the matrix: scenarios x commands ---------------------------------------------------------
  if (const toml::node* m = root.get("matrix")) {
    const auto* arr = m->as_array();
    if (arr == nullptr || arr->empty() || !arr->is_array_of_tables())
      r.fail(m, "matrix", "expected [[matrix]] tables");
    for (std::size_t e = 0; e < arr->size(); ++e) {
      const toml::table& t = *(*arr)[e].as_table();
      const std::string prefix = fmt::format("matrix[{}].", e);
      r.only(t, prefix, {"scenario", "command", "set"});
      std::vector<fs::path> scenarios;
      if (const toml::node* s = t.get("scenario")) {
        if (const auto* list = s->as_array()) {
          for (std::size_t i = 0; i < list->size(); ++i)
            scenarios.push_back(scenario_path(
                r, &(*list)[i], fmt::format("{}scenario[{}]", prefix, i), base, check_scenarios));
          if (scenarios.empty()) r.fail(s, prefix + "scenario", "an empty list of scenarios");
        } else {
          scenarios.push_back(scenario_path(r, s, prefix + "scenario", base, check_scenarios));
        }
      } else if (default_scenario) {
        scenarios.push_back(*default_scenario);
      } else {
        r.fail(&t, prefix + "scenario", "missing, and [campaign] has no scenario either");
      }
      std::vector<std::vector<std::string>> commands;
      if (const toml::node* c = t.get("command")) {
        // The entry's command is its cases' run.command: sweeping or setting that too would
        // be silently overridden by it (the command goes after `--`).
        claim("run.command", c, prefix + "command", static_cast<int>(e));
        const auto* list = c->as_array();
        if (list != nullptr && !list->empty() && (*list)[0].is_array()) {
          for (std::size_t i = 0; i < list->size(); ++i)
            commands.push_back(command_of(r, (*list)[i], fmt::format("{}command[{}]", prefix, i)));
        } else {
          commands.push_back(command_of(r, *c, prefix + "command"));
        }
      } else {
        commands.emplace_back();  // the scenario's own
      }
      const std::vector<std::string> sets = read_sets(r, t.get("set"), prefix + "set");
      for (const auto& a : sets)
        claim(key_of(a), t.get("set"), prefix + "set", static_cast<int>(e));
      for (const auto& s : scenarios)
        for (const auto& c : commands) p.cases.push_back({s, c, sets});
    }
  } else {
    if (!default_scenario)
      r.fail(campaign, "campaign.scenario", "missing (or give [[matrix]] entries with scenarios)");
    p.cases.push_back({*default_scenario, {}, {}});
  }

  // --- the grid -------------------------------------------------------------------------------
  if (const toml::node* s = root.get("sweep")) {
    const auto* arr = s->as_array();
    if (arr == nullptr || arr->empty() || !arr->is_array_of_tables())
      r.fail(s, "sweep", "expected [[sweep]] tables");
    for (std::size_t e = 0; e < arr->size(); ++e) {
      const toml::table& t = *(*arr)[e].as_table();
      const std::string prefix = fmt::format("sweep[{}].", e);
      r.only(t, prefix, {"key", "keys", "values", "range", "linspace"});
      SweepAxis axis;
      axis.where = r.at(&t);
      if (const toml::node* k = t.get("key")) {
        if (!k->is_string()) r.fail(k, prefix + "key", "expected a string");
        axis.keys.push_back(k->as_string()->get());
        claim(axis.keys.back(), k, prefix + "key");
      }
      if (const toml::node* k = t.get("keys")) {
        if (!axis.keys.empty()) r.fail(k, prefix + "keys", "give key or keys, not both");
        const auto* list = k->as_array();
        if (list == nullptr || list->empty())
          r.fail(k, prefix + "keys", "expected a non-empty array of scenario keys");
        for (const auto& e2 : *list) {
          if (!e2.is_string()) r.fail(&e2, prefix + "keys", "expected strings");
          axis.keys.push_back(e2.as_string()->get());
          claim(axis.keys.back(), &e2, prefix + "keys");
        }
      }
      if (axis.keys.empty()) r.fail(&t, prefix + "key", "missing: the scenario key swept");
      const int given = static_cast<int>(t.contains("values")) +
                        static_cast<int>(t.contains("range")) +
                        static_cast<int>(t.contains("linspace"));
      if (given != 1) r.fail(&t, prefix + "values", "give exactly one of values, range, linspace");
      if (const toml::node* v = t.get("values")) {
        const auto* list = v->as_array();
        if (list == nullptr || list->empty())
          r.fail(v, prefix + "values", "expected a non-empty array");
        for (std::size_t i = 0; i < list->size(); ++i) {
          std::vector<PlanValue> point;
          if (axis.keys.size() == 1) {
            point.push_back(value_of((*list)[i]));
          } else {
            const auto* tuple = (*list)[i].as_array();
            if (tuple == nullptr || tuple->size() != axis.keys.size())
              r.fail(&(*list)[i], fmt::format("{}values[{}]", prefix, i),
                     fmt::format("expected an array of {} values, one per key", axis.keys.size()));
            for (const auto& x : *tuple) point.push_back(value_of(x));
          }
          axis.points.push_back(std::move(point));
        }
      } else {
        const bool is_range = t.contains("range");
        const char* what = is_range ? "range" : "linspace";
        const auto* g = t.get(what)->as_table();
        const std::string gp = prefix + what + ".";
        if (g == nullptr) r.fail(t.get(what), prefix + what, "expected an inline table");
        if (axis.keys.size() != 1)
          r.fail(g, prefix + what,
                 "a range or linspace sweeps one key; use values for zipped keys");
        bool integral = true;
        r.only(*g, gp, {"from", "to", is_range ? "step" : "n"});
        const double from = number_at(r, *g, gp, "from", integral);
        const double to = number_at(r, *g, gp, "to", integral);
        std::size_t n = 0;
        double step = 0;
        if (is_range) {
          step = number_at(r, *g, gp, "step", integral);
          if (!(step != 0.0) || (to - from) / step < 0)
            r.fail(g->get("step"), gp + "step", "must be non-zero and lead from `from` to `to`");
          const double count = std::floor((to - from) / step + 1e-9) + 1;
          if (!(count <= 1e6)) r.fail(g, gp + "step", "more than a million points");
          n = static_cast<std::size_t>(count);
        } else {
          bool n_integral = true;
          const double nn = number_at(r, *g, gp, "n", n_integral);
          if (!n_integral || nn < 2 || nn > 1e6)
            r.fail(g->get("n"), gp + "n", "expected an integer from 2 to 1000000");
          n = static_cast<std::size_t>(nn);
          step = (to - from) / static_cast<double>(n - 1);
          integral = false;  // a linspace is of floats
        }
        if (integral) {
          // Integers stay integers, exactly (a seed range near 2^60 keeps every point).
          const std::int64_t f = g->get("from")->as_integer()->get();
          const std::int64_t s = g->get("step")->as_integer()->get();
          n = static_cast<std::size_t>((g->get("to")->as_integer()->get() - f) / s) + 1;
          for (std::size_t i = 0; i < n; ++i)
            axis.points.push_back({integer_value(f + static_cast<std::int64_t>(i) * s)});
        } else {
          for (std::size_t i = 0; i < n; ++i)
            axis.points.push_back({grid_value(from + static_cast<double>(i) * step, step)});
        }
        for (std::size_t i = 1; i < axis.points.size(); ++i)
          if (axis.points[i][0].toml == axis.points[i - 1][0].toml)
            r.fail(g, gp + (is_range ? "step" : "n"),
                   fmt::format("points {} and {} are the same number ({}): the step is below "
                               "what a double resolves there",
                               i - 1, i, axis.points[i][0].toml));
      }
      p.sweeps.push_back(std::move(axis));
    }
  }
  std::vector<const toml::node*> vary_nodes;  // where each distribution is written
  if (const toml::node* m = root.get("monte_carlo")) {
    const auto* t = m->as_table();
    if (t == nullptr) r.fail(m, "monte_carlo", "expected a table");
    r.only(*t, "monte_carlo.", {"n", "seed", "vary"});
    const toml::node* n = t->get("n");
    if (n == nullptr || !n->is_integer() || n->as_integer()->get() < 1 ||
        n->as_integer()->get() > 100'000'000)
      r.fail(n != nullptr ? n : t, "monte_carlo.n",
             "expected the number of samples (an integer from 1 to 100000000)");
    p.mc_n = static_cast<std::size_t>(n->as_integer()->get());
    p.mc_seed = seed_at(r, *t, "monte_carlo.", "seed", p.seed);
    if (const toml::node* v = t->get("vary")) {
      if (!v->is_table()) r.fail(v, "monte_carlo.vary", "expected a table of keys");
      read_vary(r, *v->as_table(), "", p.vary, vary_nodes);
    }
    for (std::size_t i = 0; i < p.vary.size(); ++i)
      claim(p.vary[i].key, vary_nodes[i], "monte_carlo.vary." + p.vary[i].key);
  }
  // The plan's own run.seed: the key itself, or a `run` table that holds one (a table merges,
  // so `run = {duration_s = 3}` keeps the derived seed).
  auto holds_seed = [](const nlohmann::json& v) { return v.is_object() && v.contains("seed"); };
  p.seed_is_set = std::any_of(assigned.begin(), assigned.end(),
                              [](const Assigned& a) { return a.key == "run.seed"; });
  for (const auto& s : p.sweeps)
    for (std::size_t k = 0; k < s.keys.size(); ++k)
      if (emulator::canonical_key(s.keys[k]) == "run")
        for (const auto& pt : s.points) p.seed_is_set = p.seed_is_set || holds_seed(pt[k].json);
  for (const auto& d : p.vary)
    if (emulator::canonical_key(d.key) == "run")
      for (const auto& c : d.choices) p.seed_is_set = p.seed_is_set || holds_seed(c.json);
  auto set_holds_seed = [](const std::string& s) {
    return emulator::canonical_key(key_of(s)) == "run" && s.find("seed") != std::string::npos;
  };
  p.seed_is_set = p.seed_is_set || std::any_of(p.sets.begin(), p.sets.end(), set_holds_seed);
  for (const auto& c : p.cases)
    p.seed_is_set = p.seed_is_set || std::any_of(c.sets.begin(), c.sets.end(), set_holds_seed);

  long double total = static_cast<long double>(p.cases.size());
  for (const auto& s : p.sweeps) total *= static_cast<long double>(s.points.size());
  total *= static_cast<long double>(std::max<std::size_t>(1, p.mc_n));
  if (total > static_cast<long double>(kMaxRuns))
    throw ScenarioError(fmt::format(
        "{}: the plan expands to {:.0Lf} runs (at most {}): {} case(s){}{}", file.string(), total,
        kMaxRuns, p.cases.size(),
        [&] {
          std::string s;
          for (const auto& a : p.sweeps)
            s += fmt::format(" x {} ({})", a.points.size(), fmt::join(a.keys, ", "));
          return s;
        }(),
        p.mc_n > 0 ? fmt::format(" x {} samples", p.mc_n) : ""));
  return p;
}

PlannedRun plan_run(const Plan& plan, std::size_t index) {
  PlannedRun r;
  r.index = index;
  const std::size_t per_group = std::max<std::size_t>(1, plan.mc_n);
  r.sample = index % per_group;
  r.group = index / per_group;
  std::size_t rest = r.group;
  r.point.assign(plan.sweeps.size(), 0);
  for (std::size_t a = plan.sweeps.size(); a-- > 0;) {
    r.point[a] = rest % plan.sweeps[a].points.size();
    rest /= plan.sweeps[a].points.size();
  }
  r.case_index = rest;
  const PlanCase& c = plan.cases.at(r.case_index);
  if (plan.cases.size() > 1) {
    r.params["case.scenario"] = c.scenario.stem().string();
    r.params["case.command"] =
        c.command.empty() ? std::string("(scenario's)") : shell_join(c.command);
  }
  r.seed = derive_seed(plan.seed, index);
  if (!plan.seed_is_set) {
    r.sets.push_back(fmt::format("run.seed={}", r.seed));
    r.params["run.seed"] = r.seed;
  }
  r.sets.insert(r.sets.end(), plan.sets.begin(), plan.sets.end());
  r.sets.insert(r.sets.end(), c.sets.begin(), c.sets.end());
  for (std::size_t a = 0; a < plan.sweeps.size(); ++a) {
    const SweepAxis& axis = plan.sweeps[a];
    for (std::size_t k = 0; k < axis.keys.size(); ++k) {
      const PlanValue& v = axis.points[r.point[a]][k];
      r.sets.push_back(axis.keys[k] + "=" + v.toml);
      r.params[axis.keys[k]] = v.json;
    }
  }
  if (plan.mc_n > 0) r.params["mc.sample"] = r.sample;
  for (const Distribution& d : plan.vary) {
    std::uint64_t c2 = 0;
    PlanValue v;
    const double u = uniform01(plan.mc_seed, r.sample, d.key, c2++);
    switch (d.kind) {
      // Drawn values are written exactly and kept within [min, max] (rounding in the
      // arithmetic cannot carry a draw past a bound).
      case Distribution::Kind::kUniform:
        v = double_value(std::clamp(d.a + u * (d.b - d.a), d.a, d.b));
        break;
      case Distribution::Kind::kLogUniform:
        v = double_value(
            std::clamp(std::exp(std::log(d.a) + u * (std::log(d.b) - std::log(d.a))), d.a, d.b));
        break;
      case Distribution::Kind::kInteger: {
        // In unsigned arithmetic (ib - ia may exceed INT64_MAX); a span of 2^64 wraps to 0.
        const std::uint64_t span =
            static_cast<std::uint64_t>(d.ib) - static_cast<std::uint64_t>(d.ia) + 1;
        const long double whole = span == 0 ? 18446744073709551616.0L : span;
        const auto k = std::min<std::uint64_t>(
            span - 1, static_cast<std::uint64_t>(static_cast<long double>(u) * whole));
        v = integer_value(static_cast<std::int64_t>(static_cast<std::uint64_t>(d.ia) + k));
        break;
      }
      case Distribution::Kind::kChoice:
        v = d.choices[std::min(
            d.choices.size() - 1,
            static_cast<std::size_t>(u * static_cast<double>(d.choices.size())))];
        break;
      case Distribution::Kind::kNormal: {
        double x = 0;
        for (int tries = 0; tries < 100'000; ++tries) {
          x = d.a + d.b * std_normal(plan.mc_seed, r.sample, d.key, c2);
          if ((!d.min || x >= *d.min) && (!d.max || x <= *d.max)) break;
        }
        if (d.min) x = std::max(x, *d.min);
        if (d.max) x = std::min(x, *d.max);
        v = double_value(x);
        break;
      }
    }
    r.sets.push_back(d.key + "=" + v.toml);
    r.params[d.key] = v.json;
  }
  return r;
}

nlohmann::json check_plan_inputs(const Plan& plan, const fs::path& bin_dir) {
  nlohmann::json out = nlohmann::json::array();
  const std::size_t per_case = plan.size() / plan.cases.size();
  for (std::size_t c = 0; c < plan.cases.size(); ++c) {
    const PlanCase& pc = plan.cases[c];
    const PlannedRun r = plan_run(plan, c * per_case);
    emulator::ScenarioOverrides o;
    o.sets = r.sets;
    if (!pc.command.empty()) o.command = pc.command;
    emulator::Scenario s;
    try {
      s = emulator::load_scenario(pc.scenario, o);
    } catch (const emulator::ScenarioError& e) {
      std::string what = e.what();
      // "--set KEY..." names the assignment: say where the plan makes it.
      if (what.rfind("--set ", 0) == 0) {
        const std::string key = what.substr(6, what.find_first_of(":= ", 6) - 6);
        std::string canon;
        try {
          canon = emulator::canonical_key(key);
        } catch (const emulator::ScenarioError&) {
        }
        for (const auto& [k, where] : plan.key_where)
          if (k == canon)
            throw emulator::ScenarioError(
                fmt::format("{}: {} refuses it (run {}, the first of case {}): {}", where,
                            pc.scenario.string(), r.index, c, what));
      }
      throw emulator::ScenarioError(fmt::format("{}: run {} (the first of case {}) is invalid: {}",
                                                plan.file.string(), r.index, c, what));
    }
    nlohmann::json files = nlohmann::json::array();
    for (const auto& f : s.files)
      files.push_back(
          {{"path", fs::absolute(f).lexically_normal().string()}, {"sha256", sha256_file(f)}});
    std::string program = s.command.empty() ? "" : s.command[0];
    const auto found = program.empty() ? std::nullopt : find_controller(program, bin_dir);
    if (!found)
      throw emulator::ScenarioError(fmt::format(
          "{}: case {} ({}): {}", plan.file.string(), c, pc.scenario.string(),
          program.empty() ? "no controller: give [[matrix]] command or the scenario's [run] command"
                          : fmt::format("cannot find the controller program \"{}\"", program)));
    out.push_back({{"scenario_files", files},
                   {"controller", {{"path", found->string()}, {"sha256", sha256_file(*found)}}}});
  }
  return out;
}

std::string run_dir_name(const Plan& plan, std::size_t index) {
  const std::size_t width = std::max<std::size_t>(5, std::to_string(plan.size() - 1).size());
  return fmt::format("{:0{}}", index, width);
}

std::vector<std::string> replay_args(const Plan& plan, const PlannedRun& r, const fs::path& out) {
  const PlanCase& c = plan.cases.at(r.case_index);
  std::vector<std::string> a{"run", c.scenario.string()};
  for (const auto& s : r.sets) {
    a.emplace_back("--set");
    a.push_back(s);
  }
  if (!out.empty()) {
    a.emplace_back("--out");
    a.push_back(out.string());
  }
  if (!c.command.empty()) {
    a.emplace_back("--");
    a.insert(a.end(), c.command.begin(), c.command.end());
  }
  return a;
}

std::string shell_join(const std::vector<std::string>& argv) {
  std::string out;
  for (const auto& w : argv) {
    if (!out.empty()) out += ' ';
    const bool plain = !w.empty() && std::all_of(w.begin(), w.end(), [](char c) {
      return std::isalnum(static_cast<unsigned char>(c)) ||
             std::string_view("/._-=+:,@%").find(c) != std::string_view::npos;
    });
    if (plain) {
      out += w;
    } else {
      out += '\'';
      for (const char c : w) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
      out += '\'';
    }
  }
  return out;
}

}  // namespace hil::app
