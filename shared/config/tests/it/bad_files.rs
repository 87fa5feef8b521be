//! A table of bad configuration files, each with the file, line, field and message it must
//! produce; and a good file with its validated values.

use std::path::{Path, PathBuf};

use stance_config::{BinarySearch, ConfigError, MissPolicy, RestartPolicy, Wait, load, load_str};
use stance_msgs::Role;

/// A directory with two executables standing in for process binaries.
fn bin_dir() -> (PathBuf, BinarySearch) {
    let dir = std::env::temp_dir().join(format!("stance-config-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for name in ["proc-a", "proc-b", "stance-logger", "stance-bridge"] {
        let p = dir.join(name);
        std::fs::write(&p, "#!/bin/sh\n").unwrap();
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    (dir.clone(), BinarySearch { dirs: vec![dir] })
}

const GOOD: &str = r#"
[run]
name = "demo"

[loop]
period_us = 1000
deadline_us = 800
miss_policy = "hold"
hold_cycles = 3

[[process]]
name = "owner"
role = "bench-cycle"
binary = "proc-a"
priority = 80
cpu = 1
after = ["relay"]

[[process]]
name = "relay"
role = "bench-relay"
binary = "proc-b"
wait = "hybrid"
spin_us = 50
restart = "on-failure"
max_restarts = 2
critical = false
"#;

fn check(text: &str) -> Result<stance_config::RunConfig, ConfigError> {
    let (_, bins) = bin_dir();
    load_str(Path::new("cfg/run.toml"), text, &bins)
}

#[test]
fn a_missing_section_names_the_file_the_section_and_who_needs_it() {
    let cfg = check(GOOD).unwrap();
    assert_eq!(
        cfg.require_can("can-io needs one").unwrap_err().to_string(),
        "cfg/run.toml: no [can] section: can-io needs one"
    );
    assert_eq!(
        cfg.require_sim("the simulated plant needs one")
            .unwrap_err()
            .to_string(),
        "cfg/run.toml: no [sim] section: the simulated plant needs one"
    );
}

#[test]
fn a_good_file_validates_to_typed_values() {
    let cfg = check(GOOD).unwrap();
    assert_eq!(cfg.name, "demo");
    assert_eq!(cfg.loop_.period_ns, 1_000_000);
    assert_eq!(cfg.loop_.deadline_ns, 800_000);
    assert_eq!(cfg.loop_.miss_policy, MissPolicy::Hold);
    assert_eq!(cfg.processes.len(), 2);
    let owner = cfg.process("owner").unwrap();
    assert_eq!(owner.role, Role::BenchCycle);
    assert_eq!((owner.priority, owner.cpu), (Some(80), Some(1)));
    assert_eq!(owner.wait, Wait::Event);
    assert!(owner.critical);
    let relay = cfg.process("relay").unwrap();
    assert_eq!(relay.wait, Wait::Hybrid { spin_ns: 50_000 });
    assert_eq!(relay.restart, RestartPolicy::OnFailure);
    assert_eq!(relay.max_restarts, 2);
    assert!(!relay.critical);
    // `owner` is after `relay`: start order follows `after`, not the file.
    let order: Vec<&str> = cfg
        .start_order()
        .iter()
        .map(|&i| cfg.processes[i].name.as_str())
        .collect();
    assert_eq!(order, ["relay", "owner"]);
    // `scheduled` with its defaults, and with both windows given.
    let sched =
        check(&GOOD.replace("wait = \"hybrid\"\nspin_us = 50", "wait = \"scheduled\"")).unwrap();
    assert_eq!(
        sched.process("relay").unwrap().wait,
        Wait::Scheduled {
            margin_ns: 50_000,
            spin_ns: 50_000
        }
    );
    let sched = check(&GOOD.replace(
        "wait = \"hybrid\"\nspin_us = 50",
        "wait = \"scheduled\"\nspin_us = 30\nmargin_us = 0",
    ))
    .unwrap();
    assert_eq!(
        sched.process("relay").unwrap().wait,
        Wait::Scheduled {
            margin_ns: 0,
            spin_ns: 30_000
        }
    );
    assert_eq!(cfg.cycle_owner().unwrap().name, "owner");
}

#[test]
fn the_swing_landing_is_on_by_default_and_its_section_sets_or_turns_it_off() {
    let d = stance_control::swing_landing::LandingConfig::default();
    assert_eq!(check(GOOD).unwrap().controller.law.swing_landing, Some(d));
    let set = check(&format!(
        "{GOOD}\n[controller.swing_landing]\nmax_extension_rate = 4.5\nmax_deceleration = 80.0\n"
    ))
    .unwrap();
    assert_eq!(
        set.controller.law.swing_landing,
        Some(stance_control::swing_landing::LandingConfig {
            max_extension_rate: 4.5,
            max_deceleration: 80.0,
        })
    );
    let off = check(&format!(
        "{GOOD}\n[controller.swing_landing]\nenabled = false\n"
    ))
    .unwrap();
    assert_eq!(off.controller.law.swing_landing, None);
}

/// (what, file text, expected line, expected field, a fragment of the message)
fn bad_cases() -> Vec<(
    &'static str,
    String,
    Option<usize>,
    &'static str,
    &'static str,
)> {
    vec![
        (
            "syntax error",
            GOOD.replace("hold_cycles = 3", "hold_cycles = = 3"),
            Some(9),
            "hold_cycles",
            "expected",
        ),
        (
            "unknown field",
            GOOD.replace("hold_cycles = 3", "hold_cycle = 3"),
            Some(9),
            "hold_cycle",
            "unknown field",
        ),
        (
            "unknown section",
            format!("{GOOD}\n[controler]\nkind = \"pd\"\n"),
            Some(29),
            "controler",
            "unknown field",
        ),
        (
            "wrong type",
            GOOD.replace("period_us = 1000", "period_us = \"fast\""),
            Some(6),
            "period_us",
            "invalid type",
        ),
        (
            "period too short",
            GOOD.replace("period_us = 1000", "period_us = 10"),
            Some(6),
            "loop.period_us",
            "allowed 100..=100000",
        ),
        (
            "period too long",
            GOOD.replace("period_us = 1000", "period_us = 1000000"),
            Some(6),
            "loop.period_us",
            "allowed 100..=100000",
        ),
        (
            "deadline = period",
            GOOD.replace("deadline_us = 800", "deadline_us = 1000"),
            Some(7),
            "loop.deadline_us",
            "< the period",
        ),
        (
            "deadline > period",
            GOOD.replace("deadline_us = 800", "deadline_us = 5000"),
            Some(7),
            "loop.deadline_us",
            "< the period",
        ),
        (
            "bad miss policy",
            GOOD.replace("miss_policy = \"hold\"", "miss_policy = \"ignore\""),
            Some(8),
            "loop.miss_policy",
            "expected one of \"hold\", \"safe\"",
        ),
        (
            "unknown role",
            GOOD.replace("role = \"bench-relay\"", "role = \"planner\""),
            Some(21),
            "process[relay].role",
            "expected one of",
        ),
        (
            "missing binary",
            GOOD.replace("binary = \"proc-b\"", "binary = \"no-such-binary\""),
            Some(22),
            "process[relay].binary",
            "not found",
        ),
        (
            "missing path binary",
            GOOD.replace("binary = \"proc-b\"", "binary = \"./bin/nothing\""),
            Some(22),
            "process[relay].binary",
            "no executable file",
        ),
        (
            "priority out of range",
            GOOD.replace("priority = 80", "priority = 120"),
            Some(15),
            "process[owner].priority",
            "allowed 1..=99",
        ),
        (
            "hybrid without spin",
            GOOD.replace("spin_us = 50\n", ""),
            Some(23),
            "process[relay].spin_us",
            "needs spin_us",
        ),
        (
            "spin_us without hybrid",
            GOOD.replace("wait = \"hybrid\"", "wait = \"spin\""),
            Some(24),
            "process[relay].spin_us",
            "only allowed",
        ),
        (
            "bad wait",
            GOOD.replace("wait = \"hybrid\"", "wait = \"sleep\""),
            Some(23),
            "process[relay].wait",
            "expected one of \"event\", \"spin\", \"hybrid\"",
        ),
        (
            "margin_us without scheduled",
            GOOD.replace("spin_us = 50", "spin_us = 50\nmargin_us = 20"),
            Some(25),
            "process[relay].margin_us",
            "only allowed with wait = \"scheduled\"",
        ),
        (
            "scheduled margin out of range",
            GOOD.replace("wait = \"hybrid\"", "wait = \"scheduled\"")
                .replace("spin_us = 50", "margin_us = 1000"),
            Some(24),
            "process[relay].margin_us",
            "allowed 0..=900",
        ),
        (
            "after unknown",
            GOOD.replace("after = [\"relay\"]", "after = [\"fusion\"]"),
            Some(17),
            "process[owner].after",
            "not another process",
        ),
        (
            "duplicate name",
            GOOD.replace("name = \"relay\"", "name = \"owner\"")
                .replace("after = [\"relay\"]", ""),
            Some(20),
            "process.name",
            "duplicate",
        ),
        (
            "two cycle owners",
            GOOD.replace("role = \"bench-relay\"", "role = \"sim-plant\""),
            Some(21),
            "process[relay].role",
            "second cycle owner",
        ),
        (
            "missing loop",
            GOOD.replace("[loop]", "[launcher]").replace(
                "period_us = 1000\ndeadline_us = 800\nmiss_policy = \"hold\"\nhold_cycles = 3\n",
                "",
            ),
            None,
            "loop",
            "missing section",
        ),
        (
            "missing field",
            GOOD.replace("binary = \"proc-a\"\n", ""),
            Some(11),
            "binary",
            "missing field",
        ),
        (
            "unknown controller kind",
            format!("{GOOD}\n[controller]\nkind = \"lqr\"\n"),
            Some(30),
            "controller.kind",
            "expected one of \"pd\", \"id-clf-qp\"",
        ),
        (
            "exact force without a simulator",
            format!("{GOOD}\n[controller]\nkind = \"id-clf-qp-exact\"\n"),
            None,
            "controller.kind",
            "needs a [sim] section",
        ),
        (
            "controller epsilon out of range",
            format!("{GOOD}\n[controller.qp]\nepsilon = 2.0\n"),
            Some(30),
            "controller.qp.epsilon",
            "2 is not allowed: must be > 0 and ≤ 1",
        ),
        (
            "swing landing rate zero",
            format!("{GOOD}\n[controller.swing_landing]\nmax_extension_rate = 0.0\n"),
            Some(30),
            "controller.swing_landing.max_extension_rate",
            "must be > 0",
        ),
        (
            "swing landing deceleration out of range",
            format!("{GOOD}\n[controller.swing_landing]\nmax_deceleration = 1e9\n"),
            Some(30),
            "controller.swing_landing.max_deceleration",
            "must be > 0 and ≤ 10000 rad/s²",
        ),
        (
            "a disabled swing landing's numbers are still checked",
            format!(
                "{GOOD}\n[controller.swing_landing]\nenabled = false\nmax_extension_rate = -1.0\n"
            ),
            Some(31),
            "controller.swing_landing.max_extension_rate",
            "-1 is not allowed: must be > 0 and ≤ 100 rad/s",
        ),
        (
            "controller epsilon zero",
            format!("{GOOD}\n[controller.qp]\nepsilon = 0.0\n"),
            Some(30),
            "controller.qp.epsilon",
            "must be > 0",
        ),
        (
            "ESS margin zero",
            format!("{GOOD}\n[controller.qp]\ness_eps_bar = 0.0\n"),
            Some(30),
            "controller.qp.ess_eps_bar",
            "(0, 1e9], or \"none\"",
        ),
        (
            "ESS margin a word other than none",
            format!("{GOOD}\n[controller.qp]\ness_eps_bar = \"off\"\n"),
            Some(30),
            "controller.qp.ess_eps_bar",
            "\"none\" for no ESS margin",
        ),
        (
            "controller gains of the wrong length",
            format!("{GOOD}\n[controller.stance_pd]\nkp = [1.0, 2.0, 3.0]\n"),
            Some(30),
            "controller.stance_pd.kp",
            "expected 2 numbers",
        ),
        (
            "negative torque limit",
            format!("{GOOD}\n[controller.qp]\ntorque_limit = [80.0, -1.0]\n"),
            Some(30),
            "controller.qp.torque_limit",
            "expected 2 numbers",
        ),
        (
            "controller PD damping past its limit",
            format!("{GOOD}\n[controller.swing_pd]\nkd = [1.0, 2000.0]\n"),
            Some(30),
            "controller.swing_pd.kd",
            "[1.0, 2000.0] is not allowed: expected 2 numbers (knee, ankle in N·m·s/rad), each in 0..=1000",
        ),
        (
            "negative QP start",
            format!("{GOOD}\n[controller]\nqp_after_cycles = -1\n"),
            Some(30),
            "controller.qp_after_cycles",
            "-1 is out of range: allowed 0..=10000",
        ),
        (
            "QP start past its limit",
            format!("{GOOD}\n[controller]\nqp_after_cycles = 20000\n"),
            Some(30),
            "controller.qp_after_cycles",
            "20000 is out of range: allowed 0..=10000",
        ),
        (
            "a contact weight that is not a number",
            format!("{GOOD}\n[controller.qp]\ncontact_weight = nan\n"),
            Some(30),
            "controller.qp.contact_weight",
            "NaN is out of range: allowed 0..=1000000000",
        ),
        (
            "an iteration limit unused under Clarabel's defaults is still checked",
            format!("{GOOD}\n[controller.qp]\nsolver = \"clarabel-defaults\"\nmax_iter = 0\n"),
            Some(31),
            "controller.qp.max_iter",
            "0 is out of range: allowed 1..=1000",
        ),
        (
            "unknown stance outputs",
            format!("{GOOD}\n[controller.qp]\noutputs = \"hip\"\n"),
            Some(30),
            "controller.qp.outputs",
            "\"knee\", \"knee-ankle\"",
        ),
        (
            "unknown fallback",
            format!("{GOOD}\n[controller]\nfallback = \"pray\"\n"),
            Some(30),
            "controller.fallback",
            "\"pd\", \"hold\", \"damping\"",
        ),
        (
            "unknown controller field",
            format!("{GOOD}\n[controller.qp]\nepsilonn = 0.1\n"),
            Some(30),
            "epsilonn",
            "unknown field",
        ),
        (
            "negative model-side cut-off",
            format!("{GOOD}\n[force]\napplied_cutoff_hz = -5.0\n"),
            Some(30),
            "force.applied_cutoff_hz",
            "allowed 0..=10000 Hz",
        ),
        (
            "no processes",
            GOOD.split("[[process]]").next().unwrap().to_string(),
            None,
            "process",
            "at least one",
        ),
    ]
}

#[test]
fn each_bad_file_names_file_line_field_and_what_is_allowed() {
    for (what, text, line, field, fragment) in bad_cases() {
        let err = match check(&text) {
            Ok(_) => panic!("{what}: accepted a bad file"),
            Err(e) => e,
        };
        assert_eq!(err.file, Path::new("cfg/run.toml"), "{what}: {err}");
        assert_eq!(err.line, line, "{what}: wrong line in {err}");
        assert_eq!(err.field, field, "{what}: wrong field in {err}");
        assert!(
            err.message.contains(fragment),
            "{what}: message {:?} lacks {fragment:?}",
            err.message
        );
        // The one-line form starts with file:line.
        let shown = err.to_string();
        let expected_prefix = match line {
            Some(l) => format!("cfg/run.toml:{l}: {field}: "),
            None => format!("cfg/run.toml: {field}: "),
        };
        assert!(shown.starts_with(&expected_prefix), "{what}: {shown}");
    }
}

#[test]
fn an_unreadable_file_is_named() {
    let (_, bins) = bin_dir();
    let err = load(Path::new("/nonexistent/stance.toml"), &bins).unwrap_err();
    assert_eq!(err.file, Path::new("/nonexistent/stance.toml"));
    assert!(err.message.contains("cannot read"), "{err}");
}

#[test]
fn shipped_configs_parse_as_toml() {
    // The shipped files must at least be syntactically valid and use only known fields;
    // binaries are checked where the launcher runs them.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config");
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let text = std::fs::read_to_string(&path).unwrap();
            let parsed: Result<stance_config::raw::RawFile, _> = toml::from_str(&text);
            assert!(parsed.is_ok(), "{}: {:?}", path.display(), parsed.err());
        }
    }
}

