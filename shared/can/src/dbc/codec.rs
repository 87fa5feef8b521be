//! Per-frame decoding and encoding of bound DBC signals: allocation-free, panic-free.

use super::bits::sign_extend;
use super::{MAX_SIGNALS_PER_MESSAGE, MessageHandle, SensorCodec, SignalSpec};
use crate::{CanFrame, CodecError};

/// One decoded signal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SignalValue<F> {
    /// The caller's field.
    pub field: F,
    /// Physical value, `raw · factor + offset`, in the DBC signal's unit; 0 when invalid.
    pub value: f64,
    /// False when the frame was too short to hold the signal, or the value lies outside
    /// the range the DBC gives for it (`[min|max]`, if not `[0|0]`).
    pub valid: bool,
}

/// The bound signals of one frame, in binding order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DecodedFrame<F> {
    message: MessageHandle,
    count: u8,
    values: [Option<SignalValue<F>>; MAX_SIGNALS_PER_MESSAGE],
}

impl<F: Copy + PartialEq> DecodedFrame<F> {
    /// The message this frame was.
    pub fn message(&self) -> MessageHandle {
        self.message
    }

    /// The decoded signals.
    pub fn values(&self) -> impl Iterator<Item = SignalValue<F>> + '_ {
        self.values
            .iter()
            .take(usize::from(self.count))
            .flatten()
            .copied()
    }

    /// The value of `field`, if this frame carries it.
    pub fn get(&self, field: F) -> Option<SignalValue<F>> {
        self.values().find(|v| v.field == field)
    }

    /// How many signals were decoded.
    pub fn len(&self) -> usize {
        usize::from(self.count)
    }

    /// True when no signal was decoded.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }
}

/// An encoded frame and whether any value had to be clamped to fit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EncodedFrame {
    /// The frame (CAN FD when the DBC message is longer than 8 bytes).
    pub frame: CanFrame,
    /// How many signals were clamped to their DBC range or their bit width.
    pub clamped: u8,
}

fn decode_signal<F: Copy>(s: &SignalSpec<F>, data: &[u8]) -> SignalValue<F> {
    let invalid = SignalValue {
        field: s.field,
        value: 0.0,
        valid: false,
    };
    let Some(raw) = s.placement.extract(data) else {
        return invalid;
    };
    let n = if s.signed {
        sign_extend(raw, s.placement.size) as f64
    } else {
        raw as f64
    };
    let value = n * s.factor + s.offset;
    // DBC ranges are decimal text; allow float noise of a millionth of a count.
    let tol = s.factor.abs() * 1e-6;
    let in_range = s
        .range
        .is_none_or(|(lo, hi)| (lo - tol..=hi + tol).contains(&value));
    if value.is_finite() && in_range {
        SignalValue {
            field: s.field,
            value,
            valid: true,
        }
    } else {
        SignalValue {
            value: 0.0,
            ..invalid
        }
    }
}

/// Physical value → raw bits of the signal's width, clamping; returns (raw, clamped).
fn encode_signal<F>(s: &SignalSpec<F>, value: f64) -> (u64, bool) {
    let mut clamped = false;
    let mut v = value;
    if let Some((lo, hi)) = s.range
        && (v < lo || v > hi)
    {
        clamped = true;
        v = v.clamp(lo, hi);
    }
    let r = ((v - s.offset) / s.factor).round();
    let size = s.placement.size;
    let raw = if s.signed {
        let lo = -(2f64.powi(size as i32 - 1));
        let hi = 2f64.powi(size as i32 - 1) - 1.0;
        if r < lo || r > hi {
            clamped = true;
        }
        // The cast saturates at i64 bounds; the mask keeps the signal's width.
        (r.clamp(lo, hi) as i64) as u64
    } else {
        let hi = 2f64.powi(size as i32) - 1.0;
        if r < 0.0 || r > hi {
            clamped = true;
        }
        r.clamp(0.0, hi) as u64
    };
    let mask = if size >= 64 {
        u64::MAX
    } else {
        (1u64 << size) - 1
    };
    (raw & mask, clamped)
}

impl<F: Copy + PartialEq> SensorCodec<F> {
    /// Decodes the bound signals of a frame. A frame shorter than the DBC message still
    /// decodes; the signals it cannot hold are marked invalid.
    pub fn decode(&self, frame: &CanFrame) -> Result<DecodedFrame<F>, CodecError> {
        if frame.is_remote() || frame.is_error() {
            return Err(CodecError::NotDataFrame);
        }
        let i = self
            .find(frame.id(), frame.is_extended())
            .ok_or(CodecError::UnknownMessage(frame.id()))?;
        let m = self.messages.get(i).ok_or(CodecError::InvalidHandle)?;
        let mut out = DecodedFrame {
            message: MessageHandle(i as u16),
            count: 0,
            values: [None; MAX_SIGNALS_PER_MESSAGE],
        };
        let data = frame.data();
        for (slot, s) in out.values.iter_mut().zip(&m.signals) {
            *slot = Some(decode_signal(s, data));
            out.count += 1;
        }
        Ok(out)
    }

    /// Encodes one message from `(field, value)` pairs (physical values in the DBC units).
    /// Every bound signal of the message needs a value; unbound signals of the DBC
    /// message are left as raw zero. Values outside the DBC range or the bit width are
    /// clamped and counted in [`EncodedFrame::clamped`].
    pub fn encode(
        &self,
        message: MessageHandle,
        values: &[(F, f64)],
    ) -> Result<EncodedFrame, CodecError> {
        let m = self
            .messages
            .get(usize::from(message.0))
            .ok_or(CodecError::InvalidHandle)?;
        let mut data = [0u8; 64];
        let mut clamped = 0u8;
        let buf = data
            .get_mut(..m.size)
            .ok_or(CodecError::LengthOutOfRange(m.size))?;
        for s in &m.signals {
            let &(_, v) = values
                .iter()
                .find(|(f, _)| *f == s.field)
                .ok_or(CodecError::MissingValue)?;
            if !v.is_finite() {
                return Err(CodecError::NotFinite);
            }
            let (raw, c) = encode_signal(s, v);
            clamped += u8::from(c);
            if !s.placement.insert(buf, raw) {
                return Err(CodecError::LengthOutOfRange(m.size));
            }
        }
        let bytes = data
            .get(..m.size)
            .ok_or(CodecError::LengthOutOfRange(m.size))?;
        let frame = if m.size > 8 {
            CanFrame::new_fd(m.id, m.extended, bytes)?
        } else if m.extended {
            CanFrame::new_extended(m.id, bytes)?
        } else {
            CanFrame::new_standard(m.id, bytes)?
        };
        Ok(EncodedFrame { frame, clamped })
    }
}
