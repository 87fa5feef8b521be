//! The coefficients file: the committed Winter file matches a fresh fit, round-trips
//! exactly, and bad files give errors naming the domain and field.

use stance_gait::file::{LoadError, load_gait_reference, to_toml_string};
use stance_gait::reference::ReferenceError;
use stance_gait::{BuildOptions, DesiredOutput, Domain, build_from_gait_csv};

const CSV: &str = include_str!("../../../../config/gait/winter_gait_angles.csv");
const TOML: &str = include_str!("../../../../config/gait/winter_bezier.toml");

#[test]
fn committed_file_matches_a_fresh_fit_of_the_data() {
    let loaded = load_gait_reference(TOML).unwrap();
    let (fitted, _) = build_from_gait_csv(CSV, &BuildOptions::default()).unwrap();
    for d in [Domain::Stance, Domain::Swing] {
        let (a, b) = (loaded.domain(d), fitted.domain(d));
        assert_eq!(a.phase().kind(), b.phase().kind());
        assert!((a.phase().theta_start() - b.phase().theta_start()).abs() < 1e-12);
        assert!((a.phase().theta_end() - b.phase().theta_end()).abs() < 1e-12);
        assert_eq!(a.outputs().len(), b.outputs().len());
        for (oa, ob) in a.outputs().iter().zip(b.outputs()) {
            assert_eq!(oa.joint, ob.joint);
            for (x, y) in oa.curve.coefficients().iter().zip(ob.curve.coefficients()) {
                assert!(
                    (x - y).abs() < 1e-9,
                    "{d}: stale winter_bezier.toml, regenerate it"
                );
            }
        }
    }
}

#[test]
fn writer_and_loader_round_trip_exactly() {
    let (fitted, _) = build_from_gait_csv(CSV, &BuildOptions::default()).unwrap();
    let text = to_toml_string(&fitted, "test").unwrap();
    let back = load_gait_reference(&text).unwrap();
    assert_eq!(back, fitted);
    // And the loaded reference evaluates identically.
    let q = [0.0, 0.0, 0.1, 0.3, 0.0];
    let qd = [0.0, 0.0, -1.0, 0.5, 0.0];
    let (mut a, mut b) = ([DesiredOutput::default(); 2], [DesiredOutput::default(); 2]);
    fitted.stance.evaluate(&q, &qd, &mut a).unwrap();
    back.stance.evaluate(&q, &qd, &mut b).unwrap();
    assert_eq!(a, b);
}

fn minimal(stance_body: &str) -> String {
    format!(
        r#"format = "stance-gait-bezier"
version = 1
[[domain]]
{stance_body}
[[domain]]
name = "swing"
outputs = ["knee"]
degree = 1
coefficients = [[0.5, 0.1]]
[domain.phase]
kind = "thigh_angle"
theta_start = -0.1
theta_end = 0.3
"#
    )
}

const GOOD_STANCE: &str = r#"name = "stance"
outputs = ["knee", "ankle"]
degree = 2
tau_range = [0.0, 1.0]
coefficients = [[0.1, 0.3, 0.6], [0.0, -0.1, -0.2]]
[domain.phase]
kind = "hip_over_ankle"
thigh_length = 0.42
shank_length = 0.42
theta_start = -0.25
theta_end = 0.35"#;

fn load_with(from: &str, to: &str) -> Result<stance_gait::GaitReference, LoadError> {
    assert!(
        GOOD_STANCE.contains(from),
        "test edit `{from}` does not apply"
    );
    load_gait_reference(&minimal(&GOOD_STANCE.replace(from, to)))
}

#[test]
fn minimal_file_loads() {
    let r = load_gait_reference(&minimal(GOOD_STANCE)).unwrap();
    assert_eq!(r.stance.outputs().len(), 2);
    assert_eq!(r.swing.outputs()[0].curve.coefficients(), &[0.5, 0.1]);
}

