//! The real `stance-sim-plant` process: lockstep with no controller runs its configured
//! simulated time to the end, applying zero torque, and says so.

use std::path::Path;
use std::process::Command;

#[test]
fn lockstep_without_controller_runs_to_its_stop_time_with_zero_torque() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config");
    let dir = std::env::temp_dir().join(format!("stance-sim-process-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("sim-lockstep.toml");
    let text = format!(
        r#"
[loop]
period_us = 1000

[rt]
lock_memory = false
dma_latency = false

[sim]
clock = "lockstep"
stop_after_s = 2.0
model = "{}"
gait = "{}"

[[process]]
name = "plant"
role = "sim-plant"
binary = "{}"
"#,
        root.join("model/prosthesis.urdf").display(),
        root.join("gait/winter_gait_angles.csv").display(),
        env!("CARGO_BIN_EXE_stance-sim-plant"),
    );
    std::fs::write(&cfg, text).unwrap();
    let run_id = format!("simtest{}", std::process::id());
    let out = Command::new(env!("CARGO_BIN_EXE_stance-sim-plant"))
        .args([
            "--config",
            cfg.to_str().unwrap(),
            "--run-id",
            &run_id,
            "--name",
            "plant",
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "exit {:?}: {stderr}", out.status);
    assert!(
        stderr.contains("2000 cycles (2.00 s simulated)"),
        "{stderr}"
    );
    assert!(
        stderr.contains("zero torque throughout (no controller)"),
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
