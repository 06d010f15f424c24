// SPDX-License-Identifier: MIT
// The `hil` command line as a function: main() calls it, and the campaign executor calls it in
// a forked child for each run (the very code `hil run` runs, without a new exec of hil).
#pragma once

namespace hil::app {

/// Parses `argv` as `hil` does and runs the command; returns the exit status.
int hil_main(int argc, char** argv);

}  // namespace hil::app
