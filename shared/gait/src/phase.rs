//! State-based phase variables τ(q) ∈ [0, 1] and their rates.
//!
//! Coordinates follow the project convention q = [x, z, pitch, knee, ankle, …] (rad, m):
//! pitch is the thigh angle from vertical, positive forward (hip flexion); knee flexion is
//! positive. Only the first five entries are read; longer states are accepted.
//!
//! Each variable is θ(q) normalised over its domain, τ_raw = (θ − θ⁺)/(θ⁻ − θ⁺), with θ⁺
//! the value at the domain's start and θ⁻ at its end, then saturated to [0, 1]:
//!
//! * **stance** ([`PhaseKind::HipOverAnkle`]): horizontal position of the hip relative to
//!   the stance ankle, θ = −L_t sin(pitch) − L_s sin(pitch − knee) (m). The thigh points down
//!   and forward by `pitch`, the shank by `pitch − knee`, so the ankle sits
//!   L_t sin(pitch) + L_s sin(pitch − knee) ahead of the hip; θ grows as the hip passes over
//!   the planted foot (negative at heel strike, positive at toe-off).
//! * **swing** ([`PhaseKind::ThighAngle`]): θ = pitch (rad). Thigh-only on purpose: the phase
//!   is then driven by the user's hip, not by the joints the prosthesis controls, so the
//!   output Jacobian keeps its structure. Normal gait is not monotonic in the thigh over
//!   the whole swing (the thigh peaks near 88 % of the stride and falls ~3° before heel
//!   strike), so the default swing normalisation ends at the heel-strike thigh angle (the
//!   lowest post-peak value): τ rises strictly from toe-off until the thigh first reaches
//!   that angle (~80 % of the stride in Winter's data) and stays saturated at 1 until heel
//!   strike. The swing reference is fitted so that τ = 1 is the heel-strike posture: the
//!   knee is extended by the time the thigh reaches its heel-strike angle and then held.
//!   Limit: terminal knee extension happens earlier than in the data (see `winter`), and a
//!   user whose thigh never reaches θ⁻ never gets τ = 1 (the saturation flag shows it).
//!   [`crate::terminal`] is the experimental alternative: a clock from the knee's peak.
//!
//! When τ is saturated its derivatives are those of the clamped function: τ̇ = 0, ∂τ/∂q = 0.
//! The raw (unclamped) values are kept alongside.

use thiserror::Error;

/// Number of leading coordinates the phase variables read: [x, z, pitch, knee, ankle].
pub const PHASE_COORDS: usize = 5;
/// Index of the thigh pitch in q.
pub const PITCH: usize = 2;
/// Index of the knee in q.
pub const KNEE: usize = 3;
/// Index of the ankle in q.
pub const ANKLE: usize = 4;

/// Turns q's thigh pitch (`q[PITCH]`, from the vertical) into the frame of the ground under
/// the foot, tilted by `ground_angle` (rad, toe up positive; `State::ground_angle`): the stance
/// phase is the hip's progress over the foot in that frame, the progress the gait has made
/// whatever the ground's tilt. Fusion (its published τ) and the controller both measure it
/// so. A q shorter than [`PHASE_COORDS`] is left as it is (its evaluation refuses it).
pub fn pitch_over_ground(q: &mut [f64], ground_angle: f64) {
    if let Some(p) = q.get_mut(PITCH) {
        *p -= ground_angle;
    }
}

/// Smallest |θ⁻ − θ⁺| accepted as a normalisation (unit of θ: m or rad).
pub const MIN_SPAN: f64 = 1e-6;

/// Which function of q a phase variable normalises.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PhaseKind {
    /// θ = −L_t sin(pitch) − L_s sin(pitch − knee) (m), the hip ahead of the ankle.
    HipOverAnkle {
        /// Thigh length L_t (hip to knee, m).
        thigh_length: f64,
        /// Shank length L_s (knee to ankle, m).
        shank_length: f64,
    },
    /// θ = pitch (rad), the thigh angle from vertical.
    ThighAngle,
}

/// Where τ sits relative to [0, 1].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Saturation {
    /// 0 ≤ τ_raw ≤ 1.
    #[default]
    None,
    /// τ_raw < 0, τ clamped to 0.
    Low,
    /// τ_raw > 1, τ clamped to 1.
    High,
}

/// A phase variable evaluated at (q, q̇).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Phase {
    /// τ ∈ [0, 1].
    pub tau: f64,
    /// dτ/dt (1/s), 0 while saturated.
    pub tau_dot: f64,
    /// Unclamped τ.
    pub tau_raw: f64,
    /// Unclamped dτ/dt (1/s).
    pub tau_dot_raw: f64,
    /// ∂τ/∂q for q[0..5] (1/m for x, z; 1/rad for angles), 0 while saturated.
    pub dtau_dq: [f64; PHASE_COORDS],
    /// q̇ᵀ (∂²τ/∂q²) q̇ (1/s²), so that τ̈ = ∂τ/∂q · q̈ + `tau_ddot_bias`; 0 while saturated.
    pub tau_ddot_bias: f64,
    /// Whether τ was clamped.
    pub saturation: Saturation,
}

