// SPDX-License-Identifier: MIT
#include "bridge/seccomp/target_clock.hpp"

#include <elf.h>
#include <signal.h>
#include <sys/ptrace.h>
#include <sys/syscall.h>
#include <sys/uio.h>
#include <sys/user.h>
#include <sys/wait.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <vector>

namespace hil::bridge::seccomp {

namespace wire = protocol::wire;

namespace {

bool peek(pid_t pid, std::uint64_t at, std::uint64_t& out) {
  iovec local{&out, sizeof out};
  iovec remote{reinterpret_cast<void*>(at), sizeof out};
  return ::process_vm_readv(pid, &local, 1, &remote, 1, 0) == sizeof out;
}

bool poke(pid_t pid, std::uint64_t at, std::uint64_t value) {
  iovec local{&value, sizeof value};
  iovec remote{reinterpret_cast<void*>(at), sizeof value};
  return ::process_vm_writev(pid, &local, 1, &remote, 1, 0) == sizeof value;
}

std::int64_t real_monotonic_ns() {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

#if defined(__x86_64__)
/// The vDSO's and its data's mappings in `pid` ([vdso], [vvar], [vvar_vclock]).
std::vector<std::pair<std::uint64_t, std::uint64_t>> special_mappings(pid_t pid) {
  std::vector<std::pair<std::uint64_t, std::uint64_t>> out;
  std::ifstream maps("/proc/" + std::to_string(pid) + "/maps");
  for (std::string line; std::getline(maps, line);) {
    if (!line.ends_with("[vdso]") && !line.ends_with("[vvar]") && !line.ends_with("[vvar_vclock]"))
      continue;
    char* end = nullptr;
    const std::uint64_t from = std::strtoull(line.c_str(), &end, 16);
    const std::uint64_t to = std::strtoull(end + 1, nullptr, 16);
    out.emplace_back(from, to);
  }
  return out;
}

/// Makes the stopped `pid` unmap the vDSO and its data: a `syscall` instruction put at its
/// instruction pointer for one step per mapping, then its code and registers as they were. The
/// C libraries' signal returns do not use the vDSO on x86_64 (they give SA_RESTORER).
int unmap_vdso(pid_t pid, const user_regs_struct& at_exec, std::string& error) {
  const auto maps = special_mappings(pid);
  if (maps.empty()) return 0;
  const std::uint64_t ip = at_exec.rip;
  errno = 0;
  const long code = ::ptrace(PTRACE_PEEKTEXT, pid, reinterpret_cast<void*>(ip), nullptr);
  if (errno != 0) {
    error = std::string("PTRACE_PEEKTEXT: ") + std::strerror(errno);
    return errno;
  }
  constexpr long kSyscall = 0x050f;  // 0f 05
  const long patched = static_cast<long>((static_cast<unsigned long>(code) & ~0xFFFFUL) | kSyscall);
  int rc = 0;
  if (::ptrace(PTRACE_POKETEXT, pid, reinterpret_cast<void*>(ip),
               reinterpret_cast<void*>(patched)) != 0) {
    error = std::string("PTRACE_POKETEXT: ") + std::strerror(errno);
    return errno;
  }
  for (const auto& [from, to] : maps) {
    user_regs_struct r = at_exec;
    r.orig_rax = static_cast<std::uint64_t>(-1);
    r.rax = SYS_munmap;
    r.rdi = from;
    r.rsi = to - from;
    r.rip = ip;
    iovec io{&r, sizeof r};
    int status = 0;
    if (::ptrace(PTRACE_SETREGSET, pid, reinterpret_cast<void*>(NT_PRSTATUS), &io) != 0 ||
        ::ptrace(PTRACE_SINGLESTEP, pid, nullptr, nullptr) != 0 ||
        ::waitpid(pid, &status, __WALL) != pid || !WIFSTOPPED(status) ||
        ::ptrace(PTRACE_GETREGSET, pid, reinterpret_cast<void*>(NT_PRSTATUS), &io) != 0) {
      error = std::string("the vDSO's munmap in the program: ") + std::strerror(errno);
      rc = errno != 0 ? errno : EIO;
      break;
    }
    if (r.rax != 0) {
      error = std::string("the vDSO's munmap in the program: ") +
              std::strerror(static_cast<int>(-static_cast<long>(r.rax)));
      rc = EIO;
      break;
    }
  }
  // As it was: its code, and its registers at the exec.
  user_regs_struct r = at_exec;
  iovec io{&r, sizeof r};
  if (::ptrace(PTRACE_POKETEXT, pid, reinterpret_cast<void*>(ip), reinterpret_cast<void*>(code)) !=
          0 ||
      ::ptrace(PTRACE_SETREGSET, pid, reinterpret_cast<void*>(NT_PRSTATUS), &io) != 0) {
    error = std::string("restoring the program after the vDSO's munmap: ") + std::strerror(errno);
    return errno;
  }
  return rc;
}
#endif

}  // namespace

int hide_vdso(pid_t pid, std::string& error) {
  user_regs_struct regs{};
  iovec io{&regs, sizeof regs};
  if (::ptrace(PTRACE_GETREGSET, pid, reinterpret_cast<void*>(NT_PRSTATUS), &io) != 0) {
    const int e = errno;
    error = std::string("PTRACE_GETREGSET: ") + std::strerror(e);
    return e;
  }
#if defined(__x86_64__)
  std::uint64_t at = regs.rsp;
#elif defined(__aarch64__)
  std::uint64_t at = regs.sp;
#endif
  // The new image's stack (the System V ABI's process start): argc, argv[argc], NULL, envp...,
  // NULL, then the auxiliary vector's (type, value) pairs up to AT_NULL.
  std::uint64_t argc = 0;
  if (!peek(pid, at, argc) || argc > (1U << 20)) {
    error = "cannot read the program's argument count at its start";
    return EIO;
  }
  at += 8 * (argc + 2);
  for (std::uint64_t p = 1, n = 0; p != 0; at += 8, ++n) {
    if (!peek(pid, at, p) || n > (1U << 20)) {
      error = "cannot read the program's environment at its start";
      return EIO;
    }
  }
  bool ended = false;
  for (int i = 0; i < 256 && !ended; ++i, at += 16) {
    std::uint64_t type = 0;
    if (!peek(pid, at, type)) break;
    ended = type == AT_NULL;  // (no AT_SYSINFO_EHDR: a kernel booted with vdso=0)
    if (type == AT_SYSINFO_EHDR && !poke(pid, at, AT_IGNORE)) {
      const int e = errno;
      error = std::string("cannot write the program's auxiliary vector: ") + std::strerror(e);
      return e;
    }
  }
  if (!ended) {
    error = "the program's auxiliary vector has no end";
    return EIO;
  }
#if defined(__x86_64__)
  // Gone, not only unnamed: a program that looks for it in /proc/self/maps (or takes its address
  // from /proc/self/auxv, which keeps the kernel's copy) finds nothing to call.
  return unmap_vdso(pid, regs, error);
#else
  return 0;  // (aarch64's signal return goes through the vDSO: it stays, unnamed)
#endif
}

Disposition disposition(pid_t pid, int sig, const std::uint64_t* blocked_instead) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  std::uint64_t blocked = 0, ignored = 0, caught = 0;
  while (std::getline(status, line)) {
    auto mask = [&](const char* key, std::uint64_t& out) {
      if (line.starts_with(key)) out = std::strtoull(line.c_str() + std::strlen(key), nullptr, 16);
    };
    mask("SigBlk:", blocked);
    mask("SigIgn:", ignored);
    mask("SigCgt:", caught);
  }
  if (blocked_instead != nullptr) blocked = *blocked_instead;
  const std::uint64_t bit = std::uint64_t{1} << (sig - 1);
  if ((blocked & bit) != 0) return Disposition::kBlocked;
  if ((ignored & bit) != 0) return Disposition::kIgnored;
  if ((caught & bit) != 0) return Disposition::kCaught;
  return Disposition::kDefault;
}

TargetClock::TargetClock(Transport& base, const wire::TimeConfig& config, pid_t pid)
    : base_(base), clock_(config), pid_(pid), pace_real_ns_(real_monotonic_ns()) {
  if (::clock_getcpuclockid(pid, &cpu_clock_) != 0) cpu_clock_ = -1;
}

void TargetClock::enter() {
  if (clock_.fixed_cost()) {
    clock_.charge_call();
  } else if (cpu_clock_ != -1) {
    // One thread: the process's CPU time is the thread's. It does not grow while the program
    // waits for this supervisor.
    timespec ts{};
    if (::clock_gettime(cpu_clock_, &ts) == 0) {
      const std::int64_t cpu = to_ns(ts);
      if (last_cpu_ >= 0) clock_.charge_cpu(cpu - last_cpu_);
      last_cpu_ = cpu;
    }
  }
  send_due();
}

void TargetClock::send_due() {
  while (const int sig = clock_.take_due_signal()) {
    stops_.emplace_back(sig, clock_.now());
    ::kill(pid_, sig);  // taken when the trapped call returns (its wait is killable only)
  }
}

bool TargetClock::wait(std::int64_t deadline, const std::uint64_t* blocked) {
  for (;;) {
    const std::int64_t stop = clock_.next_stop();
    if (deadline < stop) {
      clock_.advance_to(deadline);
      return true;
    }
    if (stop == kNever) return false;  // (the SIGKILL has been sent)
    clock_.advance_to(stop);
    const int sig = clock_.take_due_signal();
    if (sig == 0) continue;
    stops_.emplace_back(sig, clock_.now());
    ::kill(pid_, sig);
    // A handler runs when the wait returns: EINTR (a sleep is never restarted). A default
    // action ends the program. An ignored or blocked signal lets it wait on, to the next stop.
    const Disposition d = disposition(pid_, sig, blocked);
    if (sig == SIGKILL || d == Disposition::kCaught || d == Disposition::kDefault) return false;
  }
}

int TargetClock::call(wire::Frame& request, wire::Frame& reply, std::chrono::milliseconds timeout,
                      std::string& error) {
  enter();
  const auto t = static_cast<std::uint64_t>(clock_.now());
  const std::uint8_t waited = clock_.take_waited() ? 1 : 0;
  stamp(request, t, waited);
  // Paced (hil serve --pace): a request at engine time t waits for real time to catch up.
  if (const double pace = clock_.config().pace; pace > 0.0) {
    const double ahead =
        static_cast<double>(clock_.now() - static_cast<std::int64_t>(clock_.config().now_ns)) /
        pace;
    const std::int64_t until = pace_real_ns_ + static_cast<std::int64_t>(ahead);
    const std::int64_t left = until - real_monotonic_ns();
    if (left > 0) {
      const timespec ts = to_timespec(left);
      ::nanosleep(&ts, nullptr);
    }
  }
  const int rc = base_.call(request, reply, timeout, error);
  if (rc == 0) {
    // The bus time and any hold (an injected timeout: the fd's I2C_TIMEOUT; a delay; a loop
    // fault) move the program's clock, to the run's next stop at most; the session then does
    // not hold in real time.
    std::uint64_t* hold = nullptr;
    std::uint64_t at_least = 0;
    if (auto* r = std::get_if<wire::I2cReply>(&reply.body)) {
      hold = &r->hold_ns;
      if (r->status == protocol::I2cStatus::kTimeout)
        at_least = static_cast<std::uint64_t>(
            std::chrono::duration_cast<std::chrono::nanoseconds>(timeout).count());
    } else if (auto* d = std::get_if<wire::DaqReply>(&reply.body)) {
      hold = &d->hold_ns;
    }
    if (hold != nullptr) {
      auto h = static_cast<std::int64_t>(std::max(*hold, at_least));
      if (const std::int64_t stop = clock_.next_stop(); stop != kNever)
        h = std::clamp<std::int64_t>(stop - clock_.now(), 0, h);
      clock_.advance_by(h);
      *hold = 0;
    }
  }
  send_due();
  return rc;
}

int TargetClock::finish(std::string& error) {
  wire::Frame request{0, wire::Sync{static_cast<std::uint64_t>(clock_.now())}};
  wire::Frame reply;
  return base_.call(request, reply, std::chrono::milliseconds(2000), error);
}

}  // namespace hil::bridge::seccomp
