// SPDX-License-Identifier: MIT
#include "emulator/scenario.hpp"

#include <ctime>

#include <climits>
#include <fstream>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <toml++/toml.h>

namespace hil::emulator {

struct Options::Impl {
  std::shared_ptr<const toml::table> root;  // keeps the parsed document alive
  const toml::table* table = nullptr;
  std::string file;
  std::string prefix;
  mutable std::set<std::string> used;
  std::shared_ptr<toml::table> out_root;  // resolved tree, shared by every Options of a scenario
  toml::table* out = nullptr;
  template <typename V>
  void record(const std::string& key, V&& value) {
    if (out != nullptr) out->insert_or_assign(key, std::forward<V>(value));
  }
  /// Marks `key` as read; the node if the file has it, else records `fallback` and returns null.
  template <typename V>
  const toml::node* lookup(const std::string& key, const V& fallback) {
    used.insert(key);
    const toml::node* n = table != nullptr ? table->get(key) : nullptr;
    if (n == nullptr) record(key, fallback);
    return n;
  }
};

namespace {
std::string where(const std::string& file, const toml::source_region& src) {
  if (src.begin.line == 0) return file;
  // A key inherited through `extends` points into the base file.
  const std::string& in = (src.path && !src.path->empty()) ? *src.path : file;
  return fmt::format("{}:{}:{}", in, src.begin.line, src.begin.column);
}

/// Child values replace base values; tables merge key by key.
void merge_into(toml::table& base, const toml::table& child) {
  for (const auto& [k, v] : child) {
    toml::node* b = base.get(k);
    if (b != nullptr && b->is_table() && v.is_table()) {
      merge_into(*b->as_table(), *v.as_table());
    } else {
      base.insert_or_assign(k, v);
    }
  }
}

toml::table parse_with_extends(const std::string& text, const std::string& file_name, int depth) {
  toml::table t;
  try {
    t = toml::parse(text, file_name);
  } catch (const toml::parse_error& e) {
    throw ScenarioError(fmt::format("{}:{}:{}: {}", file_name, e.source().begin.line, e.source().begin.column,
                                    e.description()));
  }
  const toml::node* ext = t.get("extends");
  if (ext == nullptr) return t;
  if (!ext->is_string())
    throw ScenarioError(fmt::format("{}: key 'extends': expected the path of a base scenario", where(file_name, ext->source())));
  if (depth > 4) throw ScenarioError(fmt::format("{}: key 'extends': nested too deeply", where(file_name, ext->source())));
  const std::filesystem::path base_path =
      std::filesystem::path(file_name).parent_path() / ext->as_string()->get();
  std::ifstream in(base_path);
  if (!in)
    throw ScenarioError(fmt::format("{}: key 'extends': cannot open {}", where(file_name, ext->source()), base_path.string()));
  std::stringstream ss;
  ss << in.rdbuf();
  toml::table base = parse_with_extends(ss.str(), base_path.string(), depth + 1);
  t.erase("extends");
  merge_into(base, t);
  return base;
}
}  // namespace

Options::Options() : impl_(std::make_unique<Impl>()) {}
Options::Options(std::shared_ptr<const toml::table> table, std::string file, std::string prefix)
    : impl_(std::make_unique<Impl>()) {
  impl_->table = table.get();
  impl_->root = std::move(table);
  impl_->file = std::move(file);
  impl_->prefix = std::move(prefix);
}
Options::~Options() = default;
Options::Options(const Options& o) : impl_(std::make_unique<Impl>(*o.impl_)) {}
Options& Options::operator=(const Options& o) {
  *impl_ = *o.impl_;
  return *this;
}

void Options::fail(const std::string& key, const std::string& message) const {
  const toml::node* node = impl_->table != nullptr ? impl_->table->get(key) : nullptr;
  const std::string loc = node != nullptr ? where(impl_->file, node->source())
                          : impl_->table != nullptr ? where(impl_->file, impl_->table->source())
                                                    : impl_->file;
  throw ScenarioError(fmt::format("{}: key '{}{}': {}", loc, impl_->prefix, key, message));
}

bool Options::has(const std::string& key) const {
  return impl_->table != nullptr && impl_->table->contains(key);
}

double Options::number(const std::string& key, double fallback, double min, double max) {
  const toml::node* node = impl_->lookup(key, fallback);
  if (node == nullptr) return fallback;
  const toml::node& n = *node;
  double v = 0;
  if (const auto* f = n.as_floating_point()) v = f->get();
  else if (const auto* i = n.as_integer()) v = static_cast<double>(i->get());
  else fail(key, "expected a number");
  if (!(v >= min && v <= max)) fail(key, fmt::format("{} is outside {}..{}", v, min, max));
  impl_->record(key, v);
  return v;
}

std::int64_t Options::integer(const std::string& key, std::int64_t fallback, std::int64_t min,
                              std::int64_t max) {
  const toml::node* node = impl_->lookup(key, fallback);
  if (node == nullptr) return fallback;
  const auto* i = node->as_integer();
  if (i == nullptr) fail(key, "expected an integer");
  if (i->get() < min || i->get() > max) fail(key, fmt::format("{} is outside {}..{}", i->get(), min, max));
  impl_->record(key, i->get());
  return i->get();
}

bool Options::boolean(const std::string& key, bool fallback) {
  const toml::node* node = impl_->lookup(key, fallback);
  if (node == nullptr) return fallback;
  const auto* b = node->as_boolean();
  if (b == nullptr) fail(key, "expected true or false");
  impl_->record(key, b->get());
  return b->get();
}

std::string Options::string(const std::string& key, const std::string& fallback) {
  const toml::node* node = impl_->lookup(key, fallback);
  if (node == nullptr) return fallback;
  const auto* s = node->as_string();
  if (s == nullptr) fail(key, "expected a string");
  impl_->record(key, s->get());
  return s->get();
}

std::vector<double> Options::numbers(const std::string& key, const std::vector<double>& fallback,
                                     std::size_t count) {
  impl_->used.insert(key);
  std::vector<double> out = fallback;
  if (has(key)) {
    const auto* a = impl_->table->get(key)->as_array();
    if (a == nullptr || a->size() != count) fail(key, fmt::format("expected an array of {} numbers", count));
    out.clear();
    for (const toml::node& n : *a) {
      if (const auto* f = n.as_floating_point()) out.push_back(f->get());
      else if (const auto* i = n.as_integer()) out.push_back(static_cast<double>(i->get()));
      else fail(key, "expected numbers in the array");
    }
  }
  toml::array arr;
  for (double v : out) arr.push_back(v);
  impl_->record(key, std::move(arr));
  return out;
}

std::vector<std::string> Options::strings(const std::string& key) {
  impl_->used.insert(key);
  if (!has(key)) return {};
  const auto* a = impl_->table->get(key)->as_array();
  if (a == nullptr) fail(key, "expected an array of strings");
  std::vector<std::string> out;
  for (const toml::node& n : *a) {
    const auto* s = n.as_string();
    if (s == nullptr) fail(key, "expected an array of strings");
    out.push_back(s->get());
  }
  toml::array arr;
  for (const auto& v : out) arr.push_back(v);
  impl_->record(key, std::move(arr));
  return out;
}

std::vector<std::vector<double>> Options::matrix(const std::string& key) {
  impl_->used.insert(key);
  if (!has(key)) return {};
  const auto* rows = impl_->table->get(key)->as_array();
  if (rows == nullptr) fail(key, "expected an array of rows, e.g. [[1, 0], [0, 1]]");
  std::vector<std::vector<double>> out;
  for (const toml::node& row : *rows) {
    const auto* r = row.as_array();
    if (r == nullptr) fail(key, "expected an array of rows, e.g. [[1, 0], [0, 1]]");
    std::vector<double> v;
    for (const toml::node& x : *r) {
      if (const auto* f = x.as_floating_point()) v.push_back(f->get());
      else if (const auto* i = x.as_integer()) v.push_back(static_cast<double>(i->get()));
      else fail(key, "matrix entries must be numbers");
    }
    out.push_back(std::move(v));
  }
  toml::array arr;
  for (const auto& row : out) {
    toml::array r;
    for (double v : row) r.push_back(v);
    arr.push_back(std::move(r));
  }
  impl_->record(key, std::move(arr));
  return out;
}

Options Options::table(const std::string& key) {
  impl_->used.insert(key);
  Options sub;
  sub.impl_->root = impl_->root;
  sub.impl_->file = impl_->file;
  sub.impl_->prefix = impl_->prefix + key + ".";
  if (impl_->out != nullptr) {
    impl_->out->insert_or_assign(key, toml::table{});
    sub.impl_->out_root = impl_->out_root;
    sub.impl_->out = impl_->out->get(key)->as_table();
  }
  if (has(key)) {
    sub.impl_->table = impl_->table->get(key)->as_table();
    if (sub.impl_->table == nullptr) fail(key, "expected a table");
  }
  return sub;
}

void Options::record_into(std::shared_ptr<toml::table> keep_alive, toml::table* node) {
  impl_->out_root = std::move(keep_alive);
  impl_->out = node;
}

void Options::finish() const {
  if (impl_->table == nullptr) return;
  for (const auto& [k, v] : *impl_->table) {
    const std::string key(k.str());
    if (!impl_->used.contains(key)) fail(key, "unknown key (misspelled?)");
  }
}

Scenario parse_scenario(const std::string& text, const std::string& file_name) {
  auto root = std::make_shared<toml::table>(parse_with_extends(text, file_name, 0));
  Scenario s;
  s.path = file_name;
  s.resolved = std::make_shared<toml::table>();
  Options top(root, file_name, "");
  top.record_into(s.resolved, s.resolved.get());
  // [[bus]], [[device]], [[wire]], [[assert]] entries: each recorded into its own new table.
  auto record_element = [&](Options& o, const char* array_key) {
    toml::array* arr = nullptr;
    if (auto* n = s.resolved->get(array_key)) arr = n->as_array();
    if (arr == nullptr) {
      s.resolved->insert_or_assign(array_key, toml::array{});
      arr = s.resolved->get(array_key)->as_array();
    }
    arr->push_back(toml::table{});
    o.record_into(s.resolved, arr->back().as_table());
  };
  s.name = top.string("name", std::filesystem::path(file_name).stem().string());
  s.description = top.string("description", "");

  Options time = top.table("time");
  s.time_mode = time.string("mode", "wall");
  if (s.time_mode != "wall" && s.time_mode != "virtual")
    time.fail("mode", fmt::format("\"{}\": expected \"wall\" or \"virtual\"", s.time_mode));
  s.step_s = time.number("step_ms", 1.0, 0.01, 100.0) / 1000.0;
  s.bus_timing = time.boolean("bus_timing", true);
  const std::string epoch = time.string("epoch_utc", "2026-01-01T00:00:00Z");
  {
    std::tm tm{};
    const char* end = ::strptime(epoch.c_str(), "%Y-%m-%dT%H:%M:%SZ", &tm);
    if (end == nullptr || *end != '\0' || tm.tm_year < 70)
      time.fail("epoch_utc", fmt::format("\"{}\": expected a UTC time like \"2026-01-01T00:00:00Z\" (1970 or later)", epoch));
    s.epoch_ns = static_cast<std::uint64_t>(::timegm(&tm)) * 1'000'000'000ull;
  }
  s.cpu_time = time.string("cpu_time", "measured");
  if (s.cpu_time != "measured" && s.cpu_time != "fixed")
    time.fail("cpu_time", fmt::format("\"{}\": expected \"measured\" (thread CPU time) or \"fixed\" (a cost per call)", s.cpu_time));
  s.call_cost_ns = static_cast<std::uint64_t>(std::llround(time.number("call_cost_us", 2.0, 0.0, 1e6) * 1000.0));
  s.cpu_scale = time.number("cpu_scale", 1.0, 0.0, 1e6);
  time.finish();

  Options plant = top.table("plant");
  if (!plant.has("type")) top.fail("plant", "a [plant] table with a 'type' is required");
  s.plant_type = plant.string("type", "");
  s.plant_params = plant.table("params");
  plant.finish();

  auto array_of_tables = [&](const char* key) -> const toml::array* {
    const toml::node* n = root->get(key);
    if (n == nullptr) return nullptr;
    const auto* a = n->as_array();
    if (a == nullptr || !a->is_array_of_tables())
      top.fail(key, fmt::format("expected [[{}]] tables", key));
    return a;
  };

  std::set<std::uint8_t> bus_numbers;
  if (const auto* buses = array_of_tables("bus")) {
    std::size_t i = 0;
    for (const toml::node& n : *buses) {
      const auto prefix = fmt::format("bus[{}].", i++);
      auto t = std::shared_ptr<const toml::table>(root, n.as_table());
      Options o(t, file_name, prefix);
      record_element(o, "bus");
      BusSpec b;
      b.number = static_cast<std::uint8_t>(o.integer("number", 1, 0, 127));
      if (!bus_numbers.insert(b.number).second) o.fail("number", fmt::format("bus {} declared twice", b.number));
      const std::string adapter = o.string("adapter", "bcm2835");
      const auto kind = protocol::AdapterProfile::parse_kind(adapter);
      if (!kind) o.fail("adapter", fmt::format("unknown adapter \"{}\" (generic, bcm2835)", adapter));
      b.profile.kind = *kind;
      b.profile.clock_hz = static_cast<std::uint32_t>(o.integer("clock_hz", 100'000, 1'000, 3'400'000));
      b.name = o.string("name", b.profile.kind == protocol::AdapterKind::kBcm2835
                                    ? "bcm2835 (i2c@7e804000)"
                                    : fmt::format("hil-bridge emulated adapter {}", b.number));
      o.finish();
      s.buses.push_back(std::move(b));
    }
  }

  std::set<std::string> names{"plant"};
  std::set<std::pair<int, int>> addresses;
  if (const auto* devices = array_of_tables("device")) {
    std::size_t i = 0;
    for (const toml::node& n : *devices) {
      const auto prefix = fmt::format("device[{}].", i++);
      auto t = std::shared_ptr<const toml::table>(root, n.as_table());
      Options o(t, file_name, prefix);
      record_element(o, "device");
      DeviceSpec d;
      d.name = o.string("name", "");
      if (d.name.empty()) o.fail("name", "every device needs a name");
      if (!names.insert(d.name).second) o.fail("name", fmt::format("name \"{}\" used twice", d.name));
      d.type = o.string("type", "");
      static const std::set<std::string> kTypes{"md25",       "mpu9150",           "pci6221",
                                                "sabertooth", "optical_gap_sensor", "coil_amplifier"};
      if (!kTypes.contains(d.type))
        o.fail("type", fmt::format("unknown device type \"{}\" (md25, mpu9150, pci6221, sabertooth, "
                                   "optical_gap_sensor, coil_amplifier)", d.type));
      d.on_i2c = d.type == "md25" || d.type == "mpu9150";
      if (d.on_i2c) {
        d.bus = static_cast<std::uint8_t>(o.integer("bus", 1, 0, 127));
        if (!bus_numbers.contains(d.bus)) o.fail("bus", fmt::format("bus {} is not declared", d.bus));
        const std::int64_t def = d.type == "md25" ? 0x58 : 0x68;
        d.address = static_cast<std::uint8_t>(o.integer("address", def, 0x08, 0x77));
        if (!addresses.insert({d.bus, d.address}).second)
          o.fail("address", fmt::format("address 0x{:02x} on bus {} used twice", d.address, d.bus));
      } else {
        if (o.has("bus")) o.fail("bus", fmt::format("a {} is not on an I2C bus", d.type));
        if (o.has("address")) o.fail("address", fmt::format("a {} has no I2C address", d.type));
      }
      d.options = o.table("options");
      o.finish();
      s.devices.push_back(std::move(d));
    }
  }

  if (const auto* wires = array_of_tables("wire")) {
    std::size_t i = 0;
    for (const toml::node& n : *wires) {
      const auto prefix = fmt::format("wire[{}].", i++);
      auto t = std::shared_ptr<const toml::table>(root, n.as_table());
      Options o(t, file_name, prefix);
      record_element(o, "wire");
      WireSpec w;
      w.from = o.string("from", "");
      w.to = o.string("to", "");
      w.where = where(file_name, n.source());
      if (w.from.empty() || w.to.empty()) o.fail("from", "a wire needs 'from' and 'to'");
      o.finish();
      s.wires.push_back(std::move(w));
    }
  }
  Options run = top.table("run");
  s.duration_s = run.number("duration_s", 10.0, 0.001, 1e6);
  s.settle_s = run.number("settle_s", 2.0, 0.0, 1e6);
  s.command = run.strings("command");
  s.seed = static_cast<std::uint64_t>(run.integer("seed", 1, 0, INT64_MAX));
  run.finish();
  Options trace = top.table("trace");
  s.trace_rate_hz = trace.number("rate_hz", 100.0, 0.1, 10000.0);
  trace.finish();

  if (const auto* asserts = array_of_tables("assert")) {
    std::size_t i = 0;
    for (const toml::node& n : *asserts) {
      const auto prefix = fmt::format("assert[{}].", i++);
      auto t = std::shared_ptr<const toml::table>(root, n.as_table());
      Options o(t, file_name, prefix);
      record_element(o, "assert");
      AssertionSpec a;
      a.where = where(file_name, n.source());
      a.name = o.string("name", "");
      a.no_event = o.string("no_event", "");
      a.signal = o.has("signal") || a.no_event.empty() ? o.string("signal", "") : "";
      if (a.signal.empty() == a.no_event.empty())
        o.fail(a.no_event.empty() ? "signal" : "no_event", "an assertion names either a 'signal' or a 'no_event'");
      if (!a.signal.empty() && (o.has("step_to") || o.has("step_from"))) {
        a.step_from = o.number("step_from", 0.0, -1e300, 1e300);
        a.step_to = o.number("step_to", 0.0, -1e300, 1e300);
        if (*a.step_to == *a.step_from) o.fail("step_to", "a step needs step_to different from step_from");
        a.max_overshoot = o.number("max_overshoot", 0.05, 0.0, 1e6);
        a.settle_band = o.number("settle_band", 0.02, 1e-9, 1.0);
        a.max_settle_s = o.number("max_settle_s", 1e300, 0.0, 1e300);
        if (!o.has("from_s")) o.fail("from_s", "a step assertion needs from_s (the time of the step)");
        a.from_s = o.number("from_s", 0.0, 0.0, 1e300);
        a.to_s = o.number("to_s", 1e300, 0.0, 1e300);
        if (a.to_s <= a.from_s) o.fail("to_s", "window ends before it starts");
      } else if (!a.signal.empty()) {
        a.abs = o.boolean("abs", false);
        if (o.has("min")) a.min = o.number("min", 0.0, -1e300, 1e300);
        if (o.has("max")) a.max = o.number("max", 0.0, -1e300, 1e300);
        if (!a.min && !a.max) o.fail("signal", "a signal assertion needs 'min' and/or 'max'");
        a.from_s = o.number("from_s", 0.0, 0.0, 1e300);
        a.to_s = o.number("to_s", 1e300, 0.0, 1e300);
        if (a.to_s < a.from_s) o.fail("to_s", "window ends before it starts");
      }
      if (a.name.empty() && a.step_to) {
        a.name = fmt::format("{} step {} -> {} at {} s: overshoot <= {}%, {}% settling <= {} s", a.signal, *a.step_from,
                             *a.step_to, a.from_s, a.max_overshoot * 100, a.settle_band * 100, a.max_settle_s);
      } else if (a.name.empty()) {
        a.name = a.signal.empty() ? fmt::format("no \"{}\" event", a.no_event)
                                  : fmt::format("{}{}{}{} for {} <= t{}", a.min ? fmt::format("{} <= ", *a.min) : "",
                                                a.abs ? "|" + a.signal + "|" : a.signal, a.max ? " <= " : "",
                                                a.max ? fmt::format("{}", *a.max) : "", a.from_s,
                                                a.to_s < 1e300 ? fmt::format(" <= {}", a.to_s) : "");
      }
      o.finish();
      s.assertions.push_back(std::move(a));
    }
  }
  {
    static const std::set<std::string> kKnown{"name", "description", "time", "plant", "bus", "device", "wire",
                                              "run", "trace", "assert"};
    for (const auto& [k, v] : *root) {
      if (!kKnown.contains(std::string(k.str())))
        throw ScenarioError(fmt::format("{}: key '{}': unknown key (misspelled?)",
                                        where(file_name, v.source()), k.str()));
    }
  }
  return s;
}

std::string resolved_toml(const Scenario& scenario) {
  std::stringstream out;
  out << "# " << scenario.path.string() << " as resolved by hil (every default filled in)\n";
  if (scenario.resolved) out << toml::toml_formatter(*scenario.resolved) << "\n";
  return out.str();
}

Scenario load_scenario(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw ScenarioError(fmt::format("{}: cannot open scenario file", path.string()));
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_scenario(ss.str(), path.string());
}

}  // namespace hil::emulator

namespace hil::emulator {

Options options_from_assignments(const std::vector<std::string>& assignments) {
  auto table = std::make_shared<toml::table>();
  for (const std::string& a : assignments) {
    const auto eq = a.find('=');
    if (eq == std::string::npos || eq == 0)
      throw ScenarioError(fmt::format("--set \"{}\": expected key=value", a));
    const std::string key = a.substr(0, eq), value = a.substr(eq + 1);
    toml::table one;
    try {
      const std::string text = fmt::format("v = {}", value);
      one = toml::parse(std::string_view(text), std::string_view("--set"));
    } catch (const toml::parse_error&) {
      one.insert_or_assign("v", value);  // a bare word is a string
    }
    table->insert_or_assign(key, *one.get("v"));
  }
  return Options(table, "--set", "");
}

}  // namespace hil::emulator
