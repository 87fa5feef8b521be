//! Broken URDF files give the error that names what is wrong.

use crate::common;

use stance_model::{Model, ModelError};

/// The shipped URDF with one piece of text replaced (which must exist exactly once).
fn edited(from: &str, to: &str) -> String {
    assert_eq!(
        common::PROSTHESIS.matches(from).count(),
        1,
        "edit target {from}"
    );
    common::PROSTHESIS.replace(from, to)
}

fn load5(text: &str) -> ModelError {
    Model::<5>::from_urdf_str(text).expect_err("must be rejected")
}

#[test]
fn missing_link_is_named() {
    let err = load5(&edited(r#"<child link="foot"/>"#, r#"<child link="fot"/>"#));
    assert_eq!(
        err,
        ModelError::MissingLink {
            joint: "ankle".into(),
            link: "fot".into()
        }
    );
    let msg = err.to_string();
    assert!(msg.contains("'ankle'") && msg.contains("'fot'"), "{msg}");
}

#[test]
fn negative_mass_is_named_with_value() {
    let err = load5(&edited(r#"<mass value="1.8"/>"#, r#"<mass value="-1.8"/>"#));
    assert_eq!(
        err,
        ModelError::NonPositiveMass {
            link: "shank".into(),
            mass: -1.8
        }
    );
    assert!(
        err.to_string().contains("'shank' has mass -1.8 kg"),
        "{err}"
    );
}

#[test]
fn zero_mass_with_inertia_is_rejected() {
    let err = load5(&edited(r#"<mass value="0.6"/>"#, r#"<mass value="0"/>"#));
    assert_eq!(
        err,
        ModelError::NonPositiveMass {
            link: "foot".into(),
            mass: 0.0
        }
    );
}

#[test]
fn moving_body_without_any_mass_is_rejected() {
    // A massless foot (no inertial at all): D would be singular.
    let start = common::PROSTHESIS.find(r#"<link name="foot">"#).unwrap();
    let end = start + common::PROSTHESIS[start..].find("</link>").unwrap() + "</link>".len();
    let text = format!(
        "{}<link name=\"foot\"/>{}",
        &common::PROSTHESIS[..start],
        &common::PROSTHESIS[end..]
    );
    assert_eq!(
        load5(&text),
        ModelError::NonPositiveMass {
            link: "foot".into(),
            mass: 0.0
        }
    );
}

#[test]
fn singular_inertia_is_named() {
    let err = load5(&edited(
        r#"<inertia ixx="0.02871" ixy="0" ixz="0" iyy="0.02871" iyz="0" izz="0.0025"/>"#,
        r#"<inertia ixx="0.02871" ixy="0" ixz="0" iyy="0.02871" iyz="0" izz="0"/>"#,
    ));
    assert!(
        matches!(&err, ModelError::SingularInertia { link, .. } if link == "shank"),
        "{err:?}"
    );
    // Not positive definite: an off-diagonal entry larger than the diagonal.
    let err = load5(&edited(
        r#"<inertia ixx="0.00545" ixy="0" ixz="0""#,
        r#"<inertia ixx="0.00545" ixy="0.01" ixz="0""#,
    ));
    assert!(
        matches!(&err, ModelError::SingularInertia { link, .. } if link == "knee_unit"),
        "{err:?}"
    );
    assert!(err.to_string().contains("'knee_unit'"));
}

#[test]
fn wrong_joint_count_for_n() {
    let err = Model::<6>::from_urdf_str(common::PROSTHESIS).unwrap_err();
    assert_eq!(
        err,
        ModelError::WrongJointCount {
            n: 6,
            expected: 3,
            found: 2,
            names: vec!["knee".into(), "ankle".into()]
        }
    );
    let err = Model::<4>::from_urdf_str(common::PROSTHESIS).unwrap_err();
    assert!(matches!(
        err,
        ModelError::WrongJointCount {
            expected: 1,
            found: 2,
            ..
        }
    ));
    let err = Model::<2>::from_urdf_str(common::PROSTHESIS).unwrap_err();
    assert_eq!(err, ModelError::TooFewCoordinates { n: 2 });
}

#[test]
fn axis_other_than_y_is_rejected() {
    let err = load5(&edited(r#"<axis xyz="0 1 0"/>"#, r#"<axis xyz="1 0 0"/>"#));
    assert_eq!(
        err,
        ModelError::AxisNotY {
            joint: "knee".into(),
            axis: [1.0, 0.0, 0.0]
        }
    );
    // A tilted axis is not close enough to y either.
    let err = load5(&edited(
        r#"<axis xyz="0 -1 0"/>"#,
        r#"<axis xyz="0 -1 0.01"/>"#,
    ));
    assert!(matches!(err, ModelError::AxisNotY { joint, .. } if joint == "ankle"));
    // A scaled axis is fine: only its direction counts.
    assert!(
        Model::<5>::from_urdf_str(&edited(r#"<axis xyz="0 1 0"/>"#, r#"<axis xyz="0 2 0"/>"#))
            .is_ok()
    );
}

#[test]
fn tilted_joint_origin_is_rejected() {
    let text = common::PROSTHESIS.replacen(
        r#"<origin xyz="0 0 -0.4182" rpy="0 0 0"/>"#,
        r#"<origin xyz="0 0 -0.4182" rpy="0.1 0 0"/>"#,
        1,
    );
    assert!(matches!(load5(&text), ModelError::NotPlanar { what, .. } if what.contains("'ankle'")));
}

#[test]
fn branching_chain_is_rejected() {
    let extra = r#"<link name="second_shank"><inertial><mass value="1"/>
        <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
      <joint name="second_knee" type="revolute"><parent link="thigh"/><child link="second_shank"/>
        <axis xyz="0 1 0"/><limit lower="0" upper="1" effort="10" velocity="1"/></joint>
      </robot>"#;
    let err = load5(&edited("</robot>", extra));
    assert_eq!(
        err,
        ModelError::BranchingChain {
            link: "thigh".into(),
            first: "knee".into(),
            second: "second_knee".into()
        }
    );
}

#[test]
fn fixed_frames_may_branch() {
    // heel and toe both hang off the foot: that is not a branching chain.
    let model = common::prosthesis();
    assert!(model.frame("heel").is_ok() && model.frame("toe").is_ok());
}

#[test]
fn other_structural_errors() {
    let err = load5(&edited(
        r#"type="revolute">
    <parent link="shank"/>"#,
        r#"type="prismatic">
    <parent link="shank"/>"#,
    ));
    assert!(
        matches!(err, ModelError::UnsupportedJoint { joint, kind } if joint == "ankle" && kind == "prismatic")
    );
    let err = load5(&edited(r#"upper="2.0944""#, r#"upper="-1""#));
    assert!(matches!(err, ModelError::BadLimits { joint, .. } if joint == "knee"));
    let err = load5(&edited(r#"<link name="heel"/>"#, r#"<link name="toe"/>"#));
    assert!(matches!(err, ModelError::DuplicateName { name, kind: "link" } if name == "toe"));
    assert!(matches!(load5("<robot"), ModelError::Parse(_)));
    let err = load5(&edited(r#"<mass value="3.1"/>"#, r#"<mass value="NaN"/>"#));
    assert!(matches!(err, ModelError::NonFinite { what, .. } if what.contains("'thigh' mass")));
}

#[test]
fn missing_frame_lookup_names_it() {
    let model = common::prosthesis();
    let err = model.frame("heal").unwrap_err();
    assert_eq!(err.name, "heal");
    assert!(err.available.iter().any(|f| f == "heel"));
    assert!(err.to_string().contains("'heal'"));
}
