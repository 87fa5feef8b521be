//! The Bézier coefficients file (TOML), as exported by trajectory optimizers such as FROST.
//!
//! ```toml
//! format = "stance-gait-bezier"
//! version = 1
//! source = "free text: where the coefficients come from"   # optional
//!
//! [[domain]]
//! name = "stance"                    # "stance" or "swing", each exactly once
//! outputs = ["knee", "ankle"]        # rows of `coefficients`, joint angles in rad
//! degree = 7                         # M: every row has M + 1 numbers α_0..α_M
//! tau_range = [0.0, 1.0]             # optional, default [0, 1]; 0 <= a < b <= 1
//! coefficients = [[...], [...]]      # outputs × (degree + 1), rad
//! [domain.phase]
//! kind = "hip_over_ankle"            # θ = −L_t sin(pitch) − L_s sin(pitch − knee), m
//! thigh_length = 0.4165              # m
//! shank_length = 0.4182              # m
//! theta_start = -0.25                # θ at τ = 0
//! theta_end = 0.36                   # θ at τ = 1
//!
//! [[domain]]
//! name = "swing"
//! # ...
//! [domain.phase]
//! kind = "thigh_angle"               # θ = pitch, rad
//! theta_start = -0.12
//! theta_end = 0.33
//! [domain.terminal_clock]            # swing only, optional (stance_gait::terminal):
//! from_tau = 0.73                    # the thigh phase hands over to a clock here
//! ```
//!
//! Without `terminal_clock` the swing phase is the thigh's to the end.
//!
//! Parsing is in two stages: serde reads the raw layout (unknown keys rejected), then each
//! domain is validated into a [`DomainReference`] with errors naming domain and field.

use crate::bezier::{Bezier, MAX_DEGREE};
use crate::phase::{PhaseKind, PhaseSetupError, PhaseVariable};
use crate::reference::{Domain, DomainReference, GaitReference, Joint, Output, ReferenceError};
use crate::terminal::{TerminalClock, TerminalClockError};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Value of the `format` key.
pub const FORMAT: &str = "stance-gait-bezier";
/// Supported `version`.
pub const VERSION: u32 = 1;

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    format: String,
    version: u32,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    source: Option<String>,
    #[serde(default)]
    domain: Vec<RawDomain>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDomain {
    name: String,
    outputs: Vec<String>,
    degree: usize,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    tau_range: Option<[f64; 2]>,
    coefficients: Vec<Vec<f64>>,
    phase: RawPhase,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    terminal_clock: Option<RawTerminalClock>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTerminalClock {
    from_tau: f64,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
enum RawPhase {
    HipOverAnkle {
        thigh_length: f64,
        shank_length: f64,
        theta_start: f64,
        theta_end: f64,
    },
    ThighAngle {
        theta_start: f64,
        theta_end: f64,
    },
}

/// Why a coefficients file was rejected.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LoadError {
    /// Not valid TOML or not the expected layout.
    #[error("coefficients file is not valid: {0}")]
    Toml(String),
    /// Wrong `format` or `version`.
    #[error(
        "coefficients file has format = {format:?}, version = {version}; expected format = \"{FORMAT}\", version = {VERSION}"
    )]
    Format {
        /// The format found.
        format: String,
        /// The version found.
        version: u32,
    },
    /// A domain name other than stance/swing.
    #[error("unknown domain `{0}`; allowed domains are `stance` and `swing`")]
    UnknownDomain(String),
    /// A domain given twice.
    #[error("domain `{0}` appears twice; give each domain once")]
    DuplicateDomain(Domain),
    /// A domain missing.
    #[error("domain `{0}` is missing; the file must define both `stance` and `swing`")]
    MissingDomain(Domain),
    /// No outputs in a domain.
    #[error(
        "domain `{domain}`: `outputs` is empty; list at least one of {:?}",
        Joint::NAMES
    )]
    EmptyDomain {
        /// The domain.
        domain: Domain,
    },
    /// An output name that is not a joint.
    #[error(
        "domain `{domain}`: unknown output `{name}`; allowed outputs are {:?}",
        Joint::NAMES
    )]
    UnknownOutput {
        /// The domain.
        domain: Domain,
        /// The name found.
        name: String,
    },
    /// Degree above the supported maximum.
    #[error("domain `{domain}`: degree {degree} is too high; allowed degrees are 0..={MAX_DEGREE}")]
    Degree {
        /// The domain.
        domain: Domain,
        /// The degree found.
        degree: usize,
    },
    /// Number of coefficient rows differs from the number of outputs.
    #[error(
        "domain `{domain}`: `coefficients` has {rows} rows but `outputs` names {outputs}; give one row per output"
    )]
    RowCount {
        /// The domain.
        domain: Domain,
        /// Rows found.
        rows: usize,
        /// Outputs named.
        outputs: usize,
    },
    /// A row's length does not match the degree.
    #[error("domain `{domain}`, output `{output}`: {got} coefficients, but degree {degree} needs {}", degree + 1)]
    CoefficientCount {
        /// The domain.
        domain: Domain,
        /// The output.
        output: String,
        /// Coefficients found.
        got: usize,
        /// Declared degree.
        degree: usize,
    },
    /// NaN or infinity (TOML allows `nan` and `inf`).
    #[error(
        "domain `{domain}`, field `{field}`: {value} is not finite; only finite numbers are allowed"
    )]
    NonFinite {
        /// The domain.
        domain: Domain,
        /// The field (e.g. `coefficients[1][3]`).
        field: String,
        /// The value.
        value: f64,
    },
    /// Phase-variable parameters rejected.
    #[error("domain `{domain}`, [domain.phase]: {source}")]
    Phase {
        /// The domain.
        domain: Domain,
        /// Why.
        source: PhaseSetupError,
    },
    /// Terminal-clock parameters rejected.
    #[error("domain `{domain}`, [domain.terminal_clock]: {source}")]
    TerminalClock {
        /// The domain.
        domain: Domain,
        /// Why.
        source: TerminalClockError,
    },
    /// The domain reference was rejected (duplicate output, τ range).
    #[error(transparent)]
    Reference(#[from] ReferenceError),
}

