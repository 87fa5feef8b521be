//! Configuration of the fusion step and the force estimators: plain structs with defaults
//! and `validate()` functions (the caller maps them from TOML).

use stance_gait::PhaseVariable;
use stance_msgs::{INSOLE_CELLS, N_JOINTS};

use crate::residual::MAX_WINDOW;

/// A configuration value outside what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// A field holds a value outside its allowed range.
    #[error("estimation config field `{field}` = {value} is not allowed: {allowed}")]
    OutOfRange {
        /// Dotted field name.
        field: &'static str,
        /// The offending value.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
}

/// Checks `lo < value < hi` (open bounds; ±∞ allowed as bounds) and finiteness.
pub(crate) fn check(
    field: &'static str,
    value: f64,
    ok: impl Fn(f64) -> bool,
    allowed: &'static str,
) -> Result<(), ConfigError> {
    if value.is_finite() && ok(value) {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange {
            field,
            value,
            allowed,
        })
    }
}

/// Residual-dynamics estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResidualConfig {
    /// N of the moving average (1 = no averaging; 1 in simulation, ~10 on hardware).
    pub window: usize,
    /// How the window's N single estimates make F̂.
    pub fit: WindowFit,
    /// Longest accepted t_k − t_k−1 (s); a longer gap restarts the history.
    pub max_dt: f64,
    /// Shortest accepted t_k − t_k−1 (s, > 0, < `max_dt`): closer stamps are not two cycles
    /// of the loop (a repeated, forged or broken stamp), and differencing velocities over
    /// them would make F̂ as large as the noise over dt. Rejected, the previous sample kept.
    pub min_dt: f64,
    /// Cut-off (Hz) of the first-order low-pass applied to the model side
    /// B τ + J_cᵀλ − H before it is subtracted, `None` for none. Set it to the cut-off of
    /// the velocity filter the state went through: the differenced velocities then lag as
    /// much as the forces they are compared with, instead of the torque of cycle k−1 being
    /// compared with the acceleration of a few cycles earlier.
    pub applied_cutoff_hz: Option<f64>,
}

impl Default for ResidualConfig {
    /// N = 1, gaps above 20 ms (20 missed 1 kHz cycles) restart, stamps closer than
    /// 0.25 ms (a quarter of the 1 kHz cycle) are refused, no model-side filter.
    fn default() -> Self {
        Self {
            window: 1,
            fit: WindowFit::Mean,
            max_dt: 0.02,
            min_dt: 0.000_25,
            applied_cutoff_hz: None,
        }
    }
}

/// How the residual estimator combines the single estimates of its window.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WindowFit {
    /// Their mean (the study's eq. 7.3): F̂ lags (N − 1)/2 cycles behind the newest one,
    /// 4.5 ms at N = 10.
    #[default]
    Mean,
    /// The least-noise weights over the N that follow a ramp without lag and cancel an
    /// alternation from one cycle to the next (what N = 2's mean is shipped for); for an even
    /// N, a line through the means of pairs, at the newest estimate's time. White-noise gain
    /// Σw² 0.35 at N = 10 (the mean's 0.10, N = 2's 0.50); the gain |H| peaks at 1.29 near
    /// 58 Hz (N = 10), so content in that band is amplified. N ≥ 3; while the window fills
    /// (after a start, a reset or a gap), the same weights over what it holds from 3
    /// estimates on, the mean below.
    Ramp,
}

impl WindowFit {
    /// Every fit, in the order the configuration lists them.
    pub const ALL: [WindowFit; 2] = [WindowFit::Mean, WindowFit::Ramp];

    /// The name `[force] fit` takes.
    pub const fn name(self) -> &'static str {
        match self {
            WindowFit::Mean => "mean",
            WindowFit::Ramp => "ramp",
        }
    }
}

impl ResidualConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.window == 0 || self.window > MAX_WINDOW {
            return Err(ConfigError::OutOfRange {
                field: "residual.window",
                value: self.window as f64,
                allowed: "an integer from 1 to 64",
            });
        }
        if self.fit == WindowFit::Ramp && self.window < 3 {
            return Err(ConfigError::OutOfRange {
                field: "residual.window",
                value: self.window as f64,
                allowed: "an integer from 3 to 64 with the ramp fit (it has three conditions to meet)",
            });
        }
        check(
            "residual.max_dt",
            self.max_dt,
            |v| v > 0.0,
            "a positive time in s",
        )?;
        check(
            "residual.min_dt",
            self.min_dt,
            |v| v > 0.0 && v < self.max_dt,
            "a positive time in s below max_dt",
        )?;
        match self.applied_cutoff_hz {
            Some(hz) => check(
                "residual.applied_cutoff_hz",
                hz,
                |v| v > 0.0,
                "a positive frequency in Hz",
            ),
            None => Ok(()),
        }
    }
}

