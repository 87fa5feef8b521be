//! Building a [`SensorCodec`] from DBC text and bindings (set-up: may allocate and fail).

use super::bits::{Order, Placement};
use super::{MAX_SIGNALS_PER_MESSAGE, MessageSpec, SensorCodec, SignalSpec};
use crate::FD_LENGTHS;
use can_dbc::{ByteOrder, Dbc, MessageId, MultiplexIndicator, NumericValue, ValueType};
use core::fmt;
use thiserror::Error;

/// Which DBC message a binding means.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum MessageRef {
    /// By its name in the DBC.
    Name(String),
    /// By CAN id and format (true = 29-bit).
    Id {
        /// The identifier, without format flags.
        id: u32,
        /// True for a 29-bit identifier.
        extended: bool,
    },
}

impl fmt::Display for MessageRef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Name(n) => write!(f, "`{n}`"),
            Self::Id { id, extended } => {
                write!(
                    f,
                    "id {id:#x} ({})",
                    if *extended { "extended" } else { "standard" }
                )
            }
        }
    }
}

/// One binding: a DBC signal of a message, decoded into the caller's `field`.
#[derive(Clone, Debug, PartialEq)]
pub struct Binding<F> {
    /// The message.
    pub message: MessageRef,
    /// The signal's name in that message.
    pub signal: String,
    /// Where the decoded value goes.
    pub field: F,
}

impl<F> Binding<F> {
    /// A binding by message name.
    pub fn by_name(message: &str, signal: &str, field: F) -> Self {
        Self {
            message: MessageRef::Name(message.to_string()),
            signal: signal.to_string(),
            field,
        }
    }

    /// A binding by standard (11-bit) message id.
    pub fn by_id(id: u32, signal: &str, field: F) -> Self {
        Self {
            message: MessageRef::Id {
                id,
                extended: false,
            },
            signal: signal.to_string(),
            field,
        }
    }
}

/// Why a DBC and its bindings cannot make a codec.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DbcSetupError {
    /// The text is not a DBC file.
    #[error("DBC text does not parse: {0}")]
    Parse(String),
    /// No message matches.
    #[error("DBC has no message {wanted}; it has: {available}")]
    NoMessage {
        /// The message asked for.
        wanted: String,
        /// The messages the DBC has (name and id).
        available: String,
    },
    /// The message lacks the signal.
    #[error("DBC message `{message}` has no signal `{signal}`; it has: {available}")]
    NoSignal {
        /// The message.
        message: String,
        /// The signal asked for.
        signal: String,
        /// The signals the message has.
        available: String,
    },
    /// A signal this codec cannot decode.
    #[error("DBC signal `{message}.{signal}` is unsupported: {why}")]
    Unsupported {
        /// The message.
        message: String,
        /// The signal.
        signal: String,
        /// What is unsupported and what is allowed.
        why: String,
    },
    /// A message this codec cannot frame.
    #[error("DBC message `{message}` is unsupported: {why}")]
    BadMessage {
        /// The message.
        message: String,
        /// What is wrong and what is allowed.
        why: String,
    },
    /// The same signal, or the same field, is bound twice.
    #[error("binding of `{message}.{signal}` repeats a signal or field ({field}) already bound")]
    Duplicate {
        /// The message.
        message: String,
        /// The signal.
        signal: String,
        /// The field, as the caller's `Debug` prints it.
        field: String,
    },
}

fn num(v: &NumericValue) -> f64 {
    match *v {
        NumericValue::Uint(u) => u as f64,
        NumericValue::Int(i) => i as f64,
        NumericValue::Double(d) => d,
    }
}

fn id_parts(id: MessageId) -> (u32, bool) {
    match id {
        MessageId::Standard(s) => (u32::from(s), false),
        MessageId::Extended(e) => (e, true),
    }
}

/// One signal of a DBC file, as a log decoder describes it.
#[derive(Debug, Clone, PartialEq)]
pub struct DbcSignal {
    /// Its message's name.
    pub message: String,
    /// The signal's name.
    pub name: String,
    /// Its unit, as the DBC gives it (may be empty).
    pub unit: String,
    /// The DBC's factor (physical = raw × factor + offset).
    pub factor: f64,
}

/// Every plain integer signal of a DBC file, each decodable ([`SensorCodec::every_signal`]).
#[derive(Debug)]
pub struct EverySignal {
    /// The decoder; a signal's field is its index into `signals`.
    pub codec: SensorCodec<u16>,
    /// The signals, by index.
    pub signals: Vec<DbcSignal>,
    /// The signals left out (multiplexed, or a kind this codec does not decode), as
    /// `Message.Signal`.
    pub skipped: Vec<String>,
}

