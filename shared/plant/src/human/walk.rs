//! The walking human (`sim.human.mode = "walk"`, the default): one gait with the
//! prosthesis, consistent by construction, with an impedance and the weight it bears on top.
//!
//! **Stance of the prosthesis.** The human's target is the posture the prosthesis reference
//! prescribes, placed on the stance foot: at stance progress σ ∈ [0, 1] (the stance phase
//! variable τ), knee and ankle are the reference's h(σ); the thigh pitch p is the one whose
//! hip-over-ankle distance is the phase variable's θ(σ) = θ⁺ + σ (θ⁻ − θ⁺), so the phase the
//! controller measures on the target posture is σ itself; the foot angle follows,
//! φ = p − knee + ankle, and forward kinematics from the foot's pivot on the ground (the heel
//! while φ > 0, the toe while φ < 0; near flat, heel and toe within 10 mm of each other, a
//! smooth blend of the two, the foot resting on both) gives the hip. σ is read off
//! the leg's state, not a clock: it is where the hip is, horizontally, over the stance foot
//! (the inverse of the target's hip x). The human pushes forward with damping toward its
//! push speed, D_x (v_p − ẋ), and pulls z and pitch toward the target at σ with the
//! impedance; the target's rates are its slopes times the σ̇ that the speed implies. v_p
//! starts at the walking speed v and adapts stride by stride, as a walker keeps a rhythm:
//! after a stance that took r times its share of the stride, v_p ← v_p √r (within 0.7–1.5 v).
//! Stance ends when σ reaches 1, or when the foot has left the ground late in stance (5 ms
//! without contact past σ = 0.7: the leg swings when the foot is off, not when a table says).
//!
//! **Swing of the prosthesis.** The human's other leg carries the hip: x moves on at the
//! walking speed, z goes from where stance left it to the height of the reference's
//! heel-strike posture with the heel on the ground (5 mm lower, so the heel lands), plus the
//! pelvic excursion in the middle; the thigh follows the gait data's hip angle over
//! 60–100 % of the stride, rescaled to the swing phase variable's end points (its shape is
//! the data's, its ends are the reference's). Swing runs on a clock: it lasts what is left
//! of the stride period T = 120 / cadence after the stance (nominally (1 − 0.6) T, kept
//! within 0.75–1.5 times that), so the human keeps its cadence when the leg leaves the
//! ground early or late; if the foot has not landed at its end, the hip keeps lowering
//! (10 cm/s, at most 5 cm) until it does. A contact after half the swing is the heel strike.
//!
//! **Weight bearing.** share · m · g · sin(π σ) downward through stance, scaled down while the
//! ground carries less than 50 N (a foot in the air is never pushed into the ground).
//!
//! **Speed.** The gait fixes the stride: the hip advances Δx over the stance foot along the
//! reference (≈ 0.76 m for Winter's data on the shipped leg), in the stance share (60 %) of the
//! stride period T = 120 / cadence, so v = Δx / (0.6 T) (≈ 1.06 m/s at 100 steps/min). The
//! configured cadence sets the pace; `speed_mps` is for the clock-driven human only.
//!
//! At each switch (heel strike, toe-off) the new phase's force is blended in from the last
//! one over 30 ms, so the interaction force has no step.
//!
//! The impedance and the load are the interaction force F the controller does not know.

use crate::config::HumanConfig;
use stance_gait::data::GaitData;
use stance_gait::{DesiredOutput, GaitReference, Joint, Phase, PhaseKind};
use stance_model::{Coords, FrameId, Model};

use super::HumanSetupError;
use super::table::Table;
use crate::N;
use crate::contact::ContactForces;

