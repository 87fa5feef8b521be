//! `ForceStage` per cycle (commands and truths in, step) allocates nothing, in every mode
//! and on corrupted input (counting global allocator on this thread).

use crate::common;

use common::*;
use stance_msgs::ForceSource;
use stance_testkit::allocations_in;

#[test]
fn a_force_step_allocates_nothing() {
    // The counter works: set-up allocates.
    assert!(allocations_in(|| drop(stage(ForceSource::Estimated, true))) > 0);
    for source in [
        ForceSource::Estimated,
        ForceSource::Sensed,
        ForceSource::Exact,
    ] {
        let mut s = stage(source, true);
        let mut acc = 0.0;
        let n = allocations_in(|| {
            for k in 0..1000u64 {
                // 500..503 repeat cycle 1: a restarted cycle owner (fresh start).
                let mut st = state(if (500..503).contains(&k) { 1 } else { k });
                if k % 37 == 0 {
                    st.qd[1] = f64::NAN;
                }
                if k % 41 != 0 {
                    s.on_command(&command(k.saturating_sub(1), [1.0, -1.0]));
                }
                s.on_truth(&truth(k.saturating_sub(1)));
                let f = s.step(&st, k);
                acc += f.joint_force[1] + f.truth[0];
            }
        });
        assert_eq!(n, 0, "{source}: {n} allocations");
        assert!(acc.is_finite());
        assert!(s.counters().valid > 500, "{source}: {:?}", s.counters());
        assert_eq!(s.counters().restarts, 1, "{source}");
    }
}