/// Joint angle and velocity processing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointConfig {
    /// Cut-off of the first-order low-pass on joint velocities (Hz); 0: no filter.
    pub velocity_cutoff_hz: f64,
    /// Use the drives' velocity when its bit is valid; else differentiate the position.
    pub use_drive_velocity: bool,
    /// Accepted joint angle range, knee and ankle: (min, max) in rad. Outside → invalid.
    pub position_range: [(f64, f64); N_JOINTS],
    /// Largest accepted |velocity| (rad/s). Above → invalid.
    pub max_velocity: f64,
    /// The window over which the angle must move by the drive velocity's integral (s,
    /// ≤ 0.06; 0: no check).
    pub agreement_window_s: f64,
    /// How far they may differ over the window (rad, > 0).
    pub agreement_tolerance: f64,
}

impl Default for JointConfig {
    /// 100 Hz cut-off: the drives' own velocity is used, and the lag of a lower cut-off
    /// (1.6 ms here, 6.4 ms at 25 Hz) puts the swing PD's damping out of phase with the light
    /// foot (its ~30 Hz mode rang at every heel strike at 25 Hz); differentiating 14-bit
    /// encoders instead would want ~25 Hz, set it so on such hardware. Ranges are the URDF
    /// limits widened by 0.2 rad: knee [−0.2, 2.29], ankle [−0.72, 0.55]; 20 rad/s (twice
    /// the knee speed limit). Encoder and velocity agree within 0.02 rad over 20 ms: a
    /// stuck encoder is caught in 20 ms once the joint moves at 1 rad/s or faster; a drive
    /// velocity lagging 2 ms behind a 5 rad/s change errs by 0.01 rad.
    fn default() -> Self {
        Self {
            velocity_cutoff_hz: 100.0,
            use_drive_velocity: true,
            position_range: [(-0.2, 2.2944), (-0.7236, 0.5491)],
            max_velocity: 20.0,
            agreement_window_s: 0.02,
            agreement_tolerance: 0.02,
        }
    }
}

/// The planar thigh-orientation filter (complementary / Mahony with bias estimation),
/// corrected by the flat-foot inverse kinematics of the joint encoders in stance and by the
/// accelerometer only while no flat foot has been seen for a while.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PitchConfig {
    /// Proportional gain on the accelerometer tilt error (1/s): the cross-over frequency
    /// (rad/s) between gyro and accelerometer.
    pub kp: f64,
    /// Integral gain on the tilt error driving the gyro-bias estimate (1/s²).
    pub ki: f64,
    /// Proportional gain on the flat-foot pitch error (1/s).
    pub ik_kp: f64,
    /// Integral gain on the flat-foot pitch error, driving the bias estimate (1/s²).
    pub ik_ki: f64,
    /// In stance the foot is flat while its angular rate (gyro pitch rate and the joint
    /// rates) stays below this (rad/s) …
    pub flat_rate: f64,
    /// … for at least this long (s).
    pub flat_min_s: f64,
    /// The accelerometer corrects only when no flat foot was seen for this long (s): while
    /// walking, the hip's accelerations would tilt the gravity estimate.
    pub accel_after_s: f64,
    /// The accelerometer corrects only while | ‖f‖ − g | ≤ `accel_tolerance` · g (unitless):
    /// during heel strike and fast swing the specific force is not gravity.
    pub accel_tolerance: f64,
    /// Gravity magnitude (m/s²).
    pub gravity: f64,
    /// Bound on |bias| (rad/s): the estimate is clamped to it.
    pub max_bias: f64,
    /// Largest accepted |gyro| (rad/s) and ‖accel‖ (in units of g); above → invalid.
    pub max_rate: f64,
    /// Largest accepted ‖accel‖ (m/s²).
    pub max_accel: f64,
    /// The sole's tilt estimate from gravity over a stride ([`crate::level`]): the share of
    /// a stride's mean pitch error taken into the tilt per stride (0 = off, ≤ 1).
    pub level_gain: f64,
    /// Bound on |tilt| (rad).
    pub level_max: f64,
    /// A stride whose mean pitch error is larger than this (rad) is not used.
    pub level_max_step: f64,
    /// Stride lengths used (s): (shortest, longest).
    pub level_stride_s: (f64, f64),
}