/// Toe-off at this share of the stride (the gait data's).
pub const TOE_OFF: f64 = 0.6;
/// Samples of the stance and swing tables.
const SAMPLES: usize = 201;
/// Below this ground normal force (N) the load is scaled down.
const LOAD_GATE_N: f64 = 50.0;
/// A contact above this (N) is ground contact for the human's transitions.
const CONTACT_N: f64 = 20.0;
/// Stance ends this long (s) after contact was lost late in stance.
const LIFT_S: f64 = 0.005;
/// ... when σ is past this.
const LIFT_SIGMA: f64 = 0.7;
/// The heel-strike height target is this far (m) below touching.
const LANDING_PRESS_M: f64 = 0.005;
/// After the swing clock runs out, the hip lowers at this rate (m/s) …
const REACH_RATE: f64 = 0.1;
/// … by at most this much (m).
const REACH_MAX_M: f64 = 0.05;
/// A contact counts as heel strike after this share of the swing.
const SWING_MIN: f64 = 0.5;
/// The adapted push speed stays within these multiples of the walking speed.
const PUSH_LOWEST: f64 = 0.7;
const PUSH_HIGHEST: f64 = 1.5;
/// A swing lasts at least this share of the nominal swing time …
const SWING_SHORTEST: f64 = 0.75;
/// … and at most this share, whatever the stance before it took.
const SWING_LONGEST: f64 = 1.5;
/// At heel strike and toe-off the new phase's force is blended in from the old one's over
/// this long (s): the targets of stance and swing do not meet exactly, and a step of a few
/// hundred N within a sub-step is not what a human's hip does.
const SWITCH_BLEND_S: f64 = 0.03;
/// The swing thigh target blends from where stance left it over this share of the swing.
const SWING_BLEND: f64 = 0.25;
/// Gravity (m/s²) for the body-weight share.
const G: f64 = 9.81;

/// Where the human is in its stride.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WalkPhase {
    /// Prosthesis stance on the foot placed at `anchor_x` (the heel's x with the foot flat).
    Stance {
        /// Heel strike (s).
        since: f64,
        /// World x (m) of the heel when the foot is flat.
        anchor_x: f64,
        /// When contact was lost (s), while it stays lost.
        lost_since: Option<f64>,
    },
    /// Prosthesis swing, started at `t0` from the hip state there.
    Swing {
        /// Start (s).
        t0: f64,
        /// How long this swing lasts on the clock (s): what is left of the stride period
        /// after the stance, so that the human keeps its cadence.
        duration: f64,
        /// Hip x, z (m) and pitch (rad) at the start.
        start: [f64; 3],
    },
}

/// The hip pose along the stance, relative to the stance foot.
#[derive(Debug, Clone, PartialEq)]
struct StancePath {
    /// Hip x − anchor x (m), strictly increasing in σ.
    x: Table,
    /// Hip height above the foot's pivot on the ground (m).
    z: Table,
    /// Thigh pitch (rad).
    pitch: Table,
    /// Knee and ankle of the reference (rad), for the initial posture.
    knee: Table,
    ankle: Table,
}

/// The walking human.
#[derive(Debug, Clone)]
pub struct WalkHuman {
    cfg: HumanConfig,
    stance: StancePath,
    /// Swing thigh target over the swing ψ ∈ [0, 1] (rad).
    swing_pitch: Table,
    swing_s: f64,
    /// Heel-to-toe distance with the foot flat (m).
    sole_m: f64,
    /// Walking speed (m/s): the stance advance over the stance share of the stride.
    speed: f64,
    /// The speed the human pushes toward in stance (m/s): `speed`, adapted stride by stride
    /// so that stance lasts its share of the stride.
    push: f64,
    phase: WalkPhase,
    /// Height of the ground under the stance foot's pivot (m).
    ground_z: f64,
    /// The force of the last call (N, N, N·m).
    last_force: [f64; 3],
    /// At a switch of phase: when, and the force then; the new phase's force is blended in
    /// from it.
    blend_from: Option<(f64, [f64; 3])>,
}

