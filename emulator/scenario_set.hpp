// SPDX-License-Identifier: MIT
// `--set KEY=VALUE`: one assignment to any key of a scenario, applied to the parsed scenario
// (after `extends` has merged its bases, before it is read), the same way by every command
// (docs/scenarios.md "Overriding keys from the command line").
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include <toml++/toml.h>

namespace hil::emulator {

/// The arrays of tables whose entries are named by a key (`extends` merges them by it, `--set`
/// finds an entry by it).
struct MergedArray {
  const char* array;
  const char* key;  ///< the identity of an entry
};
inline constexpr MergedArray kMergedArrays[] = {
    {"bus", "number"}, {"device", "name"}, {"wire", "to"}, {"assert", "name"}, {"fault", "name"}};
const MergedArray* merged_array(std::string_view key);

/// Throws ScenarioError ("FILE:LINE:COL: ...") if `text` has a non-ASCII character outside its
/// strings and comments. TOML allows none there (bare keys and whitespace are ASCII), and
/// toml++ 3.3 reaches undefined behaviour classifying some of them as whitespace (found by
/// fuzz/campaign_fuzz.cpp): every user TOML text is checked with this before toml++ parses it.
void check_non_ascii_placement(std::string_view text, const std::string& file);

/// The value of an assignment: TOML syntax (`3.5`, `true`, `"x"`, `[1, 2]`, `{a = 1}`); a word
/// that is not TOML is taken as a string. `where` is the source name the value's node carries
/// (errors about it name it).
toml::table parse_assigned_value(const std::string& value, const std::string& where);

/// Splits "key=value" (throws ScenarioError naming `flag` if there is no '=' or no key).
std::pair<std::string, std::string> split_assignment(const std::string& assignment,
                                                     const char* flag);

/// KEY in one spelling: `plant."params".x` and `plant.params.x` are the same key, as are
/// `device.md25.k` and `device["md25"].k` (→ `device[md25].k`). Throws ScenarioError for a key
/// that does not parse.
std::string canonical_key(const std::string& key);

/// Applies each "KEY=VALUE" in order to `root` (a scenario's merged table). KEY is a dotted path
/// of table keys (`plant.params.initial_tilt_deg`, `time.call_cost_us`, `run.command`); an entry
/// of [[device]], [[fault]], [[assert]], [[wire]] or [[bus]] is named by its identity after the
/// array's name, bare or in brackets, quoted when it holds dots or spaces
/// (`device.md25.options.x`, `fault["loop delay"].delay_ms`, `wire["plant.left_voltage_v"].from`,
/// `bus[1].clock_hz`). Missing tables are created; the entry must exist. A table VALUE merges
/// into the table there key by key (as `extends` does), it does not replace it. A VALUE holding
/// a line break is refused. Throws ScenarioError naming the assignment and `scenario_file`.
void apply_sets(toml::table& root, const std::vector<std::string>& sets,
                const std::string& scenario_file);

}  // namespace hil::emulator