/// A `[sim]` section on top of the good file.
const SIM: &str = r#"
[sim]
clock = "lockstep"
seed = 7
model = "model/leg.urdf"
gait = "gait/walk.csv"
terrain = "sand"
substeps = 10

[sim.terrains.sand]
stiffness = 2.0e5
dissipation = 3.0
recovery = 0.4

[sim.human]
mode = "stand"
speed_mps = 1.1
stiffness = [1000.0, 0.0, 200.0]

[sim.sensors.encoder]
resolution_bits = 12
[sim.sensors.gyro]
noise = 0.01
bias = 0.002
delay_cycles = 2

[[sim.fault]]
kind = "load-cell-offset"
start_s = 1.0
duration_s = 0.5
value = -0.1

[[sim.fault]]
kind = "torque-disturbance"
start_s = 2.0
duration_s = 0.1
joint = "ankle"
value = 5.0
"#;

#[test]
fn a_good_sim_section_validates_to_typed_values() {
    use stance_config::{
        FaultJoint, FaultKind, HumanMode, SensorGroup, SimClock, TerrainKind, TerrainParams,
    };
    let cfg = check(&format!("{GOOD}{SIM}")).unwrap();
    let sim = cfg.sim.expect("[sim] present");
    assert_eq!(sim.clock, SimClock::Lockstep);
    assert_eq!(sim.seed, 7);
    // Paths are relative to the configuration file's directory.
    assert_eq!(sim.model_path, Path::new("cfg/model/leg.urdf"));
    assert_eq!(sim.gait_path, Path::new("cfg/gait/walk.csv"));
    assert_eq!(sim.terrain, TerrainKind::Sand);
    assert_eq!(sim.substeps, 10);
    let sand = sim.terrain_params();
    assert_eq!(sand.stiffness, 2.0e5);
    assert_eq!(sand.dissipation, 3.0);
    assert_eq!(sand.recovery, 0.4);
    // Fields not written keep the preset's values.
    assert_eq!(
        sand.exponent,
        TerrainParams::preset(TerrainKind::Sand).exponent
    );
    assert_eq!(sim.human.mode, HumanMode::Stand);
    assert_eq!(sim.human.speed_mps, 1.1);
    assert_eq!(sim.human.stiffness, [1000.0, 0.0, 200.0]);
    assert_eq!(sim.sensors.encoder_bits, 12);
    let gyro = sim.sensors.group(SensorGroup::Gyro);
    assert_eq!((gyro.noise, gyro.bias, gyro.delay_cycles), (0.01, 0.002, 2));
    assert_eq!(sim.faults.len(), 2);
    assert_eq!(
        sim.faults[0].kind,
        FaultKind::LoadCellOffset { fraction: -0.1 }
    );
    assert_eq!(
        sim.faults[1].kind,
        FaultKind::TorqueDisturbance {
            joint: FaultJoint::Ankle,
            torque: 5.0
        }
    );
    // A file without [sim] has none.
    assert!(check(GOOD).unwrap().sim.is_none());
    // The swing push of the recovery scenario, and its window for the metrics.
    let push = SIM.replace(
        "kind = \"torque-disturbance\"\nstart_s = 2.0\nduration_s = 0.1\njoint = \"ankle\"\nvalue = 5.0",
        "kind = \"swing-knee-push\"\nstart_s = 6.0\nduration_s = 3.0\nvalue = 43.6",
    );
    let sim = check(&format!("{GOOD}{push}")).unwrap().sim.unwrap();
    assert_eq!(
        sim.faults[1].kind,
        FaultKind::SwingKneePush { torque: 43.6 }
    );
    assert_eq!(sim.recovery_window_s(), Some((6.0, 9.0)));
}

