//! One emulated CANopen CiA 402 drive in cyclic synchronous torque (PROTOCOLS.md), seen
//! from the drive's side of the bus:
//!
//! - **NMT** (the transitions of `stance_can::canopen::server`): pre-operational after
//!   power-up; start / stop / pre-operational / reset (a reset restores the default PDO map
//!   and sends the boot-up message). Leaving operational while enabled disables the drive
//!   (power stage off).
//! - **SDO server** (expedited, `stance_can::canopen::server::serve_sdo` over this drive's
//!   object dictionary) for the objects a host's start-up touches: 0x1000 device
//!   type, 0x1001 error register, 0x1017 producer heartbeat time, PDO communication and
//!   mapping 0x1400–0x1403 / 0x1600–0x1603 / 0x1800–0x1803 / 0x1A00–0x1A03, 0x603F error
//!   code, 0x6040 controlword, 0x6041 statusword, 0x6060 / 0x6061 modes of operation (CST
//!   only), 0x6064 / 0x606C / 0x6077 actual values, 0x6071 target torque, 0x6076 rated
//!   torque. Unknown objects abort with 0x0602_0000, unknown subindices 0x0609_0011,
//!   writes to read-only objects 0x0601_0002, wrong lengths 0x0607_0012 / 0x0607_0013;
//!   a map is changed only while its PDO is invalid and its sub 0 is 0 (else 0x0604_0043),
//!   with mappable objects of their own length (else 0x0604_0041) and at most 64 bits
//!   (else 0x0604_0042).
//! - **Default map** (before a host remaps): RPDO1 = controlword, TPDO1 = statusword, both
//!   event-driven (transmission type 255: not sent on SYNC); the other PDOs invalid. So a
//!   host that does not remap gets no CST process data.
//! - **Process data**: in operational, a valid RPDO writes its mapped objects (controlword
//!   → the state machine of `stance_can::cia402::drive`, target torque); after each SYNC
//!   every valid TPDO with transmission type 1–240 (every n-th SYNC) is sent, with the
//!   reading at the time it leaves.
//! - **Torque**: the target torque (per mille of rated) applied at the joint through the
//!   `[can]` mapping, only in operation enabled with mode 10; zero otherwise.
//! - **Its watch on the host** (`stance_can::canopen::watchdog`), as the host configures it —
//!   none out of the box, like a real drive: RPDO1's deadline (0x1400 sub 5, ms) once RPDOs
//!   flow, and the heartbeat consumer (0x1016 sub 1) once the watched heartbeat has been
//!   heard. When either expires in operation enabled, the drive reacts as 0x6007 says
//!   (default 1): 1 fault (EMCY 0x8250 for the RPDO deadline, 0x8130 for the heartbeat;
//!   the cause is gone with the next RPDO, so a fault reset can clear it), 2 disable
//!   voltage, 3 quick stop, 0 nothing. It applies zero torque from the expiry on (except
//!   with 0). Deadlines shorter than the floor given at construction are stretched to it
//!   (lockstep: a slow cycle is not a dead host).
//!
//! Pure and allocation-free: time comes in as an argument (ns).

use stance_can::CanFrame;
use stance_can::canopen::sdo::{self, SdoRequest};
use stance_can::canopen::server::{NmtTransition, nmt_command_for, serve_sdo};
use stance_can::canopen::watchdog::{AbortConnection, decode_consumer_heartbeat_entry};
use stance_can::canopen::{Emcy, NmtState, NodeId, cob};
use stance_can::cia402::drive::DriveModel;
use stance_can::cia402::drive_pdo::DrivePdos;
use stance_can::cia402::{DriveState, controlword as cw};

mod objects;

use super::mit_drive::JointReading;
use stance_can::joint::JointMap;

/// Device type 0x1000: CiA 402 (0x0192) servo drive (0x0002 in the upper half).
pub const DEVICE_TYPE: u32 = 0x0002_0192;
/// EMCY error code of an RPDO time-out (CiA 301: 0x8250).
pub const EMCY_RPDO_TIMEOUT: u16 = 0x8250;
/// EMCY error code of a heartbeat (life guard) error (CiA 301: 0x8130).
pub const EMCY_HEARTBEAT: u16 = 0x8130;
/// 0x6007 out of the box: fault.
const DEFAULT_ABORT_CONNECTION: i16 = 1;
/// Cyclic synchronous torque.
const CST: i8 = 10;
/// Frames waiting to leave, at most.
const OUTBOX: usize = 12;

