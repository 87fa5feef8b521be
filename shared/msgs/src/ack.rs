//! `ack`: how far a reader off the real-time path (the logger, the launcher's observer) has
//! taken the run's samples. In lockstep the cycle owner waits for every reader's
//! acknowledgement before it runs ahead, so lockstep recordings and summaries are complete;
//! in real time nobody waits for it.

use crate::{ZeroCopySend, header::Header};
use serde::{Deserialize, Serialize};

/// "I have taken every sample up to and including cycle `cycle`."
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("stance::Ack")]
pub struct Ack {
    /// Header (`seq` counts the reader's acknowledgements).
    pub header: Header,
    /// Who acknowledges: the reader's process id (with `Header::source` its role), so the
    /// cycle owner tells two readers apart.
    pub reader: u32,
    /// 1 once the reader has taken cycle `cycle`; 0 while it has taken none yet (it
    /// announces itself before the first cycle).
    pub has_cycle: u32,
    /// The newest cycle (the `seq` of `sim/truth`, the last sample of a cycle) up to which
    /// every sample has been taken.
    pub cycle: u64,
}
