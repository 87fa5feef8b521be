//! The generated JSON Schemas against an independent validator (the `jsonschema` crate):
//! each is a valid draft 2020-12 schema, every encoded sample validates against its schema,
//! and the schema rejects what the wire types cannot hold. Field lists are checked against the
//! documented layout of `stance-msgs`, written out here by hand.

use proptest::prelude::*;
use serde_json::{Value, json};
use stance_msgs::{
    CanFrame, Command, CommandMode, ControllerDiag, ControllerKind, Domain, Force, ForceSource,
    Header, Health, HealthDetail, ProcessState, QpStatus, Role, SensorsRaw, SimTruth, State,
};
use stance_record::{Recordable, decode, encode, schema_of};

fn schema<T: Recordable + Default>() -> Value {
    schema_of::<T>(T::SCHEMA_NAME).expect("schema")
}

fn validator<T: Recordable + Default>() -> jsonschema::Validator {
    let s = schema::<T>();
    jsonschema::draft202012::meta::validate(&s).expect("a valid draft 2020-12 schema");
    jsonschema::validator_for(&s).expect("compiles")
}

fn to_json<T: Recordable>(s: &T) -> Value {
    let mut buf = Vec::new();
    encode(s, &mut buf).unwrap();
    serde_json::from_slice(&buf).unwrap()
}

fn assert_valid<T: Recordable + Default>(v: &jsonschema::Validator, s: &T) {
    let doc = to_json(s);
    if let Err(e) = v.validate(&doc) {
        panic!("{} does not validate: {e}\n{doc}", T::SCHEMA_NAME);
    }
}

#[test]
fn every_schema_is_valid_and_takes_the_default_sample() {
    fn check<T: Recordable + Default>() {
        assert_valid(&validator::<T>(), &T::default());
    }
    check::<SensorsRaw>();
    check::<State>();
    check::<Force>();
    check::<Command>();
    check::<ControllerDiag>();
    check::<SimTruth>();
    check::<Health>();
    check::<CanFrame>();
}