/// The stance reference's desired (knee, ankle) at phase τ.
fn reference_joints(reference: &GaitReference, tau: f64) -> Result<[f64; 2], HumanSetupError> {
    let r = &reference.stance;
    let phase = Phase {
        tau,
        tau_raw: tau,
        ..Phase::default()
    };
    let mut out = [DesiredOutput::default(); 2];
    let n = r.outputs().len();
    if n > 2 {
        return Err(HumanSetupError::Outputs);
    }
    r.evaluate_at(&phase, &mut out[..n])
        .map_err(|_| HumanSetupError::Reference)?;
    let find = |j: Joint| {
        r.outputs()
            .iter()
            .position(|o| o.joint == j)
            .map(|i| out[i].y)
    };
    match (find(Joint::Knee), find(Joint::Ankle)) {
        (Some(k), Some(a)) => Ok([k, a]),
        _ => Err(HumanSetupError::Outputs),
    }
}

/// The thigh pitch whose phase-variable value is θ with the knee at `knee`.
fn pitch_for(kind: PhaseKind, theta: f64, knee: f64) -> Result<f64, HumanSetupError> {
    match kind {
        PhaseKind::ThighAngle => Ok(theta),
        PhaseKind::HipOverAnkle {
            thigh_length: lt,
            shank_length: ls,
        } => {
            // θ(p) = −L_t sin p − L_s sin(p − knee), decreasing in p for |p|, |p − knee| < 90°.
            let mut p = 0.0f64;
            for _ in 0..50 {
                let f = -lt * p.sin() - ls * (p - knee).sin() - theta;
                let df = -lt * p.cos() - ls * (p - knee).cos();
                if df >= -1e-6 {
                    return Err(HumanSetupError::Phase);
                }
                let step = f / df;
                p -= step;
                if step.abs() < 1e-13 {
                    return Ok(p);
                }
            }
            Err(HumanSetupError::Phase)
        }
    }
}

/// Heel and toe heights (m) this close count as a flat foot resting on both.
pub const PIVOT_BLEND_M: f64 = 0.010;

/// How much of the stance target's pivot is the toe (0: the heel, 1: the toe) when the heel
/// is `heel_above_toe` (m) higher than the toe: the lower point, blended smoothly (C¹) over
/// ±[`PIVOT_BLEND_M`]. The reference's foot angle wobbles within ±0.03 rad around flat
/// through mid-stance (σ ≈ 0.2–0.65) and crosses zero three times; with a hard switch each
/// crossing stepped the hip's target height rate by 0.1–0.2 m/s, which the human's z damping
/// turned into 100–230 N steps of its force on the leg.
fn toe_share(heel_above_toe: f64) -> f64 {
    let b = ((heel_above_toe / PIVOT_BLEND_M + 1.0) / 2.0).clamp(0.0, 1.0);
    b * b * (3.0 - 2.0 * b)
}

