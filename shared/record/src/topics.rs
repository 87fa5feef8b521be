//! Which sample type travels on which topic, and a sum type of all of them.

use serde::Serialize;
use serde::de::DeserializeOwned;
use stance_msgs::{
    CanFrame, Command, ControllerDiag, Force, Header, Health, Sample, SensorsRaw, SimTruth, State,
    topic,
};

/// A sample type that can be recorded: a wire type with serde and a schema name.
pub trait Recordable: Sample + Serialize + DeserializeOwned {
    /// The schema name in the file (`stance.<Type>`, as Foxglove shows it).
    const SCHEMA_NAME: &'static str;
}

macro_rules! recordable {
    ($($ty:ident),+) => {
        $(impl Recordable for $ty {
            const SCHEMA_NAME: &'static str = concat!("stance.", stringify!($ty));
        })+
    };
}

recordable!(
    SensorsRaw,
    State,
    Force,
    Command,
    ControllerDiag,
    SimTruth,
    Health,
    CanFrame
);

/// The topic of the frame log of CAN bus `bus` (`can/<bus>`).
pub fn can_topic(bus: &str) -> String {
    format!("{}{bus}", topic::CAN_PREFIX)
}

/// Any recorded sample, tagged by its type.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AnySample {
    /// `sensors/raw`.
    SensorsRaw(SensorsRaw),
    /// `state`.
    State(State),
    /// `force`.
    Force(Force),
    /// `command`.
    Command(Command),
    /// `diag/controller`.
    ControllerDiag(ControllerDiag),
    /// `sim/truth`.
    SimTruth(SimTruth),
    /// `health`.
    Health(Health),
    /// `can/<bus>`.
    CanFrame(CanFrame),
}

/// Calls `$body` with `$s` bound to the inner sample of an [`AnySample`].
macro_rules! with_sample {
    ($any:expr, $s:ident => $body:expr) => {
        match $any {
            AnySample::SensorsRaw($s) => $body,
            AnySample::State($s) => $body,
            AnySample::Force($s) => $body,
            AnySample::Command($s) => $body,
            AnySample::ControllerDiag($s) => $body,
            AnySample::SimTruth($s) => $body,
            AnySample::Health($s) => $body,
            AnySample::CanFrame($s) => $body,
        }
    };
}
pub(crate) use with_sample;

impl AnySample {
    /// The common header.
    pub fn header(&self) -> &Header {
        with_sample!(self, s => s.header())
    }

    /// The schema name of the inner type.
    pub fn schema_name(&self) -> &'static str {
        fn name<T: Recordable>(_: &T) -> &'static str {
            T::SCHEMA_NAME
        }
        with_sample!(self, s => name(s))
    }

    /// The JSON Schema of the inner type, as the file's schema record holds it (for a live
    /// view that serves the same schemas as the recordings).
    pub fn schema_json(&self) -> Result<Vec<u8>, crate::WriteError> {
        fn text<T: Recordable>(_: &T) -> Result<Vec<u8>, crate::WriteError> {
            crate::schema::schema_text::<T>()
        }
        with_sample!(self, s => text(s))
    }

    /// Appends the JSON message encoding of the inner sample to `out` (as in the file).
    pub fn encode_json(&self, out: &mut Vec<u8>) -> Result<(), serde_json::Error> {
        with_sample!(self, s => crate::codec::encode(s, out))
    }

    /// Decodes a JSON message of the type whose schema is `schema_name`.
    pub fn decode(schema_name: &str, data: &[u8]) -> Result<Self, crate::DecodeError> {
        use crate::codec::decode;
        let bad = |e| crate::DecodeError::Json {
            schema: schema_name.to_owned(),
            error: e,
        };
        Ok(match schema_name {
            SensorsRaw::SCHEMA_NAME => AnySample::SensorsRaw(decode(data).map_err(bad)?),
            State::SCHEMA_NAME => AnySample::State(decode(data).map_err(bad)?),
            Force::SCHEMA_NAME => AnySample::Force(decode(data).map_err(bad)?),
            Command::SCHEMA_NAME => AnySample::Command(decode(data).map_err(bad)?),
            ControllerDiag::SCHEMA_NAME => AnySample::ControllerDiag(decode(data).map_err(bad)?),
            SimTruth::SCHEMA_NAME => AnySample::SimTruth(decode(data).map_err(bad)?),
            Health::SCHEMA_NAME => AnySample::Health(decode(data).map_err(bad)?),
            CanFrame::SCHEMA_NAME => AnySample::CanFrame(decode(data).map_err(bad)?),
            other => return Err(crate::DecodeError::UnknownSchema(other.to_owned())),
        })
    }
}

macro_rules! any_from {
    ($($ty:ident),+) => {
        $(impl From<$ty> for AnySample {
            fn from(s: $ty) -> Self {
                AnySample::$ty(s)
            }
        })+
    };
}

any_from!(
    SensorsRaw,
    State,
    Force,
    Command,
    ControllerDiag,
    SimTruth,
    Health,
    CanFrame
);
