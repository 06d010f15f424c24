// SPDX-License-Identifier: MIT
// libhil_preload.so, the process's own life: a program that replaces itself (the exec family)
// or ends without the C library's exit (_exit, _Exit). The run's end must not be lost in either.
#include <stdarg.h>
#include <unistd.h>

#include <cerrno>
#include <string>
#include <vector>

#include "bridge/preload/preload_runtime.hpp"
#include "bridge/real_libc.hpp"

#define HIL_EXPORT extern "C" __attribute__((visibility("default")))
#define HIL_REAL(name) \
  static const auto real_##name = hil::bridge::real::next<decltype(&::name)>(#name)

using hil::bridge::PreloadRuntime;
namespace real = hil::bridge::real;

// execve and the calls built on it (glibc's execv*/execl* call it internally, not through the
// PLT, so each is interposed): a process hosting the in-process engine ends the run refused
// first (PreloadRuntime::before_exec).

HIL_EXPORT int execve(const char* path, char* const argv[], char* const envp[]) {
  HIL_REAL(execve);
  PreloadRuntime::get().before_exec("execve", path);
  return real_execve(path, argv, envp);
}
HIL_EXPORT int execv(const char* path, char* const argv[]) {
  HIL_REAL(execv);
  PreloadRuntime::get().before_exec("execv", path);
  return real_execv(path, argv);
}
HIL_EXPORT int execvp(const char* file, char* const argv[]) {
  HIL_REAL(execvp);
  PreloadRuntime::get().before_exec("execvp", file);
  return real_execvp(file, argv);
}
HIL_EXPORT int execvpe(const char* file, char* const argv[], char* const envp[]) {
  HIL_REAL(execvpe);
  PreloadRuntime::get().before_exec("execvpe", file);
  return real_execvpe(file, argv, envp);
}
HIL_EXPORT int fexecve(int fd, char* const argv[], char* const envp[]) {
  HIL_REAL(fexecve);
  const std::string what = "descriptor " + std::to_string(fd);
  PreloadRuntime::get().before_exec("fexecve", what.c_str());
  return real_fexecve(fd, argv, envp);
}

namespace {
/// An execl-style call: its arguments up to their NULL (at most 4096; more is E2BIG), and for
/// execle the environment after them, handed to `exec(argv, envp)`.
template <typename Exec>
int exec_list(const char* first, va_list ap, bool env_follows, Exec exec) {
  std::vector<char*> argv{const_cast<char*>(first)};
  while (argv.back() != nullptr) {
    if (argv.size() > 4096) return errno = E2BIG, -1;
    argv.push_back(va_arg(ap, char*));
  }
  char* const* envp = env_follows ? va_arg(ap, char* const*) : environ;
  return exec(argv.data(), envp);
}
}  // namespace

HIL_EXPORT int execl(const char* path, const char* arg, ...) {
  va_list ap;
  va_start(ap, arg);
  const int r =
      exec_list(arg, ap, false, [&](char* const* argv, char* const*) { return execv(path, argv); });
  va_end(ap);
  return r;
}
HIL_EXPORT int execlp(const char* file, const char* arg, ...) {
  va_list ap;
  va_start(ap, arg);
  const int r = exec_list(arg, ap, false,
                          [&](char* const* argv, char* const*) { return execvp(file, argv); });
  va_end(ap);
  return r;
}
HIL_EXPORT int execle(const char* path, const char* arg, ...) {
  va_list ap;
  va_start(ap, arg);
  const int r = exec_list(arg, ap, true, [&](char* const* argv, char* const* envp) {
    return execve(path, argv, envp);
  });
  va_end(ap);
  return r;
}

// A program that ends with _exit()/_Exit() skips atexit handlers and destructors, where the run
// is finalised: finalise it here first (the in-process engine's results, the bridge report).
HIL_EXPORT void _exit(int status) {
  static const auto real = real::next<void (*)(int)>("_exit");
  PreloadRuntime::get().finalize();
  real(status);
  __builtin_unreachable();
}
HIL_EXPORT void _Exit(int status) { _exit(status); }