#[test]
fn bad_files_name_domain_and_field() {
    let msg = |r: Result<_, LoadError>| r.unwrap_err().to_string();

    let e = load_with("[0.1, 0.3, 0.6]", "[0.1, 0.3]");
    assert_eq!(
        e.clone().unwrap_err(),
        LoadError::CoefficientCount {
            domain: Domain::Stance,
            output: "knee".into(),
            got: 2,
            degree: 2
        }
    );
    assert!(msg(e).contains("degree 2 needs 3"));

    let e = load_with(r#"["knee", "ankle"]"#, r#"["knee", "hip"]"#);
    let m = msg(e);
    assert!(
        m.contains("unknown output `hip`") && m.contains("\"ankle\""),
        "{m}"
    );

    let e = load_with("degree = 2", "degree = 3");
    assert!(matches!(
        e,
        Err(LoadError::CoefficientCount {
            degree: 3,
            got: 3,
            ..
        })
    ));

    let e = load_with("degree = 2", "degree = 13");
    assert!(msg(e).contains("allowed degrees are 0..=12"));

    let e = load_with(", [0.0, -0.1, -0.2]]", "]");
    assert!(matches!(
        e,
        Err(LoadError::RowCount {
            rows: 1,
            outputs: 2,
            ..
        })
    ));

    let e = load_with("0.3, 0.6]", "nan, 0.6]");
    let m = msg(e);
    assert!(
        m.contains("domain `stance`, field `coefficients[0][1]`"),
        "{m}"
    );

    let e = load_with(r#"["knee", "ankle"]"#, "[]");
    assert!(matches!(
        e,
        Err(LoadError::EmptyDomain {
            domain: Domain::Stance
        })
    ));

    let e = load_with(r#"["knee", "ankle"]"#, r#"["knee", "knee"]"#);
    assert!(matches!(
        e,
        Err(LoadError::Reference(ReferenceError::DuplicateOutput { .. }))
    ));

    let e = load_with("theta_end = 0.35", "theta_end = -0.25");
    assert!(msg(e).contains("degenerate normalisation"));

    let e = load_with("thigh_length = 0.42", "thigh_length = -1.0");
    assert!(msg(e).contains("`thigh_length` must be a positive length"));

    let e = load_with("tau_range = [0.0, 1.0]", "tau_range = [0.5, 0.2]");
    assert!(msg(e).contains("0 <= a < b <= 1"));

    let e = load_with("tau_range = [0.0, 1.0]", "tau_range = [0.0, inf]");
    assert!(msg(e).contains("field `tau_range[1]`"));

    let e = load_with(r#"name = "stance""#, r#"name = "stand""#);
    assert_eq!(e.unwrap_err(), LoadError::UnknownDomain("stand".into()));

    let e = load_with(r#"name = "stance""#, r#"name = "swing""#);
    assert_eq!(e.unwrap_err(), LoadError::DuplicateDomain(Domain::Swing));

    let e = load_with(r#"kind = "hip_over_ankle""#, r#"kind = "cop""#);
    assert!(matches!(e, Err(LoadError::Toml(_))));

    let e = load_with("degree = 2", "degree = 2\nweight = 1");
    assert!(msg(e).contains("weight"));

    let only_swing =
        minimal(GOOD_STANCE)
            .replacen(GOOD_STANCE, "", 1)
            .replacen("[[domain]]\n\n", "", 1);
    assert_eq!(
        load_gait_reference(&only_swing).unwrap_err(),
        LoadError::MissingDomain(Domain::Stance)
    );

    let e = load_gait_reference(&minimal(GOOD_STANCE).replace("version = 1", "version = 2"));
    assert!(msg(e).contains("expected format = \"stance-gait-bezier\", version = 1"));
}

/// A swing with a terminal clock round-trips through the file; bad clock parameters and a
/// clock on stance are refused, naming the domain and the table.
#[test]
fn the_terminal_clock_round_trips_and_bad_clocks_are_refused() {
    let opts = BuildOptions {
        terminal_clock: true,
        ..BuildOptions::default()
    };
    let (fitted, _) = build_from_gait_csv(CSV, &opts).unwrap();
    let text = to_toml_string(&fitted, "test").unwrap();
    assert!(text.contains("[domain.terminal_clock]"));
    let back = load_gait_reference(&text).unwrap();
    assert_eq!(back, fitted);
    assert!(back.swing.terminal_clock().is_some());

    let swing_clock = |from_tau: f64| {
        format!(
            "{}[domain.terminal_clock]\nfrom_tau = {from_tau}\n",
            minimal(GOOD_STANCE)
        )
    };
    assert!(
        load_gait_reference(&swing_clock(0.7))
            .unwrap()
            .swing
            .terminal_clock()
            .is_some()
    );
    let err = load_gait_reference(&swing_clock(1.5)).unwrap_err();
    assert!(
        matches!(
            err,
            LoadError::TerminalClock {
                domain: Domain::Swing,
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("[domain.terminal_clock]"), "{err}");
    let on_stance = minimal(&format!(
        "{GOOD_STANCE}\n[domain.terminal_clock]\nfrom_tau = 0.7"
    ));
    assert!(matches!(
        load_gait_reference(&on_stance),
        Err(LoadError::Reference(ReferenceError::TerminalClockInStance))
    ));
}
