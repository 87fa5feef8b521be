#!/usr/bin/env bash
# The test command of the README: builds every crate and binary of the workspace and runs
# every test, including the integration tests that start real processes (ipc round trips,
# the launcher, `stance model eval`). Nothing to install beyond the Rust toolchain.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --workspace --bins
cargo test --workspace "$@"
