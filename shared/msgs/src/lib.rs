//! Wire types of stance: one `#[repr(C)]`, `Copy`, fixed-size sample type per topic.
//!
//! Every sample starts with a [`Header`] `{seq, origin_ns, publish_ns, source}` so that any
//! sample says which cycle it belongs to and how old the data behind it is. Units are SI and
//! named in the field docs (rad, rad/s, N, N·m, s, ns). Angles follow the model's joint
//! conventions: base pitch = thigh angle from vertical, positive forward; knee flexion
//! positive; ankle dorsiflexion positive.
//!
//! Enumerations travel as plain integers (`u32`) with typed accessors, because a sample in
//! shared memory is written by another process: reading an out-of-range discriminant of a
//! Rust `enum` would be undefined behaviour, reading an out-of-range `u32` is a value we can
//! reject. Validity travels as bit sets; a reading whose bit is clear must not be used as a
//! number.
//!
//! This crate does no I/O; it depends only on iceoryx2's pure building blocks for the
//! `ZeroCopySend` derive and on serde's derives: every type is `Serialize + Deserialize`
//! (field names as declared, wire enums by their lower-case names) for the MCAP recording
//! (`stance-record`), never for the real-time wire, which is the `repr(C)` layout.

mod ack;
mod actuation;
mod can_frame;
mod command;
mod diag;
mod force;
mod header;
mod health;
mod sensors;
mod state;
mod truth;

pub use ack::Ack;
pub use actuation::{Actuation, ActuationSource};
pub use can_frame::{CAN_FD_MAX_LEN, CanFrame, can_flags};
pub use command::{Command, CommandMode, ControllerKind};
pub use diag::{ControllerDiag, QpStatus, SafeReason};
pub use force::{Force, ForceSource};
pub use header::{Header, Role};
pub use health::{Health, HealthDetail, ProcessState};
pub use sensors::{ImuReading, InsoleReading, JointReading, SensorsRaw, sensor_valid};
pub use state::{Domain, State, state_valid};
pub use truth::SimTruth;

pub use iceoryx2_bb_derive_macros::ZeroCopySend;
pub use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// Degrees of freedom of the prosthesis subsystem model: base x, base z, base pitch, knee,
/// ankle.
pub const N_DOF: usize = 5;
/// Actuated joints: knee, ankle.
pub const N_JOINTS: usize = 2;
/// Index of the knee in joint arrays.
pub const KNEE: usize = 0;
/// Index of the ankle in joint arrays.
pub const ANKLE: usize = 1;
/// Pressure cells of the insole.
pub const INSOLE_CELLS: usize = 8;

/// Topic names (relative to the run prefix `stance/<run-id>/`).
pub mod topic {
    /// Raw sensor readings of cycle k, published by the cycle owner.
    pub const SENSORS_RAW: &str = "sensors/raw";
    /// The model's state estimated by fusion.
    pub const STATE: &str = "state";
    /// Joint-space interaction force term.
    pub const FORCE: &str = "force";
    /// Joint torque command.
    pub const COMMAND: &str = "command";
    /// Controller diagnostics, every cycle.
    pub const DIAG_CONTROLLER: &str = "diag/controller";
    /// Ground truth of the simulated plant.
    pub const SIM_TRUTH: &str = "sim/truth";
    /// Process health and cycle statistics.
    pub const HEALTH: &str = "health";
    /// Prefix of the CAN frame topics: `can/<bus>`.
    pub const CAN_PREFIX: &str = "can/";
    /// How far the readers off the real-time path have taken the samples (lockstep
    /// back-pressure).
    pub const ACK: &str = "ack";
}

/// A sample type that travels on a topic: fixed size, `Copy`, with a header.
pub trait Sample: Copy + Default + core::fmt::Debug + ZeroCopySend + 'static {
    /// The topic this type is published on (for `can/<bus>` the prefix).
    const TOPIC: &'static str;
    /// Whether `header.origin_ns` is the start of the cycle the sample belongs to. CAN frames
    /// carry their send time there instead, so a `scheduled` wait has no arrival within the
    /// cycle to learn from them and waits like `event`.
    const CYCLE_ORIGIN: bool = true;
    /// The common header.
    fn header(&self) -> &Header;
    /// The common header, mutable.
    fn header_mut(&mut self) -> &mut Header;
}

