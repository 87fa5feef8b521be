//! Multi-output Bézier references per domain, evaluated in a phase variable.
//!
//! A domain holds outputs (joint × Bézier curve) that share one phase variable and one
//! τ range [a, b]: the curves are parameterised by s = (τ − a)/(b − a), clamped to [0, 1],
//! so a curve exported for part of a domain still evaluates correctly.
//!
//! For the controller: y_d = h(τ), ẏ_d = h'(τ) τ̇, and
//! ÿ_d = `y_ddot_bias` + h'(τ) (∂τ/∂q · q̈) with `y_ddot_bias` = h''(τ) τ̇² + h'(τ) q̇ᵀ∇²τ q̇.

use crate::bezier::Bezier;
use crate::phase::{ANKLE, KNEE, Phase, PhaseError, PhaseVariable, Saturation};
use crate::terminal::TerminalClock;
use std::fmt;
use thiserror::Error;

/// Smallest accepted width b − a of a τ range.
pub const MIN_TAU_SPAN: f64 = 1e-6;

/// The two walking domains.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Domain {
    /// Prosthesis foot on the ground, heel strike → toe-off.
    Stance,
    /// Prosthesis foot in the air, toe-off → heel strike.
    Swing,
}

impl Domain {
    /// Name used in files: `stance` or `swing`.
    pub fn name(self) -> &'static str {
        match self {
            Domain::Stance => "stance",
            Domain::Swing => "swing",
        }
    }

    /// Parses a file name of a domain.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "stance" => Some(Domain::Stance),
            "swing" => Some(Domain::Swing),
            _ => None,
        }
    }
}

impl fmt::Display for Domain {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A joint a reference can drive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Joint {
    /// Knee flexion (`q[3]`, rad).
    Knee,
    /// Ankle dorsiflexion (`q[4]`, rad).
    Ankle,
}

impl Joint {
    /// Output names accepted in files.
    pub const NAMES: [&'static str; 2] = ["knee", "ankle"];

    /// Name used in files.
    pub fn name(self) -> &'static str {
        match self {
            Joint::Knee => "knee",
            Joint::Ankle => "ankle",
        }
    }

    /// Parses an output name.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "knee" => Some(Joint::Knee),
            "ankle" => Some(Joint::Ankle),
            _ => None,
        }
    }

    /// Index of the joint in q.
    pub fn index(self) -> usize {
        match self {
            Joint::Knee => KNEE,
            Joint::Ankle => ANKLE,
        }
    }
}

/// One output curve of a domain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output {
    /// The joint whose angle the curve prescribes.
    pub joint: Joint,
    /// The desired angle h(s) (rad).
    pub curve: Bezier,
}

/// Desired value of one output at the current phase.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DesiredOutput {
    /// y_d = h(τ) (rad).
    pub y: f64,
    /// dh/dτ (rad), 0 outside the τ range.
    pub dy_dtau: f64,
    /// d²h/dτ² (rad), 0 outside the τ range.
    pub d2y_dtau2: f64,
    /// ẏ_d = h'(τ) τ̇ (rad/s).
    pub y_dot: f64,
    /// h''(τ) τ̇² + h'(τ) q̇ᵀ∇²τ q̇ (rad/s²); add h'(τ) ∂τ/∂q · q̈ for ÿ_d.
    pub y_ddot_bias: f64,
}

/// Why a reference could not be evaluated (in the cycle).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum EvalError {
    /// The phase variable rejected the state.
    #[error("phase variable: {0}")]
    Phase(#[from] PhaseError),
    /// τ or its rates are not finite.
    #[error("non-finite τ, τ̇ or τ̈ bias")]
    NonFiniteTau,
    /// A desired value overflowed (coefficients too large for their derivatives).
    #[error("desired output or its rate is not finite")]
    NonFiniteOutput,
    /// The output buffer does not have one slot per output.
    #[error("output buffer has {got} slots, the reference has {expected} outputs")]
    OutputBuffer {
        /// Number of outputs of the domain.
        expected: usize,
        /// Length of the buffer passed in.
        got: usize,
    },
}

