//! Sensors as real ones report: quantised encoders, joint velocity and torque, a thigh IMU,
//! the socket load cell and an 8-cell insole — each group with its own white noise, bias and
//! delay (whole cycles, from a ring of past readings). Faults are applied afterwards
//! ([`crate::faults`]).

use crate::config::{MAX_SENSOR_DELAY, SensorGroup, SensorsConfig};
use nalgebra::Vector2;
use stance_msgs::{INSOLE_CELLS, SensorsRaw, sensor_valid};

use crate::rng::Rng;

/// Ring depth: one more than the longest delay.
const RING: usize = MAX_SENSOR_DELAY as usize + 1;
/// Drive temperature reported (°C): the plant has no thermal model.
const TEMPERATURE_C: f64 = 30.0;

/// What the sensors see at t_k (true values).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorInput {
    /// Thigh pitch (rad).
    pub pitch: f64,
    /// Pitch rate (rad/s).
    pub pitch_rate: f64,
    /// Knee, ankle angle (rad).
    pub joint_pos: [f64; 2],
    /// Knee, ankle rate (rad/s).
    pub joint_vel: [f64; 2],
    /// Torque at the joints (N·m).
    pub joint_torque: [f64; 2],
    /// Acceleration of the IMU point, world x and z (m/s²): the mean over the cycle ending now.
    pub imu_accel_world: Vector2<f64>,
    /// Gravity, world x and z (m/s²).
    pub gravity: Vector2<f64>,
    /// Interaction force of the human on the socket, world x and z (N).
    pub socket_force_world: Vector2<f64>,
    /// Its planar moment (N·m, about −y).
    pub socket_moment: f64,
    /// Normal force at the heel and the toe (N).
    pub heel_toe_normal: [f64; 2],
}

/// The validity bits of one sensor group.
pub const fn group_bits(group: SensorGroup) -> u32 {
    use sensor_valid as v;
    match group {
        SensorGroup::Encoder => v::JOINT_POSITION | (v::JOINT_POSITION << 1),
        SensorGroup::JointVelocity => v::JOINT_VELOCITY | (v::JOINT_VELOCITY << 1),
        SensorGroup::JointTorque => v::JOINT_TORQUE | (v::JOINT_TORQUE << 1),
        SensorGroup::Orientation => v::IMU_ORIENTATION,
        SensorGroup::Gyro => v::IMU_GYRO,
        SensorGroup::Accel => v::IMU_ACCEL,
        SensorGroup::LoadCell => v::LOAD_CELL,
        SensorGroup::Insole => v::INSOLE,
    }
}

/// Every bit the plant sets when all sensors are healthy.
pub const ALL_VALID: u32 = {
    let mut bits = sensor_valid::JOINT_TEMPERATURE | (sensor_valid::JOINT_TEMPERATURE << 1);
    let mut i = 0;
    while i < SensorGroup::ALL.len() {
        bits |= group_bits(SensorGroup::ALL[i]);
        i += 1;
    }
    bits
};

/// Copies one group's numbers from `from` into `to`.
pub fn copy_group(group: SensorGroup, from: &SensorsRaw, to: &mut SensorsRaw) {
    match group {
        SensorGroup::Encoder => {
            for j in 0..2 {
                to.joints[j].position = from.joints[j].position;
            }
        }
        SensorGroup::JointVelocity => {
            for j in 0..2 {
                to.joints[j].velocity = from.joints[j].velocity;
            }
        }
        SensorGroup::JointTorque => {
            for j in 0..2 {
                to.joints[j].torque = from.joints[j].torque;
            }
        }
        SensorGroup::Orientation => to.imu.orientation = from.imu.orientation,
        SensorGroup::Gyro => to.imu.angular_rate = from.imu.angular_rate,
        SensorGroup::Accel => to.imu.linear_acceleration = from.imu.linear_acceleration,
        SensorGroup::LoadCell => to.load_cell = from.load_cell,
        SensorGroup::Insole => to.insole = from.insole,
    }
}

/// Sets every number of one group to `value`.
pub fn fill_group(group: SensorGroup, value: f64, to: &mut SensorsRaw) {
    match group {
        SensorGroup::Encoder => to.joints.iter_mut().for_each(|j| j.position = value),
        SensorGroup::JointVelocity => to.joints.iter_mut().for_each(|j| j.velocity = value),
        SensorGroup::JointTorque => to.joints.iter_mut().for_each(|j| j.torque = value),
        SensorGroup::Orientation => to.imu.orientation = [value; 4],
        SensorGroup::Gyro => to.imu.angular_rate = [value; 3],
        SensorGroup::Accel => to.imu.linear_acceleration = [value; 3],
        SensorGroup::LoadCell => to.load_cell = [value; 6],
        SensorGroup::Insole => {
            to.insole.cells = [value; INSOLE_CELLS];
            to.insole.total = value;
        }
    }
}