impl SensorCodec<u16> {
    /// Parses `dbc_text` once and binds every signal this codec can decode, field = index,
    /// so that a log shows all a sensor sends (`stance can decode`), not only the signals
    /// mapped into `sensors/raw`. A signal it cannot decode, or one past the
    /// [`MAX_SIGNALS_PER_MESSAGE`] of its message, or of a second message of an earlier
    /// one's name or id, or a second signal of one name in a message, is skipped and named,
    /// not fatal.
    pub fn every_signal(dbc_text: &str) -> Result<EverySignal, DbcSetupError> {
        let dbc = Dbc::try_from(dbc_text).map_err(|e| DbcSetupError::Parse(e.to_string()))?;
        let mut bindings = Vec::new();
        let mut signals = Vec::new();
        let mut skipped = Vec::new();
        let mut earlier: Vec<(&str, (u32, bool))> = Vec::new();
        for m in &dbc.messages {
            // A message whose name or id an earlier one has: bindings by name would resolve to
            // the earlier one, and one id cannot decode as two messages. Named, not fatal.
            let id = id_parts(m.id);
            if let Some((other, _)) = earlier.iter().find(|(n, i)| *n == m.name || *i == id) {
                let why = format!("(its name or id {:#x} is also `{other}`'s)", id.0);
                skipped.extend(
                    m.signals
                        .iter()
                        .map(|s| format!("{}.{} {why}", m.name, s.name)),
                );
                continue;
            }
            earlier.push((&m.name, id));
            let mut bound_here = 0;
            let mut names: Vec<&str> = Vec::new();
            for s in &m.signals {
                if names.contains(&s.name.as_str()) {
                    skipped.push(format!(
                        "{}.{} (a second signal of this name in its message)",
                        m.name, s.name
                    ));
                    continue;
                }
                names.push(&s.name);
                let b = Binding::by_name(&m.name, &s.name, signals.len() as u16);
                let plain = s.multiplexer_indicator == MultiplexIndicator::Plain;
                if !plain || Self::from_dbc(&dbc, std::slice::from_ref(&b)).is_err() {
                    skipped.push(format!("{}.{}", m.name, s.name));
                    continue;
                }
                // A message of more signals than one decode holds (a 64-byte FD frame of
                // 1-bit flags): its first ones are shown, the rest named, the file still
                // decodes.
                if bound_here == MAX_SIGNALS_PER_MESSAGE {
                    skipped.push(format!(
                        "{}.{} (past the {MAX_SIGNALS_PER_MESSAGE} signals one message decodes)",
                        m.name, s.name
                    ));
                    continue;
                }
                bound_here += 1;
                signals.push(DbcSignal {
                    message: m.name.clone(),
                    name: s.name.clone(),
                    unit: s.unit.clone(),
                    factor: s.factor,
                });
                bindings.push(b);
            }
        }
        Ok(EverySignal {
            codec: Self::from_dbc(&dbc, &bindings)?,
            signals,
            skipped,
        })
    }
}

impl<F: Copy + PartialEq + fmt::Debug> SensorCodec<F> {
    /// Parses `dbc_text` and resolves every binding. Only the bound signals are decoded;
    /// other messages and signals of the DBC are ignored.
    pub fn from_dbc_text(dbc_text: &str, bindings: &[Binding<F>]) -> Result<Self, DbcSetupError> {
        let dbc = Dbc::try_from(dbc_text).map_err(|e| DbcSetupError::Parse(e.to_string()))?;
        Self::from_dbc(&dbc, bindings)
    }