/// What a frame did to the drive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cia402Effect {
    /// Not addressed to this drive.
    NotMine,
    /// Addressed to it but not decodable (wrong length, unknown command).
    Malformed,
    /// NMT command taken.
    Nmt,
    /// SYNC: TPDOs scheduled (when operational).
    Sync,
    /// SDO request answered.
    Sdo,
    /// RPDO taken (operational).
    Rpdo,
    /// An RPDO outside operational: ignored.
    Ignored,
    /// The watched host heartbeat.
    Heartbeat,
}

/// Something owed to the bus.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Out {
    /// A frame built when it was owed (SDO response, EMCY, boot-up).
    Frame(CanFrame),
    /// TPDO k (0–3), built with the reading when it leaves.
    Tpdo(u8),
}

/// An emulated CiA 402 drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cia402DriveEmu {
    node: NodeId,
    map: JointMap,
    counts_per_rev: u32,
    rated_mnm: u32,
    deadline_floor_ns: u64,
    nmt: NmtState,
    model: DriveModel,
    target_torque: i16,
    error_code: u16,
    pdos: DrivePdos,
    syncs: u64,
    heartbeat_ms: u16,
    heartbeat_next: Option<u64>,
    last_rpdo_ns: Option<u64>,
    /// 0x1016 sub 1: the host heartbeat watched.
    consumer_heartbeat: u32,
    last_host_heartbeat_ns: Option<u64>,
    /// 0x6007.
    abort_connection: i16,
    watchdog_fault: bool,
    fresh: bool,
    outbox: [Option<(u64, u64, Out)>; OUTBOX],
    seq: u64,
    dropped: u64,
}

impl Cia402DriveEmu {
    /// A powered drive (NMT pre-operational, switch on disabled, default map) with node id
    /// `node`, the joint mapping, its encoder's increments per revolution of the drive
    /// shaft, its rated torque 0x6076 (mN·m, > 0) and the shortest deadline it honours (ns;
    /// 0 in real time).
    pub fn new(
        node: NodeId,
        map: JointMap,
        counts_per_rev: u32,
        rated_torque_mnm: u32,
        deadline_floor_ns: u64,
    ) -> Self {
        let mut model = DriveModel::new();
        model.tick();
        Self {
            node,
            map,
            counts_per_rev: counts_per_rev.max(1),
            rated_mnm: rated_torque_mnm.max(1),
            deadline_floor_ns,
            nmt: NmtState::PreOperational,
            model,
            target_torque: 0,
            error_code: 0,
            pdos: DrivePdos::out_of_the_box(node),
            syncs: 0,
            heartbeat_ms: 0,
            heartbeat_next: None,
            last_rpdo_ns: None,
            consumer_heartbeat: 0,
            last_host_heartbeat_ns: None,
            abort_connection: DEFAULT_ABORT_CONNECTION,
            watchdog_fault: false,
            fresh: false,
            outbox: [None; OUTBOX],
            seq: 0,
            dropped: 0,
        }
    }

    /// The node id.
    pub fn node(&self) -> NodeId {
        self.node
    }

    /// The mapping.
    pub fn mapping(&self) -> &JointMap {
        &self.map
    }

    /// The NMT state.
    pub fn nmt_state(&self) -> NmtState {
        self.nmt
    }

    /// The CiA 402 state.
    pub fn state(&self) -> DriveState {
        self.model.state()
    }

    /// The statusword 0x6041.
    pub fn statusword(&self) -> u16 {
        self.model.statusword()
    }

    /// Whether the drive takes process data (NMT operational).
    pub fn active(&self) -> bool {
        self.nmt == NmtState::Operational
    }

    /// Whether an RPDO arrived since [`Self::consume`].
    pub fn has_fresh_command(&self) -> bool {
        self.fresh
    }

    /// Marks the RPDO as used by a plant step.
    pub fn consume(&mut self) {
        self.fresh = false;
    }

