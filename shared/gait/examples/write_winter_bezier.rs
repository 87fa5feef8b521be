//! Regenerates `config/gait/winter_bezier.toml` from `config/gait/winter_gait_angles.csv`
//! and prints the fit errors: `cargo run -p stance-gait --example write_winter_bezier`.

use stance_gait::file::to_toml_string;
use stance_gait::{BuildOptions, build_from_gait_csv};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config/gait");
    let csv = std::fs::read_to_string(dir.join("winter_gait_angles.csv"))?;
    let opts = BuildOptions::default();
    let (reference, report) = build_from_gait_csv(&csv, &opts)?;
    let source = format!(
        "least-squares fit (degree {}) to config/gait/winter_gait_angles.csv (Winter, normal \
         cadence), toe-off at {} %; thigh angle = hip angle + {:.2}° (the foot-flat offset, see stance_gait::normative); \
         regenerate with `cargo run -p stance-gait --example write_winter_bezier`",
        opts.degree,
        opts.toe_off_percent,
        report.thigh_offset.to_degrees()
    );
    std::fs::write(
        dir.join("winter_bezier.toml"),
        to_toml_string(&reference, &source)?,
    )?;
    for o in &report.outputs {
        println!(
            "{:<6} {:<5} samples {:>2}  rms {:.3} deg  max {:.3} deg  replay max {:.2} deg",
            o.domain.name(),
            o.joint.name(),
            o.samples,
            o.rms.to_degrees(),
            o.max_abs.to_degrees(),
            o.replay_max_abs.to_degrees()
        );
    }
    Ok(())
}
