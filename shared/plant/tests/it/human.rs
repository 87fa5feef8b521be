//! The walking human against the prosthesis reference and the model it is built from: one
//! gait by construction, and a stride phase that follows the leg's state, not a clock.

use crate::common;

use common::*;
use stance_gait::{DesiredOutput, Phase};
use stance_model::{Coords, Model};
use stance_plant::config::HumanConfig;
use stance_plant::contact::ContactForces;
use stance_plant::human::walk::PIVOT_BLEND_M;
use stance_plant::human::{WalkHuman, WalkPhase};

fn human() -> (WalkHuman, Model<5>, stance_gait::GaitReference) {
    let model = Model::<5>::from_urdf_str(URDF).unwrap();
    let data = stance_gait::data::parse_gait_csv(GAIT).unwrap();
    let (reference, _) =
        stance_gait::build_from_gait_csv(GAIT, &stance_gait::BuildOptions::default()).unwrap();
    let h = WalkHuman::new(&HumanConfig::default(), &model, &reference, &data).unwrap();
    (h, model, reference)
}

/// At every stance progress σ the target posture has the reference's knee and ankle at σ, the
/// stance phase variable of that posture is σ itself, and the hip sits where the foot, on the
/// ground at its pivot, puts it (checked with the model's forward kinematics).
#[test]
fn the_stance_target_is_the_reference_posture_on_the_stance_foot() {
    let (h, model, reference) = human();
    let heel = model.frame("heel").unwrap();
    let toe = model.frame("toe").unwrap();
    let q0 = Coords::<5>::zeros();
    let sole = model.frame_pose(&q0, toe).unwrap().x - model.frame_pose(&q0, heel).unwrap().x;
    let mut last_x = f64::NEG_INFINITY;
    for i in 0..=100 {
        let sigma = i as f64 / 100.0;
        let [x, z, pitch, knee, ankle] = h.stance_posture(sigma);
        let mut d = [DesiredOutput::default(); 2];
        let phase = Phase {
            tau: sigma,
            tau_raw: sigma,
            ..Phase::default()
        };
        reference.stance.evaluate_at(&phase, &mut d).unwrap();
        assert!(
            (knee - d[0].y).abs() < 1e-6 && (ankle - d[1].y).abs() < 1e-6,
            "σ {sigma}"
        );
        let q = Coords::<5>::from([x, z, pitch, knee, ankle]);
        let tau = reference
            .stance
            .phase()
            .evaluate(q.as_slice(), &[0.0; 5])
            .unwrap();
        assert!(
            (tau.tau_raw - sigma).abs() < 1e-6,
            "σ {sigma}: τ {}",
            tau.tau_raw
        );
        // The anchor at x = 0: the lower contact point is on the ground, the heel at 0 when
        // the foot rolls over it, the toe a sole ahead when it rolls over that; a foot near
        // flat (heel and toe within PIVOT_BLEND_M) rests on both: the ground between them.
        let (ph, pt) = (
            model.frame_pose(&q, heel).unwrap(),
            model.frame_pose(&q, toe).unwrap(),
        );
        if (ph.z - pt.z).abs() >= PIVOT_BLEND_M {
            assert!(
                ph.z.min(pt.z).abs() < 1e-9,
                "σ {sigma}: heel {} toe {}",
                ph.z,
                pt.z
            );
            if ph.z <= pt.z {
                assert!(ph.x.abs() < 1e-9, "σ {sigma}: heel at {}", ph.x);
            } else {
                assert!((pt.x - sole).abs() < 1e-9, "σ {sigma}: toe at {}", pt.x);
            }
        } else {
            // Between them, and the lower one never deeper than a tenth of the blend width
            // (a smoothstep blend of heights at most PIVOT_BLEND_M apart).
            assert!(
                ph.z.min(pt.z) <= 1e-9 && ph.z.max(pt.z) >= -1e-9,
                "σ {sigma}: heel {} toe {} do not straddle the ground",
                ph.z,
                pt.z
            );
            assert!(
                ph.z.min(pt.z) > -0.1 * PIVOT_BLEND_M,
                "σ {sigma}: heel {} toe {}: the lower point is sunk",
                ph.z,
                pt.z
            );
            // The anchor between the heel's place and the toe's a sole behind it.
            let (a, b) = (ph.x, pt.x - sole);
            assert!(
                a.min(b) <= 1e-9 && a.max(b) >= -1e-9,
                "σ {sigma}: heel at {}, toe at {} (sole {sole})",
                ph.x,
                pt.x
            );
        }
        // The hip only moves forward over the foot.
        assert!(x > last_x, "σ {sigma}");
        last_x = x;
    }
    // Heel strike on the heel, toe-off on the toe.
    let q = |s: f64| {
        let [x, z, p, k, a] = h.stance_posture(s);
        Coords::<5>::from([x, z, p, k, a])
    };
    assert!(model.frame_pose(&q(0.0), heel).unwrap().angle > 0.2);
    assert!(model.frame_pose(&q(1.0), heel).unwrap().angle < -0.5);
}

/// The hip's target height has no kink where the reference's foot angle changes sign (the
/// pivot moving between heel and toe): its slope over σ changes gradually. With a hard switch
/// between the pivots its slope jumped by 0.075 m per unit σ from one 1/400 of stance to the
/// next (0.13 m/s at the walking rate, 130 N through the human's z damping).
#[test]
fn the_hip_height_target_has_no_kink_at_the_pivot_switch() {
    let (h, _, _) = human();
    let n = 400;
    let z = |i: usize| h.stance_posture(i as f64 / n as f64)[1];
    let slope = |i: usize| (z(i + 1) - z(i)) * n as f64;
    let mut worst = (0.0f64, 0.0);
    // Away from heel strike and toe-off, where the reference itself bends fastest.
    for i in n / 20..n - n / 20 {
        let jump = (slope(i + 1) - slope(i)).abs();
        if jump > worst.0 {
            worst = (jump, i as f64 / n as f64);
        }
    }
    assert!(
        worst.0 < 0.04,
        "the hip height's slope jumps by {:.4} m at σ {:.4}",
        worst.0,
        worst.1
    );
}

/// The human's stance phase is where the hip is over the foot: a leg held still does not get
/// dragged through stance by the passing of time — the targets (and so the force in z and
/// pitch) stay what they are, and the human stays in stance.
#[test]
fn the_stride_phase_follows_the_leg_not_a_clock() {
    let (mut h, _, _) = human();
    let (q, _) = h.start();
    let contact = {
        let mut c = ContactForces::default();
        c.points[0].fz = 300.0;
        c.points[1].fz = 300.0;
        c.points[0].depth = 1e-3;
        c.points[1].depth = 1e-3;
        c
    };
    let pos = [q[0] + 0.2, q[1], q[2]];
    let first = h.force(0.0, &pos, &[0.0; 3], &contact);
    for k in 1..3000 {
        let f = h.force(k as f64 * 1e-3, &pos, &[0.0; 3], &contact);
        assert!(
            (f[1] - first[1]).abs() < 1e-9 && (f[2] - first[2]).abs() < 1e-9,
            "{k} ms: {f:?} vs {first:?}"
        );
        assert!(matches!(h.phase(), WalkPhase::Stance { .. }));
    }
    // Moving the hip forward over the foot is what advances it.
    let _ = h.force(3.0, &[pos[0] + 0.3, pos[1], pos[2]], &[0.0; 3], &contact);
    let moved = h.force(3.001, &[pos[0] + 0.3, pos[1], pos[2]], &[0.0; 3], &contact);
    assert!((moved[2] - first[2]).abs() > 1.0, "{moved:?} vs {first:?}");
}
