//! `[fusion]`: the tunables of the fusion step (`stance_estimate::FusionConfig`). Every field
//! is optional and defaults to the estimate crate's `Default`; the whole is checked with
//! `FusionConfig::validate`, whose complaint is reported at the field that was written.
//! The phase variables are not configured here: they come from the gait reference
//! (`[gait]`), see [`FusionSettings::config`].
//!
//! ```toml
//! [fusion]
//! max_dt_s = 0.02                 # longest accepted sample gap (s) before filters restart
//! [fusion.joints]
//! velocity_cutoff_hz = 100.0
//! use_drive_velocity = true
//! knee_range = [-0.2, 2.2944]     # rad
//! ankle_range = [-0.7236, 0.5491] # rad
//! max_velocity = 20.0             # rad/s
//! agreement_window_s = 0.02       # the angle moves by ∫ drive velocity over this window (0: off)
//! agreement_tolerance = 0.02      # rad; else the joint is invalid (a stuck encoder)
//! [fusion.pitch]
//! kp = 2.0                       # accelerometer correction (only long after a flat foot)
//! ki = 0.5
//! ik_kp = 10.0                    # flat-foot kinematics correction, 1/s
//! ik_ki = 1.0                     # 1/s²
//! flat_rate = 0.3                 # rad/s: the foot turns slower than this when flat
//! flat_min_s = 0.01               # s
//! accel_after_s = 2.0             # s without a flat foot before the accelerometer corrects
//! accel_tolerance = 0.15
//! gravity = 9.81
//! max_bias = 0.2
//! max_rate = 35.0
//! max_accel = 160.0
//! level_gain = 0.5                # sole tilt from gravity over a stride: share per stride (0: off)
//! level_max = 0.1                 # rad
//! level_max_step = 0.1            # rad: a stride's mean error above this is not used
//! level_stride_s = [0.4, 3.0]     # s: stride lengths used
//! [fusion.domain]
//! stance_on = 60.0                # N
//! swing_off = 30.0                # N
//! min_dwell = 0.08                # s
//! stance_confirm = 0.004          # s: a load that jumped over the band stays above stance_on this long
//! swing_confirm = 0.01            # s: ... stays below swing_off this long (one zero sample is not toe-off)
//! invalid_hold = 0.005            # s: the domain held through invalid contact sensing, then unknown
//! [fusion.insole]
//! cell_x = [-0.0646, ..., 0.1938] # 8 cell centres, m, heel to toe
//! sole_depth = 0.0663
//! cell_contact = 5.0
//! max_force = 3000.0
//! firm_loading_rate = 8000.0
//! loading_window = 0.05
//! [fusion.base]
//! ground_height = 0.0
//! swing_velocity_tau = 0.1
//! ```

use serde::Deserialize;
use stance_estimate::{
    BaseConfig, DomainConfig, FusionConfig, InsoleConfig, JointConfig, PitchConfig,
};
use stance_gait::PhaseVariable;
use stance_msgs::INSOLE_CELLS;
use toml::Spanned;

use crate::ConfigError;
use crate::source::Source;
use crate::written::Written;

type Real = Option<Spanned<f64>>;

/// `[fusion]` as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawFusion {
    /// Longest accepted gap between samples (s).
    pub max_dt_s: Real,
    /// `[fusion.joints]`.
    #[serde(default)]
    pub joints: RawJoints,
    /// `[fusion.pitch]`.
    #[serde(default)]
    pub pitch: RawPitch,
    /// `[fusion.domain]`.
    #[serde(default)]
    pub domain: RawDomain,
    /// `[fusion.insole]`.
    #[serde(default)]
    pub insole: RawInsole,
    /// `[fusion.base]`.
    #[serde(default)]
    pub base: RawBase,
}

/// `[fusion.joints]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawJoints {
    /// Hz.
    pub velocity_cutoff_hz: Real,
    /// Use the drives' velocity when valid.
    pub use_drive_velocity: Option<bool>,
    /// [min, max] rad.
    pub knee_range: Option<Spanned<Vec<f64>>>,
    /// [min, max] rad.
    pub ankle_range: Option<Spanned<Vec<f64>>>,
    /// rad/s.
    pub max_velocity: Real,
    /// s.
    pub agreement_window_s: Real,
    /// rad.
    pub agreement_tolerance: Real,
}

/// `[fusion.pitch]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPitch {
    /// 1/s.
    pub kp: Real,
    /// 1/s².
    pub ki: Real,
    /// 1/s.
    pub ik_kp: Real,
    /// 1/s².
    pub ik_ki: Real,
    /// rad/s.
    pub flat_rate: Real,
    /// s.
    pub flat_min_s: Real,
    /// s.
    pub accel_after_s: Real,
    /// Fraction of g.
    pub accel_tolerance: Real,
    /// m/s².
    pub gravity: Real,
    /// rad/s.
    pub max_bias: Real,
    /// rad/s.
    pub max_rate: Real,
    /// m/s².
    pub max_accel: Real,
    /// Share of a stride's mean pitch error per stride.
    pub level_gain: Real,
    /// rad.
    pub level_max: Real,
    /// rad.
    pub level_max_step: Real,
    /// [shortest, longest], s.
    pub level_stride_s: Option<Spanned<Vec<f64>>>,
}

