//! Solver settings: the tuned set for the controller's small QPs, and Clarabel's defaults,
//! both selectable so a bench can put them side by side.

use clarabel::solver::DefaultSettings;

/// Iteration cap of the tuned set.
pub const TUNED_MAX_ITER: u32 = 50;
/// Time limit of the tuned set, s (a part of the 800 µs cycle deadline).
pub const TUNED_TIME_LIMIT_S: f64 = 0.5e-3;

/// Which settings Clarabel runs with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum QpSettings {
    /// Presolve off, `max_step_fraction` 0.95, iterative refinement off, capped iterations
    /// and time (everything else Clarabel's default).
    Tuned {
        /// Maximum interior-point iterations.
        max_iter: u32,
        /// Time limit, s (`f64::INFINITY` for none).
        time_limit_s: f64,
    },
    /// Clarabel's defaults, except `verbose = false` (no printing in the loop).
    ClarabelDefaults,
}

impl QpSettings {
    /// The tuned set with [`TUNED_MAX_ITER`] and [`TUNED_TIME_LIMIT_S`].
    pub const fn tuned() -> Self {
        QpSettings::Tuned {
            max_iter: TUNED_MAX_ITER,
            time_limit_s: TUNED_TIME_LIMIT_S,
        }
    }

    /// The Clarabel settings object. Structural zeros are always kept
    /// (`input_sparse_dropzeros = false`, also Clarabel's default) so updates stay allowed.
    pub fn to_clarabel(&self) -> DefaultSettings<f64> {
        let mut s = DefaultSettings {
            verbose: false,
            input_sparse_dropzeros: false,
            ..DefaultSettings::default()
        };
        if let QpSettings::Tuned {
            max_iter,
            time_limit_s,
        } = *self
        {
            s.presolve_enable = false;
            s.max_step_fraction = 0.95;
            s.iterative_refinement_enable = false;
            s.max_iter = max_iter;
            s.time_limit = time_limit_s;
        }
        s
    }

    /// Short name for benches and logs.
    pub fn name(&self) -> &'static str {
        match self {
            QpSettings::Tuned { .. } => "tuned",
            QpSettings::ClarabelDefaults => "clarabel-defaults",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clarabel::solver::DefaultSettingsBuilder;

    /// Clarabel's own defaults, through its builder.
    fn clarabel_builder_defaults() -> DefaultSettings<f64> {
        DefaultSettingsBuilder::default()
            .verbose(false)
            .build()
            .unwrap()
    }

    #[test]
    fn defaults_are_clarabels_and_tuned_differs_only_where_stated() {
        let d = QpSettings::ClarabelDefaults.to_clarabel();
        let c = clarabel_builder_defaults();
        assert_eq!(format!("{d:?}"), format!("{c:?}"));
        let t = QpSettings::tuned().to_clarabel();
        assert!(!t.presolve_enable && !t.iterative_refinement_enable);
        assert_eq!((t.max_step_fraction, t.max_iter), (0.95, TUNED_MAX_ITER));
        assert_eq!(t.time_limit, TUNED_TIME_LIMIT_S);
        assert_eq!(
            (t.tol_gap_abs, t.equilibrate_enable),
            (c.tol_gap_abs, c.equilibrate_enable)
        );
    }
}
