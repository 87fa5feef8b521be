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
    /// Sleep until shortly before the input is due, spin briefly, then block. The input of
    /// every stage arrives at nearly the same offset after the cycle's start `origin_ns`: the
    /// subscriber learns it (a low percentile of recent `publish_ns − origin_ns`,
    /// [`crate::ArrivalSchedule`]) and, while nothing has arrived, blocks on the event service
    /// until `origin + period + offset − margin_ns` (so an early input still wakes it, at the
    /// cost of `event`), spins until `margin_ns + spin_ns` later, then blocks until the
    /// deadline (a fallback, counted). Before anything is learned, and when the due time is
    /// not within the next period (lockstep, a stopped publisher), it waits like `event`.
    Scheduled {
        /// The cycle period the inputs follow (ns): the run's `[loop] period_us`.
        period_ns: u64,
        /// How long before the learned arrival the wait stops sleeping (ns): covers the timer's
        /// wake-up latency.
        margin_ns: u64,
        /// How long past the learned arrival it keeps spinning before it blocks (ns).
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

    /// The strategy for an input without a cycle origin ([`stance_msgs::Sample::CYCLE_ORIGIN`]
    /// false: CAN frames), so there is no arrival to learn: `scheduled` waits like `event`,
    /// the others are unchanged. Applied by [`crate::Ipc::subscriber_on`].
    pub const fn for_unclocked_input(self) -> Self {
        match self {
            WaitStrategy::Scheduled { .. } => WaitStrategy::Event,
            other => other,
        }
    }

    /// Short name as used in configuration files.
    pub const fn name(self) -> &'static str {
        match self {
            WaitStrategy::Event => "event",
            WaitStrategy::Spin => "spin",
            WaitStrategy::Hybrid { .. } => "hybrid",
            WaitStrategy::Scheduled { .. } => "scheduled",
        }
    }
}
