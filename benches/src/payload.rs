//! The 256-byte sample of the round-trip benchmark.

use stance_msgs::{Header, Sample, ZeroCopySend};

/// Bytes of payload after the header, so that the sample is 256 bytes.
pub const FILL: usize = 256 - core::mem::size_of::<Header>();

/// A 256-byte sample: the common header and filler.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("stance::BenchSample")]
pub struct BenchSample {
    /// Header; `seq` identifies the round trip.
    pub header: Header,
    /// Filler (written by the sender, so the copy into shared memory is real).
    pub data: [u8; FILL],
}

impl Default for BenchSample {
    fn default() -> Self {
        Self {
            header: Header::default(),
            data: [0; FILL],
        }
    }
}

impl Sample for BenchSample {
    const TOPIC: &'static str = "bench/ping";
    fn header(&self) -> &Header {
        &self.header
    }
    fn header_mut(&mut self) -> &mut Header {
        &mut self.header
    }
}

const _: () = assert!(core::mem::size_of::<BenchSample>() == 256);

/// The sample of round trip `seq` (its first filler byte written too).
pub fn sample(seq: u64) -> BenchSample {
    let mut s = BenchSample {
        header: Header {
            seq,
            ..Header::default()
        },
        ..BenchSample::default()
    };
    s.data[0] = seq as u8;
    s
}
