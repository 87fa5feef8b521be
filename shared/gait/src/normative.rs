//! References fitted to normative gait data (e.g. Winter's stride table).
//!
//! The thigh angle from vertical (pitch) is the data's hip angle plus a constant offset c:
//! pelvis tilt and the data's foot-segment convention make Winter's hip − knee + ankle (the
//! foot's angle to the ground) about −5° through mid-stance, where a foot on level ground is
//! flat. By default c is the offset that makes the foot flat on average over
//! [`FOOT_FLAT_PERCENT`] (≈ +4.9° for Winter's table), so that the reference, its phase
//! variables and the simulated human's stance posture (forward kinematics from the foot on
//! the ground) describe one gait; `BuildOptions::thigh_offset` sets it explicitly. Each
//! sample gives q = [0, 0, hip + c, knee, ankle], from which the phase variables of
//! [`crate::phase`] are computed, and knee/ankle are fitted as Bézier curves in τ:
//!
//! * **stance** (0 % → toe-off): hip-over-ankle θ, θ⁺ = θ(0 %), θ⁻ = θ(toe-off); all stance
//!   samples are fitted, with the end values pinned to the heel-strike (0 %) and toe-off
//!   postures so that stance and swing references meet.
//! * **swing** (toe-off → 100 %): thigh angle, θ⁺ = thigh(toe-off), θ⁻ = thigh(100 %), up to
//!   peak swing knee flexion (72 % in Winter's data, τ ≈ 0.73); from there the phase runs on
//!   the terminal clock ([`crate::terminal`], `from_tau` = τ at the knee peak): the swing
//!   samples up to 94 % are fitted, the early ones at the thigh's τ, the later ones at the
//!   clock's τ (linear in the stride percentage from the knee peak to 100 %). The curve
//!   starts at the toe-off posture and ends (τ = 1, zero slope) at the heel-strike posture
//!   of 0 %. With
//!   [`BuildOptions::terminal_clock`] off, only the samples up to the knee peak are fitted and
//!   the curve reaches the heel-strike posture when the thigh reaches its heel-strike angle
//!   (~80 % of the stride): the later samples cannot be resolved by any thigh-only τ (the
//!   thigh peaks and turns back while the knee still extends), the knee leads the data by up
//!   to ~50° in terminal swing (`replay_max_abs`), and in simulation it hit its extension
//!   stop at the end of every swing. With 2 % sampling and no clock, swing allows degree
//!   ≤ 8 (8 interpolates); the clock fits every swing sample.

use crate::data::{CsvError, GaitData, parse_gait_csv};
use crate::fit::{Endpoint, FitError, fit_bezier, fit_errors};
use crate::phase::{PhaseKind, PhaseSetupError, PhaseVariable};
use crate::reference::{Domain, DomainReference, GaitReference, Joint, Output, ReferenceError};
use crate::terminal::TerminalClock;
use stance_limits::{Limit, check};
use thiserror::Error;

/// How to build references from gait data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BuildOptions {
    /// Bézier degree of the stance curves (3..=12).
    pub degree: usize,
    /// Bézier degree of the swing curves (3..=12); `None`: [`Self::degree`] without the
    /// terminal clock, 10 with it (its samples crowd into the thigh part, 12 % of the stride
    /// in τ 0–0.73, and thin out on the clock, 28 % in 0.27: degree 7 missed Winter's knee
    /// by up to 7°, degree 10 by 1.8°).
    pub swing_degree: Option<usize>,
    /// Stride percentage of toe-off (%); a sample must lie exactly there.
    pub toe_off_percent: f64,
    /// Thigh length L_t of the stance phase variable (m).
    pub thigh_length: f64,
    /// Shank length L_s of the stance phase variable (m).
    pub shank_length: f64,
    /// Thigh pitch = data hip angle + this (rad); `None`: the foot-flat offset (see the
    /// module header).
    pub thigh_offset: Option<f64>,
    /// Terminal swing on a clock from the knee's peak ([`crate::terminal`]); `false` (the
    /// default): the thigh-only swing phase to the end (the reference extends the knee by
    /// ~80 % of the stride; the controller's swing landing, `stance_control::swing_landing`,
    /// spreads that over the time left before heel strike; the clock makes the walk less
    /// robust, see [`crate::terminal`]).
    pub terminal_clock: bool,
}

