//! The estimation and control chain closed around the pure plant in one thread: every
//! controller walks the simulated leg with finite, bounded commands.

use stance_chain::{Chain, ChainOptions, CycleRecord};
use stance_config::{SimClock, SimConfig};
use stance_control::law::LawConfig;
use stance_msgs::{CommandMode, ControllerKind, Domain, ForceSource};
use stance_qp::QpSettings;

fn options(kind: ControllerKind, source: ForceSource) -> ChainOptions {
    let mut law = LawConfig {
        kind,
        ess_force: source,
        ..LawConfig::default()
    };
    if kind == ControllerKind::IdClfQpEss {
        law.idclf.ess_eps_bar = Some(1.0); // the config file's default
    }
    // No wall-clock limit on the solver: a test must not depend on the machine's load.
    law.idclf.settings = QpSettings::Tuned {
        max_iter: 50,
        time_limit_s: f64::INFINITY,
    };
    let mut opts = ChainOptions::new(
        SimConfig {
            clock: SimClock::Lockstep,
            ..SimConfig::default()
        },
        law,
    );
    opts.force_source = source;
    opts
}

fn walk(kind: ControllerKind, source: ForceSource, cycles: usize) -> Vec<CycleRecord> {
    let mut chain = Chain::new(&options(kind, source));
    (0..cycles).map(|_| chain.step()).collect()
}

#[test]
fn every_controller_walks_with_finite_bounded_commands() {
    let _machine = stance_tests::machine::shared();
    let limit = LawConfig::default().idclf.torque_limit;
    for (kind, source) in [
        (ControllerKind::Pd, ForceSource::None),
        (ControllerKind::IdClfQp, ForceSource::None),
        (ControllerKind::IdClfQpExact, ForceSource::Exact),
        (ControllerKind::IdClfQpEstimated, ForceSource::Estimated),
        (ControllerKind::IdClfQpSensed, ForceSource::Sensed),
        (ControllerKind::IdClfQpEss, ForceSource::Estimated),
    ] {
        let records = walk(kind, source, 5000);
        let mut heel_strikes = 0;
        let mut qp_cycles = 0;
        let mut fallbacks = 0;
        for w in records.windows(2) {
            if w[0].truth.domain == Domain::Swing.to_raw()
                && w[1].truth.domain == Domain::Stance.to_raw()
            {
                heel_strikes += 1;
            }
        }
        for r in &records {
            let c = &r.command;
            assert!(
                c.is_finite(),
                "{kind}: non-finite command at {}",
                c.header.seq
            );
            assert!(
                c.torque[0].abs() <= limit[0] && c.torque[1].abs() <= limit[1],
                "{kind}: torque {:?} beyond {limit:?}",
                c.torque
            );
            assert!(matches!(
                c.mode(),
                Some(CommandMode::Torque | CommandMode::Damping)
            ));
            if r.diag.qp_status != 0 && r.diag.qp_status != 7 {
                qp_cycles += 1;
                fallbacks += r.diag.fallback;
            }
        }
        // 5 s at 100 steps/min of the human: at least 3 true heel strikes of the leg.
        assert!(
            heel_strikes >= 3,
            "{kind}: only {heel_strikes} heel strikes"
        );
        if kind != ControllerKind::Pd {
            assert!(
                qp_cycles > 500,
                "{kind}: the QP ran only {qp_cycles} cycles"
            );
            assert!(
                u64::from(fallbacks) * 100 <= qp_cycles,
                "{kind}: {fallbacks} fallbacks in {qp_cycles} QP cycles"
            );
        }
    }
}

#[test]
fn the_chain_is_deterministic() {
    let _machine = stance_tests::machine::shared();
    let a = walk(
        ControllerKind::IdClfQpEstimated,
        ForceSource::Estimated,
        1500,
    );
    let b = walk(
        ControllerKind::IdClfQpEstimated,
        ForceSource::Estimated,
        1500,
    );
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.command, y.command);
        assert_eq!(x.force, y.force);
    }
}