/// Parses and validates a coefficients file from its text.
pub fn load_gait_reference(text: &str) -> Result<GaitReference, LoadError> {
    let raw: RawFile = toml::from_str(text).map_err(|e| LoadError::Toml(e.to_string()))?;
    if raw.format != FORMAT || raw.version != VERSION {
        return Err(LoadError::Format {
            format: raw.format,
            version: raw.version,
        });
    }
    let mut stance = None;
    let mut swing = None;
    for d in &raw.domain {
        let domain =
            Domain::from_name(&d.name).ok_or_else(|| LoadError::UnknownDomain(d.name.clone()))?;
        let slot = match domain {
            Domain::Stance => &mut stance,
            Domain::Swing => &mut swing,
        };
        if slot.is_some() {
            return Err(LoadError::DuplicateDomain(domain));
        }
        *slot = Some(validate_domain(domain, d)?);
    }
    Ok(GaitReference {
        stance: stance.ok_or(LoadError::MissingDomain(Domain::Stance))?,
        swing: swing.ok_or(LoadError::MissingDomain(Domain::Swing))?,
    })
}

fn validate_domain(domain: Domain, d: &RawDomain) -> Result<DomainReference, LoadError> {
    if d.outputs.is_empty() {
        return Err(LoadError::EmptyDomain { domain });
    }
    if d.degree > MAX_DEGREE {
        return Err(LoadError::Degree {
            domain,
            degree: d.degree,
        });
    }
    if d.coefficients.len() != d.outputs.len() {
        return Err(LoadError::RowCount {
            domain,
            rows: d.coefficients.len(),
            outputs: d.outputs.len(),
        });
    }
    let finite = |field: String, value: f64| {
        if value.is_finite() {
            Ok(value)
        } else {
            Err(LoadError::NonFinite {
                domain,
                field,
                value,
            })
        }
    };
    let mut outputs = Vec::with_capacity(d.outputs.len());
    for (r, (name, row)) in d.outputs.iter().zip(&d.coefficients).enumerate() {
        let joint = Joint::from_name(name).ok_or_else(|| LoadError::UnknownOutput {
            domain,
            name: name.clone(),
        })?;
        if row.len() != d.degree + 1 {
            return Err(LoadError::CoefficientCount {
                domain,
                output: name.clone(),
                got: row.len(),
                degree: d.degree,
            });
        }
        for (k, &c) in row.iter().enumerate() {
            finite(format!("coefficients[{r}][{k}]"), c)?;
        }
        // Length and finiteness are checked above, so this cannot fail; map it anyway.
        let curve = Bezier::new(row).map_err(|_| LoadError::CoefficientCount {
            domain,
            output: name.clone(),
            got: row.len(),
            degree: d.degree,
        })?;
        outputs.push(Output { joint, curve });
    }
    let [a, b] = d.tau_range.unwrap_or([0.0, 1.0]);
    finite("tau_range[0]".into(), a)?;
    finite("tau_range[1]".into(), b)?;
    let (kind, start, end) = match d.phase {
        RawPhase::HipOverAnkle {
            thigh_length,
            shank_length,
            theta_start,
            theta_end,
        } => (
            PhaseKind::HipOverAnkle {
                thigh_length,
                shank_length,
            },
            theta_start,
            theta_end,
        ),
        RawPhase::ThighAngle {
            theta_start,
            theta_end,
        } => (PhaseKind::ThighAngle, theta_start, theta_end),
    };
    let phase = PhaseVariable::new(kind, start, end)
        .map_err(|source| LoadError::Phase { domain, source })?;
    let reference = DomainReference::new(domain, phase, (a, b), outputs)?;
    match &d.terminal_clock {
        None => Ok(reference),
        Some(t) => {
            let clock = TerminalClock::new(t.from_tau)
                .map_err(|source| LoadError::TerminalClock { domain, source })?;
            Ok(reference.with_terminal_clock(clock)?)
        }
    }
}

