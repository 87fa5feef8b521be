//! [`Plant`]: the leg of the URDF on its floating base at the hip, on compliant ground, driven
//! by the human at the socket and by the joint torques, advanced one cycle at a time.
//!
//! Cycle k: [`Plant::sense`] gives the readings of the state at t_k; [`Plant::step`] takes
//! the command for the cycle (zero-order hold over the whole period, clamped to the URDF
//! effort limits), records the truth of cycle k (state at t_k, the forces there, the torque
//! applied over the cycle) and integrates to t_{k+1} in sub-steps.

use crate::config::SimConfig;
use nalgebra::{Vector2, Vector3};
use stance_gait::data::GaitData;
use stance_gait::normative::build_from_gait_data;
use stance_gait::{BuildOptions, GaitReference};
use stance_model::{Coords, FrameId, Kinematics, Model};
use stance_msgs::{
    Actuation, ActuationSource, Command, CommandMode, Domain, Header, Role, SensorsRaw, SimTruth,
};

use crate::contact::{ContactForces, contact_forces, implicit_friction};
use crate::faults::Faults;
use crate::human::Human;
use crate::integrator::{Dynamics, semi_implicit_euler};
use crate::sensors::{SensorInput, SensorModel};
use crate::terrain::{Footprint, Terrain};
use crate::{N, SetupError, StepError};

/// Joint range stops: stiffness (N·m/rad) past the URDF limits. Public because how far a limp
/// joint's impact compresses the stop is physics the safety tests bound.
pub const STOP_STIFFNESS: f64 = 1000.0;
/// Joint range stops: damping (N·m·s/rad) past the URDF limits.
const STOP_DAMPING: f64 = 10.0;
/// Viscous friction of each joint (N·m·s/rad).
const JOINT_VISCOUS: f64 = 0.1;
/// Ground normal force (N) above which the foot counts as in stance (the true domain) …
pub const STANCE_THRESHOLD_N: f64 = 20.0;
/// … and below which it counts as in swing again: a foot that lingers on the ground near the
/// on-threshold at toe-off (soft ground holds the toe back) is one contact, not several.
pub const SWING_THRESHOLD_N: f64 = 10.0;

/// Frames the plant uses, looked up once.
#[derive(Debug, Clone, Copy)]
struct Frames {
    contacts: [FrameId; 2],
    socket: FrameId,
    ankle: FrameId,
}

/// The human's action at the socket at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Interaction {
    /// World Fx (N), Fz (N), planar moment (N·m, about −y) at the socket frame.
    wrench: Vector3<f64>,
    /// Jᵀ_socket · wrench.
    joint: Coords<N>,
}

/// The simulated plant.
#[derive(Debug, Clone)]
pub struct Plant {
    model: Model<N>,
    frames: Frames,
    terrain: Terrain,
    human: Human,
    sensors: SensorModel,
    faults: Faults,
    period_ns: u64,
    substeps: u32,
    effort: [f64; 2],
    lower: [f64; 2],
    upper: [f64; 2],
    k: u64,
    q: Coords<N>,
    qd: Coords<N>,
    qdd: Coords<N>,
    contact: ContactForces,
    /// The deepest sinkage of heel and toe since they touched down.
    footprints: [Footprint; 2],
    interaction: Interaction,
    motor: [f64; 2],
    truth: SimTruth,
    environment: Coords<N>,
    /// The true domain's hysteresis state: in contact.
    in_contact: bool,
    /// The human's generalized force averaged over the last cycle's sub-steps.
    interaction_mean: Coords<N>,
    /// Ground contact's generalized force (J_cᵀλ of heel and toe) averaged over the sub-steps
    /// of the last stepped cycle.
    contact_mean: Coords<N>,
    /// The last reading's cycle, the socket's world velocity then (m/s) and the IMU
    /// acceleration it reported (m/s²): the accelerometer reads the mean over its cycle.
    last_sense: Option<(u64, Vector2<f64>, Vector2<f64>)>,
}

