//! Drive replies are checked before they are believed. A reading (position and velocity of
//! one drive in one cycle, joint coordinates) counts only if
//!
//! - it is the first answer of this cycle (a second one is a duplicate: a forged or
//!   replayed stream, or a reply that came a cycle late);
//! - it is inside the joint's physical ranges (range widened by a margin, |q̇| ≤ q̇_max);
//! - since the last believed reading it moved no more than q̇_max and q̈_max allow;
//! - its velocity agrees with the differenced position (trapezoid over the gap).
//!
//! Fault bits (MIT) and the statusword (CiA 402) are the cycle's business
//! ([`crate::cycle`]). A rejected reading is not used at all: not in `sensors/raw`, not for
//! safe-mode damping. Every rejection is counted by reason; `reject_limit` rejections within
//! `reject_window` cycles make the drive *implausible*, a fault that puts the leg in safe
//! mode and lasts until the window is clean again.
//!
//! The very first reading is believed if it is in range. After a gap longer than
//! `reanchor_after` cycles there is no reference to check motion against: a reading in
//! range becomes a candidate, and it and the next
//! reading are believed only when that next one passes the motion checks against it (one
//! reading of garbage cannot become the reference). The candidate itself is not believed
//! ([`ReplyRejection::Unconfirmed`], not counted as a rejection). Pure and allocation-free; written by hand because it is this project's
//! policy over its own joint model, not a protocol any crate implements.

use stance_msgs::N_JOINTS;

/// Largest `reject_limit` (the ring of recent rejections is this long).
pub const MAX_REJECT_LIMIT: usize = 64;

/// Why a reading was not believed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReplyRejection {
    /// A second answer in the same cycle.
    Duplicate,
    /// Position outside the widened range, or |velocity| over the joint's maximum, or not
    /// finite.
    OutOfRange,
    /// The position moved more than the maximum velocity allows since the last reading.
    PositionJump,
    /// The velocity changed more than the maximum acceleration allows.
    VelocityJump,
    /// The velocity disagrees with the differenced position.
    VelocityMismatch,
    /// No reference to check against yet (start, or after a gap): kept as a candidate,
    /// not believed, not counted.
    Unconfirmed,
}

impl ReplyRejection {
    /// Every counted reason, in counter order.
    pub const ALL: [ReplyRejection; 5] = [
        Self::Duplicate,
        Self::OutOfRange,
        Self::PositionJump,
        Self::VelocityJump,
        Self::VelocityMismatch,
    ];

    /// Index into [`ReplyCounts::by_reason`].
    pub fn index(self) -> usize {
        match self {
            Self::Duplicate => 0,
            Self::OutOfRange => 1,
            Self::PositionJump => 2,
            Self::VelocityJump => 3,
            Self::VelocityMismatch => 4,
            Self::Unconfirmed => 5,
        }
    }

    /// Name for reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Duplicate => "duplicate",
            Self::OutOfRange => "out of range",
            Self::PositionJump => "position jump",
            Self::VelocityJump => "velocity jump",
            Self::VelocityMismatch => "velocity disagrees with position",
            Self::Unconfirmed => "unconfirmed (no reference yet)",
        }
    }
}

/// One joint's physical limits for its readings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointPlausibility {
    /// Lowest believable angle (rad): the allowed range's lower end minus a margin.
    pub position_min: f64,
    /// Highest believable angle (rad).
    pub position_max: f64,
    /// Largest believable |q̇| (rad/s, > 0).
    pub max_velocity: f64,
    /// Largest believable |q̈| (rad/s², > 0).
    pub max_acceleration: f64,
}

/// The checks' settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplyPlausibility {
    /// Knee (0) and ankle (1).
    pub joints: [JointPlausibility; N_JOINTS],
    /// The loop period (s, > 0): cycles → time.
    pub period_s: f64,
    /// Position noise and resolution allowed per reading (rad, ≥ 0).
    pub position_tolerance: f64,
    /// Velocity noise allowed per reading (rad/s, ≥ 0).
    pub velocity_tolerance: f64,
    /// Rejections within `reject_window` cycles that make a drive implausible
    /// (1..=[`MAX_REJECT_LIMIT`]).
    pub reject_limit: u32,
    /// The window (cycles, ≥ 1).
    pub reject_window: u32,
    /// A reference older than this (cycles) is dropped: the next reading in range is
    /// believed as it is.
    pub reanchor_after: u32,
}

/// Rejections of one drive since start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ReplyCounts {
    /// By reason, in [`ReplyRejection::ALL`] order.
    pub by_reason: [u64; 5],
    /// Times the drive became implausible.
    pub implausible_entries: u64,
    /// The reason of the last rejection.
    pub last: Option<ReplyRejection>,
}

