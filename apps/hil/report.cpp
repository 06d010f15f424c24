// SPDX-License-Identifier: MIT
#include "apps/hil/report.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include <fmt/format.h>

#include "emulator/bus_decode.hpp"
#include "emulator/plant_model.hpp"
#include "emulator/scenario.hpp"
#include "protocol/mcap.hpp"
#include "protocol/pcap.hpp"

namespace hil::app {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
/// At most this many fault instants are drawn (a noise fault applies at every plant step); the
/// declared windows are always shown.
constexpr std::size_t kMaxFaultInstants = 5000;
constexpr std::size_t kMaxEvents = 5000;

std::string read_whole(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw std::runtime_error(
        fmt::format("cannot read {}: {}", path.string(), std::strerror(errno)));
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// trace.csv, column by column. A last line without its newline (a run cut short) is left out;
/// a row with the wrong number of cells ends the trace there. Both are noted, and so are cells
/// that are not numbers and values that are not finite (gaps in the plots).
struct Trace {
  std::vector<std::string> columns;
  std::vector<std::vector<double>> values;  // per column
};

/// A trace cell as a number (spaces around it and a leading '+' allowed); nullopt if it is none.
/// "nan", "inf" and a value beyond the double range are numbers that are not finite.
std::optional<double> cell_number(std::string_view cell) {
  while (!cell.empty() && (cell.front() == ' ' || cell.front() == '\t')) cell.remove_prefix(1);
  while (!cell.empty() && (cell.back() == ' ' || cell.back() == '\t')) cell.remove_suffix(1);
  if (!cell.empty() && cell.front() == '+') cell.remove_prefix(1);
  double v = kNaN;
  const auto [end, err] = std::from_chars(cell.data(), cell.data() + cell.size(), v);
  if (end != cell.data() + cell.size() || cell.empty()) return std::nullopt;
  if (err == std::errc::result_out_of_range) return std::numeric_limits<double>::infinity();
  if (err != std::errc()) return std::nullopt;
  return v;
}

Trace read_trace(const fs::path& path, std::vector<std::string>& notes) {
  Trace trace;
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    notes.push_back("trace.csv is not there: no time plots");
    return trace;
  }
  if (!fs::is_regular_file(path, ec)) {
    notes.push_back("trace.csv is not a file: no time plots");
    return trace;
  }
  const std::string text = read_whole(path);
  std::size_t at = 0, line = 0;
  auto next_line = [&](std::string_view& out) {
    const std::size_t end = text.find('\n', at);
    if (end == std::string::npos) return false;  // no line, or one cut short
    out = std::string_view(text).substr(at, end - at);
    if (!out.empty() && out.back() == '\r') out.remove_suffix(1);  // CRLF
    at = end + 1;
    ++line;
    return true;
  };
  if (text.rfind("\xEF\xBB\xBF", 0) == 0) at = 3;  // a UTF-8 byte order mark
  std::string_view header;
  if (!next_line(header)) {
    notes.push_back("trace.csv has no header line: no time plots");
    return trace;
  }
  for (std::size_t start = 0;;) {
    const std::size_t comma = header.find(',', start);
    trace.columns.emplace_back(header.substr(start, comma - start));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  trace.values.resize(trace.columns.size());
  std::vector<std::size_t> not_numbers(trace.columns.size()), not_finite(trace.columns.size());
  std::string_view row;
  bool stopped = false;
  while (next_line(row)) {
    std::size_t column = 0, start = 0;
    bool more = false;
    for (;;) {
      const std::size_t comma = row.find(',', start);
      if (column >= trace.columns.size()) {
        more = true;
        break;
      }
      const std::optional<double> v = cell_number(row.substr(start, comma - start));
      if (!v)
        ++not_numbers[column];
      else if (!std::isfinite(*v))
        ++not_finite[column];
      trace.values[column++].push_back(v ? *v : kNaN);
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    if (more || column != trace.columns.size()) {
      notes.push_back(fmt::format(
          "trace.csv line {} has {} cells where the header has {}: the trace is shown up to the "
          "line before it",
          line, more ? std::string("more") : std::to_string(column), trace.columns.size()));
      const std::size_t rows = trace.values.front().size() - 1;
      for (auto& v : trace.values) v.resize(rows);
      stopped = true;
      break;
    }
  }
  if (!stopped && at < text.size())
    notes.push_back(
        fmt::format("trace.csv ends inside line {} (the run was cut short there)", line + 1));
  auto list = [&](const std::vector<std::size_t>& counts) {
    std::string out;
    for (std::size_t c = 0; c < counts.size(); ++c)
      if (counts[c] > 0)
        out += fmt::format("{}{} ({})", out.empty() ? "" : ", ", trace.columns[c], counts[c]);
    return out;
  };
  for (std::size_t c = 0; c < trace.columns.size(); ++c)
    for (std::size_t d = 0; d < c; ++d)
      if (trace.columns[c] == trace.columns[d]) {
        notes.push_back(
            fmt::format("trace.csv names column \"{}\" twice (columns {} and {}); "
                        "a plot of it shows the first",
                        trace.columns[c], d + 1, c + 1));
        break;
      }
  if (!trace.values.empty()) {
    const std::vector<double>& t = trace.values.front();
    for (std::size_t i = 1; i < t.size(); ++i)
      if (t[i] < t[i - 1]) {
        notes.push_back(fmt::format("trace.csv's time goes backwards at row {} ({} after {})",
                                    i + 1, t[i], t[i - 1]));
        break;
      }
  }
  if (const std::string l = list(not_numbers); !l.empty())
    notes.push_back(fmt::format("trace.csv cells that are not numbers, shown as gaps: {}", l));
  if (const std::string l = list(not_finite); !l.empty())
    notes.push_back(
        fmt::format("trace.csv values that are not finite (nan, inf), shown as gaps: {}", l));
  return trace;
}

/// The trace column of a signal as assertions and --plot name it: a column's own name,
/// "plant.NAME" as the World resolves it (outputs, then inputs, then states); -1 if none.
int find_column(const std::vector<std::string>& columns, const std::string& name) {
  auto index = [&](const std::string& column) {
    const auto it = std::find(columns.begin(), columns.end(), column);
    return it == columns.end() ? -1 : static_cast<int>(it - columns.begin());
  };
  if (const int i = index(name); i >= 0) return i;
  if (name.rfind("plant.", 0) == 0) {
    const std::string bare = name.substr(6);
    for (const char* prefix : {"y.", "u.", "x."})
      if (const int i = index(prefix + bare); i >= 0) return i;
  }
  return -1;
}
int find_column(const Trace& trace, const std::string& name) {
  return find_column(trace.columns, name);
}

/// Each line of a JSON-lines file as an object; a line that is not one is counted in `bad`.
std::vector<json> read_json_lines(const fs::path& path, std::size_t& bad) {
  std::vector<json> out;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    try {
      json j = json::parse(line);
      if (j.is_object()) {
        out.push_back(std::move(j));
        continue;
      }
    } catch (const json::exception&) {
    }
    ++bad;
  }
  return out;
}

double number_or_nan(const json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : kNaN;
}
/// A field as text: a string as it is, anything else but null as its JSON.
std::string text_of(const json& j, const char* key) {
  const auto it = j.find(key);
  if (it == j.end() || it->is_null()) return "";
  return it->is_string() ? it->get<std::string>() : it->dump();
}

/// The timed lines of one JSON-lines file (events.jsonl, faults.jsonl) as markers with `fields`
/// as text, the first `cap` of them; `lines` counts every line read, `timed` those with a
/// numeric t. Lines that are not objects, or have no numeric t, are noted.
struct Markers {
  json entries = json::array();
  std::size_t timed = 0, lines = 0;
};
Markers read_markers(const fs::path& path, std::size_t cap,
                     std::initializer_list<const char*> fields, const char* what,
                     std::vector<std::string>& notes) {
  Markers m;
  std::size_t bad = 0, untimed = 0;
  for (const json& line : read_json_lines(path, bad)) {
    const double t = number_or_nan(line, "t");
    if (!std::isfinite(t)) {
      ++untimed;
      continue;
    }
    if (++m.timed > cap) continue;
    json entry{{"t", t}};
    for (const char* f : fields) entry[f] = text_of(line, f);
    m.entries.push_back(std::move(entry));
  }
  m.lines = m.timed + untimed + bad;
  const std::string name = path.filename().string();
  if (m.timed > cap)
    notes.push_back(fmt::format("{} has {} {}: the first {} are marked", name, m.timed, what, cap));
  if (bad > 0)
    notes.push_back(fmt::format("{} lines of {} are not JSON objects (left out)", bad, name));
  if (untimed > 0)
    notes.push_back(fmt::format("{} lines of {} have no numeric \"t\" (left out)", untimed, name));
  return m;
}

json events_and_faults(const fs::path& dir, std::vector<std::string>& notes) {
  Markers events =
      read_markers(dir / "events.jsonl", kMaxEvents, {"kind", "source", "detail"}, "events", notes);
  Markers faults;
  if (fs::exists(dir / "faults.jsonl"))
    faults = read_markers(dir / "faults.jsonl", kMaxFaultInstants, {"fault", "effect"},
                          "applications", notes);
  return {{"events", std::move(events.entries)}, {"event_count", events.timed},
          {"event_lines", events.lines},         {"fault_instants", std::move(faults.entries)},
          {"fault_count", faults.timed},         {"fault_lines", faults.lines}};
}

/// Every loop period run.mcap's /loop topic holds. `summary` says whether the run wrote the file;
/// `read` gets how many were read.
json loop_periods(const fs::path& dir, const json& summary, bool mcap_on,
                  std::vector<std::string>& notes, json& read) {
  const fs::path path = dir / "run.mcap";
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    const json files = summary.value("files", json::object());
    const bool written = files.is_object() && files.contains("run.mcap") &&
                         files["run.mcap"].is_object() && files["run.mcap"].value("exists", false);
    notes.push_back(written   ? "run.mcap is gone (summary.json says the run wrote it): no "
                                "loop-period histogram"
                    : mcap_on ? "run.mcap is not there although the scenario asks for it (the "
                                "run could not write it?): no loop-period histogram"
                              : "the run wrote no run.mcap ([trace] mcap = false): no "
                                "loop-period histogram");
    return nullptr;
  }
  if (!fs::is_regular_file(path, ec)) {
    notes.push_back("run.mcap is not a file: no loop-period histogram");
    return nullptr;
  }
  const std::string bytes = read_whole(path);
  json t = json::array(), period = json::array(), late = json::array();
  std::string request;
  std::size_t bad = 0;
  const protocol::mcap::ReadResult r =
      protocol::mcap::read_messages(bytes, [&](const protocol::mcap::MessageView& m) {
        if (m.topic != "/loop") return;
        try {
          const json j = json::parse(m.data);
          const double ti = number_or_nan(j, "t"), p = number_or_nan(j, "period_ms");
          if (!j.is_object() || !std::isfinite(ti) || !std::isfinite(p) || !j.contains("late") ||
              !j["late"].is_boolean()) {
            ++bad;
            return;
          }
          t.push_back(ti);
          period.push_back(p);
          late.push_back(j["late"].get<bool>());
          if (request.empty()) request = text_of(j, "request");
        } catch (const json::exception&) {
          ++bad;
        }
      });
  if (!r.error.empty())
    notes.push_back(fmt::format("run.mcap: {}; the {} loop periods before it are shown", r.error,
                                period.size()));
  if (r.damaged_chunks > 0)
    notes.push_back(fmt::format(
        "run.mcap: damaged chunks (CRC-32 or lengths): {}, the first {}; their messages are "
        "left out",
        r.damaged_chunks, r.damage));
  if (r.skipped_chunks > 0)
    notes.push_back(fmt::format(
        "run.mcap: compressed chunks, which this reader does not decompress: {}; their loop "
        "periods are left out (hil writes uncompressed chunks: was the file recompressed?)",
        r.skipped_chunks));
  if (bad > 0)
    notes.push_back(fmt::format(
        "run.mcap: {} /loop messages are not JSON objects with numeric t and period_ms and a "
        "boolean late (left out)",
        bad));
  read["loop_periods"] = period.size();
  return {{"t", std::move(t)},
          {"period_ms", std::move(period)},
          {"late", std::move(late)},
          {"request", request}};
}

/// Per-address statistics of bus.pcapng: messages, reads, writes, data bytes, failed messages
/// (a failed transfer's records carry a comment), first and last time.
json bus_statistics(const fs::path& dir, const emulator::Scenario& scenario, double duration_s,
                    std::vector<std::string>& notes, json& read) {
  const fs::path path = dir / "bus.pcapng";
  json rows = json::array();
  std::error_code ec;
  if (fs::exists(path, ec) && !fs::is_regular_file(path, ec)) {
    notes.push_back("bus.pcapng is not a file: no bus statistics");
    return rows;
  }
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    notes.push_back(fmt::format("bus.pcapng: {}: no bus statistics", std::strerror(errno)));
    return rows;
  }
  protocol::pcap::CaptureReader reader([&](std::uint8_t* buffer, std::size_t n) -> std::size_t {
    for (;;) {
      const ssize_t got = ::read(fd, buffer, n);
      if (got >= 0) return static_cast<std::size_t>(got);
      if (errno != EINTR) return 0;
    }
  });
  struct Stats {
    std::uint64_t messages = 0, reads = 0, writes = 0, bytes = 0, failures = 0;
  };
  std::map<std::tuple<std::uint8_t, std::uint16_t, bool>, Stats> stats;
  // What answers where: the map the capture carries (as `hil pcap decode` reads it), else the
  // scenario's devices.
  std::optional<emulator::BusDecoder> decoder;
  auto scenario_decoder = [&] {
    try {
      decoder.emplace(emulator::bus_devices(scenario));
    } catch (const std::invalid_argument&) {
    }
  };
  protocol::pcap::Record r;
  std::uint64_t messages = 0;
  while (reader.next(r)) {
    if (!decoder) {
      try {
        if (auto m = emulator::parse_device_map(reader.interfaces()[r.interface].description))
          decoder.emplace(*m);
      } catch (const std::invalid_argument&) {
      }
      if (!decoder) scenario_decoder();
    }
    ++messages;
    const bool ten_bit = (r.flags & 0x0010U) != 0;  // I2C_M_TEN
    Stats& s = stats[{r.bus, r.address, ten_bit}];
    ++s.messages;
    ((r.flags & 1U) != 0 ? s.reads : s.writes) += 1;
    s.bytes += r.data.size();
    if (!r.comment.empty()) ++s.failures;
  }
  ::close(fd);
  read["bus_messages"] = messages;
  if (!reader.error().empty())
    notes.push_back(fmt::format("bus.pcapng: {}; the {} messages before it are counted",
                                reader.error(), messages));
  for (const auto& [key, s] : stats) {
    const auto& [bus, address, ten_bit] = key;
    const std::string part = decoder
                                 ? std::string(decoder->part(bus, ten_bit ? 0x0010U : 0U,
                                                             static_cast<std::uint8_t>(address)))
                                 : std::string();
    rows.push_back(
        {{"bus", fmt::format("i2c-{}", bus)},
         {"address", ten_bit ? fmt::format("0x{:03x}", address) : fmt::format("0x{:02x}", address)},
         {"device", part},
         {"messages", s.messages},
         {"per_s", duration_s > 0 ? static_cast<double>(s.messages) / duration_s : kNaN},
         {"reads", s.reads},
         {"writes", s.writes},
         {"bytes", s.bytes},
         {"failures", s.failures}});
  }
  return rows;
}

