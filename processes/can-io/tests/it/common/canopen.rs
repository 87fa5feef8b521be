//! A scripted CANopen node set: SDO requests answered with hand-packed CiA 301 bytes (an
//! object can be told to abort), and after every SYNC each scripted node's TPDO1 and TPDO2
//! with the bytes of its current values. Preallocated queues (no allocation per frame).

use std::collections::VecDeque;

use stance_can::CanFrame;
use stance_canbus::bus::{Bus, BusError};

/// One scripted CiA 402 node's process data.
#[derive(Debug, Clone, Copy)]
pub struct Node {
    pub id: u8,
    pub statusword: u16,
    pub position: i32,
    pub velocity: i32,
    pub torque: i16,
    pub answering: bool,
}

impl Node {
    pub fn new(id: u8) -> Self {
        Self {
            id,
            statusword: 0x0237,
            position: 0,
            velocity: 0,
            torque: 0,
            answering: true,
        }
    }
}

pub struct CanOpenBus {
    pub nodes: Vec<Node>,
    /// (index, abort code): downloads to this object are aborted.
    pub abort: Option<(u16, u32)>,
    pub rx: VecDeque<CanFrame>,
    /// The last frames sent (at most 64 kept).
    pub sent: VecDeque<CanFrame>,
    pub now: u64,
}

impl CanOpenBus {
    pub fn new(nodes: Vec<Node>) -> Self {
        Self {
            nodes,
            abort: None,
            rx: VecDeque::with_capacity(256),
            sent: VecDeque::with_capacity(64),
            now: 0,
        }
    }

    pub fn inject(&mut self, f: CanFrame) {
        self.rx.push_back(f);
    }

    fn frame(id: u32, d: &[u8]) -> CanFrame {
        CanFrame::new_standard(id, d).unwrap()
    }
}

impl Bus for CanOpenBus {
    fn send(&mut self, f: &CanFrame) -> Result<(), BusError> {
        if self.sent.len() == 64 {
            self.sent.pop_front();
        }
        self.sent.push_back(*f);
        let id = f.id();
        if id == 0x080 {
            for n in &self.nodes {
                if !n.answering {
                    continue;
                }
                let [a, b] = n.statusword.to_le_bytes();
                let p = n.position.to_le_bytes();
                let v = n.velocity.to_le_bytes();
                let [t0, t1] = n.torque.to_le_bytes();
                let id = u32::from(n.id);
                self.rx
                    .push_back(Self::frame(0x180 + id, &[a, b, p[0], p[1], p[2], p[3]]));
                self.rx
                    .push_back(Self::frame(0x280 + id, &[v[0], v[1], v[2], v[3], t0, t1]));
            }
        }
        if (0x601..=0x67F).contains(&id) && f.len() == 8 {
            let node = (id - 0x600) as u8;
            if !self.nodes.iter().any(|n| n.id == node && n.answering) {
                return Ok(());
            }
            let d = f.data();
            let (cmd, lo, hi, sub) = (d[0], d[1], d[2], d[3]);
            let index = u16::from_le_bytes([lo, hi]);
            let resp = match cmd {
                // Upload: device type 0x1000 (CiA 402), statusword 0x0237, rated torque
                // 0x6076 = 2500 mN·m, mode display 10.
                0x40 => match index {
                    0x1000 => [0x43, lo, hi, sub, 0x92, 0x01, 0x02, 0x00],
                    0x6041 => [0x4B, lo, hi, sub, 0x37, 0x02, 0, 0],
                    0x6076 => [0x43, lo, hi, sub, 0xC4, 0x09, 0, 0],
                    0x6061 => [0x4F, lo, hi, sub, 0x0A, 0, 0, 0],
                    _ => [0x80, lo, hi, sub, 0x00, 0x00, 0x02, 0x06],
                },
                0x23 | 0x27 | 0x2B | 0x2F => match self.abort {
                    Some((i, code)) if i == index => {
                        let c = code.to_le_bytes();
                        [0x80, lo, hi, sub, c[0], c[1], c[2], c[3]]
                    }
                    _ => [0x60, lo, hi, sub, 0, 0, 0, 0],
                },
                _ => return Ok(()),
            };
            self.rx
                .push_back(Self::frame(0x580 + u32::from(node), &resp));
        }
        Ok(())
    }

    fn recv_until(&mut self, deadline_ns: u64) -> Result<Option<CanFrame>, BusError> {
        match self.rx.pop_front() {
            Some(f) => Ok(Some(f)),
            None => {
                self.now = self.now.max(deadline_ns);
                Ok(None)
            }
        }
    }

    fn now_ns(&self) -> u64 {
        self.now
    }
}