/// `[fusion.domain]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDomain {
    /// N.
    pub stance_on: Real,
    /// N.
    pub swing_off: Real,
    /// s.
    pub min_dwell: Real,
    /// s.
    pub stance_confirm: Real,
    /// s.
    pub swing_confirm: Real,
    /// s.
    pub invalid_hold: Real,
}

/// `[fusion.insole]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawInsole {
    /// Cell centres (m), heel to toe.
    pub cell_x: Option<Spanned<Vec<f64>>>,
    /// m.
    pub sole_depth: Real,
    /// N.
    pub cell_contact: Real,
    /// N.
    pub max_force: Real,
    /// N/s.
    pub firm_loading_rate: Real,
    /// s.
    pub loading_window: Real,
}

/// `[fusion.base]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawBase {
    /// m.
    pub ground_height: Real,
    /// s.
    pub swing_velocity_tau: Real,
}

/// `[fusion]`, validated: everything of `stance_estimate::FusionConfig` but the phase
/// variables.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FusionSettings {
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
    /// Longest accepted t_k − t_k−1 (s).
    pub max_dt: f64,
}

impl Default for FusionSettings {
    /// The estimate crate's defaults.
    fn default() -> Self {
        let d = FusionConfig::new(placeholder_phase(), placeholder_phase());
        Self {
            joints: d.joints,
            pitch: d.pitch,
            domain: d.domain,
            insole: d.insole,
            base: d.base,
            max_dt: d.max_dt,
        }
    }
}

impl FusionSettings {
    /// The fusion configuration with the gait reference's phase variables of stance and
    /// swing.
    pub fn config(&self, stance_phase: PhaseVariable, swing_phase: PhaseVariable) -> FusionConfig {
        FusionConfig {
            joints: self.joints,
            pitch: self.pitch,
            domain: self.domain,
            insole: self.insole,
            base: self.base,
            max_dt: self.max_dt,
            stance_phase,
            swing_phase,
        }
    }
}

/// A phase variable for validating the tunables (validation does not look at it).
fn placeholder_phase() -> PhaseVariable {
    match PhaseVariable::new(stance_gait::PhaseKind::ThighAngle, 0.0, 1.0) {
        Ok(p) => p,
        // θ 0 → 1 is finite and not degenerate: this arm is unreachable.
        Err(_) => unreachable!("a 0 → 1 thigh-angle phase variable is valid"),
    }
}

