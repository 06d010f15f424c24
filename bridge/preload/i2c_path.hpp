// SPDX-License-Identifier: MIT
// Which /dev/i2c-N a path names, as the kernel's path walk finds it: shared by the preload (its
// own process) and the seccomp bridge (a traced program's, through /proc/PID/root).
#pragma once

#include <optional>
#include <string>

namespace hil::bridge {

/// The path `path` names, as the kernel's walk would find it: relative to `base` (a cwd or a
/// dirfd's directory, absolute), `.`, `..` and repeated slashes resolved, and every symbolic link
/// on the way followed within `root` ("" for this process's root, "/proc/PID/root" for
/// another's; at most 40), whether or not the last component exists. nullopt: too many links.
/// `trailing_slash`: the path ended with '/'. Raw system calls only (safe inside the preload).
std::optional<std::string> resolve_path(const std::string& root, const std::string& base,
                                        const std::string& path, bool& trailing_slash);

/// N of "/dev/i2c-N" (0..255, no leading zeros), or nullopt for any other path.
std::optional<int> i2c_bus_of(const std::string& path);
/// N of "/dev/comediN" (0..47, the board minors; no leading zeros), or nullopt.
std::optional<int> comedi_minor_of(const std::string& path);

/// The target of the symbolic link `link` (a /proc magic link such as /proc/self/cwd), or "".
std::string read_link(const std::string& link);

}  // namespace hil::bridge