/// The device a "DEVICE.PORT" or "plant.SIGNAL" names ("" for the plant).
std::string device_of(const std::string& end) {
  if (end.rfind("plant.", 0) == 0) return "";
  return end.substr(0, end.find('.'));
}

json series_of(const Trace& trace, const std::vector<std::string>& names,
               std::vector<std::string>& missing) {
  json series = json::array();
  for (const std::string& name : names) {
    const int i = find_column(trace, name);
    if (i < 0) {
      missing.push_back(name);
      continue;
    }
    series.push_back({{"column", i}, {"label", trace.columns[static_cast<std::size_t>(i)]}});
  }
  return series;
}

std::vector<std::string> split_columns(std::string_view text) {
  std::vector<std::string> out;
  std::istringstream in{std::string(text)};
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

/// The plots the report draws: the plant type's own, one per signal with step assertions (with
/// the reference and each step's window), the controller's commands (device signals wired into
/// the devices that drive the plant), then those asked for.
json plots_of(const Trace& trace, const emulator::Scenario& scenario, const json& assertions,
              const std::vector<std::vector<std::string>>& requested,
              std::vector<std::string>& notes) {
  json plots = json::array();
  if (trace.columns.empty()) {
    if (!requested.empty())  // asked for, and there is nothing to plot it from
      throw std::runtime_error(fmt::format("--plot {}: the run directory has no readable trace.csv",
                                           fmt::join(requested.front(), ",")));
    return plots;
  }
  std::vector<std::string> missing;
  auto add = [&](std::string title, std::string unit, double scale, json series, std::string kind) {
    if (series.empty()) return;
    plots.push_back({{"title", std::move(title)},
                     {"unit", std::move(unit)},
                     {"scale", scale},
                     {"series", std::move(series)},
                     {"kind", std::move(kind)}});
  };
  const emulator::PlantType* type = emulator::find_plant_type(scenario.plant_type);
  if (type != nullptr && !type->plots.empty()) {
    for (const emulator::PlotDoc& p : type->plots)
      add(std::string(p.title), std::string(p.unit), p.scale,
          series_of(trace, split_columns(p.columns), missing), "plant");
  } else {  // a plant type without its own plots: every state, every input
    std::vector<std::string> states, inputs;
    for (const std::string& c : trace.columns) {
      if (c.rfind("x.", 0) == 0) states.push_back(c);
      if (c.rfind("u.", 0) == 0) inputs.push_back(c);
    }
    add("Plant state", "", 1.0, series_of(trace, states, missing), "plant");
    add("Plant inputs", "", 1.0, series_of(trace, inputs, missing), "plant");
  }
  // Step responses, one plot per signal.
  std::map<std::string, json> steps;  // by column name
  std::vector<std::string> step_order;
  for (std::size_t i = 0; i < scenario.assertions.size(); ++i) {
    const emulator::AssertionSpec& a = scenario.assertions[i];
    if (!a.step_from || !a.step_to) continue;
    const int column = find_column(trace, a.signal);
    if (column < 0) {
      missing.push_back(a.signal);
      continue;
    }
    const std::string& name = trace.columns[static_cast<std::size_t>(column)];
    json step{{"name", a.name},
              {"from_s", a.from_s},
              {"to_s", a.to_s},
              {"step_from", *a.step_from},
              {"step_to", *a.step_to},
              {"settle_band", a.settle_band},
              {"max_overshoot", a.max_overshoot},
              {"max_settle_s", a.max_settle_s >= 1e299 ? json(nullptr) : json(a.max_settle_s)}};
    // What the run measured (summary.json's assertion of the same index).
    if (assertions.is_array() && i < assertions.size() && assertions[i].is_object()) {
      const json& m = assertions[i];
      step["passed"] = m.value("passed", false);
      step["overshoot_pct"] = m.contains("overshoot_pct") ? m["overshoot_pct"] : json(nullptr);
      step["settling_s"] = m.contains("settling_s") ? m["settling_s"] : json(nullptr);
      step["detail"] = m.value("detail", "");
    }
    if (!steps.contains(name)) step_order.push_back(name);
    steps[name].push_back(std::move(step));
  }
  const std::vector<double>& t = trace.values.front();
  for (const std::string& name : step_order) {
    json& list = steps[name];
    std::sort(list.begin(), list.end(), [](const json& a, const json& b) {
      return a["from_s"].get<double>() < b["from_s"].get<double>();
    });
    // The reference: each step's target over its window, the first step's start before it.
    json reference = json::array();
    for (const double ti : t) {
      double r = list.front()["step_from"].get<double>();
      for (const json& s : list)
        if (ti >= s["from_s"].get<double>()) r = s["step_to"].get<double>();
      reference.push_back(r);
    }
    json series = series_of(trace, {name}, missing);
    plots.push_back({{"title", fmt::format("Step response of {}", name)},
                     {"unit", ""},
                     {"scale", 1.0},
                     {"series", std::move(series)},
                     {"reference", std::move(reference)},
                     {"steps", std::move(list)},
                     {"kind", "step"}});
  }
  // The controller's commands: into each device wired to a plant input, what other devices
  // feed it (a DAQ board's AO into an amplifier).
  std::set<std::string> drivers;
  for (const emulator::WireSpec& w : scenario.wires)
    if (w.to.rfind("plant.", 0) == 0 && !device_of(w.from).empty())
      drivers.insert(device_of(w.from));
  std::vector<std::string> commands;
  for (const emulator::WireSpec& w : scenario.wires) {
    const std::string from = device_of(w.from);
    if (drivers.contains(device_of(w.to)) && !from.empty() && !drivers.contains(from) &&
        std::find(commands.begin(), commands.end(), w.from) == commands.end())
      commands.push_back(w.from);
  }
  add("Controller's commands", "", 1.0, series_of(trace, commands, missing), "commands");
  if (!missing.empty()) {
    std::string list;
    for (const std::string& m : missing) list += (list.empty() ? "" : ", ") + m;
    notes.push_back(fmt::format("not in trace.csv, so not plotted: {}", list));
  }
  // Asked for: every column must be there.
  for (const std::vector<std::string>& columns : requested) {
    std::vector<std::string> absent;
    json series = series_of(trace, columns, absent);
    if (!absent.empty()) {
      std::string known;
      for (const std::string& c : trace.columns) known += (known.empty() ? "" : " ") + c;
      throw std::runtime_error(fmt::format("--plot {}: trace.csv has no column \"{}\" (it has: {})",
                                           fmt::join(columns, ","), absent.front(), known));
    }
    std::string title;
    for (const std::string& c : columns) title += (title.empty() ? "" : ", ") + c;
    add(title, "", 1.0, std::move(series), "requested");
  }
  return plots;
}

std::string html_escape(std::string_view s) {
  std::string out;
  for (const char c : s) {
    switch (c) {
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '&':
        out += "&amp;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

}  // namespace

std::vector<std::vector<std::string>> plot_columns(const std::vector<std::string>& values) {
  std::vector<std::vector<std::string>> out;
  for (const std::string& v : values) {
    std::vector<std::string> columns;
    for (std::size_t start = 0;;) {
      const std::size_t comma = v.find(',', start);
      std::string c = v.substr(start, comma - start);
      if (c.empty())
        throw std::invalid_argument(fmt::format("--plot \"{}\": an empty column name", v));
      columns.push_back(std::move(c));
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    out.push_back(std::move(columns));
  }
  return out;
}

json report_data(const ReportOptions& o, std::vector<std::string>& notes) {
  const fs::path& dir = o.run_dir;
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw std::runtime_error(
        fmt::format("{} is not a directory (give a run directory)", dir.string()));
  const fs::path summary_path = dir / "summary.json";
  if (!fs::exists(summary_path, ec))
    throw std::runtime_error(fmt::format(
        "{} is not a run directory: it has no summary.json (a run still going has none yet)",
        dir.string()));
  json summary;
  try {
    summary = json::parse(read_whole(summary_path));
  } catch (const json::parse_error& e) {
    throw std::runtime_error(fmt::format("{}: not JSON: {}", summary_path.string(), e.what()));
  }
  if (!summary.is_object() || !summary["verdict"].is_object())
    throw std::runtime_error(
        fmt::format("{}: no verdict object (not a hil run's summary)", summary_path.string()));
  emulator::Scenario scenario;
  try {
    scenario = emulator::load_scenario(dir / "scenario.toml");
  } catch (const std::exception& e) {
    throw std::runtime_error(e.what());
  }
  Trace trace = read_trace(dir / "trace.csv", notes);
  const json assertions = summary.contains("assertions") ? summary["assertions"] : json::array();
  json plots = plots_of(trace, scenario, assertions, o.plots, notes);
  double duration = number_or_nan(summary, "engine_time_s");
  if (!std::isfinite(duration)) duration = number_or_nan(summary, "duration_s");
  json read{{"trace_rows", trace.values.empty() ? 0 : trace.values.front().size()}};
  json markers = events_and_faults(dir, notes);
  read["events"] = markers["event_count"];
  read["fault_applications"] = markers["fault_count"];
  read["event_lines"] = markers["event_lines"];
  read["fault_lines"] = markers["fault_lines"];
  json loop = loop_periods(dir, summary, scenario.trace_mcap, notes, read);
  json bus = bus_statistics(dir, scenario, duration, notes, read);
  // A file cut at a record boundary reads as whole: what the run recorded says otherwise.
  const json files = summary.value("files", json::object());
  auto recorded = [&](const char* file) -> std::optional<std::uint64_t> {
    if (!files.is_object() || !files.contains(file) || !files[file].is_object() ||
        !files[file].contains("records") || !files[file]["records"].is_number_unsigned())
      return std::nullopt;
    return files[file]["records"].get<std::uint64_t>();
  };
  auto compare = [&](const char* file, const char* key, const char* what) {
    const auto want = recorded(file);
    if (!want || !read.contains(key) || !read[key].is_number()) return;
    const auto got = read[key].get<std::uint64_t>();
    if (got != *want)
      notes.push_back(
          fmt::format("{} has {} {} where summary.json recorded {} when the run "
                      "ended: it was changed or cut since, and the report shows "
                      "what it has now",
                      file, got, what, *want));
  };
  compare("trace.csv", "trace_rows", "rows");
  compare("bus.pcapng", "bus_messages", "messages");
  compare("events.jsonl", "event_lines", "lines");
  compare("faults.jsonl", "fault_lines", "lines");
  std::string name = fs::absolute(dir).lexically_normal().string();
  while (name.size() > 1 && name.back() == '/') name.pop_back();
  json data{{"title", fmt::format("{} — {}", scenario.name, fs::path(name).filename().string())},
            {"scenario",
             {{"name", scenario.name},
              {"description", scenario.description},
              {"plant", scenario.plant_type}}},
            {"summary", summary},
            {"trace", {{"columns", trace.columns}, {"values", std::move(trace.values)}}},
            {"plots", std::move(plots)},
            {"markers", std::move(markers)},
            {"loop", std::move(loop)},
            {"bus", std::move(bus)},
            {"read", std::move(read)},
            {"notes", notes}};
  return data;
}

namespace {

/// One self-contained page: `data` as JSON for `page_js`, the plotting library and the styles.
std::string html_page(const json& data, const ReportAssets& assets, std::string_view page_js) {
  // Inside <script type="application/json">, "<" only ever appears in strings: as \u003c it
  // can neither end the element nor open a comment.
  const std::string payload = data.dump(-1, ' ', false, json::error_handler_t::replace);
  std::string escaped;
  escaped.reserve(payload.size() + payload.size() / 64);
  for (const char c : payload) {
    if (c == '<')
      escaped += "\\u003c";
    else
      escaped += c;
  }
  std::string out;
  out.reserve(escaped.size() + assets.plot_js.size() + page_js.size() + 4096);
  out += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n";
  // No network at view time: nothing may be fetched, not even a favicon.
  out +=
      "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; "
      "script-src 'unsafe-inline'; style-src 'unsafe-inline'; img-src data:\">\n"
      "<link rel=\"icon\" href=\"data:,\">\n";
  out += "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n";
  out += fmt::format("<title>{}</title>\n", html_escape(data.value("title", "hil")));
  out += "<style>\n";
  out += assets.plot_css;
  out += "\n";
  out += assets.page_css;
  out += "\n</style>\n</head>\n<body>\n<main id=\"report\"></main>\n";
  out += "<script type=\"application/json\" id=\"hil-data\">";
  out += escaped;
  out += "</script>\n<script>\n";
  out += assets.plot_js;
  out += "\n</script>\n<script>\n";
  out += assets.common_js;
  out += "\n";
  out += page_js;
  out += "\n</script>\n</body>\n</html>\n";
  return out;
}

/// Writes `text` to `path` whole or not at all (a temporary file beside it, renamed).
void write_whole(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + fmt::format(".tmp-{}", ::getpid());
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f)
      throw std::runtime_error(
          fmt::format("cannot write {}: {}", tmp.string(), std::strerror(errno)));
    f.write(text.data(), static_cast<std::streamsize>(text.size()));
    f.flush();
    if (!f) {
      const std::string why = std::strerror(errno);
      f.close();
      std::error_code ec;
      fs::remove(tmp, ec);
      throw std::runtime_error(fmt::format("writing {}: {}", tmp.string(), why));
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw std::runtime_error(fmt::format("cannot write {}: {}", path.string(), ec.message()));
  }
}

/// `j` with every integer beyond ±2^53 as a string (JavaScript's numbers are doubles).
json js_safe(const json& j) {
  constexpr std::uint64_t kExact = std::uint64_t{1} << 53;
  if (j.is_number_unsigned())
    return j.get<std::uint64_t>() > kExact ? json(std::to_string(j.get<std::uint64_t>())) : j;
  if (j.is_number_integer()) {
    const auto v = j.get<std::int64_t>();
    return (v > static_cast<std::int64_t>(kExact) || v < -static_cast<std::int64_t>(kExact))
               ? json(std::to_string(v))
               : j;
  }
  if (j.is_array()) {
    json out = json::array();
    for (const json& e : j) out.push_back(js_safe(e));
    return out;
  }
  if (j.is_object()) {
    json out = json::object();
    for (const auto& [k, v] : j.items()) out[k] = js_safe(v);
    return out;
  }
  return j;
}

}  // namespace

std::string report_html(const json& data, const ReportAssets& assets) {
  return html_page(data, assets, assets.page_js);
}

json campaign_page_data(const fs::path& dir, const json& report) {
  json campaign = json::object();
  try {
    campaign = json::parse(read_whole(dir / "campaign.json"));
  } catch (const std::exception& e) {
    throw std::runtime_error(fmt::format("{}: {}", (dir / "campaign.json").string(), e.what()));
  }
  json links = json::array();
  for (const json& r : report.value("runs", json::array())) {
    const std::string run_dir = r.value("run_directory", "");
    if (run_dir.empty()) {
      links.push_back(nullptr);
      continue;
    }
    std::error_code ec;
    fs::path rel = fs::relative(run_dir, dir, ec);
    if (ec || rel.empty()) rel = fs::path(run_dir);
    // Its report only if the run has a verdict that counts and the report was written after
    // its summary: never another run's report, or one of an earlier attempt.
    const std::string result = r.value("result", "");
    const fs::path html = fs::path(run_dir) / "report.html";
    const bool counts = result == "PASS" || result == "FAIL" || result == "INVALID";
    std::error_code e1, e2;
    const auto html_time = fs::last_write_time(html, e1);
    const auto summary_time = fs::last_write_time(fs::path(run_dir) / "summary.json", e2);
    links.push_back(counts && !e1 && !e2 && html_time >= summary_time
                        ? (rel / "report.html").generic_string()
                        : rel.generic_string() + "/");
  }
  json cases = json::array();
  for (const json& c : campaign.value("cases", json::array())) {
    std::string command;
    for (const json& w : c.value("command", json::array()))
      command += (command.empty() ? "" : " ") + w.get<std::string>();
    cases.push_back({{"scenario", c.value("scenario_name", "")}, {"command", command}});
  }
  return js_safe({{"title", fmt::format("campaign {}", report.value("campaign", std::string("?")))},
                  {"report", report},
                  {"sweeps", campaign.value("sweeps", json::array())},
                  {"cases", std::move(cases)},
                  {"monte_carlo_n", campaign.value("monte_carlo_n", 0)},
                  {"links", std::move(links)}});
}

std::string campaign_html(const json& data, const ReportAssets& assets) {
  return html_page(data, assets, assets.campaign_js);
}

std::string write_campaign_html(const fs::path& dir, const json& report,
                                const ReportAssets& assets) {
  if (assets.plot_js.empty())
    return "this hil was built without npm, so without the plotting library (uPlot) report.html "
           "inlines: install nodejs and npm (scripts/setup.sh does) and rebuild";
  std::string problems;
  // The worst run of each metric gets its own report, so the campaign page links to it.
  std::set<std::size_t> worst;
  const json metrics = report.value("metrics", json::object());
  for (const auto& [name, m] : metrics.items())
    if (m.contains("worst") && m["worst"].is_object() && m["worst"]["index"].is_number())
      worst.insert(m["worst"]["index"].get<std::size_t>());
  for (const json& r : report.value("runs", json::array())) {
    if (!r["index"].is_number() || !worst.contains(r["index"].get<std::size_t>())) continue;
    ReportOptions o;
    o.run_dir = r.value("run_directory", "");
    try {
      std::vector<std::string> notes;
      (void)write_run_report(o, assets, notes);
    } catch (const std::exception& e) {
      problems += fmt::format("{}run {}: {}", problems.empty() ? "" : "; ",
                              r["index"].get<std::size_t>(), e.what());
    }
  }
  try {
    write_whole(dir / "report.html", campaign_html(campaign_page_data(dir, report), assets));
    std::cout << "report: " << (dir / "report.html").string() << "\n";
  } catch (const std::exception& e) {
    problems += fmt::format("{}{}", problems.empty() ? "" : "; ", e.what());
  }
  return problems;
}

std::string plot_column_error(const std::vector<std::string>& columns,
                              const std::vector<std::vector<std::string>>& plots) {
  for (const std::vector<std::string>& plot : plots)
    for (const std::string& c : plot)
      if (find_column(columns, c) < 0) {
        std::string known;
        for (const std::string& k : columns) known += (known.empty() ? "" : " ") + k;
        return fmt::format("--plot {}: trace.csv has no column \"{}\" (it has: {})",
                           fmt::join(plot, ","), c, known);
      }
  return "";
}

namespace {

/// Holds the run directory's lock (the one `hil run` holds while it writes the directory) for
/// as long as it lives, so that no run starts in it, and none is going on, while it is read.
class DirLock {
 public:
  explicit DirLock(const fs::path& dir) {
    fd_ = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd_ < 0)
      throw std::runtime_error(
          fmt::format("cannot open {}: {}", dir.string(), std::strerror(errno)));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd_);
      throw std::runtime_error(fmt::format(
          "{} is in use by a hil run (or another report): report it when that has ended",
          dir.string()));
    }
  }
  DirLock(const DirLock&) = delete;
  DirLock& operator=(const DirLock&) = delete;
  ~DirLock() { ::close(fd_); }

 private:
  int fd_ = -1;
};

}  // namespace