    /// Frames dropped because the outbox was full.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Whether `f` is for this drive (NMT, SYNC, its SDO requests, a valid RPDO id or the
    /// heartbeat it watches).
    pub fn addressed(&self, f: &CanFrame) -> bool {
        if f.is_error() || f.is_extended() || f.is_remote() {
            return false;
        }
        let id = f.id();
        id == cob::NMT
            || id == cob::SYNC
            || id == cob::sdo_request(self.node)
            || self.pdos.rpdo_on(id).is_some()
            || self.watched_heartbeat_id() == Some(id)
    }

    /// The COB-ID of the heartbeat 0x1016 watches, if any.
    fn watched_heartbeat_id(&self) -> Option<u32> {
        decode_consumer_heartbeat_entry(self.consumer_heartbeat).map(|(n, _)| 0x700 + u32::from(n))
    }

    fn stretched(&self, ms: u16) -> u64 {
        (u64::from(ms) * 1_000_000).max(self.deadline_floor_ns)
    }

    /// When the host's time is up, if it is watched and heard from: the RPDO deadline's and
    /// the heartbeat's expiry (ns), each `None` when not armed.
    fn expiries(&self) -> [Option<u64>; 2] {
        let rpdo = self
            .last_rpdo_ns
            .filter(|_| self.pdos.rpdo[0].event_timer_ms > 0)
            .map(|t| t.saturating_add(self.stretched(self.pdos.rpdo[0].event_timer_ms)));
        let heartbeat = decode_consumer_heartbeat_entry(self.consumer_heartbeat)
            .zip(self.last_host_heartbeat_ns)
            .map(|((_, ms), t)| t.saturating_add(self.stretched(ms)));
        [rpdo, heartbeat]
    }

    /// Whether the host's time is up at `now_ns` (and the drive reacts to it).
    fn host_lost(&self, now_ns: u64) -> Option<u16> {
        if self.abort_connection == 0 {
            return None;
        }
        let [rpdo, heartbeat] = self.expiries();
        if rpdo.is_some_and(|t| now_ns > t) {
            Some(EMCY_RPDO_TIMEOUT)
        } else if heartbeat.is_some_and(|t| now_ns > t) {
            Some(EMCY_HEARTBEAT)
        } else {
            None
        }
    }

    fn push(&mut self, due: u64, out: Out) {
        self.seq += 1;
        match self.outbox.iter_mut().find(|o| o.is_none()) {
            Some(slot) => *slot = Some((due, self.seq, out)),
            None => self.dropped += 1,
        }
    }

    /// Forgets everything owed (the drive was taken off the bus).
    pub fn clear_outbox(&mut self) {
        self.outbox = [None; OUTBOX];
    }

    fn emcy(&mut self, code: u16, now_ns: u64) {
        let register = match code {
            0 => 0,
            c if c >> 12 == 0x8 => 0x11,
            _ => 0x01,
        };
        let e = Emcy {
            node: self.node,
            error_code: code,
            error_register: register,
            manufacturer: [0; 5],
        };
        self.push(now_ns, Out::Frame(e.encode()));
    }

    /// A fault occurs (e.g. an over-current): fault reaction, then fault; EMCY `code` goes
    /// out at `now_ns`. The cause stays until [`Self::clear_fault`].
    pub fn raise_fault(&mut self, code: u16, now_ns: u64) {
        self.model.raise_fault();
        self.model.tick();
        self.error_code = code;
        self.emcy(code, now_ns);
    }

    /// The fault's cause is gone: a fault reset can now succeed.
    pub fn clear_fault(&mut self) {
        self.model.clear_fault();
    }

    fn set_controlword(&mut self, cw: u16, now_ns: u64) {
        let before = self.model.state();
        self.model.on_controlword(cw);
        self.model.tick();
        let after = self.model.state();
        if before == DriveState::Fault && after != DriveState::Fault {
            // Fault reset: CiA 301 announces the end of the error with EMCY 0x0000.
            self.error_code = 0;
            self.emcy(0, now_ns);
        }
        if after.is_enabled() && !before.is_enabled() {
            // The watchdog arms with the first RPDO in this enable.
            self.last_rpdo_ns = None;
        }
    }

    fn leave_operational(&mut self, to: NmtState, now_ns: u64) {
        if self.nmt == NmtState::Operational && self.model.torque_enabled() {
            self.set_controlword(0, now_ns);
        }
        self.nmt = to;
    }

