// SPDX-License-Identifier: MIT
#include "emulator/scenario_set.hpp"

#include <algorithm>

#include <fmt/format.h>

#include "emulator/scenario.hpp"

namespace hil::emulator {

const MergedArray* merged_array(std::string_view key) {
  for (const auto& m : kMergedArrays)
    if (key == m.array) return &m;
  return nullptr;
}

void check_non_ascii_placement(std::string_view text, const std::string& file) {
  enum class In { kCode, kComment, kBasic, kLiteral, kMultiBasic, kMultiLiteral } in = In::kCode;
  std::size_t line = 1, col = 0;
  auto starts = [&](std::size_t i, const char* s) { return text.substr(i, 3) == s; };
  for (std::size_t i = 0; i < text.size(); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if ((c & 0xC0) != 0x80) ++col;  // a UTF-8 continuation byte is not a column
    if (c == '\n') {
      ++line;
      col = 0;
      if (in == In::kComment || in == In::kBasic || in == In::kLiteral) in = In::kCode;
      continue;
    }
    switch (in) {
      case In::kCode:
        if (c >= 0x80) {
          // The code point, for the message.
          std::uint32_t cp = c;
          std::size_t extra = c >= 0xF0 ? 3 : c >= 0xE0 ? 2 : c >= 0xC0 ? 1 : 0;
          cp &= extra == 3 ? 0x07 : extra == 2 ? 0x0F : extra == 1 ? 0x1F : 0xFF;
          for (std::size_t k = 1; k <= extra && i + k < text.size(); ++k)
            cp = (cp << 6) | (static_cast<unsigned char>(text[i + k]) & 0x3F);
          throw ScenarioError(fmt::format(
              "{}:{}:{}: a non-ASCII character (U+{:04X}) outside a string or a comment (TOML "
              "allows it only in quoted keys, strings and comments)",
              file, line, col, cp));
        }
        if (c == '#') {
          in = In::kComment;
        } else if (starts(i, "\"\"\"")) {
          in = In::kMultiBasic;
          i += 2;
          col += 2;
        } else if (starts(i, "'''")) {
          in = In::kMultiLiteral;
          i += 2;
          col += 2;
        } else if (c == '"') {
          in = In::kBasic;
        } else if (c == '\'') {
          in = In::kLiteral;
        }
        break;
      case In::kBasic:
      case In::kMultiBasic:
        if (c == '\\' && i + 1 < text.size() && text[i + 1] != '\n') {
          ++i;  // an escaped character (an escaped newline is counted above)
          if ((static_cast<unsigned char>(text[i]) & 0xC0) != 0x80) ++col;
        } else if (in == In::kBasic && c == '"') {
          in = In::kCode;
        } else if (in == In::kMultiBasic && starts(i, "\"\"\"")) {
          // """" ends with the last three quotes: a quote may end the string's text.
          while (i + 3 < text.size() && text[i + 3] == '"') ++i, ++col;
          in = In::kCode;
          i += 2;
          col += 2;
        }
        break;
      case In::kLiteral:
        if (c == '\'') in = In::kCode;
        break;
      case In::kMultiLiteral:
        if (starts(i, "'''")) {
          while (i + 3 < text.size() && text[i + 3] == '\'') ++i, ++col;
          in = In::kCode;
          i += 2;
          col += 2;
        }
        break;
      case In::kComment:
        break;
    }
  }
}

toml::table parse_assigned_value(const std::string& value, const std::string& where) {
  try {
    const std::string text = fmt::format("v = {}", value);
    check_non_ascii_placement(text, where);
    return toml::parse(std::string_view(text), std::string_view(where));
  } catch (const toml::parse_error&) {
  } catch (const ScenarioError&) {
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

/// Moves every key of `from` into `into`, tables key by key.
void merge_into(toml::table& into, toml::table& from) {
  for (auto&& [k, v] : from) {
    toml::node* there = into.get(k);
    if (there != nullptr && there->is_table() && v.is_table())
      merge_into(*there->as_table(), *v.as_table());
    else
      into.insert_or_assign(k, std::move(v));
  }
}

bool bare(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
  });
}

}  // namespace

std::string canonical_key(const std::string& key) {
  const std::vector<Segment> segs = split_key(key);
  std::string out;
  for (std::size_t i = 0; i < segs.size(); ++i) {
    const std::string& t = segs[i].text;
    const bool identity = i > 0 && i == 1 && merged_array(segs[0].text) != nullptr;
    if (identity) {
      out += bare(t) ? "[" + t + "]" : "[\"" + t + "\"]";
    } else {
      out += (out.empty() ? "" : ".") + (bare(t) ? t : "\"" + t + "\"");
    }
  }
  return out;
}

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
        if (value.find_first_of("\r\n") != std::string::npos)
          throw ScenarioError(fmt::format("--set {}: the value holds a line break", key));
        toml::table one = parse_assigned_value(value, "--set " + key);
        toml::node* v = one.get("v");
        toml::node* there = t->get(s.text);
        if (v->is_table() && there != nullptr && there->is_table())
          merge_into(*there->as_table(), *v->as_table());
        else
          t->insert_or_assign(s.text, std::move(*v));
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
