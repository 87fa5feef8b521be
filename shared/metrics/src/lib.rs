//! # stance-metrics — what a researcher reads off a walking run
//!
//! Fed with the samples of a run in publish order (`state`, `diag/controller`, `force`), a
//! [`WalkMetrics`] accumulates, without storing the samples:
//!
//! - strides: fused swing → stance switches (heel strikes);
//! - knee and ankle RMS tracking error y = actual − desired, per fused domain;
//! - peak |torque| per joint;
//! - the CLF bound in stance: the share of QP cycles whose solution met V̇ ≤ −c V without
//!   relaxation (ζ ≈ 0, [`ClfShare::planned`]), and the share of stance cycles whose
//!   *measured* V̇ = (V_k − V_k−1)/Δt met the bound of cycle k−1 ([`ClfShare::measured`], for
//!   every controller, the PD included);
//! - the force estimate against the simulator's truth per model DoF: RMSE and R²;
//! - QP failures (fallbacks after a QP ran), safe commands by reason;
//! - against the simulator's truth ([`truth`]): true heel strikes beside the count the
//!   cadence implies, the true stance share, cycles with a torque at its limit, the chatter
//!   of the true joint velocities (power above 40 Hz), true tracking per true domain, and
//!   the fused state's velocity and pitch errors.
//!
//! `stance run` (summary), `stance compare` (one row per controller) and `stance report`
//! (from a recording) all use this one implementation, so their numbers agree. Pure: no
//! clock, no I/O; time comes from the samples' `stamp_ns`.

mod accumulate;
mod stats;
pub mod truth;

pub use accumulate::{ClfShare, DomainErrors, ForceFit, SafeCounts, WalkMetrics, WalkSummary};
pub use stats::{Moments, PairFit};
pub use truth::{TruthWalk, WalkSettings};