    /// Lets time pass to `now_ns`: the RPDO deadline and the heartbeat consumer.
    pub fn tick(&mut self, now_ns: u64) {
        if !self.model.torque_enabled() {
            return;
        }
        let Some(code) = self.host_lost(now_ns) else {
            return;
        };
        match AbortConnection::from_code(self.abort_connection) {
            Some(AbortConnection::Fault) => {
                self.watchdog_fault = true;
                self.raise_fault(code, now_ns);
            }
            Some(AbortConnection::DisableVoltage) => {
                self.emcy(code, now_ns);
                self.set_controlword(cw::DISABLE_VOLTAGE, now_ns);
            }
            Some(AbortConnection::QuickStop) => {
                self.emcy(code, now_ns);
                self.set_controlword(cw::QUICK_STOP, now_ns);
            }
            Some(AbortConnection::NoAction) | None => {}
        }
    }

    /// Handles a frame received at `now_ns`; a reply leaves `delay_ns` later. `reading` is
    /// the joint now (for SDO reads of actual values).
    pub fn on_frame(
        &mut self,
        f: &CanFrame,
        now_ns: u64,
        delay_ns: u64,
        reading: &JointReading,
    ) -> Cia402Effect {
        if !self.addressed(f) {
            return Cia402Effect::NotMine;
        }
        let id = f.id();
        let due = now_ns.saturating_add(delay_ns);
        if id == cob::NMT {
            return match nmt_command_for(f, self.node) {
                Ok(Some(cmd)) => {
                    self.on_nmt(NmtTransition::of(cmd), now_ns, due);
                    Cia402Effect::Nmt
                }
                Ok(None) => Cia402Effect::NotMine,
                Err(_) => Cia402Effect::Malformed,
            };
        }
        if id == cob::SYNC {
            if !f.is_empty() && f.len() != 1 {
                return Cia402Effect::Malformed;
            }
            if self.nmt == NmtState::Operational {
                self.syncs += 1;
                for k in 0..4u8 {
                    let p = self.pdos.tpdo[usize::from(k)];
                    let t = u64::from(p.transmission);
                    if p.valid() && (1..=240).contains(&t) && self.syncs.is_multiple_of(t) {
                        self.push(due, Out::Tpdo(k));
                    }
                }
            }
            return Cia402Effect::Sync;
        }
        if self.watched_heartbeat_id() == Some(id) {
            if f.len() != 1 {
                return Cia402Effect::Malformed;
            }
            self.last_host_heartbeat_ns = Some(now_ns);
            return Cia402Effect::Heartbeat;
        }
        if id == cob::sdo_request(self.node) {
            let Ok(req) = sdo::parse_request(f, self.node) else {
                return Cia402Effect::Malformed;
            };
            if let Some(resp) = self.on_sdo(&req, now_ns, reading) {
                self.push(due, Out::Frame(resp));
            }
            return Cia402Effect::Sdo;
        }
        // A valid RPDO.
        if self.nmt != NmtState::Operational {
            return Cia402Effect::Ignored;
        }
        let Some(p) = self.pdos.rpdo_on(id).copied() else {
            return Cia402Effect::NotMine;
        };
        if f.len() != p.bytes() {
            return Cia402Effect::Malformed;
        }
        // Communication is back: the watchdog fault's cause is gone (a reset may follow).
        if self.watchdog_fault {
            self.watchdog_fault = false;
            self.model.clear_fault();
        }
        let mut at = 0;
        for e in p.entries() {
            let n = usize::from(*e as u8) / 8;
            let Some(b) = f.data().get(at..at + n) else {
                return Cia402Effect::Malformed;
            };
            let mut v = [0u8; 4];
            if let Some(d) = v.get_mut(..n) {
                d.copy_from_slice(b);
            }
            at += n;
            let _ = self.write_object((*e >> 16) as u16, 0, v, n as u8, now_ns, true);
        }
        self.last_rpdo_ns = Some(now_ns);
        self.fresh = true;
        Cia402Effect::Rpdo
    }