#[test]
fn bad_sim_fields_name_file_line_field_and_what_is_allowed() {
    let base = format!("{GOOD}{SIM}");
    // (what, replace this, with this, the line holding this text, field, message fragment)
    let cases: &[(&str, &str, &str, &str, &str, &str)] = &[
        (
            "clock",
            "clock = \"lockstep\"",
            "clock = \"fast\"",
            "clock = ",
            "sim.clock",
            "\"realtime\", \"lockstep\"",
        ),
        (
            "seed",
            "seed = 7",
            "seed = -1",
            "seed = ",
            "sim.seed",
            "≥ 0",
        ),
        (
            "terrain",
            "terrain = \"sand\"",
            "terrain = \"ice\"",
            "terrain = ",
            "sim.terrain",
            "\"rigid\", \"rubber\", \"grass\", \"sand\"",
        ),
        (
            "substeps",
            "substeps = 10",
            "substeps = 0",
            "substeps = ",
            "sim.substeps",
            "1..=1000",
        ),
        (
            "terrain preset name",
            "[sim.terrains.sand]",
            "[sim.terrains.mud]",
            "[sim.terrains.mud]",
            "sim.terrains",
            "\"sand\"",
        ),
        (
            "terrain stiffness",
            "stiffness = 2.0e5",
            "stiffness = -5.0",
            "stiffness = -5.0",
            "sim.terrains.sand.stiffness",
            "allowed",
        ),
        (
            "terrain recovery",
            "recovery = 0.4",
            "recovery = 1.5",
            "recovery = 1.5",
            "sim.terrains.sand.recovery",
            "0.05..=1",
        ),
        (
            "human mode",
            "mode = \"stand\"",
            "mode = \"run\"",
            "mode = ",
            "sim.human.mode",
            "\"walk\", \"walk-clock\", \"stand\"",
        ),
        (
            "speed of the walking human",
            "mode = \"stand\"",
            "mode = \"walk\"",
            "speed_mps = ",
            "sim.human.speed_mps",
            "follows from the reference's stride and cadence_spm",
        ),
        (
            "human speed",
            "speed_mps = 1.1",
            "speed_mps = 9.0",
            "speed_mps = ",
            "sim.human.speed_mps",
            "0.1..=3 m/s",
        ),
        (
            "human stiffness",
            "stiffness = [1000.0, 0.0, 200.0]",
            "stiffness = [1000.0, 0.0]",
            "stiffness = [1000.0, 0.0]",
            "sim.human.stiffness",
            "3 numbers",
        ),
        (
            "sensor group",
            "[sim.sensors.gyro]",
            "[sim.sensors.gps]",
            "[sim.sensors.gps]",
            "sim.sensors",
            "\"gyro\"",
        ),
        (
            "delay",
            "delay_cycles = 2",
            "delay_cycles = 99",
            "delay_cycles = ",
            "sim.sensors.gyro.delay_cycles",
            "0..=50 cycles",
        ),
        (
            "resolution on a non-encoder",
            "noise = 0.01",
            "resolution_bits = 10",
            "resolution_bits = 10",
            "sim.sensors.gyro.resolution_bits",
            "only allowed in [sim.sensors.encoder]",
        ),
        (
            "fault kind",
            "kind = \"load-cell-offset\"",
            "kind = \"meteor\"",
            "kind = \"meteor\"",
            "sim.fault.kind",
            "\"dropout\"",
        ),
        (
            "fault joint",
            "joint = \"ankle\"",
            "joint = \"hip\"",
            "joint = ",
            "sim.fault.joint",
            "\"knee\", \"ankle\"",
        ),
        (
            "fault without value",
            "value = 5.0",
            "",
            "kind = \"torque-disturbance\"",
            "sim.fault.value",
            "needs `value`",
        ),
        (
            "swing push beyond any torque",
            "kind = \"torque-disturbance\"\nstart_s = 2.0\nduration_s = 0.1\njoint = \"ankle\"\nvalue = 5.0",
            "kind = \"swing-knee-push\"\nstart_s = 2.0\nduration_s = 0.1\nvalue = 900.0",
            "value = 900.0",
            "sim.fault.value",
            "-500..=500 N·m",
        ),
        (
            "offset out of range",
            "value = -0.1",
            "value = -3.0",
            "value = -3.0",
            "sim.fault.value",
            "-1..=1",
        ),
        (
            "negative substeps",
            "substeps = 10",
            "substeps = -3",
            "substeps = ",
            "sim.substeps",
            "-3 is out of range: allowed 1..=1000 sub-steps per cycle",
        ),
        (
            "stop time",
            "substeps = 10",
            "substeps = 10\nstop_after_s = 0.0",
            "stop_after_s = ",
            "sim.stop_after_s",
            "0 is out of range: allowed 0.001..=1000000 s",
        ),
        (
            "human damping element",
            "stiffness = [1000.0, 0.0, 200.0]",
            "stiffness = [1000.0, 0.0, 200.0]\ndamping = [1.0, 2.0e5, 3.0]",
            "damping = ",
            "sim.human.damping",
            "each in 0..=100000",
        ),
        (
            "encoder resolution",
            "resolution_bits = 12",
            "resolution_bits = 3",
            "resolution_bits = 3",
            "sim.sensors.encoder.resolution_bits",
            "3 is out of range: allowed 4..=32 bits per revolution",
        ),
        (
            "gyro noise",
            "noise = 0.01",
            "noise = -0.01",
            "noise = ",
            "sim.sensors.gyro.noise",
            "-0.01 is out of range: allowed 0..=10000",
        ),
        (
            "fault start",
            "start_s = 1.0",
            "start_s = -1.0",
            "start_s = -1.0",
            "sim.fault.start_s",
            "-1 is out of range: allowed 0..=1000000 s",
        ),
        (
            "emulation without devices = can",
            "substeps = 10",
            "substeps = 10\n[sim.emulation]\nstep_timeout_us = 500",
            "[sim.emulation]",
            "sim.emulation",
            "only used with sim.devices = \"can\"",
        ),
        (
            "emulation step time-out",
            "substeps = 10",
            "substeps = 10\ndevices = \"can\"\n[sim.emulation]\nstep_timeout_us = 50",
            "step_timeout_us = ",
            "sim.emulation.step_timeout_us",
            "50 is out of range: allowed 100..=1000000 µs",
        ),
        (
            "emulation reply delay past its limit",
            "substeps = 10",
            "substeps = 10\ndevices = \"can\"\n[sim.emulation]\nreply_delay_us = [100, 200000]",
            "reply_delay_us = ",
            "sim.emulation.reply_delay_us",
            "[100, 200000] is not allowed: expected 2 numbers (µs), each in 0..=100000",
        ),
        (
            "emulation reply delay reversed",
            "substeps = 10",
            "substeps = 10\ndevices = \"can\"\n[sim.emulation]\nreply_delay_us = [300, 100]",
            "reply_delay_us = ",
            "sim.emulation.reply_delay_us",
            "0 <= min <= max <= 100000",
        ),
        (
            "unknown sim field",
            "substeps = 10",
            "sub_steps = 10",
            "sub_steps",
            "sub_steps",
            "unknown field",
        ),
    ];
    for (what, from, to, marker, field, fragment) in cases {
        assert!(base.contains(from), "{what}: {from:?} not in the base file");
        let text = base.replacen(from, to, 1);
        let at = text
            .find(marker)
            .unwrap_or_else(|| panic!("{what}: marker {marker:?}"));
        let line = text[..at].matches('\n').count() + 1;
        let err = match check(&text) {
            Ok(_) => panic!("{what}: accepted a bad file"),
            Err(e) => e,
        };
        assert_eq!(err.file, Path::new("cfg/run.toml"), "{what}: {err}");
        assert_eq!(err.line, Some(line), "{what}: wrong line in {err}");
        assert_eq!(err.field, *field, "{what}: wrong field in {err}");
        assert!(
            err.message.contains(fragment),
            "{what}: message {:?} lacks {fragment:?}",
            err.message
        );
    }
}