impl WalkHuman {
    /// Builds the human's gait from the prosthesis reference, the model's foot and the gait
    /// data's swing hip shape.
    pub fn new(
        cfg: &HumanConfig,
        model: &Model<N>,
        reference: &GaitReference,
        gait: &GaitData,
    ) -> Result<Self, HumanSetupError> {
        let heel = model.frame("heel").map_err(|_| HumanSetupError::Frames)?;
        let toe = model.frame("toe").map_err(|_| HumanSetupError::Frames)?;
        let pose = |q: &Coords<N>, id: FrameId| {
            model
                .frame_pose(q, id)
                .map_err(|_| HumanSetupError::Reference)
        };
        let zero = Coords::<N>::zeros();
        let sole = pose(&zero, toe)?.x - pose(&zero, heel)?.x;
        let phase = reference.stance.phase();
        let (th0, th1) = (phase.theta_start(), phase.theta_end());
        let mut rows = Vec::with_capacity(SAMPLES);
        for i in 0..SAMPLES {
            let sigma = i as f64 / (SAMPLES - 1) as f64;
            let [knee, ankle] = reference_joints(reference, sigma)?;
            let p = pitch_for(phase.kind(), th0 + sigma * (th1 - th0), knee)?;
            let q = Coords::<N>::from([0.0, 0.0, p, knee, ankle]);
            let (h, t) = (pose(&q, heel)?, pose(&q, toe)?);
            // The lower of heel and toe is the pivot; the toe sits `sole` ahead of the
            // anchor (the heel's place with the foot flat). Near flat the pivot is a smooth
            // blend of the two (`toe_share`): a hard switch put a kink in the hip's height at
            // every sign change of the foot angle.
            let w = toe_share(h.z - t.z);
            let x = (1.0 - w) * -h.x + w * (sole - t.x);
            let pz = (1.0 - w) * h.z + w * t.z;
            rows.push([x, -pz, p, knee, ankle]);
        }
        let col = |c: usize| {
            Table::sample(SAMPLES, |u| {
                rows[((u * (SAMPLES - 1) as f64).round()) as usize][c]
            })
        };
        let stance = StancePath {
            x: col(0),
            z: col(1),
            pitch: col(2),
            knee: col(3),
            ankle: col(4),
        };
        if !stance.x.strictly_increasing() {
            return Err(HumanSetupError::NotProgressing);
        }
        let sw = reference.swing.phase();
        if sw.kind() != PhaseKind::ThighAngle {
            return Err(HumanSetupError::SwingPhase);
        }
        let (p_to, p_hs) = (sw.theta_start(), sw.theta_end());
        let hip = |s: f64| gait_hip(gait, s);
        let (h_to, h_hs) = (hip(TOE_OFF), hip(1.0));
        if (h_hs - h_to).abs() < 1e-6 {
            return Err(HumanSetupError::SwingPhase);
        }
        let swing_pitch = Table::sample(SAMPLES, |psi| {
            let shape = (hip(TOE_OFF + psi * (1.0 - TOE_OFF)) - h_to) / (h_hs - h_to);
            p_to + (p_hs - p_to) * shape
        });
        let mut human = Self {
            cfg: *cfg,
            stance,
            swing_pitch,
            swing_s: (1.0 - TOE_OFF) * 120.0 / cfg.cadence_spm,
            sole_m: sole,
            speed: 0.0,
            push: 0.0,
            phase: WalkPhase::Stance {
                since: 0.0,
                anchor_x: 0.0,
                lost_since: None,
            },
            ground_z: 0.0,
            last_force: [0.0; 3],
            blend_from: None,
        };
        human.speed = human.stance_advance() / (TOE_OFF * human.stride_period());
        human.push = human.speed;
        Ok(human)
    }

    /// Walking speed (m/s): the hip's advance over the stance foot along the reference,
    /// over the stance share (60 %) of the stride period of `cadence_spm` — the speed at
    /// which this gait has that cadence.
    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// The configuration.
    pub fn config(&self) -> &HumanConfig {
        &self.cfg
    }

    /// How far the hip moves forward over the stance foot from heel strike to toe-off
    /// along the reference's posture (m).
    pub fn stance_advance(&self) -> f64 {
        self.stance.x.eval(1.0).0 - self.stance.x.eval(0.0).0
    }

    /// The human's stance target at stance progress σ ∈ [0, 1]: hip x ahead of the anchor
    /// (the heel's place with the foot flat) and hip height above the foot's pivot (m), thigh
    /// pitch, knee and ankle (rad).
    pub fn stance_posture(&self, sigma: f64) -> [f64; 5] {
        let s = &self.stance;
        [
            s.x.eval(sigma).0,
            s.z.eval(sigma).0,
            s.pitch.eval(sigma).0,
            s.knee.eval(sigma).0,
            s.ankle.eval(sigma).0,
        ]
    }

    /// Where the human is in its stride.
    pub fn phase(&self) -> WalkPhase {
        self.phase
    }

    /// Stride period T (s) of the configured cadence.
    pub fn stride_period(&self) -> f64 {
        120.0 / self.cfg.cadence_spm
    }

    /// The heel-strike posture (q, q̇) of the gait with the hip at x = 0, moving at the
    /// walking speed; z is relative to the foot's pivot (the plant puts the foot on the
    /// ground). Starts the human's stance on that foot.
    pub fn start(&mut self) -> (Coords<N>, Coords<N>) {
        let s = &self.stance;
        let (x, dx) = s.x.eval(0.0);
        let rate = self.speed / dx.max(0.05);
        let at = |t: &Table| t.eval(0.0);
        let (z, dz) = at(&s.z);
        let (p, dp) = at(&s.pitch);
        let (k, dk) = at(&s.knee);
        let (a, da) = at(&s.ankle);
        self.phase = WalkPhase::Stance {
            since: 0.0,
            anchor_x: -x,
            lost_since: None,
        };
        (
            Coords::<N>::from([0.0, z, p, k, a]),
            Coords::<N>::from([self.speed, dz * rate, dp * rate, dk * rate, da * rate]),
        )
    }

