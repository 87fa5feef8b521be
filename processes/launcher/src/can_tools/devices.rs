//! The devices of a run configuration, as `stance can decode` sees them: MIT drives (codec
//! and joint mapping, as can-io builds them), CiA 402 nodes (named by COB-ID only), and a
//! DBC decoder bound to *every* plain integer signal of the DBC file, so a log shows all a
//! sensor sends, not only the signals mapped into `sensors/raw`.

use std::path::Path;

use anyhow::Context;
use stance_can::CanFrame;
use stance_can::config::DriveSpec;
use stance_can::dbc::SensorCodec;
use stance_can::joint::JointMap;
use stance_can::mit::MitCodec;
use stance_config::{BinarySearch, CanConfig};

/// One MIT drive.
#[derive(Debug, Clone)]
pub struct MitDevice {
    /// Joint name (`knee`, `ankle`).
    pub joint: &'static str,
    /// AK model name.
    pub model: String,
    /// Codec (id and ranges).
    pub codec: MitCodec,
    /// Joint ↔ drive coordinates.
    pub map: JointMap,
}

/// One DBC signal the decoder knows.
#[derive(Debug, Clone)]
pub struct SignalInfo {
    /// Signal name.
    pub name: String,
    /// Unit from the DBC (may be empty).
    pub unit: String,
    /// Decimal places worth printing (from the factor).
    pub decimals: usize,
    /// The `sensors/raw` field and scale the run maps it to, if any.
    pub field: Option<(String, f64)>,
}

/// Every plain integer signal of a DBC, decodable.
#[derive(Debug)]
pub struct DbcDevices {
    /// Decoder; its field is an index into `signals`.
    pub codec: SensorCodec<u16>,
    /// Signal descriptions, by index.
    pub signals: Vec<SignalInfo>,
    /// Signals left out (multiplexed or float), as `Message.Signal`.
    pub skipped: Vec<String>,
}

/// The devices of a run.
#[derive(Debug, Default)]
pub struct Devices {
    /// MIT drives.
    pub mit: Vec<MitDevice>,
    /// The id MIT drives reply on.
    pub reply_id: u32,
    /// CiA 402 nodes: (joint, node id).
    pub cia402: Vec<(&'static str, u8)>,
    /// can-io's heartbeat node id (`[can.watchdog] host_node_id`), which the CiA 402 drives
    /// watch.
    pub host_node: u8,
    /// DBC sensors.
    pub dbc: Option<DbcDevices>,
}

fn decimals_for(factor: f64) -> usize {
    if !(factor.is_finite() && factor != 0.0) {
        return 3;
    }
    (-factor.abs().log10()).ceil().clamp(0.0, 9.0) as usize
}

impl DbcDevices {
    /// Binds every plain integer signal of `text` (`stance_can`'s parse, the only one);
    /// `can` gives the run's mapping.
    pub fn from_text(text: &str, can: Option<&CanConfig>) -> anyhow::Result<Self> {
        let every = SensorCodec::every_signal(text)?;
        let signals = every
            .signals
            .iter()
            .map(|s| SignalInfo {
                name: s.name.clone(),
                unit: s.unit.clone(),
                decimals: decimals_for(s.factor),
                field: can
                    .and_then(|c| c.sensors.as_ref())
                    .and_then(|cs| {
                        cs.signals
                            .iter()
                            .find(|x| x.message == s.message && x.signal == s.name)
                    })
                    .map(|x| (x.field.clone(), x.scale)),
            })
            .collect();
        Ok(Self {
            codec: every.codec,
            signals,
            skipped: every.skipped,
        })
    }

    /// True when the DBC has a message with this frame's id.
    pub fn knows(&self, f: &CanFrame) -> bool {
        self.codec.message_by_id(f.id(), f.is_extended()).is_some()
    }
}

impl Devices {
    /// The devices of the run configuration at `path` (its `[can]` section).
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let run = stance_config::load(path, &BinarySearch::from_environment())?;
        Self::from_config(run.require_can("nothing to decode the log with")?)
    }

    /// The devices of a validated `[can]` section (reads the DBC file).
    pub fn from_config(can: &CanConfig) -> anyhow::Result<Self> {
        let mut d = Self {
            reply_id: can.reply_id,
            ..Self::default()
        };
        for (c, drive) in can.joints.iter().zip(can.drives()?) {
            match drive.spec {
                DriveSpec::Mit(codec) => d.mit.push(MitDevice {
                    joint: drive.joint,
                    model: c.model.clone().unwrap_or_default(),
                    codec,
                    map: drive.map,
                }),
                DriveSpec::Cia402 { node, .. } => d.cia402.push((drive.joint, node.get())),
            }
        }
        d.host_node = can.watchdog.host_node_id;
        if let (Some(s), Some(text)) = (&can.sensors, stance_process::load_dbc(can)?) {
            d.dbc = Some(
                DbcDevices::from_text(&text, Some(can))
                    .with_context(|| format!("can.sensors.dbc: {}", s.dbc_path.display()))?,
            );
        }
        Ok(d)
    }

    /// One line naming the devices, for the head of the output.
    pub fn describe(&self) -> Vec<String> {
        let mut out = Vec::new();
        for m in &self.mit {
            out.push(format!(
                "{}: MIT drive, CAN id {:#05x}, {} (gear {}, direction {:+}, zero offset {} rad); replies on {:#05x}",
                m.joint,
                m.codec.motor_id(),
                m.model,
                m.map.gear_ratio,
                m.map.direction,
                m.map.zero_offset,
                self.reply_id
            ));
        }
        for (j, n) in &self.cia402 {
            out.push(format!(
                "{j}: CiA 402 drive, node {n} (frames named by COB-ID, not decoded)"
            ));
        }
        if let Some(dbc) = &self.dbc {
            let msgs = dbc.codec.messages().count();
            out.push(format!(
                "sensors: DBC, {msgs} messages, {} signals{}",
                dbc.signals.len(),
                if dbc.skipped.is_empty() {
                    String::new()
                } else {
                    format!(" (not decoded: {})", dbc.skipped.join(", "))
                }
            ));
        }
        out
    }
}
