// SPDX-License-Identifier: MIT
// `hil serve`: the emulator on a socket for controllers started elsewhere (`hil exec`, another
// machine). With --run-dir it is a run: a run directory, a duration, a verdict (docs/verdict.md).
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace hil::app {

struct ServeOptions {
  std::filesystem::path scenario;
  std::string listen;                   ///< unix:PATH or tcp:HOST:PORT
  std::string time = "scenario";        ///< wall / virtual / the scenario's
  std::string bus_timing = "scenario";  ///< on / off / the scenario's
  std::string pcap, events, trace;      ///< files to write (without --run-dir)
  int poll_after_reply_us = 50;
  std::filesystem::path run_dir;  ///< a run: its directory (empty: serve until stopped)
  bool force = false;
  std::optional<double> duration_s;  ///< overrides [run] duration_s; ends the run
  int max_connections = 64;
  double owner_timeout_s = 30.0;  ///< virtual time: a silent clock owner loses the clock (0: never)
  double client_wait_s =
      60.0;  ///< --run-dir: no client by then ends the run (no_client; 0: wait for ever)
  std::string socket_mode = "0600";
  std::vector<std::string> sets;  ///< --set KEY=VALUE, in order
  std::string live;               ///< --live [HOST:]PORT ("" = none)
  double pace = 0.0;              ///< --pace: virtual time at most this × real time (0: unpaced)
  /// TCP (docs/serve.md): the token file clients must match ("": $XDG_CONFIG_HOME or
  /// ~/.config, hil-bridge/token, made if missing), or --insecure (loopback only: no token).
  std::filesystem::path token_file;
  bool insecure = false;
};

/// The token a TCP `listen` needs: read from `file` (or the default file), which must be the
/// user's alone (no group or other permissions); made with 32 random bytes (hex) if it does not
/// exist. Throws std::invalid_argument naming the file and what is wrong.
std::string serve_token(std::filesystem::path file, std::filesystem::path& used);

/// Serves until SIGINT/SIGTERM, or with a run directory until the last client leaves or the
/// duration is reached. Returns the exit code (verdict.hpp).
int serve(const ServeOptions& options);

}  // namespace hil::app
