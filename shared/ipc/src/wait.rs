//! How a subscriber waits for its next sample.

/// Wait strategy, chosen per process in the run configuration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaitStrategy {
    /// Block on the topic's event service until the publisher notifies. Lowest CPU use;
    /// wake-up latency of the kernel scheduler.
    Event,
    /// Busy-poll the subscriber. Lowest latency; one CPU at 100 %.
    Spin,
    /// Spin for up to `spin_ns` after the wait starts, then block on the event service.
    Hybrid {
        /// Spin window (ns).
        spin_ns: u64,
    },
}

impl WaitStrategy {
    /// Whether the strategy busy-polls at all (relevant for RT throttling).
    pub const fn spins(self) -> bool {
        !matches!(self, WaitStrategy::Event)
    }

    /// Whether the strategy needs a listener on the event service.
    pub const fn blocks(self) -> bool {
        !matches!(self, WaitStrategy::Spin)
    }

    /// Short name as used in configuration files.
    pub const fn name(self) -> &'static str {
        match self {
            WaitStrategy::Event => "event",
            WaitStrategy::Spin => "spin",
            WaitStrategy::Hybrid { .. } => "hybrid",
        }
    }
}