/// Why a phase variable could not be evaluated (in the cycle).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum PhaseError {
    /// q or q̇ has fewer than [`PHASE_COORDS`] entries.
    #[error("state has fewer than 5 coordinates [x, z, pitch, knee, ankle]")]
    StateTooShort,
    /// q or q̇ holds NaN or infinity in a coordinate the phase reads.
    #[error("non-finite pitch, knee or rate in the state")]
    NonFinite,
}

/// Why a phase variable could not be built (at set-up).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PhaseSetupError {
    /// A parameter is NaN or infinite.
    #[error("phase-variable parameter `{field}` is not finite ({value})")]
    NonFinite {
        /// Parameter name.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A segment length is not positive.
    #[error("phase-variable parameter `{field}` must be a positive length in m, got {value}")]
    NonPositiveLength {
        /// Parameter name.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// θ⁺ and θ⁻ (nearly) coincide.
    #[error(
        "degenerate normalisation: theta_start = {start} and theta_end = {end} differ by less than {MIN_SPAN}"
    )]
    Degenerate {
        /// θ⁺.
        start: f64,
        /// θ⁻.
        end: f64,
    },
}

/// A normalised, saturated phase variable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseVariable {
    kind: PhaseKind,
    theta_start: f64,
    theta_end: f64,
}

impl PhaseVariable {
    /// Builds τ from θ of `kind`, with θ(domain start) = `theta_start` (τ = 0) and
    /// θ(domain end) = `theta_end` (τ = 1). Either direction of θ is allowed.
    pub fn new(kind: PhaseKind, theta_start: f64, theta_end: f64) -> Result<Self, PhaseSetupError> {
        let check = |field, value: f64| {
            if value.is_finite() {
                Ok(())
            } else {
                Err(PhaseSetupError::NonFinite { field, value })
            }
        };
        check("theta_start", theta_start)?;
        check("theta_end", theta_end)?;
        if let PhaseKind::HipOverAnkle {
            thigh_length,
            shank_length,
        } = kind
        {
            for (field, v) in [
                ("thigh_length", thigh_length),
                ("shank_length", shank_length),
            ] {
                check(field, v)?;
                if v <= 0.0 {
                    return Err(PhaseSetupError::NonPositiveLength { field, value: v });
                }
            }
        }
        if (theta_end - theta_start).abs() < MIN_SPAN {
            return Err(PhaseSetupError::Degenerate {
                start: theta_start,
                end: theta_end,
            });
        }
        Ok(Self {
            kind,
            theta_start,
            theta_end,
        })
    }

    /// What θ is.
    pub fn kind(&self) -> PhaseKind {
        self.kind
    }

    /// θ⁺, the value at τ = 0.
    pub fn theta_start(&self) -> f64 {
        self.theta_start
    }

    /// θ⁻, the value at τ = 1.
    pub fn theta_end(&self) -> f64 {
        self.theta_end
    }

    /// θ(q) without normalisation (m or rad); error on a short or non-finite state.
    pub fn theta(&self, q: &[f64]) -> Result<f64, PhaseError> {
        let (p, k) = pitch_knee(q)?;
        Ok(match self.kind {
            PhaseKind::HipOverAnkle {
                thigh_length: lt,
                shank_length: ls,
            } => -lt * p.sin() - ls * (p - k).sin(),
            PhaseKind::ThighAngle => p,
        })
    }

    /// τ, τ̇, ∂τ/∂q and the velocity part of τ̈ at (q, q̇). Allocation-free.
    pub fn evaluate(&self, q: &[f64], qd: &[f64]) -> Result<Phase, PhaseError> {
        let (p, k) = pitch_knee(q)?;
        let (pd, kd) = pitch_knee(qd)?;
        let span = self.theta_end - self.theta_start;
        // θ, its gradient in (pitch, knee) and its Hessian entries.
        let (theta, gp, gk, hpp, hpk, hkk) = match self.kind {
            PhaseKind::HipOverAnkle {
                thigh_length: lt,
                shank_length: ls,
            } => {
                let (sp, cp) = p.sin_cos();
                let (ss, cs) = (p - k).sin_cos();
                (
                    -lt * sp - ls * ss,
                    -lt * cp - ls * cs,
                    ls * cs,
                    lt * sp + ls * ss,
                    -ls * ss,
                    ls * ss,
                )
            }
            PhaseKind::ThighAngle => (p, 1.0, 0.0, 0.0, 0.0, 0.0),
        };
        let tau_raw = (theta - self.theta_start) / span;
        let tau_dot_raw = (gp * pd + gk * kd) / span;
        let bias_raw = (hpp * pd * pd + 2.0 * hpk * pd * kd + hkk * kd * kd) / span;
        if !(tau_raw.is_finite() && tau_dot_raw.is_finite() && bias_raw.is_finite()) {
            return Err(PhaseError::NonFinite);
        }
        let saturation = if tau_raw < 0.0 {
            Saturation::Low
        } else if tau_raw > 1.0 {
            Saturation::High
        } else {
            Saturation::None
        };
        let mut phase = Phase {
            tau: tau_raw.clamp(0.0, 1.0),
            tau_raw,
            tau_dot_raw,
            saturation,
            ..Phase::default()
        };
        if saturation == Saturation::None {
            phase.tau_dot = tau_dot_raw;
            phase.dtau_dq[PITCH] = gp / span;
            phase.dtau_dq[KNEE] = gk / span;
            phase.tau_ddot_bias = bias_raw;
        }
        Ok(phase)
    }
}