    /// Updates the stride phase from the leg's state and returns the human's generalized
    /// force on the base coordinates (x: N, z: N, pitch: N·m) at time t.
    pub fn force(
        &mut self,
        t: f64,
        pos: &[f64; 3],
        vel: &[f64; 3],
        contact: &ContactForces,
    ) -> [f64; 3] {
        let normal = contact.normal_total();
        let before = self.phase;
        self.transition(t, pos, contact);
        if core::mem::discriminant(&before) != core::mem::discriminant(&self.phase) {
            self.blend_from = Some((t, self.last_force));
        }
        let f = self.phase_force(t, pos, vel, normal);
        let out = match self.blend_from {
            Some((t0, from)) if t - t0 < SWITCH_BLEND_S => {
                let b = ((t - t0) / SWITCH_BLEND_S).clamp(0.0, 1.0);
                let w = b * b * (3.0 - 2.0 * b);
                core::array::from_fn(|i| from[i] + w * (f[i] - from[i]))
            }
            _ => f,
        };
        self.last_force = out;
        out
    }

    /// The force of the current phase's targets.
    fn phase_force(&self, t: f64, pos: &[f64; 3], vel: &[f64; 3], normal: f64) -> [f64; 3] {
        let c = &self.cfg;
        let (k, d) = (c.stiffness, c.damping);
        let v = self.push;
        match self.phase {
            WalkPhase::Stance { anchor_x, .. } => {
                let s = &self.stance;
                let sigma = s.x.inverse(pos[0] - anchor_x);
                let (_, dx) = s.x.eval(sigma);
                let rate = if sigma < 1.0 { v / dx.max(0.05) } else { 0.0 };
                let (z, dz) = s.z.eval(sigma);
                let (p, dp) = s.pitch.eval(sigma);
                let z_d = self.ground_z + z;
                let load = c.weight_share
                    * c.body_mass_kg
                    * G
                    * (core::f64::consts::PI * sigma).sin().max(0.0)
                    * (normal / LOAD_GATE_N).clamp(0.0, 1.0);
                [
                    d[0] * (v - vel[0]),
                    k[1] * (z_d - pos[1]) + d[1] * (dz * rate - vel[1]) - load,
                    k[2] * (p - pos[2]) + d[2] * (dp * rate - vel[2]),
                ]
            }
            WalkPhase::Swing {
                t0,
                duration,
                start,
            } => {
                let (x_d, z_d, p_d) = self.swing_target(t - t0, duration, &start);
                [
                    k[0] * (x_d[0] - pos[0]) + d[0] * (x_d[1] - vel[0]),
                    k[1] * (z_d[0] - pos[1]) + d[1] * (z_d[1] - vel[1]),
                    k[2] * (p_d[0] - pos[2]) + d[2] * (p_d[1] - vel[2]),
                ]
            }
        }
    }