/// A fit option outside what [`BuildOptions::check`] allows: field names and units are those
/// of a run file's `[gait]` section (`thigh_offset_deg` in degrees), so that the config loader
/// reports the breach at the field's line.
pub use stance_limits::LimitError as FitOptionError;

/// `degree`, `swing_degree`: the Bézier degrees a fit may have.
pub const DEGREE: Limit = Limit::closed(3.0, crate::bezier::MAX_DEGREE as f64, "");
/// `toe_off_percent`.
pub const TOE_OFF_PERCENT: Limit = Limit::closed(1.0, 99.0, "% of the stride");
/// `thigh_length`, `shank_length`.
pub const SEGMENT_LENGTH: Limit = Limit::closed(0.05, 1.0, "m");
/// `thigh_offset_deg` (stored in radians, compared there: see [`BuildOptions::check`]).
pub const THIGH_OFFSET_DEG: Limit = Limit::closed(-30.0, 30.0, "degrees");

impl BuildOptions {
    /// Every option within what a fit can use, the one rule set for a run file's `[gait]` and
    /// for options built in code ([`build_from_gait_data`] checks them first).
    pub fn check(&self) -> Result<(), FitOptionError> {
        check("degree", DEGREE, self.degree as f64)?;
        if let Some(d) = self.swing_degree {
            check("swing_degree", DEGREE, d as f64)?;
        }
        check("toe_off_percent", TOE_OFF_PERCENT, self.toe_off_percent)?;
        check("thigh_length", SEGMENT_LENGTH, self.thigh_length)?;
        check("shank_length", SEGMENT_LENGTH, self.shank_length)?;
        // ±30°, compared in radians (what is stored) so that a file's 30 is not refused by the
        // round trip through radians; reported in degrees.
        if let Some(c) = self.thigh_offset
            && !(c.is_finite() && c.abs() <= THIGH_OFFSET_DEG.hi.to_radians())
        {
            return Err(FitOptionError {
                field: "thigh_offset_deg",
                value: c.to_degrees(),
                limit: THIGH_OFFSET_DEG,
            });
        }
        Ok(())
    }
}

/// The swing degree with the terminal clock unless one is given.
pub const CLOCK_SWING_DEGREE: usize = 10;

/// With the terminal clock, swing samples after this stride percentage are not fitted:
/// Winter's stride does not close (knee 2.2° at 100 % against 4.0° at 0 %, 0.5° at 98 %),
/// and those samples pulled the curve 0.7° under the heel-strike posture it ends at, so the
/// simulated knee touched its extension stop just before every heel strike.
pub const TERMINAL_FIT_END_PERCENT: f64 = 94.0;

/// Stride percentages over which the foot of level walking is flat on the ground (Winter:
/// foot flat from ~8 % to heel-off at ~40 %; the window leaves the edges out).
pub const FOOT_FLAT_PERCENT: (f64, f64) = (12.0, 40.0);

impl Default for BuildOptions {
    /// Degree 7, toe-off at 60 %, Winter's segment lengths for a 1.70 m user
    /// (thigh 0.245 H, shank 0.246 H), the foot-flat thigh offset.
    fn default() -> Self {
        Self {
            degree: 7,
            swing_degree: None,
            toe_off_percent: 60.0,
            thigh_length: 0.4165,
            shank_length: 0.4182,
            thigh_offset: None,
            terminal_clock: false,
        }
    }
}

/// Fit quality of one output of one domain (errors in rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutputFit {
    /// The domain.
    pub domain: Domain,
    /// The output.
    pub joint: Joint,
    /// Samples used in the fit.
    pub samples: usize,
    /// RMS error over the fitted samples (rad).
    pub rms: f64,
    /// Max |error| over the fitted samples (rad).
    pub max_abs: f64,
    /// Max |h(τ(q_i)) − y_i| over every sample of the domain, with τ saturated (rad).
    pub replay_max_abs: f64,
}

