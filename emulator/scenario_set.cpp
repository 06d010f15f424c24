// SPDX-License-Identifier: MIT
#include "emulator/scenario_set.hpp"

#include <fmt/format.h>

#include "emulator/scenario.hpp"

namespace hil::emulator {

const MergedArray* merged_array(std::string_view key) {
  for (const auto& m : kMergedArrays)
    if (key == m.array) return &m;
  return nullptr;
}

toml::table parse_assigned_value(const std::string& value, const std::string& where) {
  try {
    const std::string text = fmt::format("v = {}", value);
    return toml::parse(std::string_view(text), std::string_view(where));
  } catch (const toml::parse_error&) {
  }
  // A bare word is a string; parsed as one so that it too carries where it came from.
  if (value.find("'''") == std::string::npos && value.find('\n') == std::string::npos) {
    try {
      const std::string text = fmt::format("v = '''{}'''", value);
      return toml::parse(std::string_view(text), std::string_view(where));
    } catch (const toml::parse_error&) {
    }
  }
  toml::table t;
  t.insert_or_assign("v", value);
  return t;
}

std::pair<std::string, std::string> split_assignment(const std::string& assignment,
                                                     const char* flag) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw ScenarioError(fmt::format("{} \"{}\": expected KEY=VALUE", flag, assignment));
  return {assignment.substr(0, eq), assignment.substr(eq + 1)};
}

namespace {

struct Segment {
  std::string text;
  bool bracketed = false;  ///< written `[id]`: only an entry's identity may be
};

/// `a.b["c.d"].e` → a, b, [c.d], e. Throws naming `key` on an empty or unclosed part.
std::vector<Segment> split_key(const std::string& key) {
  std::vector<Segment> out;
  std::size_t i = 0;
  auto bad = [&](const std::string& why) {
    return ScenarioError(fmt::format("--set {}: {} (at character {})", key, why, i + 1));
  };
  auto quoted = [&]() {
    const std::size_t close = key.find('"', i + 1);
    if (close == std::string::npos) throw bad("a '\"' is not closed");
    std::string s = key.substr(i + 1, close - i - 1);
    i = close + 1;
    return s;
  };
  bool expect_part = true;  // at the start or after a '.'
  while (i < key.size()) {
    const char c = key[i];
    if (c == '[') {
      if (out.empty()) throw bad("a key cannot start with '['");
      ++i;
      Segment s{"", true};
      if (i < key.size() && key[i] == '"') {
        s.text = quoted();
      } else {
        const std::size_t close = key.find(']', i);
        if (close == std::string::npos) throw bad("a '[' is not closed");
        s.text = key.substr(i, close - i);
        i = close;
      }
      if (i >= key.size() || key[i] != ']') throw bad("expected ']'");
      ++i;
      if (s.text.empty()) throw bad("an empty name in brackets");
      out.push_back(std::move(s));
      expect_part = false;
      continue;
    }
    if (c == '.') {
      if (expect_part) throw bad("an empty part");
      ++i;
      expect_part = true;
      continue;
    }
    if (!expect_part) throw bad("expected '.' or '['");
    Segment s;
    if (c == '"') {
      s.text = quoted();
    } else {
      const std::size_t end = key.find_first_of(".[", i);
      s.text = key.substr(i, end == std::string::npos ? std::string::npos : end - i);
      i = end == std::string::npos ? key.size() : end;
    }
    if (s.text.empty()) throw bad("an empty part");
    out.push_back(std::move(s));
    expect_part = false;
  }
  if (expect_part) throw bad(out.empty() ? "no key" : "ends in '.'");
  return out;
}

std::string identity_of(const toml::node* n) {
  if (n == nullptr) return "";
  if (const auto* s = n->as_string()) return s->get();
  if (const auto* v = n->as_integer()) return std::to_string(v->get());
  return "";
}

/// The entry of `root[m.array]` whose identity is `id`; throws naming what there is.
toml::table& find_entry(toml::table& root, const MergedArray& m, const std::string& id,
                        const std::string& assignment, const std::string& scenario_file) {
  std::vector<std::string> have;
  if (toml::array* arr = root[m.array].as_array()) {
    for (auto& e : *arr) {
      toml::table* t = e.as_table();
      if (t == nullptr) continue;
      const std::string mine = identity_of(t->get(m.key));
      if (mine == id) return *t;
      if (!mine.empty()) have.push_back(mine);
    }
  }
  throw ScenarioError(fmt::format(
      "--set {}: {} has no [[{}]] with {} = \"{}\"{}; it has: {} (a --set changes what the "
      "scenario has; to add an entry, write a scenario that extends this one)",
      assignment, scenario_file, m.array, m.key, id, did_you_mean(id, have),
      have.empty() ? "none" : name_list(have)));
}

}  // namespace

void apply_sets(toml::table& root, const std::vector<std::string>& sets,
                const std::string& scenario_file) {
  for (const std::string& assignment : sets) {
    const auto [key, value] = split_assignment(assignment, "--set");
    const std::vector<Segment> segs = split_key(key);
    if (segs.front().text == "extends")
      throw ScenarioError(fmt::format(
          "--set {}: 'extends' cannot be set (the bases are merged before --set applies)", key));
    toml::table* t = &root;
    std::string path;  // what has been walked, for errors
    for (std::size_t i = 0; i < segs.size(); ++i) {
      const Segment& s = segs[i];
      const MergedArray* m = t == &root ? merged_array(s.text) : nullptr;
      if (s.bracketed)
        throw ScenarioError(fmt::format(
            "--set {}: [{}] follows '{}', which is not one of the arrays whose entries have "
            "names (bus, device, wire, assert, fault)",
            key, s.text, path));
      path += (path.empty() ? "" : ".") + s.text;
      if (m != nullptr) {
        if (i + 1 >= segs.size())
          throw ScenarioError(fmt::format(
              "--set {}: '{}' is an array of entries: name one and its key, e.g. {}[NAME].KEY", key,
              s.text, s.text));
        const std::string& id = segs[++i].text;
        path += "[" + id + "]";
        if (i + 1 >= segs.size())
          throw ScenarioError(fmt::format(
              "--set {}: names the whole [[{}]] \"{}\": add the key to set, e.g. {}[{}].KEY", key,
              m->array, id, m->array, id));
        t = &find_entry(root, *m, id, assignment, scenario_file);
        continue;
      }
      if (i + 1 == segs.size()) {
        toml::table one = parse_assigned_value(value, "--set " + key);
        t->insert_or_assign(s.text, std::move(*one.get("v")));
        break;
      }
      toml::node* n = t->get(s.text);
      if (n == nullptr) {
        t->insert_or_assign(s.text, toml::table{});
        n = t->get(s.text);
      } else if (!n->is_table()) {
        throw ScenarioError(fmt::format("--set {}: '{}' is a value in {}, not a table of keys", key,
                                        path, scenario_file));
      }
      t = n->as_table();
    }
  }
}

}  // namespace hil::emulator