    /// Swing targets (value, rate) of x, z and pitch, `dt` after the swing started.
    fn swing_target(&self, dt: f64, t_sw: f64, start: &[f64; 3]) -> ([f64; 2], [f64; 2], [f64; 2]) {
        let c = &self.cfg;
        let psi = dt / t_sw;
        let x = [start[0] + self.speed * dt, self.speed];
        let z_hs = self.ground_z + self.stance.z.eval(0.0).0 - LANDING_PRESS_M;
        let z = if psi < 1.0 {
            let smooth = psi * psi * (3.0 - 2.0 * psi);
            let d_smooth = 6.0 * psi * (1.0 - psi) / t_sw;
            let e = c.vertical_excursion_m;
            let arg = core::f64::consts::PI * psi;
            [
                start[1] + (z_hs - start[1]) * smooth + e * arg.sin().powi(2),
                (z_hs - start[1]) * d_smooth
                    + e * 2.0 * arg.sin() * arg.cos() * core::f64::consts::PI / t_sw,
            ]
        } else {
            let reach = REACH_RATE * (dt - t_sw);
            if reach < REACH_MAX_M {
                [z_hs - reach, -REACH_RATE]
            } else {
                [z_hs - REACH_MAX_M, 0.0]
            }
        };
        let (p, dp) = self.swing_pitch.eval(psi);
        let (p_to, _) = self.swing_pitch.eval(0.0);
        // Blend from where stance left the thigh to the swing path.
        let b = (psi / SWING_BLEND).clamp(0.0, 1.0);
        let w = 1.0 - b * b * (3.0 - 2.0 * b);
        let dw = if b < 1.0 {
            -6.0 * b * (1.0 - b) / (SWING_BLEND * t_sw)
        } else {
            0.0
        };
        let off = start[2] - p_to;
        let pitch = [p + off * w, dp / t_sw + off * dw];
        (x, z, pitch)
    }

    fn transition(&mut self, t: f64, pos: &[f64; 3], contact: &ContactForces) {
        let normal = contact.normal_total();
        let (stride, swing_s) = (self.stride_period(), self.swing_s);
        let touching = normal > CONTACT_N;
        match &mut self.phase {
            WalkPhase::Stance {
                since,
                anchor_x,
                lost_since,
            } => {
                // The pivot: the lowest point in contact sets the ground's height.
                let [heel, toe] = contact.points;
                if heel.depth > 0.0 || toe.depth > 0.0 {
                    self.ground_z = heel.position.y.min(toe.position.y);
                }
                let sigma = self.stance.x.inverse(pos[0] - *anchor_x);
                if touching {
                    *lost_since = None;
                }
                let lost = *lost_since.get_or_insert(t);
                let lifted = !touching && t - lost >= LIFT_S && sigma > LIFT_SIGMA;
                if sigma >= 1.0 || lifted {
                    let took = t - *since;
                    // Keep the rhythm: push a little harder after a slow stance, less after
                    // a quick one (half the timing error per stride, within bounds).
                    let ratio = (took / (TOE_OFF * stride)).clamp(0.5, 2.0);
                    self.push = (self.push * ratio.sqrt())
                        .clamp(PUSH_LOWEST * self.speed, PUSH_HIGHEST * self.speed);
                    let left = stride - took;
                    self.phase = WalkPhase::Swing {
                        t0: t,
                        duration: left.clamp(SWING_SHORTEST * swing_s, SWING_LONGEST * swing_s),
                        start: [pos[0], pos[1], pos[2]],
                    };
                }
            }
            WalkPhase::Swing { t0, duration, .. } => {
                if touching && (t - *t0) >= SWING_MIN * *duration {
                    let [heel, toe] = contact.points;
                    let anchor_x = if heel.fz > 0.0 || toe.fz <= 0.0 {
                        heel.position.x
                    } else {
                        toe.position.x - self.sole_m
                    };
                    self.ground_z = heel.position.y.min(toe.position.y);
                    self.phase = WalkPhase::Stance {
                        since: t,
                        anchor_x,
                        lost_since: None,
                    };
                }
            }
        }
    }
}

/// The gait data's hip angle at stride share s ∈ [0, 1] (rad), linear between samples,
/// periodic.
fn gait_hip(gait: &GaitData, s: f64) -> f64 {
    let p = &gait.percent;
    let n = p.len().min(gait.hip.len());
    if n < 2 {
        return gait.hip.first().copied().unwrap_or(0.0);
    }
    let x = 100.0 * s.clamp(0.0, 1.0);
    let i = p[..n]
        .partition_point(|&v| v <= x)
        .saturating_sub(1)
        .min(n - 2);
    let w = ((x - p[i]) / (p[i + 1] - p[i]).max(1e-9)).clamp(0.0, 1.0);
    gait.hip[i] + w * (gait.hip[i + 1] - gait.hip[i])
}
