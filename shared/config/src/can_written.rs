//! The numbers `[can]` wrote, table by table, and the `[knee, ankle]` lists: a breach of the
//! CAN crate's rules (`stance_can::config::limits`) is reported at the field's line with the
//! value as written.

use stance_can::config::CanConfig;
use stance_can::config::limits::{CanLimitError, CanTable, Limit};
use stance_can::joint::JOINT_NAMES;
use stance_msgs::N_JOINTS;
use toml::Spanned;

use crate::ConfigError;
use crate::source::Source;
use crate::written::Written;

/// The numbers `[can]` wrote, table by table, for reporting a breach of the CAN crate's rules.
pub(crate) struct CanWritten {
    pub(crate) can: Written,
    pub(crate) joints: [Written; N_JOINTS],
    pub(crate) checks: Written,
    pub(crate) watchdog: Written,
}

impl CanWritten {
    pub(crate) fn new() -> Self {
        Self {
            can: Written::new("can"),
            joints: JOINT_NAMES.map(|j| Written::new(format!("can.{j}"))),
            checks: Written::new("can.checks"),
            watchdog: Written::new("can.watchdog"),
        }
    }

    pub(crate) fn report(
        &self,
        src: &Source<'_>,
        cfg: &CanConfig,
        e: CanLimitError,
    ) -> ConfigError {
        let w = match e.table {
            CanTable::Can => &self.can,
            CanTable::Joint(j) => &self.joints[j.min(N_JOINTS - 1)],
            CanTable::Checks => &self.checks,
            CanTable::Watchdog => &self.watchdog,
        };
        let torque = cfg.joints.each_ref().map(|j| j.torque_limit);
        w.report_lists_as(src, e.error, |text, _, limit| {
            if e.error.field == "safe_torque_max" {
                safe_torque_breach(text, torque)
            } else {
                pair_breach(text, limit)
            }
        })
    }
}

/// A `[knee, ankle]` list of the wrong length or with an element outside `limit`.
pub(crate) fn pair_breach(text: &str, limit: &Limit) -> String {
    format!("{text} is not allowed: give [knee, ankle], each {limit}")
}

/// `safe_torque_max` (written as `text`) of the wrong length or past a joint's torque limit
/// (`torque`, knee and ankle).
pub(crate) fn safe_torque_breach(text: &str, torque: [f64; N_JOINTS]) -> String {
    format!(
        "{text} is not allowed: give [knee, ankle], each ≥ 0 N·m and at most the joint's torque_limit ({} / {} N·m)",
        torque[0], torque[1]
    )
}

/// `[knee, ankle]` as written, or `default`; a list of another length is refused with
/// `message` (of the text as written).
pub(crate) fn pair(
    src: &Source<'_>,
    w: &mut Written,
    v: &Option<Spanned<Vec<f64>>>,
    field: &'static str,
    message: impl Fn(&str) -> String,
    default: [f64; N_JOINTS],
) -> Result<[f64; N_JOINTS], ConfigError> {
    let Some(v) = v else { return Ok(default) };
    let text = format!("{:?}", v.get_ref());
    let [knee, ankle] = v.get_ref().as_slice() else {
        return Err(src.error_at(v.span(), w.key(field), message(&text)));
    };
    w.push(field, v.span(), text, Some(N_JOINTS));
    Ok([*knee, *ankle])
}
