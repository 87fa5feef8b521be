//! The cycle owner's rule for commands: apply a fresh one, bridge a short gap by holding the
//! last one for at most M cycles, then safe mode; leave safe mode only after a fresh stream
//! of R cycles. Pure and allocation-free: the same code decides in the simulator and in
//! `can-io`.

/// What the cycle owner applies this cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GateDecision<T> {
    /// The fresh command of this cycle.
    Apply(T),
    /// The last fresh command, held (the command of this cycle is late or missing).
    Hold(T),
    /// Safe mode: apply the safe command, not a controller's.
    Safe,
}

/// Deadline-miss policy state.
#[derive(Debug, Clone, Copy)]
pub struct CommandGate<T: Copy> {
    hold_cycles: u32,
    rearm_cycles: u32,
    last: Option<T>,
    missed_in_row: u32,
    fresh_in_row: u32,
    safe: bool,
    misses: u64,
    safe_entries: u64,
}

impl<T: Copy> CommandGate<T> {
    /// Holds for at most `hold_cycles` (M; 0 = safe at the first miss) and re-arms after
    /// `rearm_cycles` consecutive fresh commands (at least 1). Starts in safe mode: nothing is
    /// applied before a command stream exists.
    pub fn new(hold_cycles: u32, rearm_cycles: u32) -> Self {
        Self {
            hold_cycles,
            rearm_cycles: rearm_cycles.max(1),
            last: None,
            missed_in_row: 0,
            fresh_in_row: 0,
            safe: true,
            misses: 0,
            safe_entries: 0,
        }
    }

    /// Decides for one cycle, given this cycle's command if it arrived in time.
    pub fn on_cycle(&mut self, fresh: Option<T>) -> GateDecision<T> {
        match fresh {
            Some(cmd) => {
                self.missed_in_row = 0;
                self.last = Some(cmd);
                if self.safe {
                    self.fresh_in_row += 1;
                    if self.fresh_in_row < self.rearm_cycles {
                        return GateDecision::Safe;
                    }
                    self.safe = false;
                }
                GateDecision::Apply(cmd)
            }
            None => {
                self.misses += 1;
                self.fresh_in_row = 0;
                if self.safe {
                    return GateDecision::Safe;
                }
                self.missed_in_row += 1;
                match self.last {
                    Some(last) if self.missed_in_row <= self.hold_cycles => {
                        GateDecision::Hold(last)
                    }
                    _ => {
                        self.safe = true;
                        self.safe_entries += 1;
                        GateDecision::Safe
                    }
                }
            }
        }
    }

    /// Forces safe mode now (a fault); counts as an entry if it was not already safe.
    pub fn force_safe(&mut self) {
        if !self.safe {
            self.safe = true;
            self.safe_entries += 1;
        }
        self.fresh_in_row = 0;
    }

    /// Whether the gate is in safe mode.
    pub const fn is_safe(&self) -> bool {
        self.safe
    }

    /// Cycles without a fresh command (while armed or safe).
    pub const fn misses(&self) -> u64 {
        self.misses
    }

    /// Entries into safe mode (the initial safe state does not count).
    pub const fn safe_entries(&self) -> u64 {
        self.safe_entries
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use GateDecision::*;

    #[test]
    fn starts_safe_and_arms_after_the_rearm_stream() {
        let mut g = CommandGate::new(3, 2);
        assert_eq!(g.on_cycle(None), Safe);
        assert_eq!(g.on_cycle(Some(1)), Safe);
        assert_eq!(g.on_cycle(Some(2)), Apply(2));
        assert_eq!(g.safe_entries(), 0);
    }

    #[test]
    fn holds_at_most_m_cycles_then_safe_then_rearms() {
        let mut g = CommandGate::new(2, 3);
        for k in 0..3 {
            g.on_cycle(Some(k));
        }
        assert_eq!(g.on_cycle(Some(10)), Apply(10));
        assert_eq!(g.on_cycle(None), Hold(10));
        assert_eq!(g.on_cycle(None), Hold(10));
        assert_eq!(g.on_cycle(None), Safe);
        assert!(g.is_safe());
        assert_eq!(g.safe_entries(), 1);
        // A fresh command alone does not leave safe mode; an interrupted stream restarts the count.
        assert_eq!(g.on_cycle(Some(11)), Safe);
        assert_eq!(g.on_cycle(Some(12)), Safe);
        assert_eq!(g.on_cycle(None), Safe);
        assert_eq!(g.on_cycle(Some(13)), Safe);
        assert_eq!(g.on_cycle(Some(14)), Safe);
        assert_eq!(g.on_cycle(Some(15)), Apply(15));
        assert_eq!(g.misses(), 4);
    }

    #[test]
    fn a_gap_shorter_than_m_resumes_without_safe_mode() {
        let mut g = CommandGate::new(3, 1);
        g.on_cycle(Some(1));
        assert_eq!(g.on_cycle(None), Hold(1));
        assert_eq!(g.on_cycle(Some(2)), Apply(2));
        assert_eq!(g.on_cycle(None), Hold(2));
        assert_eq!(g.safe_entries(), 0);
    }

    #[test]
    fn zero_hold_is_safe_at_the_first_miss() {
        let mut g = CommandGate::new(0, 1);
        g.on_cycle(Some(1));
        assert_eq!(g.on_cycle(None), Safe);
        assert_eq!(g.safe_entries(), 1);
    }
}
