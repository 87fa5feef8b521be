//! DBC sensors of `[can.sensors]`: which DBC signal fills which field of `sensors/raw`, and
//! the range a stored value is believed in.

use std::path::PathBuf;

/// Field names a DBC signal may be mapped to.
pub const SENSOR_FIELDS: [&str; 25] = [
    "load_cell.fx",
    "load_cell.fy",
    "load_cell.fz",
    "load_cell.mx",
    "load_cell.my",
    "load_cell.mz",
    "imu.qw",
    "imu.qx",
    "imu.qy",
    "imu.qz",
    "imu.gx",
    "imu.gy",
    "imu.gz",
    "imu.ax",
    "imu.ay",
    "imu.az",
    "insole.cell0",
    "insole.cell1",
    "insole.cell2",
    "insole.cell3",
    "insole.cell4",
    "insole.cell5",
    "insole.cell6",
    "insole.cell7",
    "insole.total",
];

/// One signal mapping, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct CanSignal {
    /// DBC message name.
    pub message: String,
    /// DBC signal name.
    pub signal: String,
    /// One of [`SENSOR_FIELDS`].
    pub field: String,
    /// Scale (finite).
    pub scale: f64,
    /// Stored values outside [min, max] (field units) are not believed.
    pub range: (f64, f64),
}

/// The physical range a field's stored value is believed in when `range` is not given:
/// what the sensor can measure on a walking leg, wide enough for running and a stumble,
/// narrow enough that a full-scale garbage value is caught. Load cell forces ±2 500 N
/// (a 100 kg user at 2.5 body weights) and moments ±250 N·m; quaternion components ±1.05;
/// angular rate ±35 rad/s (a ±2 000 °/s gyro); specific force ±160 m/s² (±16 g); insole
/// cells 0–2 000 N and the total 0–5 000 N (negative pressure is not a reading).
pub fn default_sensor_range(field: &str) -> (f64, f64) {
    match field.split('.').collect::<Vec<_>>().as_slice() {
        ["load_cell", a] if a.starts_with('f') => (-2500.0, 2500.0),
        ["load_cell", _] => (-250.0, 250.0),
        ["imu", a] if a.starts_with('q') => (-1.05, 1.05),
        ["imu", a] if a.starts_with('g') => (-35.0, 35.0),
        ["imu", _] => (-160.0, 160.0),
        ["insole", "total"] => (-50.0, 5000.0),
        ["insole", _] => (-50.0, 2000.0),
        _ => (f64::NEG_INFINITY, f64::INFINITY),
    }
}

/// DBC sensors, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct CanSensors {
    /// DBC file, resolved against the configuration file's directory.
    pub dbc_path: PathBuf,
    /// Mapping rows.
    pub signals: Vec<CanSignal>,
}
