//! Stance / swing from the contact load with hysteresis, confirmation and a minimum dwell.
//!
//! Swing → stance when the load exceeds `stance_on`, stance → swing when it falls below
//! `swing_off` (< `stance_on`), and neither before `min_dwell` has passed in the current
//! domain. A load that jumps across the whole band in one sample (from below `swing_off`
//! to above `stance_on`, or back) must stay there for `stance_confirm` / `swing_confirm`
//! before it counts; so must the first load after `Unknown` (start-up, or after invalid
//! contact sensing). Noise smaller than the band cannot make it chatter; larger noise can
//! switch it at most once per `min_dwell`. Invalid contact sensing holds the domain for
//! `invalid_hold` after the last valid load (no crossing is taken meanwhile), then makes it
//! `Unknown`; a load that returns inside the hold is judged against the last valid one, and
//! a crossing pending before the gap keeps its start. After a loss past the hold, the first
//! valid load within `min_dwell` resumes the domain the loss interrupted
//! (`DomainDetector::resume`): `Unknown` lasts no longer than the loss, and a crossing that
//! load makes is confirmed from it on, as a jump. A load later than that is confirmed
//! afresh, as from start-up.
//!
//! Why the confirmation: one sample of a loaded leg reading near zero (a dropped insole
//! frame decoded as zeros, a load cell glitch) would otherwise end stance, and the swing
//! law flexes the knee at its torque limit on a leg that carries the body; one spike in
//! swing would start the stance law, which extends the knee. A crossing the load takes
//! back before it is confirmed is counted (`DomainStep::flicker`), never acted on.
//! Why only for a jump: a real toe-off unloads the leg through the band, and there the
//! switch must not wait. In the simulated walk 1 ms of delay at every toe-off (the load
//! wavers around `swing_off` as the toe rolls off, and each return restarts the wait)
//! already made the foot scuff and land again (10 true heel strikes where the cadence
//! implies 8.3, rubber, exact-force ID-CLF-QP, 2026-12-24).

use stance_msgs::Domain;

use crate::config::DomainConfig;

/// Slack on the confirmation and dwell times (s): sample times are sums of floating-point
/// steps, and "4 ms after" must not become 5 cycles at 1 kHz by a rounding error.
const TIME_SLACK: f64 = 1e-9;

/// What a loss of contact sensing past the hold interrupted.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Lost {
    domain: Domain,
    since: f64,
    cycles: u32,
}

/// The detector's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DomainDetector {
    domain: Domain,
    since: f64,
    cycles: u32,
    /// The domain the load has pointed to without a break, since when (s), and whether it
    /// must stay there for its confirmation time (it jumped there, or came from `Unknown`).
    pending: Option<(Domain, f64, bool)>,
    /// The last valid load (N), `None` after an invalid one past the hold.
    last: Option<f64>,
    /// When the last valid load came (s).
    last_valid_t: f64,
    /// The domain a loss of contact sensing ended (past the hold), with its start and its
    /// cycles then: resumed if the load comes back soon.
    lost: Option<Lost>,
}

impl Default for DomainDetector {
    fn default() -> Self {
        Self {
            domain: Domain::Unknown,
            since: f64::NEG_INFINITY,
            cycles: 0,
            pending: None,
            last: None,
            last_valid_t: f64::NEG_INFINITY,
            lost: None,
        }
    }
}

/// What one step decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DomainStep {
    /// The domain now.
    pub domain: Domain,
    /// The domain changed in this step.
    pub switched: bool,
    /// Cycles spent in the current domain (1 on the cycle it was entered).
    pub cycles: u32,
    /// The load went back inside the band (or to the current domain) before a crossing
    /// was confirmed: a flicker, ignored.
    pub flicker: bool,
    /// The contact reading was invalid and the domain is held over (`invalid_hold`).
    pub held: bool,
}

impl DomainDetector {
    /// The current domain.
    pub fn domain(&self) -> Domain {
        self.domain
    }

