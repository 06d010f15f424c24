// SPDX-License-Identifier: MIT
// Where a run came from (version, commit, scenario and controller hashes, host), and whether the
// bridge can reach a controller binary at all (LD_PRELOAD does not reach static or setuid ones).
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace hil {
extern const char* const kVersion;  ///< the project version (CMake)
extern const char* const
    kCommit;  ///< git commit it was built from, "-dirty" if modified; "unknown"
}  // namespace hil

namespace hil::app {

/// "hil-bridge 0.1.0 (commit 1234abcd…)".
std::string version_line();

/// SHA-256 of a file's bytes as lower-case hex; "" if it cannot be read. Remembered per file
/// identity (device, inode, size, modification and status-change times) once the file has not
/// changed for 2 s, so a campaign's executor hashes a scenario or controller once and the runs it
/// forks inherit the answer; a file written or replaced since is hashed again.
std::string sha256_file(const std::filesystem::path& path);
/// How many file hashes are remembered (for tests).
std::size_t sha256_files_remembered();
std::string sha256_text(const std::string& text);

/// {hostname, kernel, machine, cpus, cpu}.
nlohmann::json host_json();

/// The program `name` would run as (execvp's PATH search); nullopt if there is none.
std::optional<std::filesystem::path> find_program(const std::string& name);

/// Where hil's reference controllers are, for hil in `hil_dir`: an installed hil's private
/// libexec folder (docs/install.md) if there is one, else `hil_dir` itself (a build tree).
std::filesystem::path controller_dir(const std::filesystem::path& hil_dir);
/// An installed hil's data folder (scenarios/, examples/, wireshark/), or nullopt (a build tree).
std::optional<std::filesystem::path> installed_share_dir(const std::filesystem::path& hil_dir);

/// The controller `name` names as hil runs it: a bare name in `bin_dir` (controller_dir: where
/// the reference controllers are) first, then as find_program finds it.
std::optional<std::filesystem::path> find_controller(const std::string& name,
                                                     const std::filesystem::path& bin_dir);

/// True if `program` is an ELF executable without an interpreter (statically linked).
bool statically_linked(const std::filesystem::path& program);

/// Why LD_PRELOAD cannot serve `program`, or nullopt if it can: a statically linked ELF (no
/// PT_INTERP), a set-user-ID / set-group-ID program for another user, file capabilities (the
/// dynamic loader ignores LD_PRELOAD in secure-execution mode). Scripts are judged by their
/// interpreter. `warning` gets what may not work although the program is reachable (a Go
/// program makes its own system calls).
std::optional<std::string> unreachable_reason(const std::filesystem::path& program,
                                              std::string& warning);

}  // namespace hil::app