fs::path write_run_report(const ReportOptions& o, const ReportAssets& assets,
                          std::vector<std::string>& notes) {
  if (assets.plot_js.empty())
    throw std::runtime_error(
        "this hil was built without npm, so without the plotting library (uPlot) report.html "
        "inlines: install nodejs and npm (scripts/setup.sh does) and rebuild");
  const fs::path out = o.out.empty() ? o.run_dir / "report.html" : o.out;
  if (!o.out.empty()) {
    if (out.extension() != ".html")
      throw std::runtime_error(
          fmt::format("--out {}: give a file name ending in .html (the report is HTML; a run's "
                      "own files are never overwritten)",
                      out.string()));
    std::error_code ec;
    const fs::file_status st = fs::symlink_status(out, ec);
    if (fs::exists(st) && !fs::is_regular_file(st))
      throw std::runtime_error(
          fmt::format("--out {} exists and is not a regular file", out.string()));
  }
  std::optional<DirLock> lock;
  if (!o.dir_locked && fs::is_directory(o.run_dir)) lock.emplace(o.run_dir);
  const json data = report_data(o, notes);
  write_whole(out, report_html(data, assets));
  return out;
}

int report_command(const ReportOptions& o, const ReportAssets& assets) {
  try {
    std::vector<std::string> notes;
    const fs::path out = write_run_report(o, assets, notes);
    for (const std::string& n : notes) std::cerr << "hil report: note: " << n << "\n";
    std::cout << "report: " << out.string() << "\n";
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "hil report: " << e.what() << "\n";
    return 2;
  }
}

}  // namespace hil::app
