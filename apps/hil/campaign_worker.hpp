// SPDX-License-Identifier: MIT
// A campaign's worker processes (docs/campaigns.md "Performance"): forked once by the executor,
// each runs one run after another in its own process (the code `hil run` runs), taking each
// run's log and `hil run` arguments from a task pipe and answering on a reply pipe "pid N" (the
// run's controller has started) and "end RC PEAK_KB" (the run's exit status, the worker's peak
// memory).
#pragma once

#include <sys/types.h>

#include <functional>
#include <string>
#include <vector>

namespace hil::app {

/// A worker's process and the executor's ends of its pipes.
struct WorkerProcess {
  pid_t pid = -1;
  int pidfd = -1;    ///< readable once it has ended
  int tasks = -1;    ///< the executor's end of the task pipe
  int replies = -1;  ///< and of the reply pipe
};

/// Forks a worker that runs each task with `run_here` (main's CLI; unset: hil_main). It dies with
/// the executor (kill -9 of the campaign: its run stops as on SIGTERM and writes its files, so
/// the next invocation finds it incomplete and runs it again). Throws if it cannot.
WorkerProcess start_worker(const std::function<int(int, char**)>& run_here);

/// Gives a worker its next run: the run's log, then its `hil run` argv. False if the worker has
/// ended.
bool send_task(int tasks_fd, const std::vector<std::string>& log_and_argv);

/// This process's peak resident memory (VmHWM), kB; -1 if unknown.
long max_rss_kb();

}  // namespace hil::app