    /// Advances with the contact load (N) at time `t` (s), or `None` if no valid contact
    /// reading exists (the domain is held until `invalid_hold` after the last valid load,
    /// then becomes `Unknown`; a load back within `min_dwell` resumes the domain).
    pub fn step(&mut self, cfg: &DomainConfig, load: Option<f64>, t: f64) -> DomainStep {
        let load = load.filter(|l| l.is_finite());
        if load.is_none()
            && self.domain != Domain::Unknown
            && t - self.last_valid_t <= cfg.invalid_hold + TIME_SLACK
        {
            // No news either way: nothing switches, a pending crossing keeps its start.
            self.cycles = self.cycles.saturating_add(1);
            return DomainStep {
                domain: self.domain,
                switched: false,
                cycles: self.cycles,
                flicker: false,
                held: true,
            };
        }
        if load.is_some() {
            self.last_valid_t = t;
        }
        self.resume(cfg, load, t);
        // Where the load points on its own, apart from the current domain.
        let pointed = match load {
            None => Some(Domain::Unknown),
            Some(l) if l > cfg.stance_on => Some(Domain::Stance),
            Some(l) if l < cfg.swing_off => Some(Domain::Swing),
            Some(_) => None,
        };
        let mut flicker = false;
        let next = match pointed {
            Some(Domain::Unknown) => {
                self.pending = None;
                Domain::Unknown
            }
            Some(d) if d != self.domain => {
                let (from, jumped) = match self.pending {
                    Some((p, from, jumped)) if p == d => (from, jumped),
                    _ => {
                        let jumped = match (self.last, d) {
                            _ if self.domain == Domain::Unknown => true,
                            (None, _) => true,
                            (Some(p), Domain::Swing) => p > cfg.stance_on,
                            (Some(p), _) => p < cfg.swing_off,
                        };
                        (t, jumped)
                    }
                };
                self.pending = Some((d, from, jumped));
                let confirm = match (jumped, d) {
                    (false, _) => 0.0,
                    (true, Domain::Stance) => cfg.stance_confirm,
                    (true, _) => cfg.swing_confirm,
                };
                let dwelt =
                    self.domain == Domain::Unknown || t - self.since >= cfg.min_dwell - TIME_SLACK;
                if t - from >= confirm - TIME_SLACK && dwelt {
                    d
                } else {
                    self.domain
                }
            }
            _ => {
                flicker = self.pending.take().is_some();
                self.domain
            }
        };
        self.last = load;
        let switched = next != self.domain;
        if switched && next == Domain::Unknown {
            self.lost = Some(Lost {
                domain: self.domain,
                since: self.since,
                cycles: self.cycles,
            });
        } else if switched {
            self.lost = None;
        }
        if switched {
            self.domain = next;
            self.since = t;
            self.cycles = 0;
            self.pending = None;
        }
        self.cycles = self.cycles.saturating_add(1);
        DomainStep {
            domain: self.domain,
            switched,
            cycles: self.cycles,
            flicker,
            held: false,
        }
    }

    /// After a loss past the hold: the domain the loss ended, taken back (its start and
    /// dwell kept, its cycles counted through the loss) when the first valid load comes
    /// within `min_dwell` of the loss. That load then goes on in the domain if it agrees,
    /// and a crossing it makes is a jump confirmed from this sample on, in that domain:
    /// whatever was pending before the loss is dropped, so a loss never shortens a
    /// confirmation (two zero samples of a loaded leg with a loss between them are not
    /// toe-off). Within `min_dwell` the detector takes at most one switch. Without this,
    /// the leg stayed `Unknown` (the controller's safe command) until the load was
    /// confirmed from the band, through a toe-off or a heel strike.
    fn resume(&mut self, cfg: &DomainConfig, load: Option<f64>, t: f64) {
        if load.is_none() || self.domain != Domain::Unknown {
            return;
        }
        let Some(lost) = self.lost.take() else {
            return;
        };
        if t - self.since > cfg.min_dwell + TIME_SLACK {
            return;
        }
        // `self.cycles` counted the loss's cycles; the step adds this one.
        self.cycles = lost.cycles.saturating_add(self.cycles);
        self.domain = lost.domain;
        self.since = lost.since;
        // Nothing the loss hid counts: a crossing pending before it, or one this load
        // makes, is a jump confirmed from this sample on (no time in the dark counts
        // towards it, no load before the loss makes it a passage through the band).
        self.pending = None;
        self.last = None;
    }
}
