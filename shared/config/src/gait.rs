//! `[gait]`: the gait reference fusion takes its phase variables from (and the controller
//! tracks). Either the normative stride table, fitted with Bézier curves at start-up, or a
//! coefficients file (the form trajectory optimizers export), told apart by the extension:
//!
//! ```toml
//! [gait]
//! reference = "gait/winter_gait_angles.csv"   # .csv: fitted at start-up; .toml: coefficients
//! degree = 7              # fit options, .csv only (defaults: stance_gait::BuildOptions)
//! swing_degree = 10       # of the swing curves (default: `degree`, 10 with the clock)
//! terminal_clock = false  # true: swing after the knee's peak on a clock (experimental,
//!                         # stance_gait::terminal); false: the thigh-only swing phase
//! toe_off_percent = 60.0
//! thigh_length = 0.4165   # m, of the stance phase variable
//! shank_length = 0.4182   # m
//! thigh_offset_deg = 4.9  # thigh pitch = data hip + this; default: the foot-flat offset
//! ```
//!
//! The fit options' ranges are the gait crate's (`stance_gait::BuildOptions::check`, which
//! the fit applies to options built in code too); this file checks the types and the file's
//! extension and reports a breach at the written field.
//!
//! Without `[gait]`, a file with `[sim]` fits the plant's stride table (`sim.gait`) with the
//! default options. A file with neither has no reference; that is an error only when the
//! set has a fusion process (it needs the phase variables).

use std::path::PathBuf;

use serde::Deserialize;
use stance_gait::{BuildOptions, normative};
use stance_msgs::Role;
use toml::Spanned;

use crate::model::{first_with, relative_path};
use crate::source::Source;
use crate::written::Written;
use crate::{ConfigError, ProcessConfig, SimConfig};

/// `[gait]` as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawGait {
    /// `.csv` stride table or `.toml` coefficients, relative to the configuration file.
    pub reference: Spanned<String>,
    /// Bézier degree of the stance fit (.csv only).
    pub degree: Option<Spanned<i64>>,
    /// Bézier degree of the swing fit (.csv only).
    pub swing_degree: Option<Spanned<i64>>,
    /// Terminal swing on a clock (.csv only).
    pub terminal_clock: Option<Spanned<bool>>,
    /// Stride percentage of toe-off (.csv only).
    pub toe_off_percent: Option<Spanned<f64>>,
    /// Thigh length of the stance phase variable, m (.csv only).
    pub thigh_length: Option<Spanned<f64>>,
    /// Shank length of the stance phase variable, m (.csv only).
    pub shank_length: Option<Spanned<f64>>,
    /// Thigh pitch = data hip angle + this, degrees (.csv only; default: the offset that makes
    /// the foot flat through mid-stance, `stance_gait::foot_flat_offset`).
    pub thigh_offset_deg: Option<Spanned<f64>>,
}

/// Where the gait reference comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum GaitSource {
    /// A normative stride table (CSV), fitted at start-up with these options.
    StrideTable {
        /// The CSV file.
        path: PathBuf,
        /// Fit options.
        options: BuildOptions,
    },
    /// A coefficients file (TOML, `stance_gait::file`).
    Coefficients {
        /// The TOML file.
        path: PathBuf,
    },
}

/// `[gait]`, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct GaitConfig {
    /// The reference's source.
    pub source: GaitSource,
}

impl GaitConfig {
    /// The file the reference is read from.
    pub fn path(&self) -> &std::path::Path {
        match &self.source {
            GaitSource::StrideTable { path, .. } | GaitSource::Coefficients { path } => path,
        }
    }
}

/// `[gait]`, or `sim.gait` fitted with defaults without it; an error if fusion is in the set
/// and there is no reference.
pub(crate) fn validate_gait(
    src: &Source<'_>,
    raw: Option<&RawGait>,
    sim: Option<&SimConfig>,
    processes: &[ProcessConfig],
) -> Result<Option<GaitConfig>, ConfigError> {
    let gait = match (raw, sim) {
        (Some(r), _) => Some(validate_raw(src, r)?),
        (None, Some(s)) => Some(GaitConfig {
            source: GaitSource::StrideTable {
                path: s.gait_path.clone(),
                options: BuildOptions::default(),
            },
        }),
        (None, None) => None,
    };
    if gait.is_none()
        && let Some(p) = first_with(processes, &[Role::Fusion])
    {
        return Err(src.error(
            "gait",
            format!(
                "process {:?} ({}) needs the gait reference's phase variables: add [gait] with reference = \"<.csv or .toml file>\" (or a [sim] section, whose stride table is used)",
                p.name, p.role
            ),
        ));
    }
    Ok(gait)
}

fn validate_raw(src: &Source<'_>, r: &RawGait) -> Result<GaitConfig, ConfigError> {
    let path = relative_path(src, &r.reference, "gait.reference")?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("csv") => {
            let d = BuildOptions::default();
            // Types here; the ranges are the gait crate's (`BuildOptions::check`, which the
            // fit applies to options built in code too), reported at the written field.
            let mut w = Written::new("gait");
            let options = BuildOptions {
                degree: w.int(src, &r.degree, ("degree", normative::DEGREE), d.degree)?,
                swing_degree: r
                    .swing_degree
                    .as_ref()
                    .map(|v| w.required_int(src, v, ("swing_degree", normative::DEGREE)))
                    .transpose()?
                    .or(d.swing_degree),
                terminal_clock: r
                    .terminal_clock
                    .as_ref()
                    .map_or(d.terminal_clock, |v| *v.get_ref()),
                toe_off_percent: w.real(&r.toe_off_percent, "toe_off_percent", d.toe_off_percent),
                thigh_length: w.real(&r.thigh_length, "thigh_length", d.thigh_length),
                shank_length: w.real(&r.shank_length, "shank_length", d.shank_length),
                thigh_offset: r
                    .thigh_offset_deg
                    .as_ref()
                    .map(|v| w.required_real(v, "thigh_offset_deg").to_radians()),
            };
            options.check().map_err(|e| w.report(src, e))?;
            Ok(GaitConfig {
                source: GaitSource::StrideTable { path, options },
            })
        }
        Some("toml") => {
            let fit_option = [
                given(&r.degree, "gait.degree"),
                given(&r.swing_degree, "gait.swing_degree"),
                given(&r.terminal_clock, "gait.terminal_clock"),
                given(&r.toe_off_percent, "gait.toe_off_percent"),
                given(&r.thigh_length, "gait.thigh_length"),
                given(&r.shank_length, "gait.shank_length"),
                given(&r.thigh_offset_deg, "gait.thigh_offset_deg"),
            ];
            if let Some((span, field)) = fit_option.into_iter().flatten().next() {
                return Err(src.error_at(
                    span,
                    field,
                    "fit options are only allowed with a .csv stride table: a .toml coefficients file is used as it is",
                ));
            }
            Ok(GaitConfig {
                source: GaitSource::Coefficients { path },
            })
        }
        _ => Err(src.error_at(
            r.reference.span(),
            "gait.reference",
            format!(
                "{:?} is not allowed: expected a .csv stride table (fitted at start-up) or a .toml coefficients file",
                r.reference.get_ref()
            ),
        )),
    }
}

/// Where an optional field was written, with its name.
fn given<T>(
    v: &Option<Spanned<T>>,
    field: &'static str,
) -> Option<(std::ops::Range<usize>, &'static str)> {
    v.as_ref().map(|v| (v.span(), field))
}