    /// What the node does on an NMT command, beyond its NMT state: leaving operational while
    /// enabled disables the drive; a reset restores the default PDO map and the host watch
    /// (reset node: the drive profile's objects too) and sends the boot-up message.
    fn on_nmt(&mut self, t: NmtTransition, now_ns: u64, due: u64) {
        match t {
            NmtTransition::Enter(NmtState::Operational) => self.nmt = NmtState::Operational,
            NmtTransition::Enter(state) => self.leave_operational(state, now_ns),
            NmtTransition::Reset { application } => {
                self.leave_operational(t.state_after(), now_ns);
                self.pdos = DrivePdos::out_of_the_box(self.node);
                self.consumer_heartbeat = 0;
                self.last_host_heartbeat_ns = None;
                if application {
                    let fresh = Self::new(
                        self.node,
                        self.map,
                        self.counts_per_rev,
                        self.rated_mnm,
                        self.deadline_floor_ns,
                    );
                    self.model = fresh.model;
                    self.target_torque = 0;
                    self.abort_connection = DEFAULT_ABORT_CONNECTION;
                    self.heartbeat_ms = 0;
                    self.heartbeat_next = None;
                }
                self.push(
                    due,
                    Out::Frame(stance_can::canopen::heartbeat_frame(
                        self.node,
                        NmtState::BootUp,
                    )),
                );
            }
        }
    }

    fn on_sdo(
        &mut self,
        req: &SdoRequest,
        now_ns: u64,
        reading: &JointReading,
    ) -> Option<CanFrame> {
        let node = self.node;
        serve_sdo(
            node,
            req,
            &mut objects::SdoView {
                drive: self,
                now_ns,
                reading,
            },
        )
    }

    /// The joint torque (N·m) the drive applies: the target torque in operation enabled
    /// with mode CST while NMT operational and its host is not lost; else zero.
    pub fn joint_torque(&self, now_ns: u64) -> f64 {
        let expired = self.host_lost(now_ns).is_some();
        if !self.model.torque_enabled()
            || self.model.mode_display() != CST
            || self.nmt != NmtState::Operational
            || expired
        {
            return 0.0;
        }
        let nm = f64::from(self.target_torque) * f64::from(self.rated_mnm) / 1.0e6;
        self.map.torque(nm)
    }

    fn tpdo_frame(&self, k: u8, reading: &JointReading) -> Option<CanFrame> {
        let p = self.pdos.tpdo.get(usize::from(k))?;
        if !p.valid() {
            return None;
        }
        let mut buf = [0u8; 8];
        let mut at = 0;
        for e in p.entries() {
            let n = usize::from(*e as u8) / 8;
            // A value that cannot be read (a broken encoder) withholds the frame.
            let (v, _) = self.read_object((*e >> 16) as u16, 0, reading).ok()?;
            buf.get_mut(at..at + n)?
                .copy_from_slice(v.to_le_bytes().get(..n)?);
            at += n;
        }
        CanFrame::new_standard(p.cob_id & 0x7FF, buf.get(..at)?).ok()
    }

    /// The next frame due at or before `now_ns`, oldest first, built with `reading`.
    pub fn pop_due(&mut self, now_ns: u64, reading: &JointReading) -> Option<CanFrame> {
        if let Some(t) = self.heartbeat_next
            && t <= now_ns
        {
            let period = u64::from(self.heartbeat_ms).max(1) * 1_000_000;
            self.heartbeat_next = Some(t.saturating_add(period).max(now_ns));
            return Some(stance_can::canopen::heartbeat_frame(self.node, self.nmt));
        }
        loop {
            let i = self
                .outbox
                .iter()
                .enumerate()
                .filter_map(|(i, o)| o.map(|(due, seq, _)| (due, seq, i)))
                .filter(|(due, _, _)| *due <= now_ns)
                .min()
                .map(|(_, _, i)| i)?;
            let out = self.outbox.get_mut(i)?.take()?;
            match out.2 {
                Out::Frame(f) => return Some(f),
                Out::Tpdo(k) => {
                    if let Some(f) = self.tpdo_frame(k, reading) {
                        return Some(f);
                    }
                }
            }
        }
    }

    /// When something is next due: a frame, a heartbeat or the host's time running out.
    pub fn next_due(&self) -> Option<u64> {
        let watching = self.model.torque_enabled() && self.abort_connection != 0;
        let [rpdo, heartbeat] = self
            .expiries()
            .map(|t| t.filter(|_| watching).map(|t| t.saturating_add(1)));
        self.outbox
            .iter()
            .flatten()
            .map(|(due, _, _)| *due)
            .chain(self.heartbeat_next)
            .chain(rpdo)
            .chain(heartbeat)
            .min()
    }
}
