//! Shared by the ID-CLF-QP tests: the shipped model and gait reference, and the recorded
//! QP instances (`fixtures/qp_instances.json`, `fixtures/qp_reference.json`).

#![allow(dead_code)] // each test file uses a part

use nalgebra::SVector;
use serde_json::Value;
use stance_control::N_DOF;
use stance_gait::{BuildOptions, GaitReference, build_from_gait_csv};
use stance_model::{Model, TermFrames};

/// The shipped leg.
pub const URDF: &str = include_str!("../../../../../config/model/prosthesis.urdf");
/// The shipped gait data.
pub const GAIT: &str = include_str!("../../../../../config/gait/winter_gait_angles.csv");
/// The recorded instances (tests/tests/it/qp_record.rs of stance-tests).
pub const INSTANCES: &str = include_str!("../../fixtures/qp_instances.json");
/// Their reference solutions (scripts/qp_fixtures.py).
pub const REFERENCE: &str = include_str!("../../fixtures/qp_reference.json");

/// Model, frames and the stance/swing reference the controller uses.
pub fn setup() -> (Model<N_DOF>, TermFrames, GaitReference) {
    let model = Model::<N_DOF>::from_urdf_str(URDF).expect("model");
    let frames = TermFrames::lookup(&model).expect("frames");
    let reference = build_from_gait_csv(GAIT, &BuildOptions::default())
        .expect("gait fit")
        .0;
    (model, frames, reference)
}

/// A JSON number.
pub fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// A JSON list of numbers.
pub fn vec(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not a list: {v}"))
        .iter()
        .map(num)
        .collect()
}

/// A JSON list of rows.
pub fn mat(v: &Value) -> Vec<Vec<f64>> {
    v.as_array()
        .unwrap_or_else(|| panic!("not a matrix: {v}"))
        .iter()
        .map(vec)
        .collect()
}

/// A JSON list of numbers or `null`.
pub fn opt_vec(v: &Value) -> Vec<Option<f64>> {
    v.as_array()
        .unwrap_or_else(|| panic!("not a list: {v}"))
        .iter()
        .map(|x| x.as_f64())
        .collect()
}

/// A 5-vector from a JSON list.
pub fn dof(v: &Value) -> SVector<f64, N_DOF> {
    let x = vec(v);
    assert_eq!(x.len(), N_DOF);
    SVector::from_column_slice(&x)
}

/// The instances and the references, checked to belong together.
pub fn load() -> (Vec<Value>, Vec<Value>) {
    let inst: Value = serde_json::from_str(INSTANCES).expect("qp_instances.json");
    let refs: Value = serde_json::from_str(REFERENCE).expect("qp_reference.json");
    let inst = inst["instances"].as_array().expect("instances").clone();
    let refs = refs["instances"].as_array().expect("instances").clone();
    assert_eq!(inst.len(), refs.len(), "fixtures out of step: regenerate");
    for (i, r) in inst.iter().zip(&refs) {
        assert_eq!(
            (&i["cycle"], &i["variant"]),
            (&r["cycle"], &r["variant"]),
            "fixtures out of step: run scripts/qp_fixtures.py"
        );
    }
    (inst, refs)
}
