//! Torque scaling of CiA 402: targets and actual values are i16 per mille of the motor
//! rated torque 0x6076 (u32, mN·m).

use crate::CodecError;
use thiserror::Error;

/// A rated torque that cannot scale anything.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("rated torque (0x6076) is {0} mN·m; it must be greater than zero")]
pub struct TorqueScaleError(pub u32);

/// Per-mille ↔ N·m conversion for one drive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorqueScale {
    rated_mnm: u32,
}

impl TorqueScale {
    /// From the rated torque 0x6076 in mN·m.
    pub fn new(rated_torque_mnm: u32) -> Result<Self, TorqueScaleError> {
        if rated_torque_mnm == 0 {
            Err(TorqueScaleError(rated_torque_mnm))
        } else {
            Ok(Self {
                rated_mnm: rated_torque_mnm,
            })
        }
    }

    /// The rated torque, N·m.
    pub fn rated_nm(&self) -> f64 {
        f64::from(self.rated_mnm) / 1000.0
    }

    /// N·m → per mille of rated torque, rounded to nearest; clamped to the i16 range and
    /// reported with `true` when it was. NaN or infinite input is an error.
    pub fn to_per_mille(&self, torque_nm: f64) -> Result<(i16, bool), CodecError> {
        if !torque_nm.is_finite() {
            return Err(CodecError::NotFinite);
        }
        // per mille = τ / τ_rated · 1000 = τ[N·m] · 10⁶ / τ_rated[mN·m]
        let pm = (torque_nm * 1.0e6 / f64::from(self.rated_mnm)).round();
        let lo = f64::from(i16::MIN);
        let hi = f64::from(i16::MAX);
        let clamped = !(lo..=hi).contains(&pm);
        Ok((pm.clamp(lo, hi) as i16, clamped))
    }

    /// Per mille of rated torque → N·m.
    pub fn to_nm(&self, per_mille: i16) -> f64 {
        f64::from(per_mille) * f64::from(self.rated_mnm) / 1.0e6
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_values() {
        // Rated 2.5 N·m (2500 mN·m): 1 N·m is 400 ‰; 1000 ‰ is the rated torque.
        let s = TorqueScale::new(2500).unwrap();
        assert_eq!(s.to_per_mille(1.0), Ok((400, false)));
        assert_eq!(s.to_per_mille(-2.5), Ok((-1000, false)));
        assert_eq!(s.to_nm(1000), 2.5);
        assert_eq!(s.to_nm(-400), -1.0);
        // 100 N·m would be 40 000 ‰: clamped to i16::MAX and flagged.
        assert_eq!(s.to_per_mille(100.0), Ok((i16::MAX, true)));
        assert_eq!(s.to_per_mille(-100.0), Ok((i16::MIN, true)));
        assert_eq!(s.to_per_mille(f64::NAN), Err(CodecError::NotFinite));
        assert!(TorqueScale::new(0).is_err());
    }
}