/// Share of the heel (index 0) and toe (index 1) force taken by each insole cell: linear
/// in the cell's position between the two points, each row summing to 1.
fn cell_weights() -> [[f64; INSOLE_CELLS]; 2] {
    let mut w = [[0.0; INSOLE_CELLS]; 2];
    let n = INSOLE_CELLS as f64;
    let (mut sh, mut st) = (0.0, 0.0);
    for i in 0..INSOLE_CELLS {
        let s = (i as f64 + 0.5) / n;
        w[0][i] = 1.0 - s;
        w[1][i] = s;
        sh += 1.0 - s;
        st += s;
    }
    for i in 0..INSOLE_CELLS {
        w[0][i] /= sh;
        w[1][i] /= st;
    }
    w
}

/// The sensor suite.
#[derive(Debug, Clone)]
pub struct SensorModel {
    cfg: SensorsConfig,
    rng: Rng,
    ring: [SensorsRaw; RING],
    /// Readings written so far.
    count: u64,
    weights: [[f64; INSOLE_CELLS]; 2],
}

impl SensorModel {
    /// The suite with its imperfections and the noise seed.
    pub fn new(cfg: &SensorsConfig, seed: u64) -> Self {
        Self {
            cfg: *cfg,
            rng: Rng::new(seed),
            ring: [SensorsRaw::default(); RING],
            count: 0,
            weights: cell_weights(),
        }
    }

    /// Encoder step (rad).
    pub fn encoder_resolution(&self) -> f64 {
        core::f64::consts::TAU / (1u64 << self.cfg.encoder_bits.min(52)) as f64
    }

    fn noisy(&mut self, group: SensorGroup, value: f64) -> f64 {
        let g = self.cfg.groups[group.index()];
        let n = if g.noise > 0.0 {
            g.noise * self.rng.gaussian()
        } else {
            0.0
        };
        value + g.bias + n
    }

    /// The undelayed reading of the true values `x`.
    fn measure(&mut self, x: &SensorInput) -> SensorsRaw {
        use SensorGroup as G;
        let mut r = SensorsRaw::default();
        let res = self.encoder_resolution();
        for j in 0..2 {
            let p = self.noisy(G::Encoder, x.joint_pos[j]);
            r.joints[j].position = (p / res).round() * res;
            r.joints[j].velocity = self.noisy(G::JointVelocity, x.joint_vel[j]);
            r.joints[j].torque = self.noisy(G::JointTorque, x.joint_torque[j]);
            r.joints[j].temperature = TEMPERATURE_C;
        }
        // IMU frame = thigh frame, turned by the pitch about −y: its x axis is
        // (cos θ, sin θ) and its z axis (−sin θ, cos θ) in world (x, z).
        let theta = self.noisy(G::Orientation, x.pitch);
        let (sh, ch) = (0.5 * theta).sin_cos();
        r.imu.orientation = [ch, 0.0, -sh, 0.0];
        r.imu.angular_rate = [
            self.noisy(G::Gyro, 0.0),
            self.noisy(G::Gyro, -x.pitch_rate),
            self.noisy(G::Gyro, 0.0),
        ];
        let (s, c) = x.pitch.sin_cos();
        let to_body = |v: Vector2<f64>| Vector2::new(v.x * c + v.y * s, -v.x * s + v.y * c);
        let f = to_body(x.imu_accel_world - x.gravity);
        r.imu.linear_acceleration = [
            self.noisy(G::Accel, f.x),
            self.noisy(G::Accel, 0.0),
            self.noisy(G::Accel, f.y),
        ];
        // Load cell: the human's force on the prosthesis in the socket frame; My about the
        // frame's +y axis, i.e. minus the planar (about −y) moment.
        let fs = to_body(x.socket_force_world);
        let wrench = [fs.x, 0.0, fs.y, 0.0, -x.socket_moment, 0.0];
        for (slot, v) in r.load_cell.iter_mut().zip(wrench) {
            *slot = self.noisy(G::LoadCell, v);
        }
        let mut total = 0.0;
        for i in 0..INSOLE_CELLS {
            let f = self.weights[0][i] * x.heel_toe_normal[0]
                + self.weights[1][i] * x.heel_toe_normal[1];
            let cell = self.noisy(G::Insole, f).max(0.0);
            r.insole.cells[i] = cell;
            total += cell;
        }
        r.insole.total = total;
        r.valid = ALL_VALID;
        r
    }

    /// The reading of cycle k from the true values at t_k: each group as it was
    /// `delay_cycles` ago. A group whose delay reaches before the first reading is invalid.
    pub fn read(&mut self, x: &SensorInput) -> SensorsRaw {
        let now = self.measure(x);
        let k = self.count;
        self.ring[(k % RING as u64) as usize] = now;
        self.count += 1;
        let mut out = now;
        for g in SensorGroup::ALL {
            let d = u64::from(self.cfg.groups[g.index()].delay_cycles);
            if d == 0 {
                continue;
            }
            if d > k {
                fill_group(g, 0.0, &mut out);
                out.valid &= !group_bits(g);
            } else {
                let past = self.ring[((k - d) % RING as u64) as usize];
                copy_group(g, &past, &mut out);
            }
        }
        out
    }
}
