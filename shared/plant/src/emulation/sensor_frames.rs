//! Emulated DBC sensors: the plant's load cell, thigh IMU and insole readings encoded into
//! the frames of the DBC file, exactly the inverse of what can-io decodes. can-io stores
//! `physical · scale` of a bound signal in its `sensors/raw` field, so the emulator encodes
//! `field / scale`; a message is sent only when every field bound in it is valid and
//! finite in the reading (a missing reading stays missing, it is never invented).
//!
//! Fields are the indices of [`stance_can::config::SENSOR_FIELDS`] (load cell Fx … Mz, IMU
//! quaternion w x y z, gyro, accel, insole cells 0–7, insole total): the same table and
//! order can-io binds. Set-up allocates; [`SensorFrames::encode`] does not.

use stance_can::CanFrame;
use stance_can::config::{CanSignal, SENSOR_FIELDS};
use stance_can::dbc::{Binding, DbcSetupError, MessageHandle, SensorCodec};
use stance_msgs::{INSOLE_CELLS, SensorsRaw, sensor_valid};

/// Number of mappable fields.
pub const N_FIELDS: usize = SENSOR_FIELDS.len();

/// Most DBC messages the emulator sends per cycle.
pub const MAX_MESSAGES: usize = 16;

/// Why the sensor set cannot be emulated.
#[derive(Debug, thiserror::Error)]
pub enum SensorFramesError {
    /// The DBC file and the mapping do not fit.
    #[error("can.sensors: {0}")]
    Dbc(#[from] DbcSetupError),
    /// A field name outside [`SENSOR_FIELDS`] (config validation rejects these).
    #[error("can.sensors.signal.field: {0:?} is not a sensors/raw field")]
    Field(String),
    /// More messages bound than the emulator sends per cycle.
    #[error("can.sensors: {0} DBC messages are bound, the emulator sends at most {MAX_MESSAGES}")]
    TooManyMessages(usize),
}

/// The value of field `i` in a reading and the validity bit of its group.
pub fn field_value(raw: &SensorsRaw, i: usize) -> Option<(f64, u32)> {
    let v = match i {
        0..=5 => (raw.load_cell[i], sensor_valid::LOAD_CELL),
        6..=9 => (raw.imu.orientation[i - 6], sensor_valid::IMU_ORIENTATION),
        10..=12 => (raw.imu.angular_rate[i - 10], sensor_valid::IMU_GYRO),
        13..=15 => (raw.imu.linear_acceleration[i - 13], sensor_valid::IMU_ACCEL),
        16..=23 if i - 16 < INSOLE_CELLS => (raw.insole.cells[i - 16], sensor_valid::INSOLE),
        24 => (raw.insole.total, sensor_valid::INSOLE),
        _ => return None,
    };
    Some(v)
}

#[derive(Debug, Clone, Copy)]
struct Message {
    handle: MessageHandle,
    /// Bound fields of the message.
    fields: [u8; N_FIELDS],
    n: usize,
}

/// The DBC encoder of the configured sensor set.
#[derive(Debug, Clone)]
pub struct SensorFrames {
    codec: SensorCodec<u8>,
    scale: [f64; N_FIELDS],
    messages: [Option<Message>; MAX_MESSAGES],
}

impl SensorFrames {
    /// From DBC text and the `[[can.sensors.signal]]` rows (set-up; allocates).
    pub fn new(dbc_text: &str, signals: &[CanSignal]) -> Result<Self, SensorFramesError> {
        let mut bindings = Vec::with_capacity(signals.len());
        let mut scale = [1.0; N_FIELDS];
        for s in signals {
            let i = SENSOR_FIELDS
                .iter()
                .position(|f| *f == s.field)
                .ok_or_else(|| SensorFramesError::Field(s.field.clone()))?;
            scale[i] = s.scale;
            bindings.push(Binding::by_name(&s.message, &s.signal, i as u8));
        }
        let codec = SensorCodec::from_dbc_text(dbc_text, &bindings)?;
        let mut list: Vec<Message> = Vec::new();
        for b in &bindings {
            let Some(h) = codec.message_of_field(b.field) else {
                continue;
            };
            let m = match list.iter_mut().find(|m| m.handle == h) {
                Some(m) => m,
                None => {
                    list.push(Message {
                        handle: h,
                        fields: [0; N_FIELDS],
                        n: 0,
                    });
                    list.last_mut()
                        .ok_or(SensorFramesError::TooManyMessages(0))?
                }
            };
            if let Some(slot) = m.fields.get_mut(m.n) {
                *slot = b.field;
                m.n += 1;
            }
        }
        if list.len() > MAX_MESSAGES {
            return Err(SensorFramesError::TooManyMessages(list.len()));
        }
        let mut messages = [None; MAX_MESSAGES];
        for (slot, m) in messages.iter_mut().zip(list) {
            *slot = Some(m);
        }
        Ok(Self {
            codec,
            scale,
            messages,
        })
    }

    /// Encodes the reading into its frames, calling `send` for each one; returns how many
    /// messages were withheld (a bound field invalid or not finite).
    pub fn encode(&self, raw: &SensorsRaw, mut send: impl FnMut(&CanFrame)) -> u32 {
        let mut withheld = 0;
        for m in self.messages.iter().flatten() {
            let mut values = [(0u8, 0.0f64); N_FIELDS];
            let mut ok = true;
            for (dst, &f) in values.iter_mut().zip(m.fields.iter().take(m.n)) {
                let i = usize::from(f);
                let scale = self.scale.get(i).copied().unwrap_or(1.0);
                match field_value(raw, i) {
                    Some((v, bit)) if raw.valid & bit != 0 && v.is_finite() => {
                        *dst = (f, v / scale);
                    }
                    _ => ok = false,
                }
            }
            let encoded = values
                .get(..m.n)
                .filter(|_| ok)
                .and_then(|v| self.codec.encode(m.handle, v).ok());
            match encoded {
                Some(e) => send(&e.frame),
                None => withheld += 1,
            }
        }
        withheld
    }
}
