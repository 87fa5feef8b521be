//! What every number of the control law's parameters may be, in one place: the config loader
//! reports a breach at the field's line in the file (`[controller]`), and
//! [`crate::law::ControlLaw::new`] and [`crate::idclf::IdClfQp::new`] refuse a law built in
//! code (benches, tests) by the same rules. Field names are those of `[controller]`, limits
//! in the file's units.

use crate::idclf::IdClfQpConfig;
use crate::law_config::LawConfig;
use crate::swing_landing::LandingConfig;
use stance_qp::QpSettings;

pub use stance_limits::{Limit, LimitError};
use stance_limits::{check, check_all};

/// `stance_pd.kp`, `swing_pd.kp`.
pub const PD_KP: Limit = Limit::closed(0.0, 1e4, "knee, ankle in N·m/rad");
/// `stance_pd.kd`, `swing_pd.kd`.
pub const PD_KD: Limit = Limit::closed(0.0, 1e3, "knee, ankle in N·m·s/rad");
/// `swing_ankle_offset_rad`.
pub const SWING_ANKLE_OFFSET: Limit = Limit::closed(-0.5, 0.5, "rad");
/// `qp_after_cycles`.
pub const QP_AFTER_CYCLES: Limit = Limit::closed(0.0, 10_000.0, "");
/// `safe_damping`.
pub const SAFE_DAMPING: Limit = Limit::closed(0.0, 100.0, "knee, ankle in N·m·s/rad");
/// `swing_landing.max_extension_rate`.
pub const LANDING_RATE: Limit = Limit::above(0.0, 100.0, "rad/s");
/// `swing_landing.max_deceleration`.
pub const LANDING_DECELERATION: Limit = Limit::above(0.0, 10_000.0, "rad/s²");
/// `qp.epsilon`: the RES-CLF's ε.
pub const EPSILON: Limit = Limit::above(0.0, 1.0, "(unitless)");
/// `qp.clf_q`.
pub const CLF_Q: Limit = Limit::closed(1e-9, 1e9, "CARE weight diagonal, > 0");
/// `qp.kp`.
pub const QP_KP: Limit = Limit::closed(1e-9, 1e7, "knee, ankle in 1/s²");
/// `qp.kd`.
pub const QP_KD: Limit = Limit::closed(1e-9, 1e5, "knee, ankle in 1/s");
/// `qp.output_weight`, `qp.qdd_regularization`, `qp.torque_regularization`,
/// `qp.lambda_regularization`, `qp.relaxation_quadratic`.
pub const WEIGHT: Limit = Limit::above(0.0, 1e9, "");
/// `qp.contact_weight`.
pub const CONTACT_WEIGHT: Limit = Limit::closed(0.0, 1e9, "");
/// `qp.relaxation_penalty`.
pub const RELAXATION_PENALTY: Limit = Limit::closed(0.0, 1e12, "");
/// `qp.torque_limit`.
pub const TORQUE_LIMIT: Limit = Limit::closed(1e-3, 1e3, "knee, ankle in N·m, > 0");
/// `qp.ess_eps_bar` (when there is a margin).
pub const ESS_EPS_BAR: Limit = Limit::above(0.0, 1e9, "");
/// `qp.max_iter` (tuned solver settings).
pub const MAX_ITER: Limit = Limit::closed(1.0, 1000.0, "");
/// `qp.time_limit_us` (tuned solver settings; +∞ s in code: no limit).
pub const TIME_LIMIT_US: Limit = Limit::closed(10.0, 1_000_000.0, "");

impl IdClfQpConfig {
    /// Every number of the QP's parameters within its [`Limit`].
    pub fn check_limits(&self) -> Result<(), LimitError> {
        check("qp.epsilon", EPSILON, self.epsilon)?;
        check_all("qp.clf_q", CLF_Q, &self.clf_q)?;
        check_all("qp.kp", QP_KP, &self.kp)?;
        check_all("qp.kd", QP_KD, &self.kd)?;
        check("qp.output_weight", WEIGHT, self.output_weight)?;
        check("qp.contact_weight", CONTACT_WEIGHT, self.contact_weight)?;
        check("qp.qdd_regularization", WEIGHT, self.qdd_regularization)?;
        check(
            "qp.torque_regularization",
            WEIGHT,
            self.torque_regularization,
        )?;
        check(
            "qp.lambda_regularization",
            WEIGHT,
            self.lambda_regularization,
        )?;
        check(
            "qp.relaxation_penalty",
            RELAXATION_PENALTY,
            self.relaxation_penalty,
        )?;
        check("qp.relaxation_quadratic", WEIGHT, self.relaxation_quadratic)?;
        check_all("qp.torque_limit", TORQUE_LIMIT, &self.torque_limit)?;
        if let Some(e) = self.ess_eps_bar {
            check("qp.ess_eps_bar", ESS_EPS_BAR, e)?;
        }
        if let QpSettings::Tuned {
            max_iter,
            time_limit_s,
        } = self.settings
        {
            check("qp.max_iter", MAX_ITER, f64::from(max_iter))?;
            // +∞ is no time limit: what tests and benches set so that a solve does not
            // depend on the machine's speed; a file cannot write it.
            if time_limit_s != f64::INFINITY {
                check("qp.time_limit_us", TIME_LIMIT_US, time_limit_s * 1e6)?;
            }
        }
        Ok(())
    }
}

