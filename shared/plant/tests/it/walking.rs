//! Whole-plant behaviour: quiet standing carries the supported weight, and a joint-space PD
//! toward the gait references walks at least 10 strides at the walking human's speed and
//! hip height without falling, deterministically.

use crate::common;

use common::*;
use stance_msgs::{Domain, SimTruth};
use stance_plant::Plant;
use stance_plant::config::TerrainKind;

/// Quiet standing with locked joints: at rest the ground carries the leg's weight plus the
/// human's load, so the vertical ground reaction equals (m_leg + share · m_body) g (static
/// balance of the free hip: its z stiffness is zero).
#[test]
fn quiet_standing_carries_the_supported_weight() {
    let cfg = standing(TerrainKind::Rigid);
    let mut p = plant(&cfg);
    let supported =
        (p.model().total_mass() + cfg.human.weight_share * cfg.human.body_mass_kg) * 9.81;
    let mut fz = Vec::new();
    for k in 0..3000 {
        p.sense().unwrap();
        let tau = lock(&p, [0.0, 0.0]);
        let t = p.step(tau).unwrap();
        if k >= 2500 {
            fz.push(t.ground_reaction[1]);
        }
    }
    let mean = fz.iter().sum::<f64>() / fz.len() as f64;
    assert!(
        ((mean - supported) / supported).abs() < 0.01,
        "ground reaction {mean:.2} N vs supported weight {supported:.2} N"
    );
}

struct Walk {
    truths: Vec<SimTruth>,
    strides: usize,
    deepest: f64,
    /// Mean forward speed of the hip over the walk (m/s).
    speed: f64,
    /// Lowest and highest hip height (m).
    hip_z: (f64, f64),
    /// The walking human's speed (m/s).
    human_speed: f64,
}

fn walk(seconds: f64, terrain: TerrainKind) -> Walk {
    let mut cfg = walking();
    cfg.terrain = terrain;
    let mut p = plant(&cfg);
    let pd = PdHarness::new();
    let n = (seconds * 1000.0) as usize;
    let mut truths = Vec::with_capacity(n);
    let mut strides = 0;
    let mut swing_cycles = 0;
    let mut hip_z = (f64::INFINITY, f64::NEG_INFINITY);
    let mut deepest = 0.0f64;
    let x0 = p.state().0[0];
    for _ in 0..n {
        p.sense().unwrap();
        let tau = pd.torque(&p);
        let t = *p.step(tau).unwrap();
        hip_z = (hip_z.0.min(t.q[1]), hip_z.1.max(t.q[1]));
        deepest = p.penetration().iter().fold(deepest, |m, d| m.max(*d));
        // A stride starts at a heel strike: stance after at least 250 ms of swing (a swing
        // lasts 40 % of the 1.2 s stride; toe scuffs shorter than that do not count).
        if t.domain == Domain::Stance.to_raw() {
            if swing_cycles >= 250 {
                strides += 1;
            }
            swing_cycles = 0;
        } else {
            swing_cycles += 1;
        }
        truths.push(t);
    }
    let human_speed = match p.human() {
        stance_plant::human::Human::Walk(w) => w.speed(),
        stance_plant::human::Human::Clock(c) => c.config().speed_mps,
    };
    Walk {
        speed: (p.state().0[0] - x0) / seconds,
        truths,
        strides,
        deepest,
        hip_z,
        human_speed,
    }
}

/// The hip moves on at the human's speed (within 10 %) and stays at walking height (between
/// 0.75 and 0.95 m: the reference's stance keeps it near 0.84 m; a fall or a collapsed knee
/// drops it).
fn assert_walks(w: &Walk, what: &str) {
    assert!(
        (w.speed - w.human_speed).abs() <= 0.1 * w.human_speed,
        "{what}: the hip moved at {:.3} m/s, the human walks at {:.3} m/s",
        w.speed,
        w.human_speed
    );
    assert!(
        w.hip_z.0 > 0.75 && w.hip_z.1 < 0.95,
        "{what}: hip height between {:.3} and {:.3} m",
        w.hip_z.0,
        w.hip_z.1
    );
}

fn bits(t: &SimTruth) -> Vec<u64> {
    t.q.iter()
        .chain(&t.qd)
        .chain(&t.interaction_wrench)
        .chain(&t.interaction_joint)
        .chain(&t.ground_reaction)
        .chain(&t.applied_torque)
        .map(|x| x.to_bits())
        .chain([t.header.seq, u64::from(t.domain), u64::from(t.terrain)])
        .collect()
}

#[test]
fn pd_walking_makes_ten_strides_without_falling_and_repeats_bit_for_bit() {
    let a = walk(13.0, TerrainKind::Rigid);
    assert!(
        a.strides >= 10,
        "{} strides detected from contact",
        a.strides
    );
    assert_walks(&a, "rigid");
    let b = walk(13.0, TerrainKind::Rigid);
    assert_eq!(a.truths.len(), b.truths.len());
    for (x, y) in a.truths.iter().zip(&b.truths) {
        assert_eq!(bits(x), bits(y), "cycle {} differs", x.header.seq);
    }
}

