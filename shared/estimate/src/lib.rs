//! # stance-estimate — sensor fusion and interaction-force estimation (no I/O)
//!
//! Two pure, allocation-free per-cycle computations the `fusion` and `force-est`
//! processes wrap:
//!
//! * [`fusion`]: one `sensors/raw` sample and its time → the model's [`stance_msgs::State`]:
//!   filtered joint angles and rates ([`joints`]), thigh pitch from the IMU with gyro-bias
//!   estimation ([`pitch`]) corrected by flat-foot kinematics on a sole whose tilt gravity
//!   over a stride gives ([`flat`], [`level`]), stance / swing with hysteresis ([`domain`]), base x, z by
//!   stance-foot kinematics ([`base`]), the phase variable τ (from `stance-gait`), ground
//!   reaction, socket wrench and a terrain cue ([`wrench`]). Invalid, non-finite, out of
//!   range or stale inputs clear validity bits and are published as zeros, never as numbers
//!   (the domain alone is held over lost contact readings for `domain.invalid_hold`).
//! * [`residual`]: the residual-dynamics estimate F̂_k−1 = D(q_k−1) q̈_est − (Bτ + J_cᵀλ − H),
//!   D never inverted, averaged over the last N values (their mean, or the lag-free weights
//!   of [`ramp`]); [`sensed`]: the socket load cell wrench through the socket Jacobian
//!   transpose.
//!
//! Configuration is plain structs with `validate()` ([`config`]). Time comes in as an
//! argument (s); nothing here reads a clock, a file or the environment. Units are SI
//! (m, rad, N, N·m, s); coordinates are the model's q = [x, z, pitch, knee, ankle].

pub mod base;
pub mod config;
pub mod domain;
pub mod flat;
pub mod fusion;
pub mod joints;
pub mod level;
pub mod pitch;
pub mod ramp;
pub mod residual;
pub mod sensed;
pub mod wire;
pub mod wrench;

pub use config::{
    BaseConfig, ConfigError, DomainConfig, FusionConfig, InsoleConfig, JointConfig, PitchConfig,
    ResidualConfig, WindowFit,
};
pub use fusion::{Fusion, FusionCounters, FusionSetupError};
pub use ramp::{ramp_coefficients, ramp_weight, ramp_weights};
pub use residual::{
    Applied, MAX_WINDOW, Reported, ResidualError, ResidualEstimate, ResidualEstimator,
    ResidualSample,
};
pub use sensed::{SensedError, load_cell_to_world, sensed_force};
pub use wire::force_sample;