/// Why a domain reference could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ReferenceError {
    /// A terminal clock given to the stance domain.
    #[error("domain `stance` cannot have a terminal_clock; only swing's phase goes over to one")]
    TerminalClockInStance,
    /// No outputs.
    #[error(
        "domain `{domain}` has no outputs; give at least one of {:?}",
        Joint::NAMES
    )]
    Empty {
        /// The domain.
        domain: Domain,
    },
    /// Two curves for one joint.
    #[error("domain `{domain}` has output `{}` twice; each joint may appear once", joint.name())]
    DuplicateOutput {
        /// The domain.
        domain: Domain,
        /// The repeated joint.
        joint: Joint,
    },
    /// τ range not inside [0, 1] with positive width.
    #[error(
        "domain `{domain}` has tau_range [{a}, {b}]; it must be finite with 0 <= a < b <= 1 and b - a >= {MIN_TAU_SPAN}"
    )]
    TauRange {
        /// The domain.
        domain: Domain,
        /// Start a.
        a: f64,
        /// End b.
        b: f64,
    },
}

/// Bézier references of one domain in its phase variable.
#[derive(Debug, Clone, PartialEq)]
pub struct DomainReference {
    domain: Domain,
    phase: PhaseVariable,
    tau_range: (f64, f64),
    outputs: Vec<Output>,
    /// Swing only: where the phase goes over to a clock ([`crate::terminal`]).
    terminal: Option<TerminalClock>,
}

impl DomainReference {
    /// Builds a domain reference (set-up; allocates the output list once).
    pub fn new(
        domain: Domain,
        phase: PhaseVariable,
        tau_range: (f64, f64),
        outputs: Vec<Output>,
    ) -> Result<Self, ReferenceError> {
        if outputs.is_empty() {
            return Err(ReferenceError::Empty { domain });
        }
        for (i, o) in outputs.iter().enumerate() {
            if outputs[..i].iter().any(|p| p.joint == o.joint) {
                return Err(ReferenceError::DuplicateOutput {
                    domain,
                    joint: o.joint,
                });
            }
        }
        let (a, b) = tau_range;
        let ok = a.is_finite() && b.is_finite() && a >= 0.0 && b <= 1.0 && b - a >= MIN_TAU_SPAN;
        if !ok {
            return Err(ReferenceError::TauRange { domain, a, b });
        }
        Ok(Self {
            domain,
            phase,
            tau_range,
            outputs,
            terminal: None,
        })
    }

    /// The same reference with its terminal part on a clock ([`crate::terminal`]); swing
    /// only (stance's phase is the hip's progress over the foot throughout).
    pub fn with_terminal_clock(mut self, clock: TerminalClock) -> Result<Self, ReferenceError> {
        if self.domain != Domain::Swing {
            return Err(ReferenceError::TerminalClockInStance);
        }
        self.terminal = Some(clock);
        Ok(self)
    }

    /// The terminal clock, if the phase goes over to one.
    pub fn terminal_clock(&self) -> Option<&TerminalClock> {
        self.terminal.as_ref()
    }

    /// The domain.
    pub fn domain(&self) -> Domain {
        self.domain
    }

    /// The phase variable.
    pub fn phase(&self) -> &PhaseVariable {
        &self.phase
    }

    /// The τ range [a, b] the curves span.
    pub fn tau_range(&self) -> (f64, f64) {
        self.tau_range
    }

    /// The outputs in evaluation order.
    pub fn outputs(&self) -> &[Output] {
        &self.outputs
    }

    /// Phase at (q, q̇) and desired outputs into `out` (one slot per output, in order).
    /// Allocation-free.
    pub fn evaluate(
        &self,
        q: &[f64],
        qd: &[f64],
        out: &mut [DesiredOutput],
    ) -> Result<Phase, EvalError> {
        let phase = self.phase.evaluate(q, qd)?;
        self.evaluate_at(&phase, out)?;
        Ok(phase)
    }

    /// Desired outputs at a given phase (e.g. one computed elsewhere). Allocation-free.
    pub fn evaluate_at(&self, phase: &Phase, out: &mut [DesiredOutput]) -> Result<(), EvalError> {
        if out.len() != self.outputs.len() {
            return Err(EvalError::OutputBuffer {
                expected: self.outputs.len(),
                got: out.len(),
            });
        }
        let (tau, tau_dot, bias) = (phase.tau, phase.tau_dot, phase.tau_ddot_bias);
        if !(tau.is_finite() && tau_dot.is_finite() && bias.is_finite()) {
            return Err(EvalError::NonFiniteTau);
        }
        let (a, b) = self.tau_range;
        let w = b - a;
        let s_raw = (tau - a) / w;
        let s = s_raw.clamp(0.0, 1.0);
        // Outside [a, b] the curve is held at its end value: zero derivatives.
        let ds = if s_raw == s { 1.0 / w } else { 0.0 };
        let clamped = phase.saturation != Saturation::None;
        for (slot, o) in out.iter_mut().zip(&self.outputs) {
            let p = o.curve.eval_finite(s);
            let d1 = p.d1 * ds;
            let d2 = p.d2 * ds * ds;
            let (y_dot, y_ddot_bias) = if clamped {
                (0.0, 0.0)
            } else {
                (d1 * tau_dot, d2 * tau_dot * tau_dot + d1 * bias)
            };
            if ![p.value, d1, d2, y_dot, y_ddot_bias]
                .iter()
                .all(|v| v.is_finite())
            {
                return Err(EvalError::NonFiniteOutput);
            }
            *slot = DesiredOutput {
                y: p.value,
                dy_dtau: d1,
                d2y_dtau2: d2,
                y_dot,
                y_ddot_bias,
            };
        }
        Ok(())
    }
}