impl ReplyCounts {
    /// All rejections.
    pub fn total(&self) -> u64 {
        self.by_reason.iter().sum()
    }

    /// "position jump 3, duplicate 2" — the reasons seen, with their counts. Allocates: for
    /// logs and reports, off the cycle.
    pub fn reasons(&self) -> String {
        ReplyRejection::ALL
            .iter()
            .filter_map(|r| {
                let n = self.by_reason.get(r.index()).copied().unwrap_or(0);
                (n > 0).then(|| format!("{} {n}", r.name()))
            })
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// The last believed reading of a joint.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Reference {
    k: u64,
    /// When the drive measured it (s, on the stamps' time base): the time can-io sent the
    /// command it answers.
    t: f64,
    position: f64,
    velocity: f64,
}

/// The longest measured span (periods) the checks widen to. The host stalls seen here
/// reach 8–10 ms; past that a reading is judged as if 10 periods had passed, so that after
/// a long stall one reading cannot jump further than 10 ms at `max_velocity` allow.
pub const MAX_MEASURED_SPAN: f64 = 10.0;

/// Believed positions kept for the damping velocity.
const POSITION_HISTORY: usize = 8;

/// The shortest span (cycles) the damping velocity is differenced over.
pub const MIN_RATE_SPAN: u64 = 4;

/// One joint's state.
#[derive(Debug, Clone, Copy, PartialEq)]
struct JointState {
    reference: Option<Reference>,
    /// A reading that would anchor a new reference once the next one confirms it.
    candidate: Option<Reference>,
    /// The last believed (cycle, position) readings, a ring; cycle `u64::MAX` is empty.
    positions: [(u64, f64); POSITION_HISTORY],
    positions_head: usize,
    /// Cycle numbers of the last `reject_limit` rejections (a ring).
    recent: [u64; MAX_REJECT_LIMIT],
    /// Rejections recorded in `recent` (saturates at its length).
    filled: usize,
    head: usize,
    /// The cycle of the last believed reading, for the duplicate check.
    believed_in: Option<u64>,
    implausible: bool,
    counts: ReplyCounts,
}

impl JointState {
    fn push_position(&mut self, k: u64, q: f64) {
        if let Some(slot) = self.positions.get_mut(self.positions_head) {
            *slot = (k, q);
        }
        self.positions_head = (self.positions_head + 1) % POSITION_HISTORY;
    }
}

impl Default for JointState {
    fn default() -> Self {
        Self {
            reference: None,
            candidate: None,
            positions: [(u64::MAX, 0.0); POSITION_HISTORY],
            positions_head: 0,
            recent: [0; MAX_REJECT_LIMIT],
            filled: 0,
            head: 0,
            believed_in: None,
            implausible: false,
            counts: ReplyCounts::default(),
        }
    }
}

/// The checks for every drive.
#[derive(Debug, Clone)]
pub struct ReplyChecker {
    cfg: ReplyPlausibility,
    joints: [JointState; N_JOINTS],
    /// Checks whose measured span differed from the nominal one by more than a quarter
    /// period (the checks were widened to it: host stalls, a late command).
    retimed: u64,
}

impl ReplyChecker {
    /// A checker with no reference yet.
    pub fn new(cfg: ReplyPlausibility) -> Self {
        Self {
            cfg,
            joints: [JointState::default(); N_JOINTS],
            retimed: 0,
        }
    }

    /// Checks made over a measured span more than a quarter period off the nominal one.
    pub fn retimed(&self) -> u64 {
        self.retimed
    }

    /// The settings.
    pub fn config(&self) -> &ReplyPlausibility {
        &self.cfg
    }

    /// Checks drive `j`'s reading in cycle `k`, measured on the nominal clock (cycle k at
    /// k periods): [`Self::check_at`] with `t = k · period`.
    pub fn check(
        &mut self,
        j: usize,
        k: u64,
        position: f64,
        velocity: f64,
    ) -> Result<(), ReplyRejection> {
        self.check_at(j, k, k as f64 * self.cfg.period_s, position, velocity)
    }