/// (pitch, knee) of a state, checked for length and finiteness.
fn pitch_knee(v: &[f64]) -> Result<(f64, f64), PhaseError> {
    if v.len() < PHASE_COORDS {
        return Err(PhaseError::StateTooShort);
    }
    let (p, k) = (v[PITCH], v[KNEE]);
    if p.is_finite() && k.is_finite() {
        Ok((p, k))
    } else {
        Err(PhaseError::NonFinite)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stance() -> PhaseVariable {
        let kind = PhaseKind::HipOverAnkle {
            thigh_length: 0.4,
            shank_length: 0.4,
        };
        PhaseVariable::new(kind, -0.2, 0.3).unwrap()
    }

    #[test]
    fn straight_vertical_leg_puts_hip_over_ankle() {
        let q = [0.0; 5];
        assert_eq!(stance().theta(&q).unwrap(), 0.0);
        // Thigh and shank both tilted back by 0.3 rad (pitch −0.3, knee 0): hip is
        // 0.8 sin(0.3) ahead of the ankle.
        let q = [0.0, 0.0, -0.3, 0.0, 0.0];
        assert!((stance().theta(&q).unwrap() - 0.8 * 0.3f64.sin()).abs() < 1e-15);
    }

    #[test]
    fn saturation_zeroes_the_derivatives() {
        let s = PhaseVariable::new(PhaseKind::ThighAngle, 0.0, 0.5).unwrap();
        let ph = s
            .evaluate(&[0.0, 0.0, 0.6, 0.0, 0.0], &[0.0, 0.0, 1.0, 0.0, 0.0])
            .unwrap();
        assert_eq!(ph.saturation, Saturation::High);
        assert_eq!(ph.tau, 1.0);
        assert_eq!(ph.tau_dot, 0.0);
        assert_eq!(ph.tau_dot_raw, 2.0);
        let ph = s.evaluate(&[0.0, 0.0, -0.1, 0.0, 0.0], &[0.0; 5]).unwrap();
        assert_eq!((ph.saturation, ph.tau), (Saturation::Low, 0.0));
    }

    #[test]
    fn bad_inputs_are_errors_not_nan() {
        let s = stance();
        assert_eq!(
            s.evaluate(&[0.0; 4], &[0.0; 5]),
            Err(PhaseError::StateTooShort)
        );
        let q = [0.0, 0.0, f64::NAN, 0.0, 0.0];
        assert_eq!(s.evaluate(&q, &[0.0; 5]), Err(PhaseError::NonFinite));
        let qd = [0.0, 0.0, 0.0, f64::INFINITY, 0.0];
        assert_eq!(s.evaluate(&[0.0; 5], &qd), Err(PhaseError::NonFinite));
        // A huge but finite rate that overflows the product is caught too.
        let q = [0.0, 0.0, 0.3, 0.0, 0.0];
        let qd = [0.0, 0.0, f64::MAX, f64::MAX, 0.0];
        assert_eq!(s.evaluate(&q, &qd), Err(PhaseError::NonFinite));
    }

    #[test]
    fn degenerate_or_bad_parameters_are_rejected() {
        assert!(matches!(
            PhaseVariable::new(PhaseKind::ThighAngle, 0.1, 0.1),
            Err(PhaseSetupError::Degenerate { .. })
        ));
        let kind = PhaseKind::HipOverAnkle {
            thigh_length: -0.4,
            shank_length: 0.4,
        };
        assert!(matches!(
            PhaseVariable::new(kind, 0.0, 1.0),
            Err(PhaseSetupError::NonPositiveLength {
                field: "thigh_length",
                ..
            })
        ));
        assert!(matches!(
            PhaseVariable::new(PhaseKind::ThighAngle, f64::NAN, 1.0),
            Err(PhaseSetupError::NonFinite {
                field: "theta_start",
                ..
            })
        ));
    }
}
