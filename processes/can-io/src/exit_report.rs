//! can-io's exit lines: what the cycle counted, per drive what was not believed, and what
//! the reporters could not say in time.

use stance_can_io::cycle::{CanCycle, JOINT_NAMES};
use stance_canbus::bus::Bus;

/// Logs the run's counters after `k` cycles. `transitions` is (logged, not logged).
pub fn log<B: Bus>(
    cycle: &CanCycle<B>,
    k: u64,
    overruns: u64,
    (logged, unlogged): (u64, u64),
    readers_given_up: u64,
) {
    let n = cycle.counters();
    tracing::info!(
        "can-io: {k} cycles ({overruns} overruns), {} safe entries, {} transitions, {} rejected, {} limited (clamped or cut at a range end), {} error frames, {} receive errors, {} unknown ids, {} malformed, {} missing replies, {} readings not believed ({} checked over a measured span off the nominal one), {} sensor values out of range",
        cycle.authority().counters().safe_entries,
        cycle.authority().counters().transitions,
        cycle.authority().counters().rejected,
        cycle.authority().counters().limited,
        n.error_frames,
        n.receive_errors,
        n.unknown_ids,
        n.malformed,
        n.missing_replies,
        n.rejected_replies,
        cycle.checker().retimed(),
        n.sensor_out_of_range
    );
    for (j, name) in JOINT_NAMES.iter().enumerate() {
        let r = cycle.checker().counts(j);
        if r.total() > 0 {
            tracing::warn!(
                "can-io: {name} drive: {} readings not believed ({}); {} times implausible (safe mode)",
                r.total(),
                r.reasons(),
                r.implausible_entries
            );
        }
    }
    if unlogged > 0 {
        tracing::warn!("can-io: {logged} transitions logged, {unlogged} not (report queue full)");
    }
    if readers_given_up > 0 {
        tracing::warn!(
            "can-io: {readers_given_up} reader(s) (logger, launcher) stopped acknowledging in lockstep and were no longer waited for"
        );
    }
}
