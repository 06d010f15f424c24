// SPDX-License-Identifier: MIT
#include "bridge/preload/i2c_path.hpp"

#include <fcntl.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <climits>
#include <deque>
#include <string_view>
#include <vector>

namespace hil::bridge {

std::string read_link(const std::string& link) {
  char target[PATH_MAX];
  // (the system call itself: the preload's readlink is the program's)
  const long n = ::syscall(SYS_readlinkat, AT_FDCWD, link.c_str(), target, sizeof target - 1);
  return n > 0 ? std::string(target, static_cast<std::size_t>(n)) : std::string();
}

std::optional<std::string> resolve_path(const std::string& root, const std::string& base,
                                        const std::string& path, bool& trailing_slash) {
  trailing_slash = !path.empty() && path.back() == '/';
  std::deque<std::string> todo;
  auto push_front = [&](const std::string& p) {
    std::vector<std::string> parts;
    std::size_t start = 0;
    while (start <= p.size()) {
      const std::size_t end = std::min(p.find('/', start), p.size());
      if (end > start) parts.push_back(p.substr(start, end - start));
      start = end + 1;
    }
    todo.insert(todo.begin(), parts.begin(), parts.end());
  };
  push_front(path);
  if (path.empty() || path[0] != '/') push_front(base);
  std::vector<std::string> done;
  int links = 0;
  while (!todo.empty()) {
    std::string c = std::move(todo.front());
    todo.pop_front();
    if (c == ".") continue;
    if (c == "..") {
      if (!done.empty()) done.pop_back();
      continue;
    }
    std::string here;
    for (const auto& d : done) here += "/" + d;
    here += "/" + c;
    if (const std::string target = read_link(root + here); !target.empty()) {
      if (++links > 40) return std::nullopt;
      if (target[0] == '/') done.clear();
      push_front(target);
      continue;
    }
    done.push_back(std::move(c));
  }
  std::string out;
  for (const auto& d : done) out += "/" + d;
  return out.empty() ? std::string("/") : out;
}

namespace {
/// N of `prefix`N (no leading zeros, at most `max`).
std::optional<int> number_after(const std::string& path, std::string_view prefix, int max) {
  if (!path.starts_with(prefix)) return std::nullopt;
  const std::string digits = path.substr(prefix.size());
  if (digits.empty() || digits.size() > 3 || (digits.size() > 1 && digits[0] == '0'))
    return std::nullopt;
  int n = 0;
  for (const char c : digits) {
    if (c < '0' || c > '9') return std::nullopt;
    n = n * 10 + (c - '0');
  }
  return n <= max ? std::optional<int>(n) : std::nullopt;
}
}  // namespace

std::optional<int> i2c_bus_of(const std::string& path) {
  return number_after(path, "/dev/i2c-", 255);
}

std::optional<int> comedi_minor_of(const std::string& path) {
  return number_after(path, "/dev/comedi", 47);  // COMEDI_NUM_BOARD_MINORS
}

}  // namespace hil::bridge
