#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Builds the libFuzzer targets with clang and runs each for a bounded time.
# Usage: scripts/fuzz.sh [SECONDS_PER_TARGET]   (default 60)
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER_TARGET=${1:-60}
BUILD=build-fuzz
CC=clang CXX=clang++ cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DHIL_FUZZ=ON -DHIL_BENCH=OFF >/dev/null
cmake --build "$BUILD" -j"$(nproc)" --target wire_fuzz world_fuzz daq_fuzz engine_fuzz scenario_fuzz campaign_fuzz pcap_fuzz mcap_fuzz live_fuzz comedi_fuzz
mkdir -p "$BUILD/corpus/wire" "$BUILD/corpus/world" "$BUILD/corpus/daq" "$BUILD/corpus/engine" "$BUILD/corpus/scenario" "$BUILD/corpus/campaign" "$BUILD/corpus/pcap" "$BUILD/corpus/mcap" "$BUILD/corpus/live" "$BUILD/corpus/comedi"
# The shipped scenarios seed the scenario fuzzer (valid files to mutate from).
cp scenarios/*.toml "$BUILD/corpus/scenario/"
# A robot run's first messages seed the capture decoder's fuzzer.
cp fuzz/seeds/robot.pcapng "$BUILD/corpus/pcap/"
# A small MCAP file of one chunk (a schema, a channel, three /loop messages) seeds the MCAP reader's.
cp fuzz/seeds/loop.mcap "$BUILD/corpus/mcap/"
# A viewer's subscribe and unsubscribe seed the live view's client-message decoder.
cp fuzz/seeds/live/*.json "$BUILD/corpus/live/"
# An AI reading, a counter armed and a command started seed the comedi front end's.
cp fuzz/seeds/comedi/*.bin "$BUILD/corpus/comedi/"
# The shipped campaign plans seed the campaign fuzzer.
for f in examples/experiments/*/campaign.toml; do
  if [[ -e "$f" ]]; then cp "$f" "$BUILD/corpus/campaign/$(basename "$(dirname "$f")").toml"; fi
done
# One fuzzer per core at a time (each is single-threaded); each one's log is printed when it is
# done, and any fuzzer that fails fails the script.
JOBS=$(nproc)
for target in wire world daq engine scenario campaign pcap mcap live comedi; do
  while (($(jobs -rp | wc -l) >= JOBS)); do wait -n || true; done
  (
    set +e  # a failing fuzzer's status is recorded, not the subshell's end
    "$BUILD/fuzz/${target}_fuzz" -max_total_time="$SECONDS_PER_TARGET" -print_final_stats=1 \
      -max_len=4096 "$BUILD/corpus/$target" >"$BUILD/fuzz-$target.log" 2>&1
    echo $? >"$BUILD/fuzz-$target.rc"
  ) &
done
wait
failed=0
for target in wire world daq engine scenario campaign pcap mcap live comedi; do
  echo "fuzz: ${target}_fuzz for ${SECONDS_PER_TARGET} s"
  tail -n 12 "$BUILD/fuzz-$target.log"
  if [[ "$(cat "$BUILD/fuzz-$target.rc")" != 0 ]]; then
    echo "fuzz: ${target}_fuzz FAILED (exit $(cat "$BUILD/fuzz-$target.rc"); log: $BUILD/fuzz-$target.log)"
    failed=1
  fi
done
exit "$failed"
