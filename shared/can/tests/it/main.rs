//! The integration tests of this crate, one module per former test file, linked as one
//! binary (one link instead of one per file: issue 15).

// The no-allocation tests count per thread, so one counting allocator serves the binary.
#[global_allocator]
static GLOBAL: stance_testkit::CountingAllocator = stance_testkit::CountingAllocator;

mod canopen;
mod canopen_server;
mod cia402;
mod dbc;
mod mit;
mod no_alloc;
mod no_panic;