/// Fit quality of every output.
#[derive(Debug, Clone, PartialEq)]
pub struct FitReport {
    /// One entry per (domain, output), stance first.
    pub outputs: Vec<OutputFit>,
    /// The thigh offset c used (rad): pitch = data hip + c.
    pub thigh_offset: f64,
}

impl FitReport {
    /// The entry of one output.
    pub fn get(&self, domain: Domain, joint: Joint) -> Option<&OutputFit> {
        self.outputs
            .iter()
            .find(|o| o.domain == domain && o.joint == joint)
    }
}

/// Why references could not be built from the data.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BuildError {
    /// The CSV could not be read.
    #[error(transparent)]
    Csv(#[from] CsvError),
    /// A required stride percentage has no sample.
    #[error(
        "gait data has no sample at {percent} % ({what}); samples must include 0 %, the toe-off percentage and 100 %"
    )]
    MissingSample {
        /// The percentage looked for.
        percent: f64,
        /// What it is.
        what: &'static str,
    },
    /// The phase variable does not increase over the domain's data.
    #[error(
        "{domain} phase variable is not monotonic in the gait data at {percent} % of the stride"
    )]
    NotMonotonic {
        /// The domain.
        domain: Domain,
        /// Where it failed (%).
        percent: f64,
    },
    /// The phase variable parameters were rejected.
    #[error("{domain} phase variable: {source}")]
    Phase {
        /// The domain.
        domain: Domain,
        /// Why.
        source: PhaseSetupError,
    },
    /// A fit failed.
    #[error("fitting {domain} {}: {source}", joint.name())]
    Fit {
        /// The domain.
        domain: Domain,
        /// The output.
        joint: Joint,
        /// Why.
        source: FitError,
    },
    /// The domain reference was rejected.
    #[error(transparent)]
    Reference(#[from] ReferenceError),
    /// The terminal clock needs the swing knee's peak strictly inside the swing.
    #[error(
        "terminal_clock needs the swing knee's peak flexion strictly between toe-off and the next heel strike; the data's is at {percent} % of the stride"
    )]
    NoTerminalSwing {
        /// Where the peak is (%).
        percent: f64,
    },
    /// A fit option outside what [`BuildOptions::check`] allows.
    #[error("gait.{0}")]
    Option(#[from] FitOptionError),
}

/// Builds stance and swing references from the gait CSV text (see [`crate::data`]).
pub fn build_from_gait_csv(
    text: &str,
    opts: &BuildOptions,
) -> Result<(GaitReference, FitReport), BuildError> {
    build_from_gait_data(&parse_gait_csv(text)?, opts)
}

