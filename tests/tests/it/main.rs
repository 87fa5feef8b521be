//! The integration tests of this crate, one module per former test file, linked as one
//! binary (one link instead of one per file: issue 15).

mod bridge;
mod can_tools;
mod closed_loop;
mod compare;
mod estimate;
mod faults;
mod late_commands;
mod launcher;
mod logger_kill;
mod main_job;
mod model_eval;
mod plot;
mod qp_record;
mod report;
mod sim_can;
mod time_base;
mod walk;
