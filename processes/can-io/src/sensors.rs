//! Sensor frames described by a DBC file, decoded into `sensors/raw` fields. A group
//! (load cell, IMU orientation / rate / acceleration, insole) is valid in a cycle only when
//! every signal bound to it arrived in that cycle, decoded, inside its DBC range and inside
//! its physical range (`can.sensors.signal.range`; a value outside is counted, not stored).

use stance_can::CanFrame;
use stance_can::dbc::{Binding, DbcSetupError, SensorCodec};
use stance_msgs::{INSOLE_CELLS, SensorsRaw, sensor_valid};

/// A field of `sensors/raw` a DBC signal can be decoded into.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorField {
    /// Load cell axis 0–5: Fx, Fy, Fz (N), Mx, My, Mz (N·m).
    LoadCell(u8),
    /// IMU orientation quaternion component 0–3 (w, x, y, z).
    Quaternion(u8),
    /// IMU angular rate axis 0–2 (rad/s).
    Gyro(u8),
    /// IMU specific force axis 0–2 (m/s²).
    Accel(u8),
    /// Insole cell 0–7, heel to toe (N).
    InsoleCell(u8),
    /// Insole total (N).
    InsoleTotal,
}

impl SensorField {
    /// Parses a field name: `load_cell.fx` … `load_cell.mz`, `imu.qw` … `imu.qz`,
    /// `imu.gx` … `imu.gz`, `imu.ax` … `imu.az`, `insole.cell0` … `insole.cell7`,
    /// `insole.total`.
    pub fn from_name(name: &str) -> Option<Self> {
        const LC: [&str; 6] = ["fx", "fy", "fz", "mx", "my", "mz"];
        const Q: [&str; 4] = ["qw", "qx", "qy", "qz"];
        const G: [&str; 3] = ["gx", "gy", "gz"];
        const A: [&str; 3] = ["ax", "ay", "az"];
        let pos = |list: &[&str], s: &str| list.iter().position(|n| *n == s).map(|i| i as u8);
        if let Some(s) = name.strip_prefix("load_cell.") {
            return pos(&LC, s).map(Self::LoadCell);
        }
        if let Some(s) = name.strip_prefix("imu.") {
            return pos(&Q, s)
                .map(Self::Quaternion)
                .or_else(|| pos(&G, s).map(Self::Gyro))
                .or_else(|| pos(&A, s).map(Self::Accel));
        }
        if name == "insole.total" {
            return Some(Self::InsoleTotal);
        }
        let cell: u8 = name.strip_prefix("insole.cell")?.parse().ok()?;
        (usize::from(cell) < INSOLE_CELLS).then_some(Self::InsoleCell(cell))
    }

    /// Bit index of the field in the seen / bound masks.
    fn bit(self) -> u32 {
        match self {
            Self::LoadCell(i) => u32::from(i),
            Self::Quaternion(i) => 6 + u32::from(i),
            Self::Gyro(i) => 10 + u32::from(i),
            Self::Accel(i) => 13 + u32::from(i),
            Self::InsoleCell(i) => 16 + u32::from(i),
            Self::InsoleTotal => 24,
        }
    }

    /// The validity bit of the group the field belongs to.
    fn group(self) -> u32 {
        match self {
            Self::LoadCell(_) => sensor_valid::LOAD_CELL,
            Self::Quaternion(_) => sensor_valid::IMU_ORIENTATION,
            Self::Gyro(_) => sensor_valid::IMU_GYRO,
            Self::Accel(_) => sensor_valid::IMU_ACCEL,
            Self::InsoleCell(_) | Self::InsoleTotal => sensor_valid::INSOLE,
        }
    }
}

/// One mapping row: DBC message and signal → field, with a scale into SI units of the
/// field (e.g. an insole cell's area in m² to turn Pa into N).
#[derive(Debug, Clone, PartialEq)]
pub struct SensorMapping {
    /// DBC message name.
    pub message: String,
    /// DBC signal name.
    pub signal: String,
    /// Target field.
    pub field: SensorField,
    /// Physical value · scale is stored.
    pub scale: f64,
    /// Stored values outside [min, max] are not believed.
    pub range: (f64, f64),
}

