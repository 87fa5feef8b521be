//! The virtual bus: `can/<bus>` over the run's shared memory. Each node publishes what it
//! sends and receives every other node's frames (its own are recognised by the header's
//! source role and instance and skipped). At most `stance_ipc` `MAX_PUBLISHERS` (16) nodes
//! may send on one bus.

use stance_can::CanFrame;
use stance_ipc::{Ipc, IpcError, Publisher, Subscriber, WaitStrategy};
use stance_msgs::{CanFrame as WireFrame, Header, Role, can_flags, topic as topics};
use stance_rt::MonotonicClock;

use crate::bus::{Bus, BusError};

/// One node's port on a virtual bus.
pub struct VirtualBus {
    tx: Publisher<WireFrame>,
    rx: Subscriber<WireFrame>,
    role: Role,
    instance: u32,
    sent: u64,
    /// The wire header's publish time of the frame last sent or received (ns).
    last_frame_ns: Option<u64>,
}

impl core::fmt::Debug for VirtualBus {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("VirtualBus")
            .field("role", &self.role)
            .field("instance", &self.instance)
            .finish_non_exhaustive()
    }
}

/// Subscriber depth: a cycle's worth of frames of every node with room to spare.
const DEPTH: usize = 256;

/// The topic of bus `name`: `can/<name>`.
pub fn topic(name: &str) -> String {
    format!("{}{name}", topics::CAN_PREFIX)
}

impl VirtualBus {
    /// Joins bus `name` as `role` / `instance`.
    pub fn open(
        ipc: &Ipc,
        name: &str,
        role: Role,
        instance: u32,
        strategy: WaitStrategy,
    ) -> Result<Self, IpcError> {
        let t = topic(name);
        Ok(Self {
            tx: ipc.publisher_on::<WireFrame>(&t)?,
            rx: ipc.subscriber_on::<WireFrame>(&t, DEPTH, strategy)?,
            role,
            instance,
            sent: 0,
            last_frame_ns: None,
        })
    }
}

impl VirtualBus {
    /// Other processes on the bus now (subscribers of its topic besides this end's own).
    pub fn listeners(&self) -> usize {
        self.tx.subscribers().saturating_sub(1)
    }
}

/// The wire form of a frame.
pub fn to_wire(frame: &CanFrame, header: Header) -> WireFrame {
    let mut w = WireFrame {
        header,
        id: frame.id(),
        len: frame.len() as u32,
        ..WireFrame::default()
    };
    let mut flags = 0;
    if frame.is_extended() {
        flags |= can_flags::EXTENDED;
    }
    if frame.is_remote() {
        flags |= can_flags::RTR;
    }
    if frame.is_error() {
        flags |= can_flags::ERROR;
    }
    if frame.is_fd() {
        flags |= can_flags::FD;
    }
    w.flags = flags;
    let d = frame.data();
    if let Some(dst) = w.data.get_mut(..d.len()) {
        dst.copy_from_slice(d);
    }
    w
}

/// A frame from its wire form, or `None` when the wire frame breaks a frame invariant.
pub fn from_wire(w: &WireFrame) -> Option<CanFrame> {
    let ext = w.flags & can_flags::EXTENDED != 0;
    if w.flags & can_flags::RTR != 0 {
        return CanFrame::new_remote(w.id, ext, u8::try_from(w.len).ok()?).ok();
    }
    let len = usize::try_from(w.len).ok()?;
    CanFrame::from_parts(
        w.id,
        ext,
        false,
        w.flags & can_flags::ERROR != 0,
        w.flags & can_flags::FD != 0,
        w.data.get(..len)?,
    )
    .ok()
}

impl Bus for VirtualBus {
    fn send(&mut self, frame: &CanFrame) -> Result<(), BusError> {
        let now = MonotonicClock::now();
        let header = Header {
            seq: self.sent,
            origin_ns: now,
            publish_ns: now,
            stamp_ns: now,
            source: self.role.to_raw(),
            instance: self.instance,
        };
        self.sent += 1;
        self.last_frame_ns = Some(now);
        self.tx
            .publish(&to_wire(frame, header))
            .map_err(|_| BusError::TxFull)
    }

    fn recv_until(&mut self, deadline_ns: u64) -> Result<Option<CanFrame>, BusError> {
        let (role, instance) = (self.role.to_raw(), self.instance);
        loop {
            let got = self
                .rx
                .wait_until(deadline_ns, |w| {
                    !(w.header.source == role && w.header.instance == instance)
                })
                .map_err(|_| BusError::Io(0))?;
            match got {
                None => return Ok(None),
                Some(w) => {
                    if let Some(f) = from_wire(&w) {
                        self.last_frame_ns = Some(w.header.publish_ns);
                        return Ok(Some(f));
                    }
                    // A wire frame that breaks the invariants: hand it on as malformed
                    // would need a frame; it is dropped here (counted by the subscriber).
                }
            }
        }
    }

    fn now_ns(&self) -> u64 {
        MonotonicClock::now()
    }

    fn last_frame_ns(&self) -> Option<u64> {
        self.last_frame_ns
    }
}