    /// Checks drive `j`'s reading in cycle `k`, measured at `t` (s: when can-io sent the
    /// command it answers); a believed reading becomes the reference. A rejection is
    /// counted (call once per reading received).
    ///
    /// The time between two readings is taken to lie between the cycles' nominal span and
    /// the measured one, whichever is shorter: on hardware the joint moves in real time,
    /// and a host stall of 5 ms between two cycles is 5 ms of motion for one cycle of
    /// count (with the cycle count alone a swinging joint read as "velocity disagrees");
    /// the emulated drives step their physics per command and on a time-out, between the
    /// two. When both agree (lockstep, an undisturbed loop) the checks are the cycle
    /// count's. The measured span is capped at [`MAX_MEASURED_SPAN`] periods, and every
    /// check whose span it moved by more than a quarter period is counted
    /// ([`Self::retimed`]). A reference older than `reanchor_after` cycles is not used (a drive that
    /// missed replies); a long stall is only a long span, in which the joint may have
    /// moved further.
    pub fn check_at(
        &mut self,
        j: usize,
        k: u64,
        t: f64,
        position: f64,
        velocity: f64,
    ) -> Result<(), ReplyRejection> {
        let reach = u64::from(self.cfg.reanchor_after.max(1));
        let fresh = |r: &Reference| k > r.k && k - r.k <= reach;
        let reading = Reference {
            k,
            t,
            position,
            velocity,
        };
        let Some(s) = self.joints.get(j) else {
            return Err(ReplyRejection::OutOfRange);
        };
        let (reference, candidate, had_reference) = (
            s.reference.filter(fresh),
            s.candidate.filter(fresh),
            s.reference.is_some(),
        );
        if let Some(r) = reference.or(candidate) {
            let (short, long) = self.span(k, &r, &reading);
            let nominal = (k - r.k) as f64 * self.cfg.period_s;
            if long - nominal > 0.25 * self.cfg.period_s
                || nominal - short > 0.25 * self.cfg.period_s
            {
                self.retimed += 1;
            }
        }
        let verdict = match (reference, candidate) {
            (Some(r), _) => self.verdict(j, Some(&r), &reading),
            (None, Some(c)) => {
                let v = self.verdict(j, Some(&c), &reading);
                if v.is_ok() {
                    // Confirmed: a new reference, and a position history that starts here.
                    if let Some(s) = self.joints.get_mut(j) {
                        s.positions = [(u64::MAX, 0.0); POSITION_HISTORY];
                        s.positions_head = 0;
                        s.push_position(c.k, c.position);
                    }
                }
                v
            }
            // The very first reading (the answer to start-up's zero torque) is believed
            // in range: a forger then makes every true reading a jump, which is named.
            (None, None) if !had_reference => self.verdict(j, None, &reading),
            (None, None) => match self.verdict(j, None, &reading) {
                Ok(()) => Err(ReplyRejection::Unconfirmed),
                Err(e) => Err(e),
            },
        };
        let Some(s) = self.joints.get_mut(j) else {
            return verdict;
        };
        match verdict {
            Ok(()) => {
                s.reference = Some(reading);
                s.candidate = None;
                s.believed_in = Some(k);
                s.push_position(k, position);
            }
            Err(ReplyRejection::Unconfirmed) => s.candidate = Some(reading),
            Err(why) => {
                // A candidate that the next reading contradicts is dropped too.
                if s.reference.is_none_or(|r| !fresh(&r)) {
                    s.candidate = None;
                }
                self.record(j, k, why);
            }
        }
        verdict
    }

    /// Counts a second answer of drive `j` in cycle `k` that was not checked (CiA 402: a
    /// TPDO that came twice). Always a rejection.
    pub fn reject_duplicate(&mut self, j: usize, k: u64) {
        self.record(j, k, ReplyRejection::Duplicate);
    }

    fn record(&mut self, j: usize, k: u64, why: ReplyRejection) {
        if why == ReplyRejection::Unconfirmed {
            return;
        }
        let n = (self.cfg.reject_limit as usize).clamp(1, MAX_REJECT_LIMIT);
        let Some(s) = self.joints.get_mut(j) else {
            return;
        };
        if let Some(c) = s.counts.by_reason.get_mut(why.index()) {
            *c += 1;
        }
        s.counts.last = Some(why);
        if let Some(slot) = s.recent.get_mut(s.head) {
            *slot = k;
        }
        s.head = (s.head + 1) % n;
        s.filled = (s.filled + 1).min(n);
    }

    /// The span between a reference and a reading (s): between the nominal count × period
    /// and the measured time, the measured time capped at [`MAX_MEASURED_SPAN`] periods.
    fn span(&self, k: u64, r: &Reference, reading: &Reference) -> (f64, f64) {
        let nominal = (k - r.k) as f64 * self.cfg.period_s;
        let cap = MAX_MEASURED_SPAN * self.cfg.period_s;
        let measured = reading.t - r.t;
        if measured.is_finite() && measured > 0.0 {
            let measured = measured.min(cap.max(nominal));
            (nominal.min(measured), nominal.max(measured))
        } else {
            (nominal, nominal)
        }
    }

