//! The fusion step: one `sensors/raw` sample and its time → [`State`].
//!
//! Order per step: time check → joints → contact load and domain → flat foot and pitch →
//! base x, z → phase τ → wrenches and terrain → scrub. Each part sets its validity bit only when all
//! its inputs were valid, finite and in range; every field whose bit is clear is published
//! as zero. A sample whose time does not advance is rejected whole (all bits clear).
//!
//! Contact load for the domain: the insole total when the insole is valid, else the axial
//! compression −Fz of the socket load cell (socket frame, the human's action on the
//! prosthesis, so compression is negative Fz), else none (domain unknown).

use stance_model::{FrameId, Model};
use stance_msgs::{
    Actuation, Domain, Header, N_DOF, Role, SensorsRaw, State, sensor_valid, state_valid,
};

use crate::base::{BaseEstimator, LegPose, Sole};
use crate::config::{ConfigError, FusionConfig};
use crate::domain::DomainDetector;
use crate::flat::{FlatFoot, FootAngle};
use crate::joints::JointFilter;
use crate::level::SoleLevel;
use crate::pitch::{ImuInput, PitchFilter};
use crate::sensed::load_cell_to_world;
use crate::wrench::{TerrainCue, ground_reaction, insole_total};

/// Why a fusion stage could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum FusionSetupError {
    /// The configuration is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The model lacks a frame fusion needs.
    #[error(
        "the model has no frame `{0}` (fusion needs `foot` on the ankle axis, `heel`, `toe` and `socket`)"
    )]
    MissingFrame(&'static str),
    /// The model could not be evaluated at the zero pose.
    #[error("the model could not be evaluated at q = 0")]
    Model,
}

/// Counts of what fusion refused, since construction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FusionCounters {
    /// Samples handled.
    pub samples: u64,
    /// Samples rejected whole: non-finite time or time not after the previous sample.
    pub rejected_time: u64,
    /// Gaps longer than `max_dt` (filters restarted).
    pub gaps: u64,
    /// Samples with invalid joint readings.
    pub invalid_joints: u64,
    /// Samples with no usable pitch.
    pub invalid_pitch: u64,
    /// Samples with no usable contact load.
    pub invalid_contact: u64,
    /// Samples with an invalid load cell.
    pub invalid_load_cell: u64,
    /// Samples with an invalid insole.
    pub invalid_insole: u64,
    /// Samples whose pitch was corrected by the flat-foot kinematics.
    pub flat_foot: u64,
    /// Samples on which a joint's encoder and drive velocity disagreed (a stuck encoder, a
    /// lying velocity); counted in `invalid_joints` too.
    pub joint_disagreements: u64,
    /// Contact loads that crossed a domain threshold and came back before the crossing was
    /// confirmed (`domain.stance_confirm`, `domain.swing_confirm`): ignored, not switched on.
    pub domain_flickers: u64,
    /// Samples whose domain was held over invalid contact sensing (`domain.invalid_hold`);
    /// counted in `invalid_contact` too.
    pub domain_held: u64,
}

/// The fusion stage: filters and their state.
#[derive(Debug, Clone)]
pub struct Fusion {
    config: FusionConfig,
    socket: FrameId,
    foot: FrameId,
    joints: JointFilter,
    pitch: PitchFilter,
    flat: FlatFoot,
    level: SoleLevel,
    /// A flat-foot fix since the last heel strike (a stance may hold several).
    flat_this_stance: bool,
    /// The last published base velocity x, z (m/s).
    last_base_velocity: Option<[f64; 2]>,
    domain: DomainDetector,
    base: BaseEstimator,
    terrain: TerrainCue,
    last_t: Option<f64>,
    counters: FusionCounters,
}

