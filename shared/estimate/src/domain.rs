//! Stance / swing from the contact load with hysteresis and a minimum dwell.
//!
//! Swing → stance when the load exceeds `stance_on`, stance → swing when it falls below
//! `swing_off` (< `stance_on`), and neither before `min_dwell` has passed in the current
//! domain. From `Unknown` (start-up or after invalid contact sensing) the first load
//! outside the band decides at once. Noise smaller than the band cannot make it chatter;
//! larger noise can switch it at most once per `min_dwell`.

use stance_msgs::Domain;

use crate::config::DomainConfig;

/// The detector's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DomainDetector {
    domain: Domain,
    since: f64,
    cycles: u32,
}

impl Default for DomainDetector {
    fn default() -> Self {
        Self {
            domain: Domain::Unknown,
            since: f64::NEG_INFINITY,
            cycles: 0,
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
}

impl DomainDetector {
    /// The current domain.
    pub fn domain(&self) -> Domain {
        self.domain
    }

    /// Advances with the contact load (N) at time `t` (s), or `None` if no valid contact
    /// reading exists (the domain becomes `Unknown`).
    pub fn step(&mut self, cfg: &DomainConfig, load: Option<f64>, t: f64) -> DomainStep {
        let next = match (load.filter(|l| l.is_finite()), self.domain) {
            (None, _) => Domain::Unknown,
            (Some(l), Domain::Unknown) if l > cfg.stance_on => Domain::Stance,
            (Some(l), Domain::Unknown) if l < cfg.swing_off => Domain::Swing,
            (Some(l), Domain::Swing) if l > cfg.stance_on && t - self.since >= cfg.min_dwell => {
                Domain::Stance
            }
            (Some(l), Domain::Stance) if l < cfg.swing_off && t - self.since >= cfg.min_dwell => {
                Domain::Swing
            }
            (Some(_), d) => d,
        };
        let switched = next != self.domain;
        if switched {
            self.domain = next;
            self.since = t;
            self.cycles = 0;
        }
        self.cycles = self.cycles.saturating_add(1);
        DomainStep {
            domain: self.domain,
            switched,
            cycles: self.cycles,
        }
    }
}