/// `[model]`, `[gait]`, `[fusion]` and `[force]` on top of the good file.
const EST: &str = r#"
[model]
urdf = "model/leg.urdf"

[gait]
reference = "gait/walk.csv"
degree = 6
swing_degree = 9
terminal_clock = true
toe_off_percent = 62.0

[fusion]
max_dt_s = 0.05
[fusion.joints]
velocity_cutoff_hz = 30.0
knee_range = [-0.1, 2.0]
[fusion.pitch]
kp = 3.0
[fusion.domain]
stance_on = 80.0
swing_off = 40.0
swing_confirm = 0.02
invalid_hold = 0.01
[fusion.insole]
cell_x = [-0.06, -0.02, 0.02, 0.06, 0.1, 0.12, 0.15, 0.19]

[force]
source = "sensed"
window = 10
max_dt_s = 0.01
"#;

#[test]
fn good_estimation_sections_validate_to_typed_values() {
    use stance_config::{ForceConfig, FusionSettings, GaitSource};
    use stance_msgs::ForceSource;
    let cfg = check(&format!("{GOOD}{EST}")).unwrap();
    assert_eq!(
        cfg.model.unwrap().urdf_path,
        Path::new("cfg/model/leg.urdf")
    );
    let gait = cfg.gait.unwrap();
    let GaitSource::StrideTable { path, options } = &gait.source else {
        panic!("a .csv is a stride table: {gait:?}");
    };
    assert_eq!(path, Path::new("cfg/gait/walk.csv"));
    assert_eq!((options.degree, options.toe_off_percent), (6, 62.0));
    assert_eq!(
        (options.swing_degree, options.terminal_clock),
        (Some(9), true)
    );
    // Unwritten fit options keep the gait crate's defaults.
    assert_eq!(
        options.thigh_length,
        stance_gait::BuildOptions::default().thigh_length
    );
    let f = cfg.fusion;
    let d = FusionSettings::default();
    assert_eq!(f.max_dt, 0.05);
    assert_eq!(f.joints.velocity_cutoff_hz, 30.0);
    assert_eq!(f.joints.position_range[0], (-0.1, 2.0));
    assert_eq!(f.joints.position_range[1], d.joints.position_range[1]);
    assert_eq!((f.pitch.kp, f.pitch.ki), (3.0, d.pitch.ki));
    assert_eq!((f.domain.stance_on, f.domain.swing_off), (80.0, 40.0));
    assert_eq!(
        (f.domain.swing_confirm, f.domain.stance_confirm),
        (0.02, d.domain.stance_confirm)
    );
    assert_eq!(
        (f.domain.invalid_hold, d.domain.invalid_hold),
        (0.01, 0.005)
    );
    assert_eq!(f.insole.cell_x[7], 0.19);
    assert_eq!(f.base, d.base);
    assert_eq!(cfg.force.source, ForceSource::Sensed);
    assert_eq!(
        (cfg.force.residual.window, cfg.force.residual.max_dt),
        (10, 0.01)
    );
    // Unwritten, the model-side filter follows the fusion's velocity filter; the window's
    // estimates are averaged (the study's mean) unless the ramp fit is asked for.
    assert_eq!(cfg.force.residual.applied_cutoff_hz, Some(30.0));
    assert_eq!(cfg.force.residual.fit, stance_estimate::WindowFit::Mean);
    let ramp = check(&format!("{GOOD}{EST}").replace("window = 10", "window = 10\nfit = \"ramp\""))
        .unwrap();
    assert_eq!(ramp.force.residual.fit, stance_estimate::WindowFit::Ramp);

    // Without the sections: defaults, no model or gait without [sim] ...
    let bare = check(GOOD).unwrap();
    assert!(bare.model.is_none() && bare.gait.is_none());
    assert_eq!(
        bare.force.residual.applied_cutoff_hz,
        Some(d.joints.velocity_cutoff_hz)
    );
    assert_eq!(
        (bare.force.source, bare.force.residual.window),
        (ForceConfig::default().source, 1)
    );
    assert_eq!(bare.fusion, d);
    // ... and the plant's files with it.
    let sim = check(&format!("{GOOD}{SIM}")).unwrap();
    assert_eq!(
        sim.model.unwrap().urdf_path,
        Path::new("cfg/model/leg.urdf")
    );
    assert_eq!(sim.gait.unwrap().path(), Path::new("cfg/gait/walk.csv"));
    // A .toml reference is a coefficients file; exact is fine with [sim].
    let toml_ref = format!(
        "{GOOD}{SIM}\n[gait]\nreference = \"gait/ref.toml\"\n\n[force]\nsource = \"exact\"\n"
    );
    let c = check(&toml_ref).unwrap();
    assert_eq!(
        c.gait.unwrap().source,
        GaitSource::Coefficients {
            path: Path::new("cfg/gait/ref.toml").into()
        }
    );
    assert_eq!(c.force.source, ForceSource::Exact);
    assert_eq!(c.force.offset, [0.0; 5]);

    // exact-offset: the study's offset unless written, times the scale; and ESS runs on it.
    let offset = |force: &str| {
        check(&format!(
            "{GOOD}{SIM}\n[controller]\nkind = \"id-clf-qp-ess\"\n[controller.qp]\ness_eps_bar = \"none\"\n\n[force]\nsource = \"exact-offset\"\n{force}"
        ))
        .unwrap()
    };
    let c = offset("");
    assert_eq!(c.force.source, ForceSource::ExactOffset);
    assert_eq!(c.force.offset, stance_config::force::STUDY_FORCE_OFFSET);
    assert_eq!(c.force.offset, [-16.0, -62.0, -5.0, 0.0, 0.0]);
    assert_eq!(c.controller.law.force_source(), ForceSource::ExactOffset);
    assert_eq!(c.controller.law.idclf.ess_eps_bar, None);
    let c = offset("offset = [1.0, 2.0, 3.0, 4.0, 5.0]\noffset_scale = 5\n");
    assert_eq!(c.force.offset, [5.0, 10.0, 15.0, 20.0, 25.0]);
    for (bad, field, fragment) in [
        ("offset = [1.0, 2.0]\n", "force.offset", "5 finite numbers"),
        (
            "offset_scale = 200.0\n",
            "force.offset_scale",
            "allowed 0..=100",
        ),
    ] {
        let err = check(&format!(
            "{GOOD}{SIM}\n[force]\nsource = \"exact-offset\"\n{bad}"
        ))
        .unwrap_err();
        assert_eq!(err.field, field, "{err}");
        assert!(err.message.contains(fragment), "{err}");
    }
    // ESS follows whatever source the file gives it, F̂ by default.
    let c = check(&format!(
        "{GOOD}{SIM}\n[controller]\nkind = \"id-clf-qp-ess\"\n"
    ))
    .unwrap();
    assert_eq!(c.controller.law.force_source(), ForceSource::Estimated);
    assert_eq!(c.controller.law.idclf.ess_eps_bar, Some(1.0));
}

