//! # stance-plant — the simulated human–prosthesis plant
//!
//! The leg of the URDF (`shared/model`, q = [x, z, pitch, knee, ankle], floating base at the
//! hip) on compliant ground, driven at the socket by a human the controller does not know,
//! read by imperfect sensors. This library is the physics and is pure: no clock, file or
//! socket; time advances by [`Plant::step`], the noise seed comes in with the configuration.
//! The process `processes/sim-plant` wires it to the transport and the clock.
//!
//! - [`config`]: the validated `[sim]` section (clock, terrain presets, human, sensors,
//!   faults), the plant's own types; `stance-config` reads and checks it;
//! - [`terrain`]: Hunt–Crossley normal force and regularised Coulomb friction, four presets;
//! - [`contact`]: heel and toe contact forces and their generalized force;
//! - [`human`]: the human walking the prosthesis reference's gait (stance posture from the
//!   reference on the stance foot, stride phase from the leg's state), an impedance toward it
//!   plus the weight-bearing load, applied as a socket wrench (the interaction force);
//! - [`integrator`]: semi-implicit Euler sub-steps (stability argument there);
//! - [`sensors`]: quantised encoders, joint rate and torque, thigh IMU, load cell, insole,
//!   with noise, bias and delay; [`faults`]: dropout, NaN burst, stuck encoder, load-cell
//!   offset, torque disturbance;
//! - [`plant`]: the cycle — sense, step with a zero-order-hold torque, truth;
//! - [`emulation`]: the plant behind the virtual CAN bus as MIT drives and DBC sensors
//!   (`sim.devices = "can"`), with can-io owning the cycle.
//!
//! Units are SI (m, rad, N, N·m, s). Per-cycle calls allocate nothing (checked by
//! `tests/it/no_alloc.rs`) and return a `Copy` [`StepError`] instead of panicking.

// Index loops over the two joints and the eight cells read better than zipped iterators.
#![allow(clippy::needless_range_loop)]

pub mod config;
pub mod contact;
pub mod emulation;
pub mod faults;
pub mod human;
pub mod integrator;
pub mod plant;
pub mod rng;
pub mod sensors;
pub mod terrain;

pub use plant::{Plant, STANCE_THRESHOLD_N, SWING_THRESHOLD_N};

/// Coordinates of the leg: base x, base z, base pitch, knee, ankle.
pub const N: usize = 5;

/// Why the plant could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// The URDF was rejected.
    #[error("model: {0}")]
    Model(#[from] stance_model::ModelError),
    /// The URDF lacks a frame the plant needs (heel, toe, socket, foot).
    #[error("model: {0}")]
    Frame(#[from] stance_model::FrameNotFound),
    /// The gait CSV was rejected.
    #[error("gait data: {0}")]
    Gait(#[from] stance_gait::data::CsvError),
    /// No reference could be fitted to the gait data.
    #[error("gait reference: {0}")]
    Reference(#[from] stance_gait::normative::BuildError),
    /// The walking human could not be built from the reference.
    #[error("human: {0}")]
    Human(#[from] crate::human::HumanSetupError),
    /// The period is zero.
    #[error("the cycle period must be > 0 ns")]
    Period,
    /// A number of `[sim]` outside what [`config::limits`] allows (names the table and field).
    #[error("{0}")]
    Limit(#[from] config::limits::SimLimitError),
    /// The initial posture could not be evaluated (non-finite gait data).
    #[error("the initial posture from the gait data is not finite")]
    InitialState,
}

/// Why a cycle failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum StepError {
    /// The model rejected the state (non-finite values).
    #[error("the model rejected the state (non-finite)")]
    Model,
    /// D(q) is not positive definite.
    #[error("the mass matrix is not positive definite")]
    SingularMassMatrix,
    /// The state became non-finite.
    #[error("the simulation diverged (non-finite state)")]
    Diverged,
}