    /// The checks of one reading against a reference (or, without one, range only).
    fn verdict(
        &self,
        j: usize,
        reference: Option<&Reference>,
        reading: &Reference,
    ) -> Result<(), ReplyRejection> {
        let (Some(lim), Some(s)) = (self.cfg.joints.get(j), self.joints.get(j)) else {
            return Err(ReplyRejection::OutOfRange);
        };
        let (k, q, v) = (reading.k, reading.position, reading.velocity);
        if s.believed_in == Some(k) {
            return Err(ReplyRejection::Duplicate);
        }
        let in_range = q.is_finite()
            && v.is_finite()
            && q >= lim.position_min
            && q <= lim.position_max
            && v.abs() <= lim.max_velocity;
        if !in_range {
            return Err(ReplyRejection::OutOfRange);
        }
        let Some(r) = reference else {
            return Ok(());
        };
        let (short, long) = self.span(k, r, reading);
        let tq = self.cfg.position_tolerance;
        let tv = self.cfg.velocity_tolerance;
        let dq = q - r.position;
        if dq.abs() > lim.max_velocity * long + tq {
            return Err(ReplyRejection::PositionJump);
        }
        if (v - r.velocity).abs() > lim.max_acceleration * long + tv {
            return Err(ReplyRejection::VelocityJump);
        }
        // Over the gap the joint moved at a rate between the two readings' velocities (for
        // a velocity that changes monotonically, an impact included), up to the noise of
        // both ends; over a gap between `short` and `long` that rate is between
        // dq / long and dq / short.
        let (lowest, highest) = if dq >= 0.0 {
            (dq / long, dq / short)
        } else {
            (dq / short, dq / long)
        };
        let slack = tv + 2.0 * tq / short;
        if highest < v.min(r.velocity) - slack || lowest > v.max(r.velocity) + slack {
            return Err(ReplyRejection::VelocityMismatch);
        }
        Ok(())
    }

    /// The velocity safe-mode damping uses for drive `j` in cycle `k` (rad/s): the rate of
    /// the believed positions over the last (up to) 8 cycles, the newest at most
    /// `reanchor_after` cycles old. Positions are continuous and checked for jumps, so no
    /// reading, however forged, moves this by more than `max_velocity`; the drive's own
    /// velocity is not used. `None` unless two believed positions at least
    /// [`MIN_RATE_SPAN`] cycles apart are in reach (a shorter span would amplify the
    /// encoder's resolution).
    pub fn damping_velocity(&self, j: usize, k: u64) -> Option<f64> {
        let s = self.joints.get(j)?;
        let newest = s.reference?;
        let reach = u64::from(self.cfg.reanchor_after.max(1));
        if k < newest.k || k - newest.k > reach {
            return None;
        }
        let oldest = s
            .positions
            .iter()
            .filter(|(pk, _)| *pk != u64::MAX && *pk < newest.k && newest.k - *pk < 8 + reach)
            .min_by_key(|(pk, _)| *pk)
            .filter(|(pk, _)| newest.k - *pk >= MIN_RATE_SPAN)?;
        let dt = (newest.k - oldest.0) as f64 * self.cfg.period_s;
        let lim = self.cfg.joints.get(j)?;
        Some(((newest.position - oldest.1) / dt).clamp(-lim.max_velocity, lim.max_velocity))
    }

    /// Ends cycle `k`: updates every drive's implausible flag (`reject_limit` rejections
    /// within the last `reject_window` cycles). Returns the flags.
    pub fn end_cycle(&mut self, k: u64) -> [bool; N_JOINTS] {
        let n = (self.cfg.reject_limit as usize).clamp(1, MAX_REJECT_LIMIT);
        let window = u64::from(self.cfg.reject_window.max(1));
        let mut flags = [false; N_JOINTS];
        for (s, f) in self.joints.iter_mut().zip(flags.iter_mut()) {
            // The oldest of the last n rejections is at `head` once the ring is full.
            let oldest = s.recent.get(s.head).copied().unwrap_or(0);
            let now = s.filled >= n && k.saturating_sub(oldest) < window;
            if now && !s.implausible {
                s.counts.implausible_entries += 1;
            }
            s.implausible = now;
            *f = now;
        }
        flags
    }

    /// Drive `j` is implausible (as of the last [`Self::end_cycle`]).
    pub fn implausible(&self, j: usize) -> bool {
        self.joints.get(j).is_some_and(|s| s.implausible)
    }

    /// Drive `j`'s rejections since start.
    pub fn counts(&self, j: usize) -> ReplyCounts {
        self.joints.get(j).map(|s| s.counts).unwrap_or_default()
    }

    /// Every drive's rejections since start.
    pub fn total(&self) -> u64 {
        self.joints.iter().map(|s| s.counts.total()).sum()
    }
}
