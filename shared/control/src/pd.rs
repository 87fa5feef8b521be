//! PD on the outputs, the model-independent baseline.
//!
//! Sign convention: ν is the *desired output acceleration* ÿ (rad/s²) that drives y → 0,
//! `ν = −K_p y − K_d ẏ`. Applied exactly (ÿ = ν) it gives `ÿ + K_d ẏ + K_p y = 0`,
//! exponentially stable for K_p, K_d positive definite (diagonal: each output a damped
//! oscillator with ω² = k_p, 2ζω = k_d).

use nalgebra::{SMatrix, SVector};
use thiserror::Error;

/// Why PD gains were rejected.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PdGainError {
    /// A gain is NaN or infinite.
    #[error("output PD gain {which} holds a non-finite entry; gains must be finite")]
    NonFinite {
        /// "K_p" or "K_d".
        which: &'static str,
    },
    /// A diagonal gain is negative.
    #[error("output PD gain {which}[{index}] = {value} is negative; gains must be ≥ 0")]
    Negative {
        /// "K_p" or "K_d".
        which: &'static str,
        /// Output index.
        index: usize,
        /// The rejected value.
        value: f64,
    },
}

/// Per-cycle PD error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PdError {
    /// y or ẏ held NaN or infinity.
    NonFiniteInput,
    /// The result overflowed.
    NonFiniteOutput,
}

/// Output PD law `ν = −K_p y − K_d ẏ` on `NY` outputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutputPd<const NY: usize> {
    kp: SMatrix<f64, NY, NY>,
    kd: SMatrix<f64, NY, NY>,
}

impl<const NY: usize> OutputPd<NY> {
    /// Diagonal gains: `kp` in 1/s², `kd` in 1/s, each ≥ 0 and finite.
    pub fn diagonal(kp: &SVector<f64, NY>, kd: &SVector<f64, NY>) -> Result<Self, PdGainError> {
        for (which, g) in [("K_p", kp), ("K_d", kd)] {
            for (index, &value) in g.iter().enumerate() {
                if !value.is_finite() {
                    return Err(PdGainError::NonFinite { which });
                }
                if value < 0.0 {
                    return Err(PdGainError::Negative {
                        which,
                        index,
                        value,
                    });
                }
            }
        }
        Ok(Self {
            kp: SMatrix::from_diagonal(kp),
            kd: SMatrix::from_diagonal(kd),
        })
    }

    /// Full gain matrices (e.g. an LQR gain split into its y and ẏ blocks).
    pub fn full(kp: &SMatrix<f64, NY, NY>, kd: &SMatrix<f64, NY, NY>) -> Result<Self, PdGainError> {
        for (which, g) in [("K_p", kp), ("K_d", kd)] {
            if g.iter().any(|v| !v.is_finite()) {
                return Err(PdGainError::NonFinite { which });
            }
        }
        Ok(Self { kp: *kp, kd: *kd })
    }

    /// ν = −K_p y − K_d ẏ (rad/s²). Allocation-free, no panic.
    pub fn nu(
        &self,
        y: &SVector<f64, NY>,
        ydot: &SVector<f64, NY>,
    ) -> Result<SVector<f64, NY>, PdError> {
        if y.iter().chain(ydot.iter()).any(|v| !v.is_finite()) {
            return Err(PdError::NonFiniteInput);
        }
        let nu = -(self.kp * y) - self.kd * ydot;
        if nu.iter().all(|v| v.is_finite()) {
            Ok(nu)
        } else {
            Err(PdError::NonFiniteOutput)
        }
    }

    /// K_p.
    pub fn kp(&self) -> &SMatrix<f64, NY, NY> {
        &self.kp
    }
    /// K_d.
    pub fn kd(&self) -> &SMatrix<f64, NY, NY> {
        &self.kd
    }
}
