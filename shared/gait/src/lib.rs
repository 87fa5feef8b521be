//! stance-gait: gait references for the prosthesis controllers (no I/O).
//!
//! Bézier polynomials in a state-based phase variable τ ∈ [0, 1], per walking domain
//! (stance: prosthesis foot on the ground, heel strike → toe-off; swing: the rest):
//!
//! * [`bezier`]: Bernstein-form curves of any degree up to 12, value and two derivatives,
//!   allocation-free.
//! * [`fit`]: least-squares fit of coefficients to samples, with endpoint constraints.
//! * [`phase`]: phase variables τ(q) and τ̇(q, q̇) — hip over ankle in stance, thigh angle in
//!   swing — saturated to [0, 1], with a `Copy` error for bad input.
//! * [`mod@reference`]: multi-output references per domain, evaluated in the cycle.
//! * [`terminal`]: terminal swing on a clock (the swing phase after the knee's peak).
//! * [`data`] and [`normative`]: references fitted to a normative stride table (Winter).
//! * [`mod@file`]: the TOML coefficients file (the form FROST-like optimizers export).
//!
//! Swing phase choice (details in [`phase`], [`terminal`] and [`normative`]): the thigh
//! angle, normalised from its toe-off value to its heel-strike value, saturated at 1 from the
//! moment the thigh first reaches its heel-strike angle; the swing reference ends at the
//! heel-strike posture there. It is a function of q only and never decreases over Winter's
//! swing, at the price of extending the knee earlier than the data do. The experimental alternative (`[gait] terminal_clock`, off by default): a clock
//! from the knee's peak ([`terminal`]) that ends when the next heel strike is due by the
//! walker's stride, so that the knee extends over the time the data give it and not in the
//! ~0.1 s the thigh leaves (with the thigh-only phase and the reference as it is, the knee
//! hit its extension stop at the end of every swing in simulation; the controller's swing
//! landing, `stance_control::swing_landing`, is what the default walk uses against that).
//!
//! Coordinates: q = [x, z, pitch, knee, ankle, …], pitch the thigh angle from vertical
//! (positive forward), knee flexion and ankle dorsiflexion positive, all in rad. Parsing
//! takes text; the caller reads files.

pub mod bezier;
pub mod data;
pub mod file;
pub mod fit;
pub mod normative;
pub mod phase;
pub mod reference;
pub mod terminal;

pub use bezier::{Bezier, BezierPoint, MAX_DEGREE, NonFiniteParameter};
pub use fit::{Endpoint, Fit, fit_bezier};
pub use normative::{
    BuildOptions, FOOT_FLAT_PERCENT, FitOptionError, FitReport, OutputFit, build_from_gait_csv,
    foot_flat_offset,
};
pub use phase::{Phase, PhaseError, PhaseKind, PhaseVariable, Saturation, pitch_over_ground};
pub use reference::{DesiredOutput, Domain, DomainReference, EvalError, GaitReference, Joint};
pub use terminal::{TerminalClock, TerminalClockError, TerminalTimer};