/// Builds stance and swing references from parsed gait data.
pub fn build_from_gait_data(
    data: &GaitData,
    opts: &BuildOptions,
) -> Result<(GaitReference, FitReport), BuildError> {
    opts.check()?;
    let find = |percent: f64, what| {
        data.percent
            .iter()
            .position(|p| (p - percent).abs() < 1e-9)
            .ok_or(BuildError::MissingSample { percent, what })
    };
    let i_hs = find(0.0, "heel strike")?;
    let i_to = find(opts.toe_off_percent, "toe-off")?;
    let i_end = find(100.0, "next heel strike")?;
    let offset = match opts.thigh_offset {
        Some(c) => c,
        None => foot_flat_offset(data)?,
    };
    let pitch = |i: usize| data.hip[i] + offset;
    let q = |i: usize| [0.0, 0.0, pitch(i), data.knee[i], data.ankle[i]];
    let joint_data = |j: Joint| match j {
        Joint::Knee => &data.knee,
        Joint::Ankle => &data.ankle,
    };
    let mut report = FitReport {
        outputs: vec![],
        thigh_offset: offset,
    };

    // Stance: hip over ankle, every sample 0 % ..= toe-off.
    let kind = PhaseKind::HipOverAnkle {
        thigh_length: opts.thigh_length,
        shank_length: opts.shank_length,
    };
    let theta = |i: usize| -> f64 {
        let (p, k) = (pitch(i), data.knee[i]);
        -opts.thigh_length * p.sin() - opts.shank_length * (p - k).sin()
    };
    let stance_phase =
        PhaseVariable::new(kind, theta(i_hs), theta(i_to)).map_err(|source| BuildError::Phase {
            domain: Domain::Stance,
            source,
        })?;
    let stance_idx: Vec<usize> = (i_hs..=i_to).collect();
    let stance_tau = taus(&stance_phase, &stance_idx, q, data, Domain::Stance)?;
    strictly_increasing(&stance_tau, &stance_idx, data, Domain::Stance)?;
    let mut stance_out = vec![];
    for joint in [Joint::Knee, Joint::Ankle] {
        let y = joint_data(joint);
        let ys: Vec<f64> = stance_idx.iter().map(|&i| y[i]).collect();
        let start = Endpoint::Value(y[i_hs]);
        let end = Endpoint::Value(y[i_to]);
        let fit = fit_bezier(&stance_tau, &ys, opts.degree, start, end).map_err(|source| {
            BuildError::Fit {
                domain: Domain::Stance,
                joint,
                source,
            }
        })?;
        report.outputs.push(OutputFit {
            domain: Domain::Stance,
            joint,
            samples: ys.len(),
            rms: fit.rms,
            max_abs: fit.max_abs,
            replay_max_abs: fit_errors(&fit.curve, &stance_tau, &ys).1,
        });
        stance_out.push(Output {
            joint,
            curve: fit.curve,
        });
    }

    // Swing: thigh angle, toe-off → thigh at the next heel strike.
    let swing_phase = PhaseVariable::new(PhaseKind::ThighAngle, pitch(i_to), pitch(i_end))
        .map_err(|source| BuildError::Phase {
            domain: Domain::Swing,
            source,
        })?;
    let swing_idx: Vec<usize> = (i_to..=i_end).collect();
    let swing_tau = taus(&swing_phase, &swing_idx, q, data, Domain::Swing)?;
    // Over the whole swing τ must never go back (it may saturate at 1).
    if let Some(w) = swing_tau.windows(2).position(|w| w[1] < w[0]) {
        return Err(BuildError::NotMonotonic {
            domain: Domain::Swing,
            percent: data.percent[swing_idx[w + 1]],
        });
    }
    // Toe-off up to peak knee flexion in swing: at the thigh's τ. Later samples: with the
    // terminal clock, at the clock's τ (linear in the stride percentage from the knee peak
    // to 100 %); without it they are not fitted (the thigh peaks and turns back while the
    // knee extends, so no thigh-only τ resolves them; their deviation is the replay error).
    let i_pk = (0..swing_idx.len())
        .max_by(|&a, &b| data.knee[swing_idx[a]].total_cmp(&data.knee[swing_idx[b]]))
        .unwrap_or(0);
    strictly_increasing(
        &swing_tau[..=i_pk],
        &swing_idx[..=i_pk],
        data,
        Domain::Swing,
    )?;
    if let Some(k) = swing_tau[..=i_pk].iter().position(|&t| t >= 1.0) {
        return Err(BuildError::NotMonotonic {
            domain: Domain::Swing,
            percent: data.percent[swing_idx[k]],
        });
    }
    let s_pk = data.percent[swing_idx[i_pk]];
    let tau_pk = swing_tau[i_pk];
    let terminal = match opts.terminal_clock {
        false => None,
        true if i_pk > 0 && i_pk + 1 < swing_idx.len() => Some(
            TerminalClock::new(tau_pk)
                .map_err(|_| BuildError::NoTerminalSwing { percent: s_pk })?,
        ),
        true => return Err(BuildError::NoTerminalSwing { percent: s_pk }),
    };
    // τ of every swing sample as the controller will see it along the data.
    let replay_tau: Vec<f64> = match terminal {
        Some(_) => swing_idx
            .iter()
            .enumerate()
            .map(|(k, &i)| {
                if k <= i_pk {
                    swing_tau[k]
                } else {
                    tau_pk + (1.0 - tau_pk) * (data.percent[i] - s_pk) / (100.0 - s_pk)
                }
            })
            .collect(),
        None => swing_tau.clone(),
    };
    let fit_idx = match terminal {
        Some(_) => {
            let n = swing_idx
                .iter()
                .take_while(|&&i| data.percent[i] <= TERMINAL_FIT_END_PERCENT)
                .count();
            &swing_idx[..n.max(i_pk + 1)]
        }
        None => &swing_idx[..=i_pk],
    };
    let fit_tau = &replay_tau[..fit_idx.len()];
    let mut swing_out = vec![];
    for joint in [Joint::Knee, Joint::Ankle] {
        let y = joint_data(joint);
        let ys: Vec<f64> = fit_idx.iter().map(|&i| y[i]).collect();
        // With the clock's higher degree the start needs its slope too: free, it came out at
        // 45 times the data's (the first samples' difference in τ), a desired knee rate of
        // ~200 rad/s at toe-off.
        let start = match terminal {
            Some(_) => Endpoint::ValueSlope(y[i_to], (ys[1] - ys[0]) / (fit_tau[1] - fit_tau[0])),
            None => Endpoint::Value(y[i_to]),
        };
        let end = Endpoint::ValueSlope(y[i_hs], 0.0);
        let degree = opts.swing_degree.unwrap_or(match terminal {
            Some(_) => CLOCK_SWING_DEGREE,
            None => opts.degree,
        });
        let fit =
            fit_bezier(fit_tau, &ys, degree, start, end).map_err(|source| BuildError::Fit {
                domain: Domain::Swing,
                joint,
                source,
            })?;
        let all_y: Vec<f64> = swing_idx.iter().map(|&i| y[i]).collect();
        report.outputs.push(OutputFit {
            domain: Domain::Swing,
            joint,
            samples: ys.len(),
            rms: fit.rms,
            max_abs: fit.max_abs,
            replay_max_abs: fit_errors(&fit.curve, &replay_tau, &all_y).1,
        });
        swing_out.push(Output {
            joint,
            curve: fit.curve,
        });
    }

    let full = (0.0, 1.0);
    let swing = DomainReference::new(Domain::Swing, swing_phase, full, swing_out)?;
    let reference = GaitReference {
        stance: DomainReference::new(Domain::Stance, stance_phase, full, stance_out)?,
        swing: match terminal {
            Some(clock) => swing.with_terminal_clock(clock)?,
            None => swing,
        },
    };
    Ok((reference, report))
}