impl Default for PitchConfig {
    /// kp = 2 /s (0.32 Hz cross-over: the gyro carries the stride-frequency motion, the
    /// accelerometer the drift), ki = 0.5 /s² (error poles at the roots of s² + kp s + ki,
    /// −0.29 and −1.71 /s: real, slowest time constant 3.4 s; ki ≤ kp²/4 = 1 keeps them
    /// real), 15 % gate, g = 9.81, 0.2 rad/s bias bound, 35 rad/s (≈ 2000 °/s gyro range),
    /// 160 m/s² (16 g). Flat foot: ik_kp = 10 /s, ik_ki = 1 /s² (poles −0.1 and −9.9 /s: the
    /// pitch settles within ~0.1 s of foot flat; the bias over ~10 s, so that a foot that is
    /// not quite level on soft ground — tilted by its sinkage — does not pass for gyro bias
    /// and drift the swing that follows), flat below 0.3 rad/s for 10 ms (heel and toe
    /// rockers turn the foot at 2–5 rad/s), the accelerometer after 2 s without a flat foot.
    /// Sole tilt: half of each stride's mean error (settles in ~5 strides, averages the
    /// stride-to-stride noise of ~1 mrad), within ±0.1 rad (5.7°: soft ground and a gentle
    /// slope), strides of 0.4–3 s whose mean error is under 0.1 rad.
    fn default() -> Self {
        Self {
            kp: 2.0,
            ki: 0.5,
            ik_kp: 10.0,
            ik_ki: 1.0,
            flat_rate: 0.3,
            flat_min_s: 0.01,
            accel_after_s: 2.0,
            accel_tolerance: 0.15,
            gravity: 9.81,
            max_bias: 0.2,
            max_rate: 35.0,
            max_accel: 160.0,
            level_gain: 0.5,
            level_max: 0.1,
            level_max_step: 0.1,
            level_stride_s: (0.4, 3.0),
        }
    }
}

/// Stance / swing detection from the contact load.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DomainConfig {
    /// Load above which swing becomes stance (N).
    pub stance_on: f64,
    /// Load below which stance becomes swing (N); must be below `stance_on`.
    pub swing_off: f64,
    /// Minimum time in a domain before it may switch (s). Also how soon after a loss of
    /// contact sensing past `invalid_hold` the first valid load resumes the interrupted
    /// domain (instead of being confirmed afresh from `Unknown`).
    pub min_dwell: f64,
    /// How long a load that jumped from below `swing_off` to above `stance_on` in one
    /// sample (or came after `Unknown`) must stay above before it counts as stance (s); a
    /// shorter spike in swing is a flicker, counted and ignored.
    pub stance_confirm: f64,
    /// How long a load that jumped from above `stance_on` to below `swing_off` in one
    /// sample (or came after `Unknown`) must stay below before it counts as swing (s); a
    /// shorter drop (one zero sample of a loaded leg) is a flicker, counted and ignored. A
    /// load that comes down through the band is swing at once.
    pub swing_confirm: f64,
    /// How long the domain is held through invalid contact sensing (s) before it becomes
    /// `Unknown` (and the controller sends its safe command). One lost sample of the insole
    /// and the load cell in late stance made `Unknown`, then a stance started afresh from the
    /// load band: 40 ms of safe damping at toe-off and 12 true heel strikes for 9 in the
    /// simulated walk (PD, seed 1, 2026-12-25). No crossing is taken on an invalid sample.
    pub invalid_hold: f64,
}

impl Default for DomainConfig {
    /// On at 60 N, off at 30 N (≈ 10 % and 5 % of a 62 kg body weight), 80 ms dwell
    /// (shorter than the ~0.4 s swing and ~0.6 s stance of level walking). A jump across
    /// the band is stance after 4 ms above 60 N (a late stance costs little) and swing after
    /// 10 ms below 30 N (a false swing flexes a loaded knee at the torque limit). Invalid
    /// contact sensing is held over for 5 ms (a few lost frames); a longer loss is `Unknown`.
    fn default() -> Self {
        Self {
            stance_on: 60.0,
            swing_off: 30.0,
            min_dwell: 0.08,
            stance_confirm: 0.004,
            swing_confirm: 0.01,
            invalid_hold: 0.005,
        }
    }
}