impl LandingConfig {
    /// Both numbers of the swing knee's landing within their [`Limit`]s (the config loader
    /// checks them also when the landing is disabled: a file is never half-checked).
    pub fn check_limits(&self) -> Result<(), LimitError> {
        check(
            "swing_landing.max_extension_rate",
            LANDING_RATE,
            self.max_extension_rate,
        )?;
        check(
            "swing_landing.max_deceleration",
            LANDING_DECELERATION,
            self.max_deceleration,
        )
    }
}

impl LawConfig {
    /// Every number of the law's parameters within its [`Limit`] (the QP's included).
    pub fn check_limits(&self) -> Result<(), LimitError> {
        check_all("stance_pd.kp", PD_KP, &self.stance_pd.kp)?;
        check_all("stance_pd.kd", PD_KD, &self.stance_pd.kd)?;
        check_all("swing_pd.kp", PD_KP, &self.swing_pd.kp)?;
        check_all("swing_pd.kd", PD_KD, &self.swing_pd.kd)?;
        check(
            "swing_ankle_offset_rad",
            SWING_ANKLE_OFFSET,
            self.swing_ankle_offset,
        )?;
        check(
            "qp_after_cycles",
            QP_AFTER_CYCLES,
            f64::from(self.qp_after_cycles),
        )?;
        check_all("safe_damping", SAFE_DAMPING, &self.safe_damping)?;
        if let Some(l) = self.swing_landing {
            l.check_limits()?;
        }
        self.idclf.check_limits()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_are_within_every_limit() {
        assert_eq!(LawConfig::default().check_limits(), Ok(()));
    }

    #[test]
    fn an_open_lower_bound_refuses_the_bound_and_a_closed_one_takes_it() {
        assert!(!EPSILON.allows(0.0));
        assert!(EPSILON.allows(1.0));
        assert!(!EPSILON.allows(1.0 + 1e-12));
        assert!(CONTACT_WEIGHT.allows(0.0));
        assert!(!CONTACT_WEIGHT.allows(f64::NAN));
        assert!(!PD_KP.allows(f64::INFINITY));
        assert_eq!(EPSILON.to_string(), "> 0 and ≤ 1 (unitless)");
        assert_eq!(QP_AFTER_CYCLES.to_string(), "0..=10000");
    }

    #[test]
    fn a_breach_names_the_field_of_the_file_and_the_value() {
        let mut c = LawConfig::default();
        c.swing_pd.kd[1] = -1.0;
        let e = c.check_limits().unwrap_err();
        assert_eq!((e.field, e.value), ("swing_pd.kd", -1.0));
        let mut c = LawConfig::default();
        c.idclf.settings = QpSettings::Tuned {
            max_iter: 50,
            time_limit_s: 5e-6,
        };
        let e = c.check_limits().unwrap_err();
        assert_eq!(e.field, "qp.time_limit_us");
        // The law's set-up error names the field as the file does.
        let text = crate::law_config::LawSetupError::from(e).to_string();
        assert!(
            text.starts_with("controller.qp.time_limit_us = ")
                && text.ends_with(" is not allowed: 10..=1000000"),
            "{text}"
        );
        // A disabled landing is not checked; a broken one is.
        let mut c = LawConfig {
            swing_landing: None,
            ..LawConfig::default()
        };
        assert_eq!(c.check_limits(), Ok(()));
        c.swing_landing = Some(crate::swing_landing::LandingConfig {
            max_extension_rate: 0.0,
            ..Default::default()
        });
        assert_eq!(
            c.check_limits().unwrap_err().field,
            "swing_landing.max_extension_rate"
        );
    }
}