/// References for both domains.
#[derive(Debug, Clone, PartialEq)]
pub struct GaitReference {
    /// Stance (heel strike → toe-off).
    pub stance: DomainReference,
    /// Swing (toe-off → heel strike).
    pub swing: DomainReference,
}

impl GaitReference {
    /// The reference of `domain`.
    pub fn domain(&self, domain: Domain) -> &DomainReference {
        match domain {
            Domain::Stance => &self.stance,
            Domain::Swing => &self.swing,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phase::PhaseKind;

    fn thigh(a: f64, b: f64) -> PhaseVariable {
        PhaseVariable::new(PhaseKind::ThighAngle, a, b).unwrap()
    }

    fn line(a0: f64, a1: f64) -> Bezier {
        Bezier::new(&[a0, a1]).unwrap()
    }

    #[test]
    fn tau_range_rescales_and_holds_outside() {
        let knee = Output {
            joint: Joint::Knee,
            curve: line(0.0, 1.0),
        };
        let r =
            DomainReference::new(Domain::Swing, thigh(0.0, 1.0), (0.5, 1.0), vec![knee]).unwrap();
        let mut out = [DesiredOutput::default()];
        // τ = 0.75 is s = 0.5; dh/dτ = 1/(b − a) = 2; pitch rate 0.5 rad/s → τ̇ = 0.5.
        let q = [0.0, 0.0, 0.75, 0.0, 0.0];
        let qd = [0.0, 0.0, 0.5, 0.0, 0.0];
        r.evaluate(&q, &qd, &mut out).unwrap();
        assert!((out[0].y - 0.5).abs() < 1e-15);
        assert!((out[0].dy_dtau - 2.0).abs() < 1e-15);
        assert!((out[0].y_dot - 1.0).abs() < 1e-15);
        // τ = 0.25 < a: held at h(0) with zero slope.
        let q = [0.0, 0.0, 0.25, 0.0, 0.0];
        r.evaluate(&q, &qd, &mut out).unwrap();
        assert_eq!((out[0].y, out[0].dy_dtau, out[0].y_dot), (0.0, 0.0, 0.0));
    }

    #[test]
    fn overflowing_rates_are_an_error_not_infinity() {
        let huge = Output {
            joint: Joint::Ankle,
            curve: Bezier::new(&[-1e308, 1e308]).unwrap(),
        };
        let r =
            DomainReference::new(Domain::Swing, thigh(0.0, 1.0), (0.0, 1.0), vec![huge]).unwrap();
        let mut out = [DesiredOutput::default()];
        let q = [0.0, 0.0, 0.5, 0.0, 0.0];
        assert_eq!(
            r.evaluate(&q, &[0.0; 5], &mut out),
            Err(EvalError::NonFiniteOutput)
        );
    }

    #[test]
    fn rejects_bad_domains_and_buffers() {
        let k = Output {
            joint: Joint::Knee,
            curve: line(0.0, 1.0),
        };
        assert!(matches!(
            DomainReference::new(Domain::Stance, thigh(0.0, 1.0), (0.0, 1.0), vec![]),
            Err(ReferenceError::Empty { .. })
        ));
        assert!(matches!(
            DomainReference::new(Domain::Stance, thigh(0.0, 1.0), (0.0, 1.0), vec![k, k]),
            Err(ReferenceError::DuplicateOutput { .. })
        ));
        assert!(matches!(
            DomainReference::new(Domain::Stance, thigh(0.0, 1.0), (0.6, 0.6), vec![k]),
            Err(ReferenceError::TauRange { .. })
        ));
        let r = DomainReference::new(Domain::Stance, thigh(0.0, 1.0), (0.0, 1.0), vec![k]).unwrap();
        let mut two = [DesiredOutput::default(); 2];
        assert_eq!(
            r.evaluate(&[0.0; 5], &[0.0; 5], &mut two),
            Err(EvalError::OutputBuffer {
                expected: 1,
                got: 2
            })
        );
    }
}