/// The insole: cell geometry, ground reaction, terrain cue.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InsoleConfig {
    /// Cell centres along the foot, in the foot frame relative to the ankle axis (m,
    /// heel negative, toe positive), heel (0) to toe (last).
    pub cell_x: [f64; INSOLE_CELLS],
    /// Depth of the sole below the ankle axis (m, positive).
    pub sole_depth: f64,
    /// A cell carrying more than this is in contact (N).
    pub cell_contact: f64,
    /// Largest accepted cell or total force (N).
    pub max_force: f64,
    /// Loading rate (N/s) over the first `loading_window` s of stance above which the
    /// terrain cue says firm ground; below it, compliant.
    pub firm_loading_rate: f64,
    /// Time after heel strike over which the loading rate is measured (s).
    pub loading_window: f64,
}

impl Default for InsoleConfig {
    /// Eight cells evenly from the heel (−0.0646 m) to the toe (+0.1938 m) of the shipped
    /// foot, sole 0.0663 m below the ankle; 5 N contact; 3000 N (≈ 5 body weights);
    /// firm above 8000 N/s over the first 50 ms (≈ 1 body weight in 75 ms).
    fn default() -> Self {
        let heel = -0.0646;
        let toe = 0.1938;
        let step = (toe - heel) / (INSOLE_CELLS as f64 - 1.0);
        Self {
            cell_x: core::array::from_fn(|i| heel + step * i as f64),
            sole_depth: 0.0663,
            cell_contact: 5.0,
            max_force: 3000.0,
            firm_loading_rate: 8000.0,
            loading_window: 0.05,
        }
    }
}

/// Base position by stance-foot kinematics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseConfig {
    /// Height of the ground under the stance foot (m).
    pub ground_height: f64,
    /// Time constant of the low-pass on the stance hip velocity that is carried through
    /// swing (s).
    pub swing_velocity_tau: f64,
}

impl Default for BaseConfig {
    /// Level ground at z = 0; 0.1 s.
    fn default() -> Self {
        Self {
            ground_height: 0.0,
            swing_velocity_tau: 0.1,
        }
    }
}

/// Everything the fusion step needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FusionConfig {
    /// Joint angles and rates.
    pub joints: JointConfig,
    /// Thigh pitch filter.
    pub pitch: PitchConfig,
    /// Domain detection.
    pub domain: DomainConfig,
    /// Insole.
    pub insole: InsoleConfig,
    /// Base position.
    pub base: BaseConfig,
    /// Longest accepted t_k − t_k−1 (s): a longer gap resets the filters.
    pub max_dt: f64,
    /// Phase variable of stance (usually the gait reference's).
    pub stance_phase: PhaseVariable,
    /// Phase variable of swing.
    pub swing_phase: PhaseVariable,
}