#[test]
fn bad_estimation_fields_name_file_line_field_and_what_is_allowed() {
    let base = format!("{GOOD}{EST}");
    // (what, replace this, with this, the line holding this text, field, message fragment)
    let cases: &[(&str, &str, &str, &str, &str, &str)] = &[
        (
            "empty urdf path",
            "urdf = \"model/leg.urdf\"",
            "urdf = \" \"",
            "urdf = ",
            "model.urdf",
            "empty path",
        ),
        (
            "unknown model field",
            "urdf = \"model/leg.urdf\"",
            "urdf = \"model/leg.urdf\"\nmesh = \"x\"",
            "mesh",
            "mesh",
            "unknown field",
        ),
        (
            "gait extension",
            "reference = \"gait/walk.csv\"",
            "reference = \"gait/walk.json\"",
            "reference = ",
            "gait.reference",
            ".csv stride table",
        ),
        (
            "gait degree",
            "degree = 6",
            "degree = 20",
            "degree = ",
            "gait.degree",
            "3..=12",
        ),
        (
            "gait swing degree",
            "swing_degree = 9",
            "swing_degree = 2",
            "swing_degree = ",
            "gait.swing_degree",
            "3..=12",
        ),
        (
            "thigh offset",
            "degree = 6",
            "degree = 6\nthigh_offset_deg = 45.0",
            "thigh_offset_deg = ",
            "gait.thigh_offset_deg",
            "-30..=30 degrees",
        ),
        (
            "negative gait degree",
            "degree = 6",
            "degree = -1",
            "degree = ",
            "gait.degree",
            "-1 is out of range: allowed 3..=12",
        ),
        (
            "thigh offset just past its limit",
            "degree = 6",
            "degree = 6\nthigh_offset_deg = -30.01",
            "thigh_offset_deg = ",
            "gait.thigh_offset_deg",
            "-30.01 is out of range: allowed -30..=30 degrees",
        ),
        (
            "toe-off",
            "toe_off_percent = 62.0",
            "toe_off_percent = 100.0",
            "toe_off_percent = ",
            "gait.toe_off_percent",
            "1..=99",
        ),
        (
            "fit option with coefficients",
            "reference = \"gait/walk.csv\"",
            "reference = \"gait/walk.toml\"",
            "degree = ",
            "gait.degree",
            "only allowed with a .csv",
        ),
        (
            "swing fit option with coefficients",
            "reference = \"gait/walk.csv\"\ndegree = 6\nswing_degree = 9\n",
            "reference = \"gait/walk.toml\"\n",
            "terminal_clock = ",
            "gait.terminal_clock",
            "only allowed with a .csv",
        ),
        (
            "fusion gap",
            "max_dt_s = 0.05",
            "max_dt_s = -1.0",
            "max_dt_s = -1.0",
            "fusion.max_dt_s",
            "a positive time in s",
        ),
        (
            "fusion cut-off",
            "velocity_cutoff_hz = 30.0",
            "velocity_cutoff_hz = -1.0",
            "velocity_cutoff_hz = ",
            "fusion.joints.velocity_cutoff_hz",
            "a frequency ≥ 0 in Hz (0: no filter)",
        ),
        (
            "fusion joint range reversed",
            "knee_range = [-0.1, 2.0]",
            "knee_range = [2.0, -0.1]",
            "knee_range = ",
            "fusion.joints.position_range",
            "min < max",
        ),
        (
            "fusion joint range length",
            "knee_range = [-0.1, 2.0]",
            "knee_range = [-0.1]",
            "knee_range = ",
            "fusion.joints.knee_range",
            "expected 2 numbers",
        ),
        (
            "fusion pitch gain",
            "kp = 3.0",
            "kp = -3.0",
            "kp = ",
            "fusion.pitch.kp",
            "a positive gain",
        ),
        (
            "flat-foot pitch gain",
            "kp = 3.0",
            "kp = 3.0\nik_kp = 0.0",
            "ik_kp = ",
            "fusion.pitch.ik_kp",
            "a positive gain",
        ),
        (
            "sole tilt gain",
            "kp = 3.0",
            "kp = 3.0\nlevel_gain = 1.5",
            "level_gain = ",
            "fusion.pitch.level_gain",
            "a share in [0, 1]",
        ),
        (
            "sole tilt strides reversed",
            "kp = 3.0",
            "kp = 3.0\nlevel_stride_s = [3.0, 0.4]",
            "level_stride_s = ",
            "fusion.pitch.level_stride_s",
            "0 < shortest < longest",
        ),
        (
            "sole tilt strides length",
            "kp = 3.0",
            "kp = 3.0\nlevel_stride_s = [0.4]",
            "level_stride_s = ",
            "fusion.pitch.level_stride_s",
            "expected 2 numbers [min, max] in s",
        ),
        (
            "fusion hysteresis",
            "swing_off = 40.0",
            "swing_off = 90.0",
            "stance_on = ",
            "fusion.domain.stance_on",
            "above `domain.swing_off`",
        ),
        (
            "swing confirmation longer than a step",
            "swing_confirm = 0.02",
            "swing_confirm = 0.5",
            "swing_confirm = ",
            "fusion.domain.swing_confirm",
            "from 0 to 0.1 s",
        ),
        (
            "stance confirmation negative",
            "swing_confirm = 0.02",
            "swing_confirm = 0.02\nstance_confirm = -0.001",
            "stance_confirm = ",
            "fusion.domain.stance_confirm",
            "from 0 to 0.1 s",
        ),
        (
            "domain hold over invalid contact longer than 20 ms",
            "invalid_hold = 0.01",
            "invalid_hold = 0.05",
            "invalid_hold = ",
            "fusion.domain.invalid_hold",
            "from 0 to 0.02 s",
        ),
        (
            "fusion insole cell count",
            "cell_x = [-0.06, -0.02, 0.02, 0.06, 0.1, 0.12, 0.15, 0.19]",
            "cell_x = [-0.06, 0.19]",
            "cell_x = ",
            "fusion.insole.cell_x",
            "expected 8 cell centres",
        ),
        (
            "fusion insole cell order",
            "cell_x = [-0.06, -0.02, 0.02, 0.06, 0.1, 0.12, 0.15, 0.19]",
            "cell_x = [-0.06, -0.02, 0.02, 0.06, 0.1, 0.12, 0.19, 0.15]",
            "cell_x = ",
            "fusion.insole.cell_x",
            "strictly increasing",
        ),
        (
            "unknown fusion field",
            "kp = 3.0",
            "kd = 3.0",
            "kd = ",
            "kd",
            "unknown field",
        ),
        (
            "force source",
            "source = \"sensed\"",
            "source = \"guessed\"",
            "source = ",
            "force.source",
            "\"estimated\", \"sensed\", \"exact\", \"exact-offset\"",
        ),
        (
            "exact without sim",
            "source = \"sensed\"",
            "source = \"exact\"",
            "source = ",
            "force.source",
            "only allowed with a [sim] section",
        ),
        (
            "exact-offset without sim",
            "source = \"sensed\"",
            "source = \"exact-offset\"",
            "source = ",
            "force.source",
            "\"exact-offset\" reads the simulator's truth",
        ),
        (
            "an offset for another source",
            "max_dt_s = 0.01",
            "max_dt_s = 0.01\noffset_scale = 5.0",
            "offset_scale",
            "force.offset_scale",
            "only used with source = \"exact-offset\" (this file has \"sensed\")",
        ),
        (
            "force window",
            "window = 10",
            "window = 65",
            "window = ",
            "force.window",
            "1..=64",
        ),
        (
            "force fit",
            "window = 10",
            "window = 10\nfit = \"median\"",
            "fit = ",
            "force.fit",
            "\"mean\", \"ramp\"",
        ),
        (
            "force ramp fit with a short window",
            "window = 10",
            "window = 2\nfit = \"ramp\"",
            "fit = ",
            "force.fit",
            "needs force.window of 3 or more (it is 2)",
        ),
        (
            "force window zero",
            "window = 10",
            "window = 0",
            "window = ",
            "force.window",
            "1..=64",
        ),
        (
            "force gap",
            "max_dt_s = 0.01",
            "max_dt_s = 0.0",
            "max_dt_s = 0.0\n",
            "force.max_dt_s",
            "a positive time in s",
        ),
    ];
    for (what, from, to, marker, field, fragment) in cases {
        assert!(base.contains(from), "{what}: {from:?} not in the base file");
        let text = base.replacen(from, to, 1);
        let at = text
            .find(marker)
            .unwrap_or_else(|| panic!("{what}: marker {marker:?}"));
        let line = text[..at].matches('\n').count() + 1;
        let err = match check(&text) {
            Ok(_) => panic!("{what}: accepted a bad file"),
            Err(e) => e,
        };
        assert_eq!(err.file, Path::new("cfg/run.toml"), "{what}: {err}");
        assert_eq!(err.line, Some(line), "{what}: wrong line in {err}");
        assert_eq!(err.field, *field, "{what}: wrong field in {err}");
        assert!(
            err.message.contains(fragment),
            "{what}: message {:?} lacks {fragment:?}",
            err.message
        );
    }
}

