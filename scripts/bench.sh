#!/usr/bin/env bash
# Every latency figure of the README's "Latest figures", in one go, each table under the
# command that made it, headed by the machine and the date:
#
#   the machine alone: a 1 kHz SCHED_FIFO thread per CPU, its wake-up latency and stalls;
#   ipc round trip (raw iceoryx2 spin/event, stance spin/event/hybrid, Unix datagram socket);
#   the 1 kHz pipeline of stand-in relays, per wait strategy;
#   the main job (`stance run config/sim.toml`), per wait strategy, and with the live view off;
#   the main job over the emulated CAN bus (`config/sim-can.toml`);
#   the controller's steps (the condensed QP, tuned, beside the full formulation and Clarabel's defaults);
#   the main job with the logger off and on;
#   a timed wait: the iceoryx2 listener's against ppoll;
#   the physical limit (Σ stage compute + 4 × the raw spin hop) and end-to-end / limit for
#   the pipeline and main-job runs above.
#
#   scripts/bench.sh [OUT_DIR]      (default out/bench; all.txt holds everything)
#
# Environment: SAMPLES (ipc round trips, 100000), DURATION (s per pipeline strategy and per
# main-job run, 10), MAIN_WAITS (main-job strategies, "event hybrid scheduled": `spin` needs
# a CPU per spinning process, four here; on fewer it starves the machine, see the pipeline's
# spin row).
#
# Run as root on an idle machine (SCHED_FIFO, mlockall, /dev/cpu_dma_latency; without root
# they are warned about and skipped), never during a build: compare rows of one run.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-out/bench}"
samples="${SAMPLES:-100000}"
duration="${DURATION:-10}"
main_waits="${MAIN_WAITS:-event hybrid scheduled}"
mkdir -p "$out"
cargo build --release --workspace
bin=./target/release
all="$out/all.txt"
: > "$all"

section() { # title: a heading in all.txt and on stdout
    printf '\n=== %s\n' "$1" | tee -a "$all"
}

{
    echo "date: $(date -u '+%Y-%m-%d %H:%M') UTC"
    echo "commit: $(git rev-parse --short HEAD 2>/dev/null || echo unknown)$(git diff --quiet HEAD 2>/dev/null || echo ' + uncommitted changes')"
    echo "machine: $(nproc) CPUs, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//'), Linux $(uname -r)"
    echo "virtualisation: $(systemd-detect-virt 2>/dev/null || echo unknown)"
    echo "RT throttling: sched_rt_runtime_us = $(cat /proc/sys/kernel/sched_rt_runtime_us 2>/dev/null || echo unknown)"
    echo "user: $(id -un); load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
} | tee "$out/machine.txt" >> "$all"
cat "$out/machine.txt"

# The machine alone first: the stalls it gives a 1 kHz SCHED_FIFO thread bound every
# real-time figure below (a VM's host may stop a CPU for milliseconds).
section "stance-host-bench --duration $duration"
"$bin/stance-host-bench" --duration "$duration" --json "$out/host.json" | tee "$out/host.txt" | tee -a "$all"

section "stance-ipc-bench --samples $samples"
"$bin/stance-ipc-bench" --samples "$samples" --json "$out/ipc.json" | tee "$out/ipc.txt" | tee -a "$all"

section "stance-pipeline-bench --duration $duration"
"$bin/stance-pipeline-bench" --duration "$duration" --json "$out/pipeline.json" |
    tee "$out/pipeline.txt" | tee -a "$all"

# The main job per wait strategy: the shipped file with every process's `wait` changed, in
# config/ so that its relative paths (model, gait) still resolve.
trap 'rm -f config/.bench-main-*.toml' EXIT
main_job() { # name, config, then stance run arguments
    local name="$1" cfg="$2"
    shift 2
    section "$name: stance run $cfg --duration $duration $*"
    "$bin/stance" run "$cfg" --duration "$duration" --run-id "bench-$name" --force \
        --summary-json "$out/$name.json" "$@" 2>/dev/null | tee "$out/$name.txt" | tee -a "$all"
}
for w in $main_waits; do
    cfg="config/.bench-main-$w.toml"
    spin=""
    [ "$w" = hybrid ] && spin='\nspin_us = 50' # the pipeline bench's window
    sed "s/^wait = \"[a-z]*\"/wait = \"$w\"$spin/" config/sim.toml > "$cfg"
    main_job "main-$w" "$cfg"
done
main_job main-bridge-off config/sim.toml --set bridge.foxglove=off
main_job sim-can config/sim-can.toml

section "stance-controller-bench --seconds 8 --repeat 3"
"$bin/stance-controller-bench" --seconds 8 --repeat 3 --json "$out/controller.json" |
    tee "$out/controller.txt" | tee -a "$all"

section "stance-record-bench --duration 8 --rounds 3"
"$bin/stance-record-bench" --duration 8 --rounds 3 --json "$out/record.json" |
    tee "$out/record.txt" | tee -a "$all"

section "stance-wait-bench --timeout-us 100 --waits 2000"
"$bin/stance-wait-bench" --timeout-us 100 --waits 2000 | tee "$out/wait.txt" | tee -a "$all"

# The physical limit (stage compute + 4 raw spin hops) beside each run's end-to-end latency,
# from the files above: the live-view-off run is the main job's chain alone.
limit_args=(--ipc "$out/ipc.json" --controller "$out/controller.json" --pipeline "$out/pipeline.json")
for w in $main_waits; do limit_args+=(--main "$w=$out/main-$w.json"); done
limit_args+=(--main "shipped, live view off=$out/main-bridge-off.json")
section "stance-bench-limit (from the files above)"
"$bin/stance-bench-limit" "${limit_args[@]}" --json "$out/limit.json" |
    tee "$out/limit.txt" | tee -a "$all"

echo
echo "bench.sh: everything in $all"