/// The same harness walks on every preset; the feet sink deeper the softer the ground.
#[test]
fn pd_walking_survives_every_terrain_and_sinks_deeper_on_softer_ground() {
    let mut last = 0.0;
    for terrain in TerrainKind::ALL {
        let w = walk(13.0, terrain);
        assert!(w.strides >= 10, "{}: {} strides", terrain.name(), w.strides);
        assert_walks(&w, terrain.name());
        assert!(
            w.deepest > last,
            "{}: deepest {} m",
            terrain.name(),
            w.deepest
        );
        last = w.deepest;
    }
}

/// Sub-step convergence: 10 sub-steps per cycle (the default) and 40 give nearly the same
/// walk, so the default step is inside the scheme's accurate range for the stiff contact.
#[test]
fn ten_substeps_agree_with_forty() {
    let run = |substeps: u32| {
        let mut cfg = walking();
        cfg.substeps = substeps;
        let mut p = plant(&cfg);
        let pd = PdHarness::new();
        let mut out = Vec::new();
        for _ in 0..2400 {
            p.sense().unwrap();
            let tau = pd.torque(&p);
            out.push(p.step(tau).unwrap().q);
        }
        out
    };
    let (coarse, fine) = (run(10), run(40));
    let worst = coarse
        .iter()
        .zip(&fine)
        .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs()))
        .fold(0.0f64, f64::max);
    assert!(worst < 0.01, "largest difference over two strides: {worst}");
}

/// `swing-knee-push`: from the first true toe-off of its window to the next true heel strike
/// the knee gets the push on top of the motor; before it the walk is bit for bit the
/// undisturbed one; the leg lands with the knee more flexed; it acts once.
#[test]
fn a_swing_knee_push_acts_from_toe_off_to_heel_strike_and_lands_the_knee_flexed() {
    use stance_plant::config::{FaultConfig, FaultKind};
    let torque = 40.0;
    let mut cfg = walking();
    cfg.faults = vec![FaultConfig {
        kind: FaultKind::SwingKneePush { torque },
        start_s: 1.5,
        duration_s: 3.0,
    }];
    let (mut calm, mut pushed) = (plant(&walking()), plant(&cfg));
    let pd = PdHarness::new();
    let (mut last_calm, mut last_pushed) = (Domain::Stance.to_raw(), Domain::Stance.to_raw());
    let mut parted = None;
    let mut landed = None;
    for k in 0..4000u64 {
        let same = calm.state() == pushed.state();
        let (tc, tp) = (pd.torque(&calm), pd.torque(&pushed));
        calm.step(tc).unwrap();
        pushed.step(tp).unwrap();
        if same && parted.is_none() && calm.state() != pushed.state() {
            // The first pushed cycle: from the same state, the push on the knee, after a true
            // toe-off at or after 1.5 s. (Within 2 N·m: the toe still grazes the ground at
            // toe-off, under the 10 N swing threshold, and its contact force answers the push
            // during the cycle's sub-steps.)
            let d = pushed.environment_generalized() - calm.environment_generalized();
            assert!((d[3] - torque).abs() < 2.0, "knee row {}", d[3]);
            assert_eq!(
                last_pushed,
                Domain::Swing.to_raw(),
                "cycle {k}: not in swing"
            );
            assert!(k as f64 * 1e-3 >= 1.5, "cycle {k}: before the window");
            parted = Some(k);
        }
        let (dc, dp) = (calm.truth().domain, pushed.truth().domain);
        if parted.is_some()
            && landed.is_none()
            && dp == Domain::Stance.to_raw()
            && last_pushed == Domain::Swing.to_raw()
        {
            landed = Some((k, pushed.truth().q[3]));
        }
        if let Some((_, q_pushed)) = landed
            && dc == Domain::Stance.to_raw()
            && last_calm == Domain::Swing.to_raw()
        {
            let q_calm = calm.truth().q[3];
            assert!(
                q_pushed - q_calm > 3f64.to_radians(),
                "landed with the knee at {q_pushed} rad, undisturbed {q_calm} rad"
            );
            break;
        }
        last_calm = dc;
        last_pushed = dp;
    }
    assert!(
        parted.is_some() && landed.is_some(),
        "{parted:?} {landed:?}"
    );
    // Once, from toe-off to heel strike only.
    let mut faults = stance_plant::faults::Faults::new(&cfg.faults);
    let t = |s: f64| (s * 1e9) as u64;
    assert_eq!(faults.swing_knee_push(t(1.0), true), 0.0);
    assert_eq!(
        faults.swing_knee_push(t(1.1), false),
        0.0,
        "toe-off before the window"
    );
    assert_eq!(faults.swing_knee_push(t(1.6), true), 0.0);
    assert_eq!(
        faults.swing_knee_push(t(2.0), false),
        torque,
        "toe-off in the window"
    );
    assert_eq!(faults.swing_knee_push(t(2.1), false), torque);
    assert_eq!(
        faults.swing_knee_push(t(2.4), true),
        0.0,
        "heel strike ends it"
    );
    assert_eq!(
        faults.swing_knee_push(t(3.0), false),
        0.0,
        "a second toe-off"
    );
}

