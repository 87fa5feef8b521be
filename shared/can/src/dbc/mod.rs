//! Sensor frames described by DBC files (Vector format).
//!
//! At set-up the caller gives the DBC *text* and a list of bindings
//! `(message name or id, signal name) → field`, where the field is the caller's own
//! `Copy` value (an enum of load-cell axes, IMU axes, insole cells…). [`SensorCodec`]
//! resolves every binding once — naming the message or signal that is missing — and
//! afterwards decodes frames into a fixed array of `(field, value, valid)` and encodes
//! values back into frames (for simulators), without allocating.

mod bits;
mod codec;
mod setup;

pub use bits::{Order, Placement};
pub use codec::{DecodedFrame, EncodedFrame, SignalValue};
pub use setup::{Binding, DbcSetupError, DbcSignal, EverySignal, MessageRef};

/// Most signals one message may bind (the decoded array's capacity).
pub const MAX_SIGNALS_PER_MESSAGE: usize = 32;

/// Names one message of a [`SensorCodec`]; obtained at set-up, cheap to copy.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct MessageHandle(pub(crate) u16);

/// One bound signal, resolved.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct SignalSpec<F> {
    pub field: F,
    pub name: String,
    pub placement: Placement,
    pub signed: bool,
    pub factor: f64,
    pub offset: f64,
    /// Physical range from the DBC, if it gives one (`[0|0]` means none).
    pub range: Option<(f64, f64)>,
}

/// One message with at least one bound signal.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct MessageSpec<F> {
    pub name: String,
    pub id: u32,
    pub extended: bool,
    /// DBC message size, bytes (≤ 64; > 8 means CAN FD).
    pub size: usize,
    pub signals: Vec<SignalSpec<F>>,
}

/// Decoder and encoder for the bound signals of a DBC.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorCodec<F> {
    /// Sorted by (extended, id) for binary search.
    pub(crate) messages: Vec<MessageSpec<F>>,
}

impl<F: Copy + PartialEq> SensorCodec<F> {
    /// The handle of a bound message by name.
    pub fn message_by_name(&self, name: &str) -> Option<MessageHandle> {
        self.messages
            .iter()
            .position(|m| m.name == name)
            .map(|i| MessageHandle(i as u16))
    }

    /// The handle of a bound message by CAN id.
    pub fn message_by_id(&self, id: u32, extended: bool) -> Option<MessageHandle> {
        self.find(id, extended).map(|i| MessageHandle(i as u16))
    }

    /// The handle of the message that carries `field`.
    pub fn message_of_field(&self, field: F) -> Option<MessageHandle> {
        self.messages
            .iter()
            .position(|m| m.signals.iter().any(|s| s.field == field))
            .map(|i| MessageHandle(i as u16))
    }

    /// Every bound message.
    pub fn messages(&self) -> impl Iterator<Item = MessageHandle> + '_ {
        (0..self.messages.len()).map(|i| MessageHandle(i as u16))
    }

    /// The DBC name of a message.
    pub fn message_name(&self, h: MessageHandle) -> Option<&str> {
        self.messages.get(usize::from(h.0)).map(|m| m.name.as_str())
    }

    /// The CAN id and format (true = extended) of a message.
    pub fn message_id(&self, h: MessageHandle) -> Option<(u32, bool)> {
        self.messages
            .get(usize::from(h.0))
            .map(|m| (m.id, m.extended))
    }

    pub(crate) fn find(&self, id: u32, extended: bool) -> Option<usize> {
        self.messages
            .binary_search_by(|m| (m.extended, m.id).cmp(&(extended, id)))
            .ok()
    }
}
