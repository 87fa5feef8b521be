//! Fault injection: configured windows of sensor dropout, NaN bursts, stuck encoders, a load
//! cell offset, a joint torque disturbance and a knee push through one swing, applied to the
//! published readings and to the plant's joint torques.

use crate::config::{FaultConfig, FaultKind, SensorGroup};
use stance_msgs::SensorsRaw;

use crate::sensors::{fill_group, group_bits};

/// The configured faults and what they remember (stuck values, frozen offsets).
#[derive(Debug, Clone)]
pub struct Faults {
    faults: Vec<FaultConfig>,
    /// Per fault: whether it was active last cycle.
    was_active: Vec<bool>,
    /// Per fault: the held value (stuck encoder) or the offsets (load cell).
    memory: Vec<[f64; 6]>,
    /// Running minimum of each load-cell axis over the valid readings so far.
    load_cell_min: [f64; 6],
    /// Last published encoder values.
    last_encoder: [f64; 2],
    /// Per fault: a once-only fault (swing-knee-push) is acting / has acted.
    pushing: Vec<bool>,
    fired: Vec<bool>,
    /// The true contact of the last cycle the push logic saw.
    last_contact: Option<bool>,
}

impl Faults {
    /// The faults of a run (set-up allocates their state once).
    pub fn new(faults: &[FaultConfig]) -> Self {
        Self {
            faults: faults.to_vec(),
            was_active: vec![false; faults.len()],
            memory: vec![[0.0; 6]; faults.len()],
            load_cell_min: [f64::INFINITY; 6],
            last_encoder: [0.0; 2],
            pushing: vec![false; faults.len()],
            fired: vec![false; faults.len()],
            last_contact: None,
        }
    }

    /// Active over [start, start + duration) in whole nanoseconds, so that a window of
    /// 0.2 s + 0.1 s ends exactly at cycle 300 of a 1 ms loop (no floating-point edge).
    fn active(f: &FaultConfig, t_ns: u64) -> bool {
        let start = (f.start_s * 1e9).round() as u64;
        let end = start.saturating_add((f.duration_s * 1e9).round() as u64);
        t_ns >= start && t_ns < end
    }

    /// Applies the sensor faults active at time `t_ns` (ns of simulated time) to a
    /// reading, in place.
    pub fn apply_to_reading(&mut self, t_ns: u64, r: &mut SensorsRaw) {
        for (i, v) in r.load_cell.iter().enumerate() {
            if v.is_finite() {
                self.load_cell_min[i] = self.load_cell_min[i].min(*v);
            }
        }
        for (i, f) in self.faults.iter().enumerate() {
            let on = Self::active(f, t_ns);
            let onset = on && !self.was_active[i];
            self.was_active[i] = on;
            if !on {
                continue;
            }
            match f.kind {
                FaultKind::Dropout(g) => {
                    fill_group(g, 0.0, r);
                    r.valid &= !group_bits(g);
                }
                FaultKind::NanBurst(g) => fill_group(g, f64::NAN, r),
                FaultKind::ZeroReading(g) => fill_group(g, 0.0, r),
                FaultKind::StuckEncoder(j) => {
                    let j = j as usize;
                    if onset {
                        self.memory[i][0] = self.last_encoder[j];
                    }
                    r.joints[j].position = self.memory[i][0];
                }
                FaultKind::LoadCellOffset { fraction } => {
                    if onset {
                        for (m, lo) in self.memory[i].iter_mut().zip(self.load_cell_min) {
                            *m = if lo.is_finite() { fraction * lo } else { 0.0 };
                        }
                    }
                    for (v, m) in r.load_cell.iter_mut().zip(self.memory[i]) {
                        *v += m;
                    }
                }
                FaultKind::TorqueDisturbance { .. }
                | FaultKind::DriveSilent(_)
                | FaultKind::SwingKneePush { .. } => {}
            }
        }
        if r.valid & group_bits(SensorGroup::Encoder) != 0 {
            self.last_encoder = [r.joints[0].position, r.joints[1].position];
        }
    }

    /// Per joint (knee, ankle): whether a `drive-silent` fault is active at `t_ns`.
    pub fn drive_silent(&self, t_ns: u64) -> [bool; 2] {
        let mut out = [false; 2];
        for f in &self.faults {
            if let FaultKind::DriveSilent(joint) = f.kind
                && Self::active(f, t_ns)
            {
                out[joint as usize] = true;
            }
        }
        out
    }

    /// The knee torque (N·m) of the `swing-knee-push` faults for the cycle at `t_ns`, given
    /// the true contact of the cycle before (`in_contact`): a push starts at the first true
    /// toe-off inside its window and ends at the next true heel strike (once per fault).
    pub fn swing_knee_push(&mut self, t_ns: u64, in_contact: bool) -> f64 {
        let last = self.last_contact.replace(in_contact);
        let toe_off = last == Some(true) && !in_contact;
        let heel_strike = last == Some(false) && in_contact;
        let mut out = 0.0;
        for ((f, pushing), fired) in self
            .faults
            .iter()
            .zip(self.pushing.iter_mut())
            .zip(self.fired.iter_mut())
        {
            let FaultKind::SwingKneePush { torque } = f.kind else {
                continue;
            };
            if *pushing && heel_strike {
                *pushing = false;
            }
            if !*fired && toe_off && Self::active(f, t_ns) {
                *fired = true;
                *pushing = true;
            }
            if *pushing {
                out += torque;
            }
        }
        out
    }

    /// External joint torques (knee, ankle; N·m) of the disturbances active at `t_ns`.
    pub fn torque_disturbance(&self, t_ns: u64) -> [f64; 2] {
        let mut out = [0.0; 2];
        for f in &self.faults {
            if let FaultKind::TorqueDisturbance { joint, torque } = f.kind
                && Self::active(f, t_ns)
            {
                out[joint as usize] += torque;
            }
        }
        out
    }
}
