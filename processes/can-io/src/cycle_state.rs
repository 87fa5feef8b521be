//! What the cycle is set up with and what it knows: its settings, the bus counters and each
//! drive's status. Apart from [`crate::cycle`] so that the drive report reads them without
//! importing the cycle back.

use stance_can::canopen::{Emcy, NmtState};
use stance_can::cia402::DriveState;
use stance_can::mit::MitFault;

use crate::plausibility::{ReplyCounts, ReplyPlausibility};

/// Settings of the cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleSettings {
    /// The CAN id MIT drives reply on (the host's "master" id).
    pub reply_id: u32,
    /// Consecutive cycles without a valid reply after which a drive counts as lost.
    pub lost_after: u32,
    /// What a reply must satisfy to be believed.
    pub plausibility: ReplyPlausibility,
    /// The drives' watch on can-io, when a CiA 402 drive is in the set: the cycle sends
    /// can-io's heartbeat for it.
    pub host_watch: Option<crate::host_watch::HostWatch>,
}

/// Bus counters since start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BusCounters {
    /// Frames received.
    pub received: u64,
    /// CAN error frames received.
    pub error_frames: u64,
    /// Frames with an identifier no configured device uses.
    pub unknown_ids: u64,
    /// Frames of a known device that could not be decoded.
    pub malformed: u64,
    /// Sends that failed.
    pub send_errors: u64,
    /// Receives that failed (an I/O error; the cycle's sensing ends there and a drive whose
    /// reply was not read counts as missing).
    pub receive_errors: u64,
    /// Cycles spent bus-off.
    pub bus_off_cycles: u64,
    /// Valid drive replies missing (one per drive and cycle; for CiA 402: TPDO1 and
    /// TPDO2 not both in; a reply not believed counts here too).
    pub missing_replies: u64,
    /// Drive readings not believed ([`crate::plausibility`]), all drives and reasons.
    pub rejected_replies: u64,
    /// DBC sensor values outside their physical range (not stored).
    pub sensor_out_of_range: u64,
    /// CiA 402 emergency (EMCY) messages received.
    pub emcy: u64,
    /// CANopen heartbeats received.
    pub heartbeats: u64,
}

/// What the cycle knows of one drive.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DriveStatus {
    /// Consecutive cycles without a valid reply.
    pub missing_in_row: u32,
    /// The drive counts as lost (missing for `lost_after` cycles).
    pub lost: bool,
    /// Last fault code reported.
    pub fault: Option<MitFault>,
    /// Last temperature reported (°C).
    pub temperature: Option<u8>,
    /// CiA 402: the last statusword and its state.
    pub statusword: Option<(u16, Option<DriveState>)>,
    /// CiA 402: the NMT state of the last heartbeat.
    pub nmt: Option<NmtState>,
    /// CiA 402: the last emergency message, and how many came since start.
    pub emcy: Option<(Emcy, u32)>,
    /// CiA 402: the drive left "operation enabled" (or "operational") during the cycle and
    /// is held disabled until can-io restarts.
    pub latched_off: bool,
    /// Readings not believed since start, by reason.
    pub rejections: ReplyCounts,
    /// Too many readings were not believed lately: the drive counts as faulted.
    pub implausible: bool,
}