/// The accelerometer reads the mean acceleration over its cycle: summed over a walk with heel
/// strikes on the rigid floor, the specific force rotated into the world (true pitch) minus
/// gravity, times the period, equals the IMU point's change of velocity, computed from the
/// truth with the model's socket Jacobian. A sample of the acceleration at t_k would miss
/// this by the impacts it aliases.
#[test]
fn the_accelerometer_reads_the_mean_acceleration_of_its_cycle() {
    let cfg = walking();
    let mut p = plant(&cfg);
    let pd = PdHarness::new();
    let socket = p.model().frame("socket").unwrap();
    let velocity = |p: &Plant| {
        let (q, qd) = p.state();
        let j = p
            .model()
            .kinematics(&q, &qd)
            .unwrap()
            .frame_jacobian(socket)
            .unwrap();
        let v = j * qd;
        [v.x, v.y]
    };
    let dt = PERIOD_NS as f64 * 1e-9;
    p.sense().unwrap();
    let start = velocity(&p);
    let mut sum = [0.0f64; 2];
    let mut heel_strikes = 0;
    let mut was_stance = true;
    for _ in 0..3000 {
        let t = p.step(pd.torque(&p)).unwrap();
        let stance = t.domain == stance_msgs::Domain::Stance.to_raw();
        heel_strikes += usize::from(stance && !was_stance);
        was_stance = stance;
        let r = p.sense().unwrap();
        let th = p.state().0[2];
        let [fx, _, fz] = r.imu.linear_acceleration;
        // Body → world for the thigh turned by θ about −y (sensors.rs).
        let (s, c) = th.sin_cos();
        sum[0] += (fx * c - fz * s) * dt;
        sum[1] += (fx * s + fz * c - 9.81) * dt;
    }
    // The readings of cycles 1..=3000 cover t_0 … t_3000.
    let end = velocity(&p);
    assert!(heel_strikes >= 2, "{heel_strikes} heel strikes in 3 s");
    for i in 0..2 {
        let dv = end[i] - start[i];
        assert!(
            (sum[i] - dv).abs() < 1e-6,
            "axis {i}: Σ a·T = {:.6} m/s, Δv = {dv:.6} m/s",
            sum[i]
        );
    }
}

/// The ground's force sampled at t_k (what `sim/truth` carries) is the force of the cycle: it
/// agrees with the cycle's sub-step mean in stance (away from the first cycles after a
/// touchdown, where the stiff contact rises by hundreds of N within one cycle). A friction
/// that alternates between its ±μF_n bounds from one sub-step to the next (an explicit viscous
/// slope too stiff for the light foot) makes the sample tens of times the mean.
#[test]
fn the_sampled_ground_force_is_the_cycles_force_in_stance() {
    for terrain in [TerrainKind::Rigid, TerrainKind::Sand] {
        let mut cfg = walking();
        cfg.terrain = terrain;
        let mut p = plant(&cfg);
        let pd = PdHarness::new();
        let (mut sq, mut n, mut worst) = ([0.0f64; 3], 0usize, [0.0f64; 3]);
        let mut stance_cycles = 0;
        for _ in 0..8000 {
            p.sense().unwrap();
            let tau = pd.torque(&p);
            let t = *p.step(tau).unwrap();
            if t.domain != Domain::Stance.to_raw() {
                stance_cycles = 0;
                continue;
            }
            stance_cycles += 1;
            if stance_cycles <= 20 {
                continue;
            }
            let mean = p.contact_generalized_mean();
            for (i, r) in [0usize, 1, 2].into_iter().enumerate() {
                let e = t.contact_joint[r] - mean[r];
                sq[i] += e * e;
                worst[i] = worst[i].max(e.abs());
            }
            n += 1;
        }
        let rms = sq.map(|s| (s / n as f64).sqrt());
        eprintln!("{terrain:?}: {n} cycles, sampled − mean RMS {rms:?}, worst {worst:?}");
        assert!(n > 1000, "{terrain:?}: {n} stance cycles");
        assert!(
            rms[0] < 10.0 && rms[1] < 20.0 && rms[2] < 10.0,
            "{terrain:?}: ground force at t_k − cycle mean RMS (x N, z N, pitch N·m) {rms:?}"
        );
    }
}
