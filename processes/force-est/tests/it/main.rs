//! The integration tests of this crate, one module per former test file, linked as one
//! binary (one link instead of one per file: issue 15).

// The no-allocation tests count per thread, so one counting allocator serves the binary.
#[global_allocator]
static GLOBAL: stance_testkit::CountingAllocator = stance_testkit::CountingAllocator;

mod common;
mod no_alloc;
#[path = "../../../../shared/plant/tests/it/common/mod.rs"]
mod plant_common;
mod residual_truth;
mod stage;
