//! A scripted in-process bus with fake MIT drives: each drive answers a frame sent to its
//! id with a reply on the host id (independent drive-side codec use), unless told to stay
//! silent. Preallocated queues, so the cycle can be checked for allocations over it.

#![allow(dead_code)]

pub mod canopen;

use std::collections::VecDeque;

use stance_can::CanFrame;
use stance_can::mit::{AkModel, MitCodec, MitFault, MitRanges, MitReply, MitRequest};
use stance_canbus::bus::{Bus, BusError};

pub const REPLY_ID: u32 = 0x000;

/// Reply checks for scripted drives, which hold a position while reporting a velocity (no
/// joint does that): velocity against position is let through, every other check stays
/// (velocity against position is tested in tests/plausibility.rs). 1 kHz, joints in
/// [−2, 2] rad.
pub fn checks_for_scripted_drives(
    lost_after: u32,
) -> stance_can_io::plausibility::ReplyPlausibility {
    stance_can_io::setup::plausibility(
        &stance_config::ReplyChecks {
            velocity_tolerance: 100.0,
            ..stance_config::ReplyChecks::default()
        },
        [(-2.0, 2.0); 2],
        1_000_000,
        lost_after,
    )
}

pub struct FakeDrive {
    pub codec: MitCodec,
    pub position: f64,
    pub velocity: f64,
    pub temperature: u8,
    pub fault: MitFault,
    pub answering: bool,
    pub in_motor_mode: bool,
    /// Torque of the last command received (N·m, drive side).
    pub last_torque: Option<f64>,
    pub commands: u64,
}

impl FakeDrive {
    pub fn new(id: u8, model: AkModel) -> Self {
        Self {
            codec: MitCodec::new(id, MitRanges::for_model(model)),
            position: 0.0,
            velocity: 0.0,
            temperature: 30,
            fault: MitFault::None,
            answering: true,
            in_motor_mode: false,
            last_torque: None,
            commands: 0,
        }
    }
}

pub struct FakeBus {
    pub drives: Vec<FakeDrive>,
    pub rx: VecDeque<CanFrame>,
    pub now: u64,
    pub sent: u64,
    pub bus_off: bool,
    /// This many receives fail with an I/O error before frames come again.
    pub failing_receives: u32,
}

impl FakeBus {
    pub fn new(drives: Vec<FakeDrive>) -> Self {
        Self {
            drives,
            rx: VecDeque::with_capacity(256),
            now: 0,
            sent: 0,
            bus_off: false,
            failing_receives: 0,
        }
    }

    /// Injects a frame as if another node had sent it.
    pub fn inject(&mut self, f: CanFrame) {
        self.rx.push_back(f);
    }
}

impl Bus for FakeBus {
    fn send(&mut self, frame: &CanFrame) -> Result<(), BusError> {
        if self.bus_off {
            return Err(BusError::BusOff);
        }
        self.sent += 1;
        for d in &mut self.drives {
            if frame.id() != u32::from(d.codec.motor_id()) {
                continue;
            }
            let Ok(req) = d.codec.decode_request(frame) else {
                continue;
            };
            match req {
                MitRequest::Special(_) => d.in_motor_mode = true,
                MitRequest::Command(c) => {
                    d.last_torque = Some(c.torque);
                    d.commands += 1;
                }
            }
            if d.answering {
                let r = MitReply {
                    motor_id: d.codec.motor_id(),
                    position: d.position,
                    velocity: d.velocity,
                    torque: d.last_torque.unwrap_or(0.0),
                    temperature: Some(d.temperature),
                    fault: Some(d.fault),
                };
                let (f, _) = d.codec.encode_reply(&r, REPLY_ID).unwrap();
                self.rx.push_back(f);
            }
        }
        Ok(())
    }

    fn recv_until(&mut self, deadline_ns: u64) -> Result<Option<CanFrame>, BusError> {
        if self.bus_off {
            return Err(BusError::BusOff);
        }
        if self.failing_receives > 0 {
            self.failing_receives -= 1;
            return Err(BusError::Io(5));
        }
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