impl Plant {
    /// Builds the plant from a loaded model, the parsed gait data, the prosthesis reference
    /// the set tracks (the walking human walks its gait) and the `[sim]` section, for a
    /// cycle of `period_ns`. The leg starts at heel strike of the gait (walking) or standing
    /// on a flat foot, touching the ground.
    pub fn new(
        model: Model<N>,
        gait: &GaitData,
        reference: &GaitReference,
        cfg: &SimConfig,
        period_ns: u64,
    ) -> Result<Self, SetupError> {
        if period_ns == 0 {
            return Err(SetupError::Period);
        }
        cfg.check_limits()?;
        let frames = Frames {
            contacts: [model.frame("heel")?, model.frame("toe")?],
            socket: model.frame("socket")?,
            ankle: model.frame("foot")?,
        };
        let limits = model.joint_limits();
        let effort = [limits[3].effort, limits[4].effort];
        let lower = [limits[3].lower, limits[4].lower];
        let upper = [limits[3].upper, limits[4].upper];
        let mut human = Human::new(&cfg.human, &model, reference, gait)?;
        let (mut q, qd) = human.start(lower, upper);
        // Lowest contact point on the ground.
        let lowest = frames
            .contacts
            .iter()
            .map(|id| model.frame_pose(&q, *id).map(|p| p.z))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|_| SetupError::InitialState)?
            .into_iter()
            .fold(f64::INFINITY, f64::min);
        q[1] -= lowest;
        let terrain = Terrain::new(cfg.terrain, *cfg.terrain_params());
        let mut plant = Self {
            model,
            frames,
            terrain,
            human,
            sensors: SensorModel::new(&cfg.sensors, cfg.seed),
            faults: Faults::new(&cfg.faults),
            period_ns,
            substeps: cfg.substeps.max(1),
            effort,
            lower,
            upper,
            k: 0,
            q,
            qd,
            qdd: Coords::<N>::zeros(),
            contact: ContactForces::default(),
            footprints: [Footprint::default(); 2],
            interaction: Interaction {
                wrench: Vector3::zeros(),
                joint: Coords::<N>::zeros(),
            },
            motor: [0.0; 2],
            truth: SimTruth::default(),
            environment: Coords::<N>::zeros(),
            in_contact: false,
            interaction_mean: Coords::<N>::zeros(),
            contact_mean: Coords::<N>::zeros(),
            last_sense: None,
        };
        // Forces at the initial state, so the first readings are consistent.
        let kin = plant
            .model
            .kinematics(&plant.q, &plant.qd)
            .map_err(|_| SetupError::InitialState)?;
        let (contact, interaction) = Self::forces(
            &mut plant.human,
            &plant.terrain,
            &mut plant.footprints,
            &plant.frames,
            (&plant.q, &plant.qd),
            &kin,
            0.0,
        )
        .map_err(|_| SetupError::InitialState)?;
        plant.contact = contact;
        plant.interaction = interaction;
        Ok(plant)
    }

    /// Builds the plant from the URDF text and the gait CSV text, with the reference fitted
    /// to that table with the default options (what a run without `[gait]` tracks).
    pub fn from_texts(
        urdf: &str,
        gait_csv: &str,
        cfg: &SimConfig,
        period_ns: u64,
    ) -> Result<Self, SetupError> {
        let model = Model::<N>::from_urdf_str(urdf)?;
        let gait = stance_gait::data::parse_gait_csv(gait_csv)?;
        let (reference, _) = build_from_gait_data(&gait, &BuildOptions::default())?;
        Self::new(model, &gait, &reference, cfg, period_ns)
    }

    /// The cycle about to run, k.
    pub fn cycle(&self) -> u64 {
        self.k
    }

    /// Simulated time t_k (s).
    pub fn time(&self) -> f64 {
        self.k as f64 * self.period_s()
    }

    fn period_s(&self) -> f64 {
        self.period_ns as f64 * 1e-9
    }

    /// True q and q̇ now.
    pub fn state(&self) -> (Coords<N>, Coords<N>) {
        (self.q, self.qd)
    }

    /// The model the plant integrates.
    pub fn model(&self) -> &Model<N> {
        &self.model
    }

    /// The human.
    pub fn human(&self) -> &Human {
        &self.human
    }

    /// The terrain.
    pub fn terrain(&self) -> &Terrain {
        &self.terrain
    }

    /// Penetration of the heel and the toe now (m, > 0 inside the ground).
    pub fn penetration(&self) -> [f64; 2] {
        [self.contact.points[0].depth, self.contact.points[1].depth]
    }

    /// Truth of the last stepped cycle.
    pub fn truth(&self) -> &SimTruth {
        &self.truth
    }

    /// The generalized force the plant's own physics applied over the last stepped cycle,
    /// besides the motor torque and the human's interaction force — ground contact (J_cᵀλ of
    /// heel and toe), joint range stops, joint viscous friction, injected torque disturbances
    /// — averaged over its sub-steps (N, N, N·m, N·m, N·m): the impulse-equivalent constant
    /// force of the cycle, which is what a velocity difference over the cycle sees (the stiff
    /// contact changes by hundreds of N within one cycle at heel strike, so its value at t_k
    /// would not be). Read-only, for checking estimators against the truth.
    pub fn environment_generalized(&self) -> Coords<N> {
        self.environment
    }

    /// The human's generalized force (Jᵀ_socket · wrench) averaged over the last stepped
    /// cycle's sub-steps: what a velocity difference over the cycle sees of it, where
    /// `sim/truth` samples it at t_k. Read-only, for checking estimators against the truth.
    pub fn interaction_generalized_mean(&self) -> Coords<N> {
        self.interaction_mean
    }

    /// The ground contact's generalized force (J_cᵀλ of heel and toe) averaged over the last
    /// stepped cycle's sub-steps, where `sim/truth` samples it at t_k. Read-only, for checking
    /// the truth and estimators.
    pub fn contact_generalized_mean(&self) -> Coords<N> {
        self.contact_mean
    }

    /// Per joint (knee, ankle): whether its emulated drive is off the bus now (a
    /// `drive-silent` fault active at t_k).
    pub fn drive_silent(&self) -> [bool; 2] {
        self.faults
            .drive_silent(self.k.saturating_mul(self.period_ns))
    }

    /// Torque limits of knee and ankle from the URDF (N·m).
    pub fn effort_limits(&self) -> [f64; 2] {
        self.effort
    }

    /// Contact and human forces at the state of `kin`, at time t.
    fn forces(
        human: &mut Human,
        terrain: &Terrain,
        footprints: &mut [Footprint; 2],
        frames: &Frames,
        state: (&Coords<N>, &Coords<N>),
        kin: &Kinematics<'_, N>,
        t: f64,
    ) -> Result<(ContactForces, Interaction), StepError> {
        let (q, qd) = state;
        let contact = contact_forces(kin, qd, &frames.contacts, terrain, footprints)?;
        let base = [q[0], q[1], q[2]];
        let base_v = [qd[0], qd[1], qd[2]];
        let f = human.force(t, &base, &base_v, &contact);
        // The human acts through the socket: find the socket wrench w whose generalized
        // force Jᵀ_socket w is f on the base coordinates (the socket is on the base body, so
        // the joint columns of its Jacobian are zero and the base block is unit triangular).
        let j = kin
            .frame_jacobian(frames.socket)
            .map_err(|_| StepError::Model)?;
        let wrench = Vector3::new(f[0], f[1], f[2] - j[(0, 2)] * f[0] - j[(1, 2)] * f[1]);
        let joint = j.transpose() * wrench;
        Ok((contact, Interaction { wrench, joint }))
    }

    /// Clamps a command to the effort limits; a non-finite entry becomes zero.
    pub fn clamp_torque(&self, cmd: [f64; 2]) -> [f64; 2] {
        let mut out = [0.0; 2];
        for j in 0..2 {
            out[j] = if cmd[j].is_finite() {
                cmd[j].clamp(-self.effort[j], self.effort[j])
            } else {
                0.0
            };
        }
        out
    }

    /// What the plant applies over the next step for the cycle owner's decision, and the
    /// owner's report of it for the next `sensors/raw`: `command` (on time or held, as
    /// `source` says) in its mode — its torque, −d q̇ at the joints' rates now, or zero —
    /// clamped like [`Self::clamp_torque`]; `None`: the owner's safe zero torque.
    pub fn applies(&self, decision: Option<(&Command, ActuationSource)>) -> ([f64; 2], Actuation) {
        let Some((c, source)) = decision else {
            return ([0.0; 2], Actuation::own(ActuationSource::Safe, [0.0; 2]));
        };
        let rates = [self.qd[3], self.qd[4]];
        let torque = self.clamp_torque(match c.mode() {
            Some(CommandMode::Torque) => c.torque,
            Some(CommandMode::Damping) => [-c.damping[0] * rates[0], -c.damping[1] * rates[1]],
            _ => [0.0; 2],
        });
        (torque, Actuation::of_command(source, c.header.seq, torque))
    }

    /// The readings of cycle k (state at t_k), with noise, bias, delay and faults.
    pub fn sense(&mut self) -> Result<SensorsRaw, StepError> {
        let kin = self
            .model
            .kinematics(&self.q, &self.qd)
            .map_err(|_| StepError::Model)?;
        let js = kin
            .frame_jacobian(self.frames.socket)
            .map_err(|_| StepError::Model)?;
        let jdqd = kin
            .frame_jdot_qdot(self.frames.socket)
            .map_err(|_| StepError::Model)?;
        // The accelerometer reads the mean acceleration over the cycle that ended at t_k,
        // (v(t_k) − v(t_k−1)) / T in the world, turned into the thigh at t_k below: a MEMS
        // IMU's decimation filter averages its kHz samples into one output. The sub-step
        // value at t_k would alias the contact's sub-millisecond impacts (on the rigid floor
        // a stride's mean of it was 2.2 m/s² off gravity).
        let v = js * self.qd;
        let v = Vector2::new(v.x, v.y);
        let a = match self.last_sense {
            Some((k, _, a)) if k == self.k => a,
            Some((k, v_prev, _)) if k + 1 == self.k => (v - v_prev) / self.period_s(),
            _ => {
                let a = js * self.qdd + jdqd;
                Vector2::new(a.x, a.y)
            }
        };
        self.last_sense = Some((self.k, v, a));
        let input = SensorInput {
            pitch: self.q[2],
            pitch_rate: self.qd[2],
            joint_pos: [self.q[3], self.q[4]],
            joint_vel: [self.qd[3], self.qd[4]],
            joint_torque: self.motor,
            imu_accel_world: a,
            gravity: self.model.gravity(),
            socket_force_world: Vector2::new(self.interaction.wrench.x, self.interaction.wrench.y),
            socket_moment: self.interaction.wrench.z,
            heel_toe_normal: [self.contact.points[0].fz, self.contact.points[1].fz],
        };
        let mut r = self.sensors.read(&input);
        self.faults
            .apply_to_reading(self.k.saturating_mul(self.period_ns), &mut r);
        r.header = Header::new(self.k, self.k * self.period_ns, Role::SimPlant);
        Ok(r)
    }

    /// Runs cycle k with the commanded joint torques (knee, ankle; N·m) and returns its truth.
    pub fn step(&mut self, command: [f64; 2]) -> Result<&SimTruth, StepError> {
        let motor = self.clamp_torque(command);
        let t0 = self.time();
        let t_ns = self.k.saturating_mul(self.period_ns);
        let mut disturbance = self.faults.torque_disturbance(t_ns);
        // The true contact of cycle k−1 (this cycle's is known after its first sub-step).
        disturbance[0] += self.faults.swing_knee_push(t_ns, self.in_contact);
        let h = self.period_s() / f64::from(self.substeps);
        let mut environment = Coords::<N>::zeros();
        let mut interaction_sum = Coords::<N>::zeros();
        let mut contact_sum = Coords::<N>::zeros();
        for i in 0..self.substeps {
            let t = t0 + f64::from(i) * h;
            let kin = self
                .model
                .kinematics(&self.q, &self.qd)
                .map_err(|_| StepError::Model)?;
            let (mut contact, interaction) = Self::forces(
                &mut self.human,
                &self.terrain,
                &mut self.footprints,
                &self.frames,
                (&self.q, &self.qd),
                &kin,
                t,
            )?;
            let mut tau = contact.generalized + interaction.joint;
            for j in 0..2 {
                let (qj, vj) = (self.q[3 + j], self.qd[3 + j]);
                let stop = if qj < self.lower[j] {
                    STOP_STIFFNESS * (self.lower[j] - qj) - STOP_DAMPING * vj
                } else if qj > self.upper[j] {
                    STOP_STIFFNESS * (self.upper[j] - qj) - STOP_DAMPING * vj
                } else {
                    0.0
                };
                tau[3 + j] += motor[j] + disturbance[j] + stop - JOINT_VISCOUS * vj;
            }
            let dynamics = Dynamics::at(&kin)?;
            let mut qdd = dynamics.accelerations(&tau);
            tau += implicit_friction(&mut contact, |x| dynamics.solve(x), &mut qdd, h);
            environment += tau - interaction.joint;
            interaction_sum += interaction.joint;
            contact_sum += contact.generalized;
            for j in 0..2 {
                environment[3 + j] -= motor[j];
            }
            if i == 0 {
                let ankle = kin
                    .frame_pose(self.frames.ankle)
                    .map_err(|_| StepError::Model)?;
                self.record_truth(
                    &contact,
                    &interaction,
                    Vector2::new(ankle.x, ankle.z),
                    motor,
                );
            }
            self.contact = contact;
            self.interaction = interaction;
            self.qdd = qdd;
            semi_implicit_euler(&mut self.q, &mut self.qd, &qdd, h);
        }
        if !(self.q.iter().chain(self.qd.iter()).all(|x| x.is_finite())) {
            return Err(StepError::Diverged);
        }
        self.environment = environment / f64::from(self.substeps);
        self.interaction_mean = interaction_sum / f64::from(self.substeps);
        self.contact_mean = contact_sum / f64::from(self.substeps);
        self.motor = motor;
        self.k += 1;
        Ok(&self.truth)
    }

    fn record_truth(
        &mut self,
        contact: &ContactForces,
        interaction: &Interaction,
        ankle: Vector2<f64>,
        motor: [f64; 2],
    ) {
        let grf = contact.ground_reaction(&ankle);
        let normal = contact.normal_total();
        self.in_contact = if self.in_contact {
            normal >= SWING_THRESHOLD_N
        } else {
            normal > STANCE_THRESHOLD_N
        };
        let domain = if self.in_contact {
            Domain::Stance
        } else {
            Domain::Swing
        };
        self.truth = SimTruth {
            header: Header::new(self.k, self.k * self.period_ns, Role::SimPlant),
            q: self.q.into(),
            qd: self.qd.into(),
            interaction_wrench: interaction.wrench.into(),
            interaction_joint: interaction.joint.into(),
            contact_joint: contact.generalized.into(),
            ground_reaction: grf.into(),
            applied_torque: motor,
            terrain: self.terrain.kind.id(),
            domain: domain.to_raw(),
        };
    }
}
