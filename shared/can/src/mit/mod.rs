//! CubeMars / T-Motor AK series "MIT mode" (classic CAN, 8-byte frames): command packing,
//! reply unpacking, the special frames, and the per-model scaling ranges.
//!
//! Layouts follow `shared/PROTOCOLS.md`. Values are SI: rad, rad/s, N·m, N·m/rad,
//! N·m·s/rad.

mod command;
mod reply;
mod scale;

pub use command::{Clamped, MitCodec, MitCommand, MitRequest, SpecialCommand};
pub use reply::{MitFault, MitReply};
pub use scale::Range;

use thiserror::Error;

/// Bits of the position field in commands and replies.
pub const P_BITS: u32 = 16;
/// Bits of the velocity, kp, kd and torque fields.
pub const FIELD_BITS: u32 = 12;

/// The AK models whose ranges `shared/PROTOCOLS.md` lists.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AkModel {
    /// AK80-9: ±50 rad/s, ±18 N·m.
    Ak80_9,
    /// AK10-9: ±50 rad/s, ±65 N·m.
    Ak10_9,
    /// AK70-10: ±50 rad/s, ±25 N·m.
    Ak70_10,
    /// AK60-6: ±50 rad/s, ±15 N·m.
    Ak60_6,
    /// AK80-6: ±76 rad/s, ±12 N·m.
    Ak80_6,
    /// AK80-64: ±8 rad/s, ±144 N·m.
    Ak80_64,
}

impl AkModel {
    /// Every model, in the order of the table.
    pub const ALL: [AkModel; 6] = [
        Self::Ak80_9,
        Self::Ak10_9,
        Self::Ak70_10,
        Self::Ak60_6,
        Self::Ak80_6,
        Self::Ak80_64,
    ];

    /// The model's name as CubeMars writes it (`"AK80-9"`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Ak80_9 => "AK80-9",
            Self::Ak10_9 => "AK10-9",
            Self::Ak70_10 => "AK70-10",
            Self::Ak60_6 => "AK60-6",
            Self::Ak80_6 => "AK80-6",
            Self::Ak80_64 => "AK80-64",
        }
    }

    /// Looks a model up by name (case-insensitive, `"AK80-9"` or `"ak80_9"`).
    pub fn from_name(name: &str) -> Result<Self, UnknownModel> {
        let norm = |s: &str| s.trim().to_ascii_uppercase().replace('_', "-");
        let wanted = norm(name);
        Self::ALL
            .into_iter()
            .find(|m| m.name() == wanted)
            .ok_or_else(|| UnknownModel(name.to_string()))
    }

    /// The model's torque half-span at its output shaft (N·m): its MIT torque range is
    /// ± this.
    pub fn torque_span(self) -> f64 {
        self.limits().1
    }

    /// (velocity half-span in rad/s, torque half-span in N·m).
    fn limits(self) -> (f64, f64) {
        match self {
            Self::Ak80_9 => (50.0, 18.0),
            Self::Ak10_9 => (50.0, 65.0),
            Self::Ak70_10 => (50.0, 25.0),
            Self::Ak60_6 => (50.0, 15.0),
            Self::Ak80_6 => (76.0, 12.0),
            Self::Ak80_64 => (8.0, 144.0),
        }
    }
}

/// A model name that is not in the table.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error(
    "unknown AK motor model `{0}`; known models: AK80-9, AK10-9, AK70-10, AK60-6, AK80-6, AK80-64 (or give explicit ranges)"
)]
pub struct UnknownModel(pub String);

/// An explicit range that cannot be used.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("MIT range for {field} is [{min}, {max}]; bounds must be finite with min < max")]
pub struct InvalidRange {
    /// Which field (`"position"`, `"velocity"`, `"torque"`, `"kp"`, `"kd"`).
    pub field: &'static str,
    /// The lower bound given.
    pub min: f64,
    /// The upper bound given.
    pub max: f64,
}

/// The scaling ranges of the five MIT fields.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MitRanges {
    /// Position, rad.
    pub position: Range,
    /// Velocity, rad/s.
    pub velocity: Range,
    /// Torque (feed-forward in commands, estimate in replies), N·m.
    pub torque: Range,
    /// Position gain, N·m/rad.
    pub kp: Range,
    /// Velocity gain, N·m·s/rad.
    pub kd: Range,
}

impl MitRanges {
    /// The ranges of a model: p ±12.5 rad, kp 0–500, kd 0–5, v and τ from the table.
    pub fn for_model(model: AkModel) -> Self {
        let (v, t) = model.limits();
        // Every pair below is a finite range with min < max (checked by the tests).
        let r = Range::known;
        Self {
            position: r(-12.5, 12.5),
            velocity: r(-v, v),
            torque: r(-t, t),
            kp: r(0.0, 500.0),
            kd: r(0.0, 5.0),
        }
    }

    /// The ranges of a model given by name.
    pub fn for_model_name(name: &str) -> Result<Self, UnknownModel> {
        AkModel::from_name(name).map(Self::for_model)
    }

    /// Explicit ranges as `(min, max)` pairs, for firmware whose limits differ.
    pub fn explicit(
        position: (f64, f64),
        velocity: (f64, f64),
        torque: (f64, f64),
        kp: (f64, f64),
        kd: (f64, f64),
    ) -> Result<Self, InvalidRange> {
        let mk = |field: &'static str, (min, max): (f64, f64)| {
            Range::new(min, max).ok_or(InvalidRange { field, min, max })
        };
        Ok(Self {
            position: mk("position", position)?,
            velocity: mk("velocity", velocity)?,
            torque: mk("torque", torque)?,
            kp: mk("kp", kp)?,
            kd: mk("kd", kd)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_resolve() {
        assert_eq!(AkModel::from_name("AK80-9"), Ok(AkModel::Ak80_9));
        assert_eq!(AkModel::from_name(" ak80_64 "), Ok(AkModel::Ak80_64));
        let e = AkModel::from_name("AK99-1").unwrap_err();
        assert!(e.to_string().contains("AK99-1"));
        for m in AkModel::ALL {
            assert_eq!(AkModel::from_name(m.name()), Ok(m));
        }
    }

    #[test]
    fn model_table() {
        let r = MitRanges::for_model(AkModel::Ak80_6);
        assert_eq!((r.velocity.min(), r.velocity.max()), (-76.0, 76.0));
        assert_eq!((r.torque.min(), r.torque.max()), (-12.0, 12.0));
        assert_eq!((r.position.min(), r.position.max()), (-12.5, 12.5));
        assert_eq!((r.kp.min(), r.kp.max()), (0.0, 500.0));
        assert_eq!((r.kd.min(), r.kd.max()), (0.0, 5.0));
        let r = MitRanges::for_model(AkModel::Ak80_64);
        assert_eq!((r.velocity.max(), r.torque.max()), (8.0, 144.0));
    }

    #[test]
    fn explicit_ranges_checked() {
        let e = MitRanges::explicit((0.0, 1.0), (1.0, 1.0), (0.0, 1.0), (0.0, 1.0), (0.0, 1.0))
            .unwrap_err();
        assert_eq!(e.field, "velocity");
    }
}