#[test]
fn estimator_processes_need_a_model_and_a_gait_reference() {
    let fusion_set = GOOD.replace("role = \"bench-relay\"", "role = \"fusion\"");
    let err = check(&fusion_set).unwrap_err();
    assert_eq!((err.field.as_str(), err.line), ("model", None), "{err}");
    assert!(err.message.contains("needs the model"), "{err}");
    let with_model = format!("{fusion_set}\n[model]\nurdf = \"leg.urdf\"\n");
    let err = check(&with_model).unwrap_err();
    assert_eq!(err.field, "gait", "{err}");
    assert!(err.message.contains("phase variables"), "{err}");
    // A force-est needs the model but no gait reference.
    let force_set = GOOD.replace("role = \"bench-relay\"", "role = \"force-est\"");
    assert_eq!(check(&force_set).unwrap_err().field, "model");
    assert!(check(&format!("{force_set}\n[model]\nurdf = \"leg.urdf\"\n")).is_ok());
    // With [sim], the plant's files serve.
    assert!(check(&format!("{fusion_set}{SIM}")).is_ok());
}

const CAN: &str = r#"
[can]
backend = "virtual"
bus = "leg0"
reply_id = 0
startup_timeout_ms = 50
reply_window_us = 250
lost_after_cycles = 4
safe_mode = "damping"
safe_damping = [2.0, 1.5]

[can.knee]
protocol = "mit"
node_id = 1
model = "AK10-9"
gear_ratio = 1.0
direction = -1
zero_offset = 0.1
torque_limit = 40.0
range = [-0.1, 2.0]
max_temperature_c = 75

[can.ankle]
protocol = "mit"
node_id = 2
model = "ak80-9"
gear_ratio = 2.0
torque_limit = 30.0
range = [-0.5, 0.4]

[can.sensors]
dbc = "can/sensors.dbc"

[[can.sensors.signal]]
message = "LoadCell_Force"
signal = "Fx"
field = "load_cell.fx"

[[can.sensors.signal]]
message = "Insole_Pressure"
signal = "Cell1"
field = "insole.cell0"
scale = 0.0002
"#;

#[test]
fn a_good_can_section_validates_to_typed_values() {
    use stance_config::{CanBackend, CanSafeMode, DriveProtocol};
    let cfg = check(&format!("{GOOD}{CAN}")).unwrap();
    let c = cfg.can.unwrap();
    assert_eq!(c.backend, CanBackend::Virtual);
    assert_eq!(c.bus, "leg0");
    assert_eq!(
        (
            c.reply_id,
            c.startup_timeout_ms,
            c.reply_window_ns,
            c.lost_after_cycles
        ),
        (0, 50, 250_000, 4)
    );
    assert_eq!(c.safe_mode, CanSafeMode::Damping([2.0, 1.5]));
    let [k, a] = &c.joints;
    assert_eq!(
        (k.protocol, k.node_id, k.model.as_deref()),
        (DriveProtocol::Mit, 1, Some("AK10-9"))
    );
    assert_eq!(
        (
            k.direction,
            k.zero_offset,
            k.torque_limit,
            k.range,
            k.max_temperature_c
        ),
        (-1.0, 0.1, 40.0, (-0.1, 2.0), 75.0)
    );
    // Defaults: direction 1, offset 0, 80 °C; the model name is normalised.
    assert_eq!(
        (
            a.model.as_deref(),
            a.gear_ratio,
            a.direction,
            a.zero_offset,
            a.max_temperature_c
        ),
        (Some("AK80-9"), 2.0, 1.0, 0.0, 80.0)
    );
    let s = c.sensors.unwrap();
    assert_eq!(s.dbc_path, Path::new("cfg/can/sensors.dbc"));
    assert_eq!(s.signals.len(), 2);
    assert_eq!(
        (s.signals[0].field.as_str(), s.signals[0].scale),
        ("load_cell.fx", 1.0)
    );
    assert_eq!(
        (s.signals[1].field.as_str(), s.signals[1].scale),
        ("insole.cell0", 0.0002)
    );
    assert_eq!((k.counts_per_rev, a.counts_per_rev), (None, None));
    // A CiA 402 ankle: no model, its encoder resolution instead.
    let cia = format!("{GOOD}{CAN}").replace(
        "protocol = \"mit\"\nnode_id = 2\nmodel = \"ak80-9\"",
        "protocol = \"cia402\"\nnode_id = 2\ncounts_per_rev = 16384",
    );
    let a = &check(&cia).unwrap().can.unwrap().joints[1];
    assert_eq!(
        (a.protocol, a.node_id, a.model.as_deref(), a.counts_per_rev),
        (DriveProtocol::Cia402, 2, None, Some(16384))
    );
    // Without [can] there is none; zero-torque needs no damping.
    assert!(check(GOOD).unwrap().can.is_none());
    let zt = format!("{GOOD}{CAN}")
        .replace("safe_mode = \"damping\"", "safe_mode = \"zero-torque\"")
        .replace("safe_damping = [2.0, 1.5]\n", "");
    assert_eq!(
        check(&zt).unwrap().can.unwrap().safe_mode,
        CanSafeMode::ZeroTorque
    );
}

#[test]
fn a_can_io_process_needs_a_can_section() {
    let set = GOOD.replace("role = \"bench-cycle\"", "role = \"can-io\"");
    let err = check(&set).unwrap_err();
    assert_eq!((err.field.as_str(), err.line), ("can", None), "{err}");
    assert!(err.message.contains("missing section [can]"), "{err}");
    assert!(check(&format!("{set}{CAN}")).is_ok());
}

