#!/usr/bin/env bash
# Runs the latency benches of the README in one go and writes tables (out/*.txt) and JSON
# (out/*.json): the two-process ipc round trip (raw iceoryx2, stance spin/event/hybrid, Unix
# datagram socket) and the 1 kHz pipeline per wait strategy. Run as root for SCHED_FIFO,
# mlockall and /dev/cpu_dma_latency (without root they are warned about and skipped).
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p out
cargo build --release --workspace
./target/release/stance-ipc-bench --samples "${SAMPLES:-100000}" --json out/ipc.json | tee out/ipc.txt
./target/release/stance-pipeline-bench --duration "${DURATION:-10}" --json out/pipeline.json | tee out/pipeline.txt