#[test]
fn header_and_can_frame_fields_match_the_documented_layout() {
    let s = schema::<CanFrame>();
    let props = s["properties"].as_object().unwrap();
    let names: Vec<&str> = props.keys().map(String::as_str).collect();
    let mut expected = vec!["header", "id", "flags", "len", "_reserved", "data"];
    expected.sort();
    let mut got = names.clone();
    got.sort();
    assert_eq!(got, expected);
    assert_eq!(s["properties"]["data"]["minItems"], 64);
    assert_eq!(s["properties"]["data"]["maxItems"], 64);
    assert_eq!(s["properties"]["data"]["items"]["maximum"], 255);
    let h = &s["properties"]["header"];
    let required: Vec<&str> = h["required"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(
        required,
        [
            "seq",
            "origin_ns",
            "publish_ns",
            "stamp_ns",
            "source",
            "instance"
        ]
    );
    assert_eq!(h["properties"]["seq"]["maximum"], json!(u64::MAX));
    assert_eq!(h["properties"]["source"]["maximum"], json!(u32::MAX));
    // SensorsRaw: 2 joints of 6 fields, a quaternion of 4, 8 insole cells.
    let r = schema::<SensorsRaw>();
    assert_eq!(r["properties"]["joints"]["minItems"], 2);
    assert_eq!(
        r["properties"]["joints"]["items"]["required"]
            .as_array()
            .unwrap()
            .len(),
        6
    );
    assert_eq!(
        r["properties"]["imu"]["properties"]["orientation"]["maxItems"],
        4
    );
    assert_eq!(
        r["properties"]["insole"]["properties"]["cells"]["maxItems"],
        8
    );
}

#[test]
fn schemas_reject_what_the_wire_type_cannot_hold() {
    let v = validator::<Command>();
    let good = to_json(&Command::default());
    assert!(v.is_valid(&good));
    let mut missing = good.clone();
    missing.as_object_mut().unwrap().remove("torque");
    assert!(!v.is_valid(&missing), "a missing field");
    let mut extra = good.clone();
    extra["bogus"] = json!(1);
    assert!(!v.is_valid(&extra), "an unknown field");
    let mut short = good.clone();
    short["torque"] = json!([1.0]);
    assert!(!v.is_valid(&short), "an array of the wrong length");
    let mut negative = good.clone();
    negative["mode"] = json!(-1);
    assert!(!v.is_valid(&negative), "a negative u32");
    let mut big = good.clone();
    big["mode"] = json!(u64::from(u32::MAX) + 1);
    assert!(!v.is_valid(&big), "a u32 out of range");
    let mut text = good.clone();
    text["torque"] = json!(["1.0", 2.0]);
    assert!(!v.is_valid(&text), "a string for a number");
    let mut fraction = good;
    fraction["header"]["seq"] = json!(1.5);
    assert!(!v.is_valid(&fraction), "a fraction for an integer");
    let c = validator::<CanFrame>();
    let mut frame = to_json(&CanFrame::default());
    frame["data"][3] = json!(256);
    assert!(!c.is_valid(&frame), "a byte above 255");
}

#[test]
fn non_finite_floats_travel_as_null_and_come_back_as_nan() {
    let mut s = SensorsRaw::default();
    s.load_cell[2] = f64::NAN;
    s.joints[1].torque = f64::INFINITY;
    let doc = to_json(&s);
    assert_eq!(doc["load_cell"][2], Value::Null);
    assert_valid(&validator::<SensorsRaw>(), &s);
    let mut buf = Vec::new();
    encode(&s, &mut buf).unwrap();
    let back: SensorsRaw = decode(&buf).unwrap();
    assert!(back.load_cell[2].is_nan());
    assert!(back.joints[1].torque.is_nan());
    assert_eq!(back.load_cell[0], 0.0);
}

#[test]
fn wire_enums_serialise_as_their_configuration_names() {
    fn check<T: serde::Serialize + Copy>(all: &[T], name: impl Fn(T) -> &'static str) {
        for &v in all {
            assert_eq!(serde_json::to_value(v).unwrap(), json!(name(v)));
        }
    }
    check(Role::ALL, Role::name);
    check(CommandMode::ALL, CommandMode::name);
    check(ControllerKind::ALL, ControllerKind::name);
    check(QpStatus::ALL, QpStatus::name);
    check(ForceSource::ALL, ForceSource::name);
    check(ProcessState::ALL, ProcessState::name);
    check(HealthDetail::ALL, HealthDetail::name);
    check(Domain::ALL, Domain::name);
    let back: Role = serde_json::from_value(json!("sim-plant")).unwrap();
    assert_eq!(back, Role::SimPlant);
}

fn header() -> impl Strategy<Value = Header> {
    (any::<u64>(), any::<u64>(), any::<u64>(), any::<u32>()).prop_map(|(seq, o, p, src)| Header {
        seq,
        origin_ns: o,
        publish_ns: p,
        stamp_ns: o / 2,
        source: src,
        instance: src / 3,
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn sensors_round_trip_and_validate(
        h in header(),
        f in prop::array::uniform8(-1e6f64..1e6),
        bits in any::<u32>(),
    ) {
        let mut s = SensorsRaw { header: h, valid: bits, ..SensorsRaw::default() };
        s.joints[0].position = f[0];
        s.joints[1].velocity = f[1];
        s.imu.orientation = [f[2], f[3], f[4], f[5]];
        s.load_cell[5] = f[6];
        s.insole.cells = f;
        s.joints[0].fault_bits = bits.rotate_left(7);
        assert_valid(&validator::<SensorsRaw>(), &s);
        let mut buf = Vec::new();
        encode(&s, &mut buf).unwrap();
        prop_assert_eq!(decode::<SensorsRaw>(&buf).unwrap(), s);
    }

    #[test]
    fn can_frames_round_trip_and_validate(
        h in header(),
        id in 0u32..(1 << 29),
        data in prop::collection::vec(any::<u8>(), 64),
        len in 0u32..=64,
    ) {
        let mut f = CanFrame { header: h, id, len, flags: 8, ..CanFrame::default() };
        f.data.copy_from_slice(&data);
        assert_valid(&validator::<CanFrame>(), &f);
        let mut buf = Vec::new();
        encode(&f, &mut buf).unwrap();
        prop_assert_eq!(decode::<CanFrame>(&buf).unwrap(), f);
    }

    #[test]
    fn diag_health_command_round_trip_and_validate(
        h in header(),
        x in -1e3f64..1e3,
        n in any::<u64>(),
        r in any::<u32>(),
    ) {
        let d = ControllerDiag { header: h, v: x, zeta: -x, solve_ns: n, qp_status: r, y: [x, 2.0 * x], ..ControllerDiag::default() };
        assert_valid(&validator::<ControllerDiag>(), &d);
        let mut buf = Vec::new();
        encode(&d, &mut buf).unwrap();
        prop_assert_eq!(decode::<ControllerDiag>(&buf).unwrap(), d);
        let he = Health { header: h, cycles: n, latency_max_ns: n / 7, pid: r, ..Health::default() };
        assert_valid(&validator::<Health>(), &he);
        buf.clear();
        encode(&he, &mut buf).unwrap();
        prop_assert_eq!(decode::<Health>(&buf).unwrap(), he);
        let c = Command { header: h, torque: [x, -x], mode: r, ..Command::default() };
        assert_valid(&validator::<Command>(), &c);
        buf.clear();
        encode(&c, &mut buf).unwrap();
        prop_assert_eq!(decode::<Command>(&buf).unwrap(), c);
    }
}