    /// Resolves every binding against a parsed DBC.
    pub fn from_dbc(dbc: &Dbc, bindings: &[Binding<F>]) -> Result<Self, DbcSetupError> {
        let mut messages: Vec<MessageSpec<F>> = Vec::new();
        for b in bindings {
            let msg = find_message(dbc, &b.message)?;
            let (id, extended) = id_parts(msg.id);
            let mi = match messages.iter().position(|m| m.name == msg.name) {
                Some(i) => i,
                None => {
                    messages.push(new_message(&msg.name, id, extended, msg.size)?);
                    messages.len() - 1
                }
            };
            let msg_size = messages[mi].size;
            let sig = msg
                .signals
                .iter()
                .find(|s| s.name == b.signal)
                .ok_or_else(|| DbcSetupError::NoSignal {
                    message: msg.name.clone(),
                    signal: b.signal.clone(),
                    available: msg
                        .signals
                        .iter()
                        .map(|s| s.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", "),
                })?;
            let unsupported = |why: String| DbcSetupError::Unsupported {
                message: msg.name.clone(),
                signal: sig.name.clone(),
                why,
            };
            if sig.multiplexer_indicator != MultiplexIndicator::Plain {
                return Err(unsupported(
                    "multiplexed signals are not supported; bind plain signals only".into(),
                ));
            }
            if let Some(t) = dbc.extended_value_type_for_signal(msg.id, &sig.name)
                && *t != can_dbc::SignalExtendedValueType::SignedOrUnsignedInteger
            {
                return Err(unsupported(format!(
                    "{t:?} signals are not supported; only integer signals"
                )));
            }
            let order = match sig.byte_order {
                ByteOrder::LittleEndian => Order::Intel,
                ByteOrder::BigEndian => Order::Motorola,
            };
            let start = u32::try_from(sig.start_bit).unwrap_or(u32::MAX);
            let size = u32::try_from(sig.size).unwrap_or(u32::MAX);
            let placement = Placement::new(start, size, order)
                .filter(|p| p.last < msg_size)
                .ok_or_else(|| {
                    unsupported(format!(
                        "start bit {start}, {size} bits ({order:?}) does not lie within the message's {} bytes, or the size is not 1-64",
                        msg_size
                    ))
                })?;
            if !sig.factor.is_finite() || sig.factor == 0.0 || !sig.offset.is_finite() {
                return Err(unsupported(format!(
                    "factor {} / offset {}: the factor must be finite and non-zero, the offset finite",
                    sig.factor, sig.offset
                )));
            }
            let (lo, hi) = (num(&sig.min), num(&sig.max));
            let range = (lo.is_finite() && hi.is_finite() && lo < hi).then_some((lo, hi));
            let taken = messages.iter().enumerate().any(|(i, m)| {
                m.signals
                    .iter()
                    .any(|s| s.field == b.field || (i == mi && s.name == sig.name))
            });
            if taken {
                return Err(DbcSetupError::Duplicate {
                    message: msg.name.clone(),
                    signal: sig.name.clone(),
                    field: format!("{:?}", b.field),
                });
            }
            let spec = &mut messages[mi];
            if spec.signals.len() == MAX_SIGNALS_PER_MESSAGE {
                return Err(DbcSetupError::BadMessage {
                    message: msg.name.clone(),
                    why: format!("more than {MAX_SIGNALS_PER_MESSAGE} bound signals"),
                });
            }
            spec.signals.push(SignalSpec {
                field: b.field,
                name: sig.name.clone(),
                placement,
                signed: sig.value_type == ValueType::Signed,
                factor: sig.factor,
                offset: sig.offset,
                range,
            });
        }
        messages.sort_by_key(|m| (m.extended, m.id));
        for w in messages.windows(2) {
            if (w[0].extended, w[0].id) == (w[1].extended, w[1].id) {
                return Err(DbcSetupError::BadMessage {
                    message: w[1].name.clone(),
                    why: format!("its id {:#x} is also used by `{}`", w[1].id, w[0].name),
                });
            }
        }
        Ok(Self { messages })
    }
}

fn find_message<'d>(dbc: &'d Dbc, r: &MessageRef) -> Result<&'d can_dbc::Message, DbcSetupError> {
    dbc.messages
        .iter()
        .find(|m| match r {
            MessageRef::Name(n) => m.name == *n,
            MessageRef::Id { id, extended } => id_parts(m.id) == (*id, *extended),
        })
        .ok_or_else(|| DbcSetupError::NoMessage {
            wanted: r.to_string(),
            available: dbc
                .messages
                .iter()
                .map(|m| {
                    let (id, _) = id_parts(m.id);
                    format!("{} ({id:#x})", m.name)
                })
                .collect::<Vec<_>>()
                .join(", "),
        })
}

fn new_message<F>(
    name: &str,
    id: u32,
    extended: bool,
    size: u64,
) -> Result<MessageSpec<F>, DbcSetupError> {
    let bad = |why: String| DbcSetupError::BadMessage {
        message: name.to_string(),
        why,
    };
    let max_id = if extended {
        crate::MAX_EXTENDED_ID
    } else {
        crate::MAX_STANDARD_ID
    };
    if id > max_id {
        return Err(bad(format!("id {id:#x} does not fit its format")));
    }
    let size = usize::try_from(size).unwrap_or(usize::MAX);
    if size > 8 && !FD_LENGTHS.contains(&size) {
        return Err(bad(format!(
            "size {size} bytes; allowed: 0-8 (classic CAN) or 12, 16, 20, 24, 32, 48, 64 (CAN FD)"
        )));
    }
    Ok(MessageSpec {
        name: name.to_string(),
        id,
        extended,
        size,
        signals: Vec::new(),
    })
}