/// The thigh offset c (rad) that makes the foot's angle to the ground, hip + c − knee + ankle,
/// zero on average over the samples in [`FOOT_FLAT_PERCENT`].
pub fn foot_flat_offset(data: &GaitData) -> Result<f64, BuildError> {
    let (lo, hi) = FOOT_FLAT_PERCENT;
    let (mut sum, mut n) = (0.0, 0usize);
    for i in 0..data.percent.len() {
        if data.percent[i] >= lo && data.percent[i] <= hi {
            sum += data.hip[i] - data.knee[i] + data.ankle[i];
            n += 1;
        }
    }
    if n == 0 {
        return Err(BuildError::MissingSample {
            percent: lo,
            what: "foot flat (needed for the thigh offset; set it explicitly otherwise)",
        });
    }
    Ok(-sum / n as f64)
}

/// Saturated τ of the phase variable at the given samples.
fn taus(
    phase: &PhaseVariable,
    idx: &[usize],
    q: impl Fn(usize) -> [f64; 5],
    data: &GaitData,
    domain: Domain,
) -> Result<Vec<f64>, BuildError> {
    idx.iter()
        .map(|&i| {
            phase
                .evaluate(&q(i), &[0.0; 5])
                .map(|p| p.tau)
                .map_err(|_| BuildError::NotMonotonic {
                    domain,
                    percent: data.percent[i],
                })
        })
        .collect()
}

fn strictly_increasing(
    tau: &[f64],
    idx: &[usize],
    data: &GaitData,
    domain: Domain,
) -> Result<(), BuildError> {
    match tau.windows(2).position(|w| w[1] <= w[0]) {
        Some(w) => Err(BuildError::NotMonotonic {
            domain,
            percent: data.percent[idx[w + 1]],
        }),
        None => Ok(()),
    }
}
