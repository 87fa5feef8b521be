//! The plant's port on a virtual CAN bus (`can/<bus>` over the run's shared memory), the
//! same wire form as can-io's virtual bus: every node publishes what it sends and receives
//! every other node's frames; its own (same source role and instance) are skipped.

use stance_can::CanFrame;
use stance_ipc::{Deadline, Ipc, IpcError, Publisher, Subscriber, WaitStrategy};
use stance_msgs::{CanFrame as WireFrame, Header, Role, can_flags, topic};
use stance_rt::MonotonicClock;

/// Subscriber depth: a cycle's worth of frames of every node with room to spare.
const DEPTH: usize = 256;

/// One node's port.
pub struct CanPort {
    tx: Publisher<WireFrame>,
    rx: Subscriber<WireFrame>,
    sent: u64,
}

impl CanPort {
    /// Joins bus `name` as the sim-plant.
    pub fn open(ipc: &Ipc, name: &str, strategy: WaitStrategy) -> Result<Self, IpcError> {
        let t = format!("{}{name}", topic::CAN_PREFIX);
        Ok(Self {
            tx: ipc.publisher_on::<WireFrame>(&t)?,
            rx: ipc.subscriber_on::<WireFrame>(&t, DEPTH, strategy)?,
            sent: 0,
        })
    }

    /// Sends one frame (a full queue drops it: the bus lost it).
    pub fn send(&mut self, f: &CanFrame) -> bool {
        let now = MonotonicClock::now();
        let mut w = WireFrame {
            header: Header {
                seq: self.sent,
                origin_ns: now,
                publish_ns: now,
                stamp_ns: now,
                source: Role::SimPlant.to_raw(),
                instance: 0,
            },
            id: f.id(),
            len: f.len() as u32,
            ..WireFrame::default()
        };
        let mut flags = 0;
        if f.is_extended() {
            flags |= can_flags::EXTENDED;
        }
        if f.is_remote() {
            flags |= can_flags::RTR;
        }
        if f.is_error() {
            flags |= can_flags::ERROR;
        }
        if f.is_fd() {
            flags |= can_flags::FD;
        }
        w.flags = flags;
        let d = f.data();
        if let Some(dst) = w.data.get_mut(..d.len()) {
            dst.copy_from_slice(d);
        }
        self.sent += 1;
        self.tx.publish(&w).is_ok()
    }

    /// The next frame of another node, waiting until `deadline_ns` (CLOCK_MONOTONIC) at
    /// the latest; `None` when the deadline passed (or the transport failed).
    pub fn recv_until(&mut self, deadline_ns: u64) -> Option<CanFrame> {
        let me = Role::SimPlant.to_raw();
        loop {
            let w = self
                .rx
                .wait_until(Deadline::from(deadline_ns), |w| {
                    !(w.header.source == me && w.header.instance == 0)
                })
                .ok()
                .flatten()?;
            if let Some(f) = from_wire(&w) {
                return Some(f);
            }
        }
    }
}

fn from_wire(w: &WireFrame) -> Option<CanFrame> {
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