#[test]
fn bad_can_fields_name_file_line_field_and_what_is_allowed() {
    let base = format!("{GOOD}{CAN}");
    // (what, replace this, with this, the line holding this text, field, message fragment)
    let cases: &[(&str, &str, &str, &str, &str, &str)] = &[
        (
            "backend",
            "backend = \"virtual\"",
            "backend = \"usb\"",
            "backend",
            "can.backend",
            "expected one of \"virtual\", \"socketcan\"",
        ),
        (
            "bus name",
            "bus = \"leg0\"",
            "bus = \"leg 0\"",
            "bus =",
            "can.bus",
            "1-15 characters",
        ),
        (
            "reply id",
            "reply_id = 0",
            "reply_id = 4096",
            "reply_id",
            "can.reply_id",
            "allowed 0..=2047",
        ),
        (
            "startup timeout",
            "startup_timeout_ms = 50",
            "startup_timeout_ms = 0",
            "startup_timeout_ms",
            "can.startup_timeout_ms",
            "allowed 1..=60000 ms",
        ),
        (
            "reply window",
            "reply_window_us = 250",
            "reply_window_us = 1000",
            "reply_window_us",
            "can.reply_window_us",
            "less than the loop period",
        ),
        (
            "lost after",
            "lost_after_cycles = 4",
            "lost_after_cycles = 0",
            "lost_after_cycles",
            "can.lost_after_cycles",
            "allowed 1..=1000",
        ),
        (
            "safe mode",
            "safe_mode = \"damping\"",
            "safe_mode = \"limp\"",
            "safe_mode",
            "can.safe_mode",
            "expected one of \"damping\", \"zero-torque\"",
        ),
        (
            "negative damping",
            "safe_damping = [2.0, 1.5]",
            "safe_damping = [2.0, -1.5]",
            "safe_damping",
            "can.safe_damping",
            "give [knee, ankle], each ≥ 0 N·m·s/rad",
        ),
        (
            "damping count",
            "safe_damping = [2.0, 1.5]",
            "safe_damping = [2.0]",
            "safe_damping",
            "can.safe_damping",
            "[knee, ankle]",
        ),
        (
            "damping without values",
            "safe_damping = [2.0, 1.5]\n",
            "",
            "safe_mode",
            "can.safe_damping",
            "needs safe_damping",
        ),
        (
            "damping with zero torque",
            "safe_mode = \"damping\"",
            "safe_mode = \"zero-torque\"",
            "safe_damping",
            "can.safe_damping",
            "only used with safe_mode = \"damping\"",
        ),
        (
            "protocol",
            "protocol = \"mit\"\nnode_id = 1",
            "protocol = \"j1939\"\nnode_id = 1",
            "protocol = \"j1939\"",
            "can.knee.protocol",
            "expected one of \"mit\", \"cia402\"",
        ),
        (
            "node id",
            "node_id = 1\n",
            "node_id = 300\n",
            "node_id = 300",
            "can.knee.node_id",
            "allowed 1..=255",
        ),
        (
            "cia402 node id",
            "protocol = \"mit\"\nnode_id = 2\nmodel = \"ak80-9\"",
            "protocol = \"cia402\"\nnode_id = 200",
            "node_id = 200",
            "can.ankle.node_id",
            "allowed 1..=127",
        ),
        (
            "node id is the reply id",
            "reply_id = 0",
            "reply_id = 2",
            "node_id = 2",
            "can.ankle.node_id",
            "is the reply id",
        ),
        (
            "duplicate node id",
            "node_id = 2",
            "node_id = 1",
            "node_id = 1\nmodel = \"ak80-9\"",
            "can.ankle.node_id",
            "every drive needs its own",
        ),
        (
            "unknown model",
            "model = \"AK10-9\"",
            "model = \"AK99-1\"",
            "model = \"AK99",
            "can.knee.model",
            "expected one of AK80-9, AK10-9",
        ),
        (
            "mit without a model",
            "model = \"AK10-9\"\n",
            "",
            "protocol = \"mit\"\nnode_id = 1",
            "can.knee.model",
            "needs model",
        ),
        (
            "cia402 with a model",
            "protocol = \"mit\"\nnode_id = 2",
            "protocol = \"cia402\"\nnode_id = 2",
            "model = \"ak80-9\"",
            "can.ankle.model",
            "not used with protocol \"cia402\"",
        ),
        (
            "cia402 without counts_per_rev",
            "protocol = \"mit\"\nnode_id = 2\nmodel = \"ak80-9\"",
            "protocol = \"cia402\"\nnode_id = 2",
            "protocol = \"cia402\"",
            "can.ankle.counts_per_rev",
            "needs counts_per_rev",
        ),
        (
            "cia402 counts_per_rev out of range",
            "protocol = \"mit\"\nnode_id = 2\nmodel = \"ak80-9\"",
            "protocol = \"cia402\"\nnode_id = 2\ncounts_per_rev = 0",
            "counts_per_rev = 0",
            "can.ankle.counts_per_rev",
            "allowed 1..=1073741824",
        ),
        (
            "mit with counts_per_rev",
            "model = \"ak80-9\"",
            "model = \"ak80-9\"\ncounts_per_rev = 4096",
            "counts_per_rev = 4096",
            "can.ankle.counts_per_rev",
            "not used with protocol \"mit\"",
        ),
        (
            "gear ratio",
            "gear_ratio = 2.0",
            "gear_ratio = 0.0",
            "gear_ratio = 0.0",
            "can.ankle.gear_ratio",
            "must be > 0",
        ),
        (
            "direction",
            "direction = -1",
            "direction = 2",
            "direction",
            "can.knee.direction",
            "1 or -1",
        ),
        (
            "zero offset",
            "zero_offset = 0.1",
            "zero_offset = 9.0",
            "zero_offset",
            "can.knee.zero_offset",
            "(|zero_offset| ≤ 2π)",
        ),
        (
            "torque limit above the model",
            "torque_limit = 30.0",
            "torque_limit = 37.0",
            "torque_limit = 37.0",
            "can.ankle.torque_limit",
            "must be > 0 and ≤ 36 N·m (the model's torque range times the gear ratio)",
        ),
        (
            "torque limit zero",
            "torque_limit = 40.0",
            "torque_limit = 0.0",
            "torque_limit = 0.0",
            "can.knee.torque_limit",
            "> 0",
        ),
        (
            "range order",
            "range = [-0.1, 2.0]",
            "range = [2.0, -0.1]",
            "range = [2.0",
            "can.knee.range",
            "min < max",
        ),
        (
            "range length",
            "range = [-0.5, 0.4]",
            "range = [0.4]",
            "range = [0.4]",
            "can.ankle.range",
            "[min, max]",
        ),
        (
            "temperature",
            "max_temperature_c = 75",
            "max_temperature_c = 500",
            "max_temperature_c",
            "can.knee.max_temperature_c",
            "20..=150",
        ),
        (
            "negative range margin",
            "\n[can.knee]",
            "\n[can.checks]\nrange_margin = -0.1\n\n[can.knee]",
            "range_margin",
            "can.checks.range_margin",
            "-0.1 is not allowed: must be ≥ 0 rad",
        ),
        (
            "reject window",
            "\n[can.knee]",
            "\n[can.checks]\nreject_window_cycles = 0\n\n[can.knee]",
            "reject_window_cycles",
            "can.checks.reject_window_cycles",
            "0 is out of range: allowed 1..=100000 cycles",
        ),
        (
            "acceleration bound count",
            "\n[can.knee]",
            "\n[can.checks]\nmax_acceleration = [1.0, 2.0, 3.0]\n\n[can.knee]",
            "max_acceleration",
            "can.checks.max_acceleration",
            "give [knee, ankle], each > 0 rad/s²",
        ),
        (
            "heartbeat",
            "\n[can.knee]",
            "\n[can.watchdog]\nheartbeat_ms = 0\n\n[can.knee]",
            "heartbeat_ms",
            "can.watchdog.heartbeat_ms",
            "0 is out of range: allowed 1..=1000 ms",
        ),
        (
            "heartbeat past u16",
            "\n[can.knee]",
            "\n[can.watchdog]\nheartbeat_ms = 70000\n\n[can.knee]",
            "heartbeat_ms",
            "can.watchdog.heartbeat_ms",
            "70000 is out of range: allowed 1..=1000 ms",
        ),
        (
            "safe torque bound count",
            "safe_damping = [2.0, 1.5]",
            "safe_damping = [2.0, 1.5]\nsafe_torque_max = [5.0]",
            "safe_torque_max",
            "can.safe_torque_max",
            "[5.0] is not allowed: give [knee, ankle], each ≥ 0 N·m and at most the joint's torque_limit (40 / 30 N·m)",
        ),
        (
            "safe torque past the ankle's limit",
            "safe_damping = [2.0, 1.5]",
            "safe_damping = [2.0, 1.5]\nsafe_torque_max = [5.0, 31.0]",
            "safe_torque_max",
            "can.safe_torque_max",
            "at most the joint's torque_limit (40 / 30 N·m)",
        ),
        (
            "heartbeat past its limit, with a time-out past u16",
            "\n[can.knee]",
            "\n[can.watchdog]\nheartbeat_ms = 6000\nheartbeat_timeout_ms = 70000\n\n[can.knee]",
            "heartbeat_ms",
            "can.watchdog.heartbeat_ms",
            "6000 is out of range: allowed 1..=1000 ms",
        ),
        (
            "host node id",
            "\n[can.knee]",
            "\n[can.watchdog]\nhost_node_id = 128\n\n[can.knee]",
            "host_node_id",
            "can.watchdog.host_node_id",
            "128 is out of range: allowed 1..=127 (a CANopen node id)",
        ),
        (
            "unknown joint field",
            "max_temperature_c = 75",
            "max_temperature = 75",
            "max_temperature",
            "max_temperature",
            "unknown field",
        ),
        (
            "empty dbc path",
            "dbc = \"can/sensors.dbc\"",
            "dbc = \"\"",
            "dbc =",
            "can.sensors.dbc",
            "empty path",
        ),
        (
            "unknown field",
            "field = \"load_cell.fx\"",
            "field = \"load_cell.fw\"",
            "field = \"load_cell.fw\"",
            "can.sensors.signal.field",
            "not a sensors/raw field",
        ),
        (
            "field twice",
            "field = \"insole.cell0\"",
            "field = \"load_cell.fx\"",
            "field = \"load_cell.fx\"\nscale",
            "can.sensors.signal.field",
            "mapped twice",
        ),
        (
            "zero scale",
            "scale = 0.0002",
            "scale = 0.0",
            "scale = 0.0",
            "can.sensors.signal.scale",
            "non-zero",
        ),
    ];
    for (what, from, to, marker, field, fragment) in cases {
        assert!(base.contains(from), "{what}: {from:?} not in the base file");
        let text = base.replacen(from, to, 1);
        let at = text
            .find(marker)
            .unwrap_or_else(|| panic!("{what}: marker {marker:?}"));
        let line = text[..at].matches('\n').count() + 1;
        let err = match check(&text) {
            Ok(_) => panic!("{what}: accepted a bad file"),
            Err(e) => e,
        };
        assert_eq!(err.file, Path::new("cfg/run.toml"), "{what}: {err}");
        assert_eq!(err.line, Some(line), "{what}: wrong line in {err}");
        assert_eq!(err.field, *field, "{what}: wrong field in {err}");
        assert!(
            err.message.contains(fragment),
            "{what}: message {:?} lacks {fragment:?}",
            err.message
        );
    }
    // No drive for a joint: named without a line.
    let no_ankle = base.replace("[can.ankle]", "[can.foot]");
    let err = check(&no_ankle).unwrap_err();
    assert_eq!(err.field, "foot", "{err}");
    let cut = &base[..base.find("[can.ankle]").unwrap()];
    let err = check(cut).unwrap_err();
    assert_eq!((err.field.as_str(), err.line), ("can.ankle", None), "{err}");
    assert!(err.message.contains("missing section [can.ankle]"), "{err}");
}

