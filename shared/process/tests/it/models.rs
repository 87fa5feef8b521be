//! `load_model` and `load_gait` read what the configuration names and say which file was
//! wrong.

use std::path::{Path, PathBuf};

use stance_config::{BinarySearch, RunConfig, load_str};
use stance_gait::{Domain, Phase};
use stance_process::{load_gait, load_model};

fn shipped() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../config")
        .canonicalize()
        .unwrap()
}

/// A run file "in" the shipped config directory, so relative paths resolve there.
fn run(sections: &str) -> RunConfig {
    let text = format!(
        "[loop]\nperiod_us = 1000\n\n[[process]]\nname = \"p\"\nrole = \"bench-relay\"\nbinary = \"/bin/sh\"\n{sections}"
    );
    load_str(
        &shipped().join("test.toml"),
        &text,
        &BinarySearch::default(),
    )
    .unwrap()
}

fn knee_at(reference: &stance_gait::GaitReference, domain: Domain, tau: f64) -> f64 {
    let r = reference.domain(domain);
    let mut out = [stance_gait::DesiredOutput::default(); 2];
    let phase = Phase {
        tau,
        ..Phase::default()
    };
    r.evaluate_at(&phase, &mut out).unwrap();
    let i = r
        .outputs()
        .iter()
        .position(|o| o.joint == stance_gait::Joint::Knee)
        .unwrap();
    out[i].y
}

#[test]
fn the_shipped_model_and_both_gait_forms_load() {
    let cfg = run(
        "[model]\nurdf = \"model/prosthesis.urdf\"\n[gait]\nreference = \"gait/winter_gait_angles.csv\"\n",
    );
    let model = load_model(&cfg).unwrap();
    for frame in ["socket", "foot", "heel", "toe"] {
        assert!(model.frame(frame).is_ok(), "no frame {frame}");
    }
    let fitted = load_gait(&cfg).unwrap();
    // The shipped coefficients file is the export of the same degree-7 fit of the same
    // table: the two routes must give the same curves.
    let file = load_gait(&run("[gait]\nreference = \"gait/winter_bezier.toml\"\n")).unwrap();
    for domain in [Domain::Stance, Domain::Swing] {
        for tau in [0.0, 0.3, 0.7, 1.0] {
            let (a, b) = (knee_at(&fitted, domain, tau), knee_at(&file, domain, tau));
            assert!((a - b).abs() < 1e-9, "{domain:?} τ={tau}: {a} vs {b}");
        }
    }
}

#[test]
fn errors_name_the_file() {
    let cfg =
        run("[model]\nurdf = \"model/missing.urdf\"\n[gait]\nreference = \"gait/none.csv\"\n");
    let e = format!("{:#}", load_model(&cfg).unwrap_err());
    assert!(
        e.contains("model/missing.urdf") && e.contains("cannot read"),
        "{e}"
    );
    let e = format!("{:#}", load_gait(&cfg).unwrap_err());
    assert!(e.contains("gait/none.csv"), "{e}");
    // A file that exists but is not a URDF.
    let cfg = run("[model]\nurdf = \"gait/winter_gait_angles.csv\"\n");
    let e = format!("{:#}", load_model(&cfg).unwrap_err());
    assert!(e.contains("not a usable model"), "{e}");
    // No section at all.
    let e = format!("{:#}", load_model(&run("")).unwrap_err());
    assert!(e.contains("no [model] section"), "{e}");
}
