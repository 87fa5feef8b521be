//! Sensor groups and their imperfections (noise, bias, delay, encoder resolution).

/// Sensor groups with their own noise, bias and delay.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SensorGroup {
    /// Joint encoders (rad).
    Encoder = 0,
    /// Joint velocity (rad/s).
    JointVelocity = 1,
    /// Joint torque (N·m).
    JointTorque = 2,
    /// IMU orientation (rad, applied to the pitch angle).
    Orientation = 3,
    /// IMU gyro (rad/s).
    Gyro = 4,
    /// IMU accelerometer (m/s²).
    Accel = 5,
    /// Socket load cell (N, N·m).
    LoadCell = 6,
    /// Insole cells (N).
    Insole = 7,
}

impl SensorGroup {
    /// Every group, in index order.
    pub const ALL: [SensorGroup; 8] = [
        Self::Encoder,
        Self::JointVelocity,
        Self::JointTorque,
        Self::Orientation,
        Self::Gyro,
        Self::Accel,
        Self::LoadCell,
        Self::Insole,
    ];

    /// Name in configuration files.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Encoder => "encoder",
            Self::JointVelocity => "joint-velocity",
            Self::JointTorque => "joint-torque",
            Self::Orientation => "orientation",
            Self::Gyro => "gyro",
            Self::Accel => "accel",
            Self::LoadCell => "load-cell",
            Self::Insole => "insole",
        }
    }

    /// Index into per-group arrays.
    pub const fn index(self) -> usize {
        self as usize
    }
}

/// Longest configurable sensor delay (cycles).
pub const MAX_SENSOR_DELAY: u32 = 50;

/// Imperfection of one sensor group.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorNoise {
    /// Standard deviation of white Gaussian noise.
    pub noise: f64,
    /// Constant bias.
    pub bias: f64,
    /// Delay (cycles, ≤ [`MAX_SENSOR_DELAY`]).
    pub delay_cycles: u32,
}

/// `[sim.sensors]`, validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorsConfig {
    /// Per group, indexed by [`SensorGroup::index`].
    pub groups: [SensorNoise; 8],
    /// Encoder resolution (bits per revolution).
    pub encoder_bits: u32,
}

impl Default for SensorsConfig {
    /// Ideal sensors except a 14-bit encoder.
    fn default() -> Self {
        Self {
            groups: [SensorNoise::default(); 8],
            encoder_bits: 14,
        }
    }
}

impl SensorsConfig {
    /// The imperfections of `group`.
    pub fn group(&self, group: SensorGroup) -> &SensorNoise {
        &self.groups[group.index()]
    }
}