#[test]
fn a_record_section_starts_a_logger_first_without_real_time_priority() {
    let c = check(&format!(
        "{GOOD}\n[record]\nout = \"rec/{{run_id}}.mcap\"\n"
    ))
    .unwrap();
    let r = c.record.as_ref().unwrap();
    assert!(r.enabled);
    assert_eq!(r.path_for("sim-42"), Path::new("rec/sim-42.mcap"));
    assert_eq!(c.processes.len(), 3);
    let logger = &c.processes[0];
    assert_eq!(
        (logger.name.as_str(), logger.role),
        ("logger", Role::Logger)
    );
    assert!(logger.binary.ends_with("stance-logger"));
    // A recording that stops must not stop the leg, nor compete with the loop.
    assert_eq!((logger.priority, logger.critical), (None, false));
    assert_eq!(logger.restart, RestartPolicy::Never);
    assert_eq!(
        c.start_order()[0],
        0,
        "the logger starts before everything else"
    );

    // Defaults: runs/{run_id}.mcap.
    let c = check(&format!("{GOOD}\n[record]\n")).unwrap();
    assert_eq!(c.record.unwrap().path_for("x"), Path::new("runs/x.mcap"));
    // The one line that turns it off; and no section, no logger.
    let off = check(&format!("{GOOD}\n[record]\nenabled = false\n")).unwrap();
    assert_eq!(off.processes.len(), 2);
    assert!(!off.has_role(Role::Logger));
    assert_eq!(check(GOOD).unwrap().processes.len(), 2);
}

#[test]
fn a_listed_logger_is_not_doubled_by_the_record_section() {
    let text = format!(
        "{GOOD}\n[record]\n\n[[process]]\nname = \"rec\"\nrole = \"logger\"\nbinary = \"stance-logger\"\n"
    );
    let c = check(&text).unwrap();
    let loggers: Vec<_> = c
        .processes
        .iter()
        .filter(|p| p.role == Role::Logger)
        .collect();
    assert_eq!(loggers.len(), 1);
    assert_eq!(loggers[0].name, "rec");
}

#[test]
fn bad_record_fields_name_the_field_and_what_is_allowed() {
    let cases = [
        ("out = \"run.txt\"", "record.out", "ending in .mcap"),
        ("out = \"\"", "record.out", "ending in .mcap"),
        ("cpu = -1", "record.cpu", "0..=1023"),
        ("enabled = \"yes\"", "enabled", "bool"),
        ("level = 3", "level", "unknown field"),
    ];
    for (line, field, fragment) in cases {
        let err = check(&format!("{GOOD}\n[record]\n{line}\n")).unwrap_err();
        assert!(
            err.field.contains(field) || err.message.contains(field),
            "{line}: {err}"
        );
        assert!(err.message.contains(fragment), "{line}: {err}");
        assert_eq!(err.file, Path::new("cfg/run.toml"));
        assert!(err.line.is_some(), "{line}: no line in {err}");
    }
    // A process already called "logger" that is not one.
    let clash = GOOD
        .replace("name = \"relay\"", "name = \"logger\"")
        .replace("after = [\"relay\"]", "after = [\"logger\"]");
    let err = check(&format!("{clash}\n[record]\n")).unwrap_err();
    assert_eq!(err.field, "record");
    assert!(err.message.contains("named \"logger\""), "{err}");
}

#[test]
fn a_bridge_section_starts_the_live_view_after_the_logger_without_real_time_priority() {
    let c = check(&format!(
        "{GOOD}\n[record]\n\n[bridge]\nfoxglove = \"127.0.0.1:8765\"\n"
    ))
    .unwrap();
    assert_eq!(
        c.bridge.as_ref().unwrap().foxglove,
        Some("127.0.0.1:8765".parse().unwrap())
    );
    let roles: Vec<Role> = c.processes.iter().map(|p| p.role).collect();
    assert_eq!(&roles[..2], &[Role::Logger, Role::Bridge], "{roles:?}");
    let bridge = &c.processes[1];
    assert!(bridge.binary.ends_with("stance-bridge"));
    // A live view that stops must not stop the leg, nor compete with the loop.
    assert_eq!((bridge.priority, bridge.critical), (None, false));
    assert_eq!(bridge.restart, RestartPolicy::Never);
    // Without a logger it comes first; "off" and no section add nothing.
    let c = check(&format!("{GOOD}\n[bridge]\nfoxglove = \"0.0.0.0:9000\"\n")).unwrap();
    assert_eq!(c.processes[0].role, Role::Bridge);
    let off = check(&format!("{GOOD}\n[bridge]\nfoxglove = \"off\"\n")).unwrap();
    assert!(!off.has_role(Role::Bridge));
    assert_eq!(off.bridge.unwrap().foxglove, None);
    assert!(!check(GOOD).unwrap().has_role(Role::Bridge));
}

#[test]
fn bad_bridge_fields_name_the_field_and_what_is_allowed() {
    let cases = [
        (
            "foxglove = \"localhost\"",
            "bridge.foxglove",
            "an IP address and port",
        ),
        (
            "foxglove = \"127.0.0.1:99999\"",
            "bridge.foxglove",
            "\"off\"",
        ),
        ("foxglove = 8765", "foxglove", "string"),
        ("cpu = 5000", "bridge.cpu", "0..=1023"),
        ("viewer = 1", "viewer", "unknown field"),
    ];
    for (line, field, fragment) in cases {
        let err = check(&format!("{GOOD}\n[bridge]\n{line}\n")).unwrap_err();
        assert!(
            err.field.contains(field) || err.message.contains(field),
            "{line}: {err}"
        );
        assert!(err.message.contains(fragment), "{line}: {err}");
        assert_eq!(err.file, Path::new("cfg/run.toml"));
        assert!(err.line.is_some(), "{line}: no line in {err}");
    }
}

#[test]
fn a_zenoh_bridge_publishes_the_chosen_topics_and_bad_fields_are_named() {
    let c = check(&format!(
        "{GOOD}\n[bridge]\nzenoh = {{ listen = \"tcp/0.0.0.0:7447\", topics = [\"state\", \"can/leg0\"] }}\n"
    ))
    .unwrap();
    assert!(c.has_role(Role::Bridge), "zenoh alone starts the bridge");
    let z = c.bridge.unwrap().zenoh.unwrap();
    assert_eq!(z.mode, stance_config::ZenohMode::Peer);
    assert_eq!(z.listen, ["tcp/0.0.0.0:7447"]);
    assert_eq!(z.topics, ["state", "can/leg0"]);
    // Defaults: a peer on loopback publishing every topic.
    let c = check(&format!("{GOOD}\n[bridge]\nzenoh = {{}}\n")).unwrap();
    let z = c.bridge.unwrap().zenoh.unwrap();
    assert_eq!(z.listen, ["tcp/127.0.0.1:7447"]);
    assert_eq!(z.topics.len(), 7);

    let cases = [
        (
            "zenoh = { mode = \"router\" }",
            "bridge.zenoh.mode",
            "\"peer\" or \"client\"",
        ),
        (
            "zenoh = { listen = \"udp/1.2.3.4:7\" }",
            "bridge.zenoh.listen",
            "tcp/<ip>:<port>",
        ),
        (
            "zenoh = { connect = [\"tcp/host:7447\"] }",
            "bridge.zenoh.connect",
            "tcp/<ip>:<port>",
        ),
        (
            "zenoh = { mode = \"client\" }",
            "bridge.zenoh.connect",
            "needs the router",
        ),
        (
            "zenoh = { topics = [\"stat\"] }",
            "bridge.zenoh.topics",
            "can/<bus>",
        ),
        ("zenoh = { topic = [\"state\"] }", "topic", "unknown field"),
    ];
    for (line, field, fragment) in cases {
        let err = check(&format!("{GOOD}\n[bridge]\n{line}\n")).unwrap_err();
        assert!(
            err.field.contains(field) || err.message.contains(field),
            "{line}: {err}"
        );
        assert!(err.message.contains(fragment), "{line}: {err}");
        assert_eq!(err.file, Path::new("cfg/run.toml"));
        assert!(err.line.is_some(), "{line}: no line in {err}");
    }
}

/// The `[gait]` limits are the gait crate's, and its ends are allowed: a file's ±30° thigh
/// offset survives the round trip through radians, the toe-off at 1 % and 99 % is taken.
#[test]
fn the_gait_fit_options_ends_are_allowed() {
    use stance_config::GaitSource;
    for (written, toe_off) in [("30.0", "99.0"), ("-30.0", "1.0")] {
        let text = format!("{GOOD}{EST}").replace(
            "degree = 6",
            &format!("degree = 6\nthigh_offset_deg = {written}"),
        );
        let text = text.replace(
            "toe_off_percent = 62.0",
            &format!("toe_off_percent = {toe_off}"),
        );
        let cfg = check(&text).unwrap();
        let GaitSource::StrideTable { options, .. } = cfg.gait.unwrap().source else {
            panic!("a .csv is a stride table");
        };
        let deg: f64 = written.parse().unwrap();
        assert_eq!(options.thigh_offset, Some(deg.to_radians()));
        assert_eq!(options.check(), Ok(()));
    }
}
