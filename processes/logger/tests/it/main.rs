//! The integration tests of this crate, one module per former test file, linked as one
//! binary (one link instead of one per file: issue 15).

mod run;