/// A `[min, max]` field (`field` in the file, `key` in the estimate crate's complaints).
fn pair(
    src: &Source<'_>,
    w: &mut Written,
    v: &Option<Spanned<Vec<f64>>>,
    (field, key, unit): (&str, &'static str, &str),
    default: (f64, f64),
) -> Result<(f64, f64), ConfigError> {
    let Some(v) = v else { return Ok(default) };
    match v.get_ref().as_slice() {
        [lo, hi] => {
            w.push(key, v.span(), format!("{:?}", v.get_ref()), Some(2));
            Ok((*lo, *hi))
        }
        other => Err(src.error_at(
            v.span(),
            field,
            format!("{other:?} is not allowed: expected 2 numbers [min, max] in {unit}"),
        )),
    }
}

pub(crate) fn validate_fusion(
    src: &Source<'_>,
    raw: Option<&RawFusion>,
) -> Result<FusionSettings, ConfigError> {
    let d = FusionSettings::default();
    let Some(raw) = raw else { return Ok(d) };
    // Keyed by the estimate crate's field names (its complaints name them).
    let mut w = Written::new("fusion");
    let j = &raw.joints;
    let joints = JointConfig {
        velocity_cutoff_hz: w.real(
            &j.velocity_cutoff_hz,
            "joints.velocity_cutoff_hz",
            d.joints.velocity_cutoff_hz,
        ),
        use_drive_velocity: j.use_drive_velocity.unwrap_or(d.joints.use_drive_velocity),
        position_range: [
            pair(
                src,
                &mut w,
                &j.knee_range,
                ("fusion.joints.knee_range", "joints.position_range", "rad"),
                d.joints.position_range[0],
            )?,
            pair(
                src,
                &mut w,
                &j.ankle_range,
                ("fusion.joints.ankle_range", "joints.position_range", "rad"),
                d.joints.position_range[1],
            )?,
        ],
        max_velocity: w.real(
            &j.max_velocity,
            "joints.max_velocity",
            d.joints.max_velocity,
        ),
        agreement_window_s: w.real(
            &j.agreement_window_s,
            "joints.agreement_window_s",
            d.joints.agreement_window_s,
        ),
        agreement_tolerance: w.real(
            &j.agreement_tolerance,
            "joints.agreement_tolerance",
            d.joints.agreement_tolerance,
        ),
    };
    let p = &raw.pitch;
    let dp = d.pitch;
    let pitch = PitchConfig {
        kp: w.real(&p.kp, "pitch.kp", dp.kp),
        ki: w.real(&p.ki, "pitch.ki", dp.ki),
        ik_kp: w.real(&p.ik_kp, "pitch.ik_kp", dp.ik_kp),
        ik_ki: w.real(&p.ik_ki, "pitch.ik_ki", dp.ik_ki),
        flat_rate: w.real(&p.flat_rate, "pitch.flat_rate", dp.flat_rate),
        flat_min_s: w.real(&p.flat_min_s, "pitch.flat_min_s", dp.flat_min_s),
        accel_after_s: w.real(&p.accel_after_s, "pitch.accel_after_s", dp.accel_after_s),
        accel_tolerance: w.real(
            &p.accel_tolerance,
            "pitch.accel_tolerance",
            dp.accel_tolerance,
        ),
        gravity: w.real(&p.gravity, "pitch.gravity", dp.gravity),
        max_bias: w.real(&p.max_bias, "pitch.max_bias", dp.max_bias),
        max_rate: w.real(&p.max_rate, "pitch.max_rate", dp.max_rate),
        max_accel: w.real(&p.max_accel, "pitch.max_accel", dp.max_accel),
        level_gain: w.real(&p.level_gain, "pitch.level_gain", dp.level_gain),
        level_max: w.real(&p.level_max, "pitch.level_max", dp.level_max),
        level_max_step: w.real(&p.level_max_step, "pitch.level_max_step", dp.level_max_step),
        level_stride_s: pair(
            src,
            &mut w,
            &p.level_stride_s,
            ("fusion.pitch.level_stride_s", "pitch.level_stride_s", "s"),
            dp.level_stride_s,
        )?,
    };
    let dm = &raw.domain;
    let domain = DomainConfig {
        stance_on: w.real(&dm.stance_on, "domain.stance_on", d.domain.stance_on),
        swing_off: w.real(&dm.swing_off, "domain.swing_off", d.domain.swing_off),
        min_dwell: w.real(&dm.min_dwell, "domain.min_dwell", d.domain.min_dwell),
        stance_confirm: w.real(
            &dm.stance_confirm,
            "domain.stance_confirm",
            d.domain.stance_confirm,
        ),
        swing_confirm: w.real(
            &dm.swing_confirm,
            "domain.swing_confirm",
            d.domain.swing_confirm,
        ),
        invalid_hold: w.real(
            &dm.invalid_hold,
            "domain.invalid_hold",
            d.domain.invalid_hold,
        ),
    };
    let i = &raw.insole;
    let di = d.insole;
    let cell_x = match &i.cell_x {
        Some(v) => match <[f64; INSOLE_CELLS]>::try_from(v.get_ref().as_slice()) {
            Ok(a) => {
                w.push(
                    "insole.cell_x",
                    v.span(),
                    format!("{:?}", v.get_ref()),
                    Some(INSOLE_CELLS),
                );
                a
            }
            Err(_) => {
                return Err(src.error_at(
                    v.span(),
                    "fusion.insole.cell_x",
                    format!(
                        "{} numbers are not allowed: expected {INSOLE_CELLS} cell centres in m, heel to toe",
                        v.get_ref().len()
                    ),
                ));
            }
        },
        None => di.cell_x,
    };
    let insole = InsoleConfig {
        cell_x,
        sole_depth: w.real(&i.sole_depth, "insole.sole_depth", di.sole_depth),
        cell_contact: w.real(&i.cell_contact, "insole.cell_contact", di.cell_contact),
        max_force: w.real(&i.max_force, "insole.max_force", di.max_force),
        firm_loading_rate: w.real(
            &i.firm_loading_rate,
            "insole.firm_loading_rate",
            di.firm_loading_rate,
        ),
        loading_window: w.real(
            &i.loading_window,
            "insole.loading_window",
            di.loading_window,
        ),
    };
    let b = &raw.base;
    let base = BaseConfig {
        ground_height: w.real(&b.ground_height, "base.ground_height", d.base.ground_height),
        swing_velocity_tau: w.real(
            &b.swing_velocity_tau,
            "base.swing_velocity_tau",
            d.base.swing_velocity_tau,
        ),
    };
    let settings = FusionSettings {
        joints,
        pitch,
        domain,
        insole,
        base,
        max_dt: w.real(&raw.max_dt_s, "max_dt", d.max_dt),
    };
    let stance_estimate::ConfigError::OutOfRange {
        field,
        value,
        allowed,
    } = match settings
        .config(placeholder_phase(), placeholder_phase())
        .validate()
    {
        Ok(()) => return Ok(settings),
        Err(e) => e,
    };
    // The estimate crate names `max_dt`; the file says `max_dt_s`.
    let written = if field == "max_dt" { "max_dt_s" } else { field };
    let name = format!("fusion.{written}");
    let message = format!("{value} is not allowed: {allowed}");
    Err(match w.written(field) {
        Some((span, _)) => src.error_at(span, name, message),
        // A default clashing with a written neighbour (e.g. stance_on left at its default
        // below a written swing_off): no line of its own.
        None => src.error(name, format!("{message} (default value)")),
    })
}
