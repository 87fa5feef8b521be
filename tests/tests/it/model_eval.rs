//! `stance model eval --json` on the shipped URDF equals Pinocchio on the committed fixture
//! states (the fixture is written by `scripts/pinocchio_fixtures.py`).

use std::process::Command;

use stance_tests::bin;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * b.abs().max(1.0)
}

fn flat(v: &serde_json::Value) -> Vec<f64> {
    match v {
        serde_json::Value::Array(a) => a.iter().flat_map(flat).collect(),
        serde_json::Value::Number(n) => vec![n.as_f64().unwrap()],
        other => panic!("not a number: {other}"),
    }
}

#[test]
fn model_eval_json_matches_pinocchio_fixtures() {
    let _machine = stance_tests::machine::shared();
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let fixture: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(format!(
            "{root}/shared/model/tests/fixtures/pinocchio_prosthesis.json"
        ))
        .unwrap(),
    )
    .unwrap();
    for state in fixture["states"].as_array().unwrap().iter().take(5) {
        let nums =
            |k: &str| -> Vec<String> { flat(&state[k]).iter().map(|x| format!("{x}")).collect() };
        let out = Command::new(bin("stance"))
            .args([
                "model",
                "eval",
                "--urdf",
                &format!("{root}/config/model/prosthesis.urdf"),
                "--json",
                "--q",
            ])
            .args(nums("q"))
            .arg("--qd")
            .args(nums("qd"))
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let got: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        for (mine, theirs) in [("D", "D"), ("H", "H"), ("G", "G")] {
            let (a, b) = (flat(&got[mine]), flat(&state[theirs]));
            assert_eq!(a.len(), b.len(), "{mine}");
            assert!(
                a.iter().zip(&b).all(|(x, y)| close(*x, *y)),
                "{mine}: {a:?} vs pinocchio {b:?}"
            );
        }
        for frame in ["heel", "toe", "socket"] {
            let (a, b) = (flat(&got[frame]["J"]), flat(&state["frames"][frame]["J"]));
            assert!(
                a.iter().zip(&b).all(|(x, y)| close(*x, *y)),
                "{frame} J: {a:?} vs {b:?}"
            );
        }
    }
}

#[test]
fn model_eval_rejects_a_wrong_number_of_coordinates() {
    let _machine = stance_tests::machine::shared();
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let out = Command::new(bin("stance"))
        .args([
            "model",
            "eval",
            "--urdf",
            &format!("{root}/config/model/prosthesis.urdf"),
            "--q",
            "0",
            "1",
            "--qd",
            "0",
            "0",
            "0",
            "0",
            "0",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("expected 5 numbers"));
}