macro_rules! impl_sample {
    ($ty:ty, $topic:expr) => {
        impl_sample!($ty, $topic, true);
    };
    ($ty:ty, $topic:expr, $cycle_origin:expr) => {
        impl $crate::Sample for $ty {
            const TOPIC: &'static str = $topic;
            const CYCLE_ORIGIN: bool = $cycle_origin;
            fn header(&self) -> &$crate::Header {
                &self.header
            }
            fn header_mut(&mut self) -> &mut $crate::Header {
                &mut self.header
            }
        }
    };
}

impl_sample!(SensorsRaw, topic::SENSORS_RAW);
impl_sample!(State, topic::STATE);
impl_sample!(Force, topic::FORCE);
impl_sample!(Command, topic::COMMAND);
impl_sample!(ControllerDiag, topic::DIAG_CONTROLLER);
impl_sample!(SimTruth, topic::SIM_TRUTH);
impl_sample!(Health, topic::HEALTH);
impl_sample!(CanFrame, topic::CAN_PREFIX, false);
impl_sample!(Ack, topic::ACK);

/// Declares a `u32`-backed wire enumeration with a checked conversion from the raw value and
/// the lower-case name used in configuration files and reports.
macro_rules! wire_enum {
    ($(#[$meta:meta])* $name:ident { $($(#[$vmeta:meta])* $variant:ident = $value:expr => $text:expr),+ $(,)? }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
        #[serde(rename_all = "kebab-case")]
        #[repr(u32)]
        pub enum $name {
            $($(#[$vmeta])* $variant = $value),+
        }

        impl $name {
            /// Every variant, in declaration order.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];

            /// The value on the wire.
            pub const fn to_raw(self) -> u32 {
                self as u32
            }

            /// Checked conversion from the value on the wire.
            pub const fn from_raw(raw: u32) -> Option<Self> {
                match raw {
                    $($value => Some($name::$variant),)+
                    _ => None,
                }
            }

            /// Lower-case name, as used in configuration and reports.
            pub const fn name(self) -> &'static str {
                match self {
                    $($name::$variant => $text,)+
                }
            }

            /// Parses the lower-case name.
            pub fn from_name(text: &str) -> Option<Self> {
                Self::ALL.iter().copied().find(|v| v.name() == text)
            }
        }

        impl core::fmt::Display for $name {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                f.write_str(self.name())
            }
        }
    };
}
pub(crate) use wire_enum;

#[cfg(test)]
mod tests {
    use super::*;

    /// Layout facts other processes and the logger rely on: sizes are multiples of 8 and the
    /// header is the first field of every sample.
    #[test]
    fn header_is_first_and_sizes_are_aligned() {
        fn check<T: Sample>() {
            let s = T::default();
            let base = &s as *const T as usize;
            let head = s.header() as *const Header as usize;
            assert_eq!(
                head,
                base,
                "{} header not first",
                core::any::type_name::<T>()
            );
            assert_eq!(core::mem::size_of::<T>() % 8, 0);
        }
        check::<SensorsRaw>();
        check::<State>();
        check::<Force>();
        check::<Command>();
        check::<ControllerDiag>();
        check::<SimTruth>();
        check::<Health>();
        check::<CanFrame>();
        check::<Ack>();
        assert_eq!(core::mem::size_of::<Header>(), 40);
    }

    #[test]
    fn explicit_type_names() {
        // SAFETY: `type_name` is only unsafe because it may be overridden inconsistently.
        unsafe {
            assert_eq!(
                <SensorsRaw as ZeroCopySend>::type_name(),
                "stance::SensorsRaw"
            );
            assert_eq!(<Command as ZeroCopySend>::type_name(), "stance::Command");
            assert_eq!(<CanFrame as ZeroCopySend>::type_name(), "stance::CanFrame");
        }
    }

    #[test]
    fn wire_enums_round_trip_and_reject_unknown() {
        for r in Role::ALL {
            assert_eq!(Role::from_raw(r.to_raw()), Some(*r));
        }
        assert_eq!(Role::from_raw(9999), None);
        assert_eq!(Domain::from_raw(77), None);
        assert_eq!(CommandMode::from_raw(u32::MAX), None);
    }
}