const GROUPS: [u32; 5] = [
    sensor_valid::LOAD_CELL,
    sensor_valid::IMU_ORIENTATION,
    sensor_valid::IMU_GYRO,
    sensor_valid::IMU_ACCEL,
    sensor_valid::INSOLE,
];

/// The DBC codec, the scales and the per-cycle bookkeeping.
#[derive(Debug, Clone)]
pub struct SensorSet {
    codec: SensorCodec<SensorField>,
    scale: [f64; 25],
    range: [(f64, f64); 25],
    /// Values outside their physical range since start.
    out_of_range: u64,
    /// Per group: the bits of its bound fields.
    bound: [u32; 5],
    seen: u32,
}

impl SensorSet {
    /// Builds the codec from DBC text and the mapping (set-up; allocates).
    pub fn new(dbc_text: &str, mapping: &[SensorMapping]) -> Result<Self, DbcSetupError> {
        let bindings: Vec<Binding<SensorField>> = mapping
            .iter()
            .map(|m| Binding::by_name(&m.message, &m.signal, m.field))
            .collect();
        let codec = SensorCodec::from_dbc_text(dbc_text, &bindings)?;
        let mut scale = [1.0; 25];
        let mut range = [(f64::NEG_INFINITY, f64::INFINITY); 25];
        let mut bound = [0u32; 5];
        for m in mapping {
            let b = m.field.bit();
            if let Some(s) = scale.get_mut(b as usize) {
                *s = m.scale;
            }
            if let Some(r) = range.get_mut(b as usize) {
                *r = m.range;
            }
            for (g, mask) in GROUPS.iter().zip(bound.iter_mut()) {
                if m.field.group() == *g {
                    *mask |= 1 << b;
                }
            }
        }
        Ok(Self {
            codec,
            scale,
            range,
            out_of_range: 0,
            bound,
            seen: 0,
        })
    }

    /// Starts a cycle: nothing seen yet.
    pub fn begin(&mut self) {
        self.seen = 0;
    }

    /// Whether `frame` is one of the DBC messages.
    pub fn knows(&self, frame: &CanFrame) -> bool {
        self.codec
            .message_by_id(frame.id(), frame.is_extended())
            .is_some()
    }

    /// Decodes a frame into `raw`. Returns false for a malformed frame (decode error);
    /// invalid signals are not written and leave their group invalid.
    pub fn on_frame(&mut self, frame: &CanFrame, raw: &mut SensorsRaw) -> bool {
        let Ok(d) = self.codec.decode(frame) else {
            return false;
        };
        for v in d.values() {
            if !v.valid || !v.value.is_finite() {
                continue;
            }
            let b = v.field.bit();
            let x = v.value * self.scale.get(b as usize).copied().unwrap_or(1.0);
            let (lo, hi) = self.range.get(b as usize).copied().unwrap_or((x, x));
            if !(lo..=hi).contains(&x) {
                self.out_of_range += 1;
                continue;
            }
            let slot = match v.field {
                SensorField::LoadCell(i) => raw.load_cell.get_mut(usize::from(i)),
                SensorField::Quaternion(i) => raw.imu.orientation.get_mut(usize::from(i)),
                SensorField::Gyro(i) => raw.imu.angular_rate.get_mut(usize::from(i)),
                SensorField::Accel(i) => raw.imu.linear_acceleration.get_mut(usize::from(i)),
                SensorField::InsoleCell(i) => raw.insole.cells.get_mut(usize::from(i)),
                SensorField::InsoleTotal => Some(&mut raw.insole.total),
            };
            if let Some(s) = slot {
                *s = x;
                self.seen |= 1 << b;
            }
        }
        true
    }

    /// Values outside their physical range since start (not stored).
    pub fn out_of_range(&self) -> u64 {
        self.out_of_range
    }

    /// Every configured signal arrived this cycle (nothing more to wait for).
    pub fn complete(&self) -> bool {
        let all = self.bound.iter().fold(0, |a, m| a | m);
        self.seen & all == all
    }

    /// The validity bits of the groups complete this cycle.
    pub fn valid_bits(&self) -> u32 {
        let mut v = 0;
        for (g, mask) in GROUPS.iter().zip(self.bound.iter()) {
            if *mask != 0 && self.seen & mask == *mask {
                v |= g;
            }
        }
        v
    }
}