impl FusionConfig {
    /// Defaults for everything but the phase variables, which come from the gait
    /// reference the controller tracks.
    pub fn new(stance_phase: PhaseVariable, swing_phase: PhaseVariable) -> Self {
        Self {
            joints: JointConfig::default(),
            pitch: PitchConfig::default(),
            domain: DomainConfig::default(),
            insole: InsoleConfig::default(),
            base: BaseConfig::default(),
            max_dt: 0.02,
            stance_phase,
            swing_phase,
        }
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let pos = |v: f64| v > 0.0;
        let j = &self.joints;
        check(
            "joints.velocity_cutoff_hz",
            j.velocity_cutoff_hz,
            |v| v >= 0.0,
            "a frequency ≥ 0 in Hz (0: no filter)",
        )?;
        check(
            "joints.max_velocity",
            j.max_velocity,
            pos,
            "a positive rate in rad/s",
        )?;
        check(
            "joints.agreement_window_s",
            j.agreement_window_s,
            |v| (0.0..=0.06).contains(&v),
            "a window of 0 to 0.06 s (0: no check)",
        )?;
        check(
            "joints.agreement_tolerance",
            j.agreement_tolerance,
            pos,
            "a positive angle in rad",
        )?;
        for (lo, hi) in j.position_range {
            check(
                "joints.position_range",
                hi - lo,
                pos,
                "finite (min, max) with min < max, in rad",
            )?;
        }
        let p = &self.pitch;
        check("pitch.kp", p.kp, pos, "a positive gain in 1/s")?;
        check("pitch.ki", p.ki, |v| v >= 0.0, "a gain ≥ 0 in 1/s²")?;
        check("pitch.ik_kp", p.ik_kp, pos, "a positive gain in 1/s")?;
        check("pitch.ik_ki", p.ik_ki, |v| v >= 0.0, "a gain ≥ 0 in 1/s²")?;
        check(
            "pitch.flat_rate",
            p.flat_rate,
            pos,
            "a positive rate in rad/s",
        )?;
        check(
            "pitch.flat_min_s",
            p.flat_min_s,
            |v| v >= 0.0,
            "a time ≥ 0 in s",
        )?;
        check(
            "pitch.accel_after_s",
            p.accel_after_s,
            |v| v >= 0.0,
            "a time ≥ 0 in s",
        )?;
        check(
            "pitch.accel_tolerance",
            p.accel_tolerance,
            |v| v > 0.0 && v < 1.0,
            "a fraction of g strictly between 0 and 1",
        )?;
        check(
            "pitch.gravity",
            p.gravity,
            pos,
            "a positive acceleration in m/s²",
        )?;
        check(
            "pitch.max_bias",
            p.max_bias,
            |v| v >= 0.0,
            "a rate ≥ 0 in rad/s",
        )?;
        check(
            "pitch.max_rate",
            p.max_rate,
            pos,
            "a positive rate in rad/s",
        )?;
        check(
            "pitch.max_accel",
            p.max_accel,
            |v| v > p.gravity,
            "an acceleration in m/s² above `pitch.gravity`",
        )?;
        check(
            "pitch.level_gain",
            p.level_gain,
            |v| (0.0..=1.0).contains(&v),
            "a share in [0, 1] (0: no sole-tilt estimate)",
        )?;
        check(
            "pitch.level_max",
            p.level_max,
            |v| (0.0..=0.5).contains(&v),
            "an angle in [0, 0.5] rad",
        )?;
        check(
            "pitch.level_max_step",
            p.level_max_step,
            |v| v > 0.0 && v <= 0.5,
            "an angle in (0, 0.5] rad",
        )?;
        let (lo, hi) = p.level_stride_s;
        check(
            "pitch.level_stride_s",
            lo,
            pos,
            "(shortest, longest) in s, 0 < shortest < longest",
        )?;
        check(
            "pitch.level_stride_s",
            hi - lo,
            pos,
            "(shortest, longest) in s, 0 < shortest < longest",
        )?;
        let d = &self.domain;
        check(
            "domain.swing_off",
            d.swing_off,
            |v| v >= 0.0,
            "a load ≥ 0 in N",
        )?;
        check(
            "domain.stance_on",
            d.stance_on,
            |v| v > d.swing_off,
            "a load in N above `domain.swing_off` (the hysteresis band)",
        )?;
        check(
            "domain.min_dwell",
            d.min_dwell,
            |v| v >= 0.0,
            "a time ≥ 0 in s",
        )?;
        check(
            "domain.stance_confirm",
            d.stance_confirm,
            |v| (0.0..=0.1).contains(&v),
            "a time from 0 to 0.1 s (longer would swallow a step)",
        )?;
        check(
            "domain.swing_confirm",
            d.swing_confirm,
            |v| (0.0..=0.1).contains(&v),
            "a time from 0 to 0.1 s (longer would swallow a step)",
        )?;
        check(
            "domain.invalid_hold",
            d.invalid_hold,
            |v| (0.0..=0.02).contains(&v),
            "a time from 0 to 0.02 s (longer runs a law on a domain no sensor has seen)",
        )?;
        let i = &self.insole;
        for w in i.cell_x.windows(2) {
            check(
                "insole.cell_x",
                w[1] - w[0],
                pos,
                "finite positions in m, strictly increasing heel to toe",
            )?;
        }
        check(
            "insole.sole_depth",
            i.sole_depth,
            |v| v >= 0.0,
            "a depth ≥ 0 in m",
        )?;
        check(
            "insole.cell_contact",
            i.cell_contact,
            |v| v >= 0.0,
            "a force ≥ 0 in N",
        )?;
        check(
            "insole.max_force",
            i.max_force,
            pos,
            "a positive force in N",
        )?;
        check(
            "insole.firm_loading_rate",
            i.firm_loading_rate,
            pos,
            "a positive rate in N/s",
        )?;
        check(
            "insole.loading_window",
            i.loading_window,
            pos,
            "a positive time in s",
        )?;
        check(
            "base.ground_height",
            self.base.ground_height,
            |_| true,
            "a finite height in m",
        )?;
        check(
            "base.swing_velocity_tau",
            self.base.swing_velocity_tau,
            pos,
            "a positive time constant in s",
        )?;
        check("max_dt", self.max_dt, pos, "a positive time in s")
    }
}