impl Fusion {
    /// Validates the configuration and looks up the model's frames (set-up; may fail).
    pub fn new(model: &Model<N_DOF>, config: FusionConfig) -> Result<Self, FusionSetupError> {
        config.validate()?;
        let frame = |n: &'static str| {
            model
                .frame(n)
                .map_err(|_| FusionSetupError::MissingFrame(n))
        };
        let socket = frame("socket")?;
        let foot = frame("foot")?;
        let heel = frame("heel")?;
        let toe = frame("toe")?;
        let sole = Sole::from_model(model, heel, toe).ok_or(FusionSetupError::Model)?;
        let foot_angle = FootAngle::from_model(model, foot).ok_or(FusionSetupError::Model)?;
        Ok(Self {
            config,
            socket,
            foot,
            joints: JointFilter::default(),
            pitch: PitchFilter::default(),
            flat: FlatFoot::new(foot_angle),
            level: SoleLevel::default(),
            flat_this_stance: false,
            last_base_velocity: None,
            domain: DomainDetector::default(),
            base: BaseEstimator::new(sole),
            terrain: TerrainCue::default(),
            last_t: None,
            counters: FusionCounters::default(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &FusionConfig {
        &self.config
    }

    /// What was refused so far.
    pub fn counters(&self) -> FusionCounters {
        FusionCounters {
            joint_disagreements: self.joints.disagreements(),
            ..self.counters
        }
    }

    /// The gyro-bias estimate on the pitch rate (rad/s).
    pub fn pitch_bias(&self) -> f64 {
        self.pitch.bias()
    }

    /// One step at time `t` (s; the fusion process passes the header's `stamp_ns` · 1e−9). Never
    /// panics, never allocates, never outputs a non-finite number.
    pub fn step(&mut self, model: &Model<N_DOF>, raw: &SensorsRaw, t: f64) -> State {
        self.counters.samples += 1;
        let mut header = Header::new(raw.header.seq, raw.header.origin_ns, Role::Fusion);
        header.stamp_ns = raw.header.stamp_ns;
        let mut s = State {
            header,
            domain: Domain::Unknown.to_raw(),
            applied: passed_on(&raw.applied),
            ..State::default()
        };
        let dt = match self.last_t {
            _ if !t.is_finite() => None,
            Some(last) if t <= last => None,
            Some(last) => Some(t - last),
            None => Some(0.0),
        };
        let Some(mut dt) = dt else {
            self.counters.rejected_time += 1;
            return s;
        };
        if dt > self.config.max_dt {
            self.counters.gaps += 1;
            self.joints.reset();
            self.pitch.reset_pitch();
            self.level.interrupt();
            dt = 0.0;
        }
        let first = self.last_t.is_none() || dt == 0.0;
        self.last_t = Some(t);
        let bits = raw.valid;
        let cfg = self.config;

        // Joints.
        let joints = self
            .joints
            .step(&cfg.joints, &raw.joints, bits, t, (!first).then_some(dt));
        match joints {
            Some(j) => {
                for (i, e) in j.iter().enumerate() {
                    if let (Some(q), Some(qd)) = (s.q.get_mut(3 + i), s.qd.get_mut(3 + i)) {
                        *q = e.position;
                        *qd = e.velocity;
                    }
                }
                s.valid |= state_valid::JOINTS;
            }
            None => self.counters.invalid_joints += 1,
        }

        // Contact load and domain.
        let insole = if bits & sensor_valid::INSOLE != 0 {
            insole_total(&cfg.insole, &raw.insole)
        } else {
            None
        };
        if insole.is_none() {
            self.counters.invalid_insole += 1;
        }
        let lc = &raw.load_cell;
        let lc_ok = bits & sensor_valid::LOAD_CELL != 0
            && lc
                .iter()
                .all(|v| v.is_finite() && v.abs() <= cfg.insole.max_force);
        if !lc_ok {
            self.counters.invalid_load_cell += 1;
        }
        let load = insole.or_else(|| lc_ok.then(|| -lc[2]));
        if load.is_none() {
            self.counters.invalid_contact += 1;
        }
        let d = self.domain.step(&cfg.domain, load, t);
        if d.flicker {
            self.counters.domain_flickers += 1;
        }
        if d.held {
            self.counters.domain_held += 1;
        }
        s.domain = d.domain.to_raw();
        s.domain_cycles = d.cycles;
        if d.domain != Domain::Unknown {
            s.valid |= state_valid::DOMAIN;
        }

        // Pitch: the gyro, corrected by the flat-foot kinematics in stance (or, long after
        // the last flat foot, by the accelerometer).
        let imu = &raw.imu;
        let gyro_y = (bits & sensor_valid::IMU_GYRO != 0).then_some(imu.angular_rate[1]);
        let pitch_rate = gyro_y
            .filter(|g| g.is_finite())
            .map(|g| -g - self.pitch.bias());
        let joint_state =
            (s.valid & state_valid::JOINTS != 0).then(|| ([s.q[3], s.q[4]], [s.qd[3], s.qd[4]]));
        let level_foot = self.flat.step(
            &cfg.pitch,
            d.domain == Domain::Stance,
            pitch_rate,
            joint_state,
            t,
        );
        // A stride for the sole's tilt runs from the first flat foot of one stance to the
        // first of the next (level.rs). There the tilt takes the stride's correction, the
        // pitch moves by the same and the base's pivot is placed afresh under the hip, so
        // that nothing jumps or slides; the base velocity is the kinematics' of the last
        // cycle, the foot already still.
        let heel_strike = d.switched && d.domain == Domain::Stance;
        if heel_strike {
            self.flat_this_stance = false;
        }
        if level_foot.is_some() && !self.flat_this_stance {
            self.flat_this_stance = true;
            let change = self
                .level
                .stride_boundary(&cfg.pitch, self.last_base_velocity);
            if change != 0.0 {
                self.pitch.shift(change);
                self.base.reanchor();
            }
        }
        // The sole stands at the tilt when flat.
        let flat_foot = level_foot.map(|p| p + self.level.tilt());
        if flat_foot.is_some() {
            self.counters.flat_foot += 1;
        }
        let accel_xz = (bits & sensor_valid::IMU_ACCEL != 0)
            .then_some((imu.linear_acceleration[0], imu.linear_acceleration[2]));
        let input = ImuInput {
            gyro_y,
            accel_xz,
            flat_foot,
        };
        let pitch = self.pitch.step(&cfg.pitch, input, dt);
        match pitch {
            Some(p) => {
                s.q[2] = p.pitch;
                s.qd[2] = p.rate;
                s.ground_angle = self.level.tilt();
                s.valid |= state_valid::PITCH;
            }
            None => self.counters.invalid_pitch += 1,
        }
        self.level
            .accumulate(&cfg.pitch, pitch.map(|p| p.pitch), accel_xz, dt);

        // Base position, phase: need joints and pitch.
        let kin_ok = s.valid & (state_valid::JOINTS | state_valid::PITCH)
            == (state_valid::JOINTS | state_valid::PITCH);
        if kin_ok {
            let pose = LegPose {
                angles: [s.q[2], s.q[3], s.q[4]],
                rates: [s.qd[2], s.qd[3], s.qd[4]],
                // To the ground under the foot, which stands at the sole's tilt when flat.
                foot_angle: s.q[2] + self.flat.foot().relative([s.q[3], s.q[4]])
                    - self.level.tilt(),
            };
            if let Some(b) = self.base.step(model, &cfg.base, d.domain, pose, dt) {
                s.q[0] = b.position.x;
                s.q[1] = b.position.y;
                s.qd[0] = b.velocity.x;
                s.qd[1] = b.velocity.y;
                s.valid |= state_valid::BASE_POSITION;
            }
            let mut q_phase = s.q;
            let phase = match d.domain {
                Domain::Stance => {
                    stance_gait::pitch_over_ground(&mut q_phase, self.level.tilt());
                    Some(&cfg.stance_phase)
                }
                Domain::Swing => Some(&cfg.swing_phase),
                Domain::Unknown => None,
            };
            if let Some(Ok(p)) = phase.map(|v| v.evaluate(q_phase.as_slice(), s.qd.as_slice())) {
                s.tau = p.tau;
                s.tau_dot = p.tau_dot;
                s.valid |= state_valid::PHASE;
            }
        } else {
            // Without joints or pitch the kinematic chain is unknown: no anchor survives.
            let _ = self
                .base
                .step(model, &cfg.base, Domain::Unknown, LegPose::default(), dt);
        }

        // Wrenches: the ground reaction needs the foot angle, the socket wrench the socket
        // angle; both are frame angles of the model at the estimated q.
        if s.valid & state_valid::PITCH != 0 {
            let q = stance_model::Coords::<N_DOF>::from(s.q);
            if lc_ok && let Ok(p) = model.frame_pose(&q, self.socket) {
                s.socket_wrench = load_cell_to_world(lc, p.angle);
                s.valid |= state_valid::SOCKET_WRENCH;
            }
            if insole.is_some()
                && s.valid & state_valid::JOINTS != 0
                && let Ok(p) = model.frame_pose(&q, self.foot)
            {
                s.ground_reaction = ground_reaction(&cfg.insole, &raw.insole, p.angle);
                s.valid |= state_valid::GROUND_REACTION;
            }
        }
        s.terrain = self.terrain.step(&cfg.insole, t, heel_strike, insole);
        if s.terrain != crate::wrench::terrain::UNKNOWN {
            s.valid |= state_valid::TERRAIN;
        }
        scrub(&mut s);
        self.last_base_velocity =
            (s.valid & state_valid::BASE_POSITION != 0).then_some([s.qd[0], s.qd[1]]);
        s
    }

    /// The sole's tilt estimate ψ̂ (rad, toe up) and the strides used and refused for it.
    pub fn sole_tilt(&self) -> (f64, (u64, u64)) {
        (self.level.tilt(), self.level.strides())
    }
}

/// Zeroes every field whose bit is clear and clears the bit of any non-finite field.
fn scrub(s: &mut State) {
    fn finite(v: &[f64]) -> bool {
        v.iter().all(|x| x.is_finite())
    }
    let groups: [(u32, bool); 5] = [
        (
            state_valid::BASE_POSITION,
            finite(&s.q[..2]) && finite(&s.qd[..2]),
        ),
        (
            state_valid::PITCH,
            s.q[2].is_finite() && s.qd[2].is_finite() && s.ground_angle.is_finite(),
        ),
        (state_valid::JOINTS, finite(&s.q[3..]) && finite(&s.qd[3..])),
        (
            state_valid::PHASE,
            s.tau.is_finite() && s.tau_dot.is_finite(),
        ),
        (
            state_valid::GROUND_REACTION | state_valid::SOCKET_WRENCH,
            finite(&s.ground_reaction) && finite(&s.socket_wrench),
        ),
    ];
    for (bit, ok) in groups {
        if !ok {
            s.valid &= !bit;
        }
    }
    let v = s.valid;
    let keep = |bit: u32| v & bit != 0;
    if !keep(state_valid::BASE_POSITION) {
        s.q[..2].fill(0.0);
        s.qd[..2].fill(0.0);
    }
    if !keep(state_valid::PITCH) {
        s.q[2] = 0.0;
        s.qd[2] = 0.0;
        s.ground_angle = 0.0;
    }
    if !keep(state_valid::JOINTS) {
        s.q[3..].fill(0.0);
        s.qd[3..].fill(0.0);
    }
    if !keep(state_valid::PHASE) {
        s.tau = 0.0;
        s.tau_dot = 0.0;
    }
    if !keep(state_valid::GROUND_REACTION) || !finite(&s.ground_reaction) {
        s.ground_reaction = [0.0; 3];
    }
    if !keep(state_valid::SOCKET_WRENCH) || !finite(&s.socket_wrench) {
        s.socket_wrench = [0.0; 3];
    }
    if !keep(state_valid::TERRAIN) {
        s.terrain = 0;
    }
}

/// The owner's report of what it applied, passed on to `state` as it came, except that a
/// non-finite torque (a corrupt or forged report) is passed on as a source no one knows
/// (`u32::MAX`, torque 0): force-est then refuses that cycle's estimate and counts it,
/// and `state` holds no non-finite number.
fn passed_on(applied: &Actuation) -> Actuation {
    if applied.torque.iter().all(|t| t.is_finite()) {
        *applied
    } else {
        Actuation {
            source: u32::MAX,
            ..Actuation::default()
        }
    }
}
