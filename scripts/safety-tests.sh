#!/usr/bin/env bash
# The safety tests, N times in a row (default 20), stopping at the first failure: the
# real-process tests of can-io's safety authority and the drives' shutdown —
#   sim_can: both controller-kill tests, forged/garbage replies, the silent drive, a panic
#            in can-io's cycle, can-io stopped while its logger lags;
#   faults:  every [[sim.fault]] kind with the real process set;
#   logger_kill: a killed logger changes nothing in the loop, its file is repaired; a
#            starved logger still records every cycle; a lockstep owner told to stop while
#            its logger lags exits by itself.
# Each run's output goes to target/safety-tests/run-<i>.log, with what the sim_can tests
# print when they pass (the forged test's margins, for example). Run it idle, and once beside a
# build (`cargo build --release --workspace` in another shell) for the loaded case.
#   scripts/safety-tests.sh [N]
set -uo pipefail
cd "$(dirname "$0")/.."
n=${1:-20}
cargo build --workspace --bins --tests   # as scripts/test.sh: one feature resolution
# Below, `--workspace --test it` (every crate's `it` binary, the filters pick the tests) and
# not `-p stance-tests`: that resolves features for one package and rebuilt the workspace crates.
mkdir -p target/safety-tests
# The filters select by module path in the one test binary; a filter that matched nothing
# would pass silently, so every run must show this many passed tests: sim_can 6, faults 1,
# logger_kill 4.
expected=11   # 6 sim_can, 1 faults, 4 logger_kill
for i in $(seq 1 "$n"); do
  log=target/safety-tests/run-$i.log
  start=$(date +%s)
  if cargo test --workspace --test it -- sim_can::killing sim_can::forged \
    sim_can::a_drive_that_stops sim_can::a_panic sim_can::can_io_told --show-output >"$log" 2>&1 \
    && cargo test --workspace --test it -- faults::each_fault_kind_with_the_real_process_set >>"$log" 2>&1 \
    && cargo test --workspace --test it -- logger_kill:: >>"$log" 2>&1 \
    && [ "$(grep -c '^test .* \.\.\. ok$' "$log")" -eq "$expected" ]; then
    echo "run $i/$n: passed ($(( $(date +%s) - start )) s)"
  else
    echo "run $i/$n: FAILED ($(( $(date +%s) - start )) s), see $log"
    grep -E "panicked at|FAILED" "$log" | head -10
    exit 1
  fi
done
echo "the safety tests passed $n runs in a row ($(date -u +%Y-%m-%d))"
