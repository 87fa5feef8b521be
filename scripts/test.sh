#!/usr/bin/env bash
# The test command of the README: builds every crate and binary of the workspace and runs
# every test, including the integration tests that start real processes (ipc round trips,
# the launcher, `stance model eval`). Nothing to install beyond the Rust toolchain.
set -euo pipefail
cd "$(dirname "$0")/.."
# Binaries and test targets in one build: the integration tests run the binaries of other
# crates, and building the binaries alone (`--bins`, without the dev-dependencies' features)
# compiled 149 dependencies a second time for the tests (nalgebra, iceoryx2, clarabel,
# tokio, …) in a clean-clone CI run (2026-12-23).
cargo build --workspace --bins --tests
cargo test --workspace "$@"
