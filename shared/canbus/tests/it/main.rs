//! The integration tests of this crate, one module per subject, linked as one binary.

mod candump;
mod candump_fixture;
mod candump_socketcan;