/// Writes `reference` as a coefficients file; `source` goes into the `source` key.
/// [`load_gait_reference`] reads it back exactly (floats are written round-trip).
pub fn to_toml_string(reference: &GaitReference, source: &str) -> Result<String, toml::ser::Error> {
    let domains = [&reference.stance, &reference.swing];
    // One degree per domain in the file: lower-degree curves are elevated (exactly).
    let raw = RawFile {
        format: FORMAT.to_string(),
        version: VERSION,
        source: Some(source.to_string()),
        domain: domains.iter().map(|d| raw_domain(d)).collect(),
    };
    let body = toml::to_string(&raw)?;
    Ok(format!(
        "# Bezier gait references for stance (see shared/gait/src/file.rs for the format).\n\
         # Angles in rad; q = [x, z, pitch, knee, ankle]; rows of `coefficients` follow `outputs`.\n\
         {body}"
    ))
}

fn raw_domain(d: &DomainReference) -> RawDomain {
    let (theta_start, theta_end) = (d.phase().theta_start(), d.phase().theta_end());
    let phase = match d.phase().kind() {
        PhaseKind::HipOverAnkle {
            thigh_length,
            shank_length,
        } => RawPhase::HipOverAnkle {
            thigh_length,
            shank_length,
            theta_start,
            theta_end,
        },
        PhaseKind::ThighAngle => RawPhase::ThighAngle {
            theta_start,
            theta_end,
        },
    };
    let (a, b) = d.tau_range();
    let degree = d
        .outputs()
        .iter()
        .map(|o| o.curve.degree())
        .max()
        .unwrap_or(0);
    RawDomain {
        name: d.domain().name().to_string(),
        outputs: d
            .outputs()
            .iter()
            .map(|o| o.joint.name().to_string())
            .collect(),
        degree,
        tau_range: Some([a, b]),
        coefficients: d
            .outputs()
            .iter()
            .map(|o| o.curve.elevated(degree).coefficients().to_vec())
            .collect(),
        phase,
        terminal_clock: d.terminal_clock().map(|c| RawTerminalClock {
            from_tau: c.from_tau(),
        }),
    }
}
