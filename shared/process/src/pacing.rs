//! How a cycle owner paces its cycle: by the period (hardware, or the emulated devices in real
//! time), or in lockstep with the simulator (`sim.clock = "lockstep"`), where each cycle waits
//! for every reply and the command instead of a deadline, so that a run is the same every time.
//! Decided once from `[loop]` and `[sim]`.

use stance_config::{LoopConfig, SimClock, SimConfig, SimDevices};

/// The pacing of one run's cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CyclePacing {
    /// Lockstep with the simulator: no period, no deadline.
    pub lockstep: bool,
    /// Replies wait this long after t_k (ns).
    pub reply_window_ns: u64,
    /// The command waits this long after t_k (ns): the deadline, or in lockstep the time-out
    /// after which a dead controller no longer hangs the chain.
    pub command_wait_ns: u64,
    /// `sim.stop_after_s` in cycles: the cycle owner ends the run.
    pub stop_after: Option<u64>,
    /// The devices are the simulator's (`sim.devices = "can"`): cycle k measures simulated
    /// time k · period, which `sensors/raw` carries as its measurement stamp (the plant steps
    /// one period per cycle, whatever the wall clock did; in lockstep the wall clock says
    /// nothing about the physics).
    pub period_ns: Option<u64>,
}

impl CyclePacing {
    /// The pacing of a run with `[loop]` `lp`, its `[sim]` section if any, and a reply window
    /// (ns; 0 for an owner without replies).
    pub fn of(sim: Option<&SimConfig>, lp: &LoopConfig, reply_window_ns: u64) -> Self {
        let lockstep = sim.is_some_and(|s| s.clock == SimClock::Lockstep);
        Self {
            lockstep,
            reply_window_ns,
            command_wait_ns: if lockstep {
                SimClock::LOCKSTEP_TIMEOUT_NS
            } else {
                lp.deadline_ns
            },
            stop_after: sim
                .and_then(|s| s.stop_after_s)
                .map(|s| (s * 1e9 / lp.period_ns as f64).ceil() as u64),
            period_ns: sim
                .is_some_and(|s| s.devices == SimDevices::Can)
                .then_some(lp.period_ns),
        }
    }

    /// How long a cycle collects replies: the window, or in lockstep until all are in (also
    /// in cycle 0: the start-up's zero torques are owed their replies).
    pub fn reply_wait_ns(&self) -> u64 {
        if self.lockstep {
            SimClock::LOCKSTEP_TIMEOUT_NS
        } else {
            self.reply_window_ns
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use stance_config::MissPolicy;

    fn loop_1khz() -> LoopConfig {
        LoopConfig {
            period_ns: 1_000_000,
            deadline_ns: 800_000,
            miss_policy: MissPolicy::Hold,
            hold_cycles: 3,
            rearm_cycles: 10,
        }
    }

    fn sim(clock: SimClock, devices: SimDevices, stop: Option<f64>) -> SimConfig {
        SimConfig {
            clock,
            devices,
            stop_after_s: stop,
            ..SimConfig::default()
        }
    }

    #[test]
    fn hardware_is_paced_by_the_deadline_and_never_stops_by_itself() {
        let lp = loop_1khz();
        let p = CyclePacing::of(None, &lp, 300_000);
        assert!(!p.lockstep);
        assert_eq!(p.command_wait_ns, 800_000);
        assert_eq!(p.reply_wait_ns(), 300_000);
        assert_eq!(p.stop_after, None);
        assert_eq!(p.period_ns, None);
    }

    #[test]
    fn lockstep_waits_the_time_out_and_stops_after_whole_cycles() {
        let lp = loop_1khz();
        let s = sim(SimClock::Lockstep, SimDevices::Can, Some(2.0005));
        let p = CyclePacing::of(Some(&s), &lp, 300_000);
        assert!(p.lockstep);
        assert_eq!(p.command_wait_ns, SimClock::LOCKSTEP_TIMEOUT_NS);
        assert_eq!(p.reply_wait_ns(), SimClock::LOCKSTEP_TIMEOUT_NS);
        // 2.0005 s at 1 kHz, rounded up to a whole cycle.
        assert_eq!(p.stop_after, Some(2001));
        assert_eq!(p.period_ns, Some(1_000_000));
    }

    #[test]
    fn the_direct_simulation_in_real_time_keeps_the_deadline_and_has_no_device_stamp() {
        let lp = loop_1khz();
        let s = sim(SimClock::Realtime, SimDevices::Direct, None);
        let p = CyclePacing::of(Some(&s), &lp, 0);
        assert!(!p.lockstep);
        assert_eq!(p.command_wait_ns, 800_000);
        assert_eq!(p.period_ns, None);
    }
}
