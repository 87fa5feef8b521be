//! The latency figures' data: per stage, the time from a cycle's origin to each sample's
//! publication, matched by `seq`, and the histogram and quantiles drawn from it.

use std::collections::HashMap;

use stance_msgs::Header;

use super::Window;

/// The name of the last latency stage, the cycle's origin to the command's publication
/// (drawn side by side for several recordings).
pub const END_TO_END_STAGE: &str = "origin → command published";

/// One latency stage: its name and one value per cycle (µs).
#[derive(Debug, Clone, PartialEq)]
pub struct Stage {
    /// What it measures.
    pub name: &'static str,
    /// Latencies (µs).
    pub us: Vec<f64>,
}

/// The header times of one run's pipeline, per topic (each in publish order).
#[derive(Debug, Clone, Copy, Default)]
pub struct Pipeline<'a> {
    /// `sensors/raw` headers.
    pub sensors: &'a [Header],
    /// `state` headers.
    pub state: &'a [Header],
    /// `force` headers.
    pub force: &'a [Header],
    /// `command` headers.
    pub command: &'a [Header],
}

/// Per-stage latencies from the header times of the same cycle (`seq`) on consecutive
/// topics, and origin → command published (command published − the cycle's `sensors/raw`
/// origin; the run summary's end-to-end latency is the later time the cycle owner took it),
/// all in µs. A stage is measured on the cycles both its topics hold (the first
/// sample of a seq on a topic counts), inside `w` by the later sample's stamp; a stage with
/// a topic absent from the recording is left out. Negative differences (a sample published
/// before its input: impossible on one clock) are left out too.
pub fn latency(p: Pipeline<'_>, w: Window) -> Vec<Stage> {
    let by_seq = |hs: &[Header]| {
        let mut m: HashMap<u64, Header> = HashMap::with_capacity(hs.len());
        for h in hs {
            m.entry(h.seq).or_insert(*h);
        }
        m
    };
    let sensors = by_seq(p.sensors);
    let state = by_seq(p.state);
    let force = by_seq(p.force);
    // (name, the earlier topic by seq and which of its times, the later topic)
    type Time = fn(&Header) -> u64;
    type StageInput<'a> = (&'static str, &'a HashMap<u64, Header>, Time, &'a [Header]);
    let publish: Time = |h| h.publish_ns;
    let origin: Time = |h| h.origin_ns;
    let stages: [StageInput<'_>; 5] = [
        (
            "cycle owner: origin → sensors/raw",
            &sensors,
            origin,
            p.sensors,
        ),
        ("fusion: sensors/raw → state", &sensors, publish, p.state),
        ("force-est: state → force", &state, publish, p.force),
        ("controller: force → command", &force, publish, p.command),
        // Not the run summary's end-to-end latency, which is when the cycle owner *took* the
        // command (its own clock, in its health): this is when the controller published it.
        ("origin → command published", &sensors, origin, p.command),
    ];
    let mut out = Vec::new();
    for (name, from, time, later) in stages {
        if from.is_empty() || later.is_empty() {
            continue;
        }
        let mut seen = std::collections::HashSet::with_capacity(later.len());
        let us: Vec<f64> = later
            .iter()
            .filter(|h| seen.insert(h.seq) && w.time(h.stamp_ns).is_some())
            .filter_map(|h| {
                let t0 = time(from.get(&h.seq)?);
                h.publish_ns.checked_sub(t0).map(|d| d as f64 * 1e-3)
            })
            .collect();
        out.push(Stage { name, us });
    }
    out
}

/// Equal-width histogram of `values` over [lo, hi): the count of each of `bins` bins, and
/// how many values fell outside (non-finite ones included).
pub fn histogram(values: &[f64], lo: f64, hi: f64, bins: usize) -> (Vec<u64>, u64) {
    let mut counts = vec![0u64; bins];
    let mut outside = 0;
    let width = (hi - lo) / bins as f64;
    for &v in values {
        if v.is_finite() && v >= lo && v < hi && width > 0.0 {
            let b = (((v - lo) / width) as usize).min(bins - 1);
            counts[b] += 1;
        } else {
            outside += 1;
        }
    }
    (counts, outside)
}

/// The `q`-quantile (0..1) of `values` by the nearest rank; `None` when empty.
pub fn quantile(values: &[f64], q: f64) -> Option<f64> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let rank = ((q.clamp(0.0, 1.0) * v.len() as f64).ceil() as usize).clamp(1, v.len());
    Some(v[rank - 1])
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    const ALL: Window = Window {
        t0_ns: 0,
        warmup_ns: 0,
        end_ns: u64::MAX,
    };

    fn header(seq: u64, origin: u64, publish: u64) -> Header {
        Header {
            seq,
            origin_ns: origin,
            publish_ns: publish,
            stamp_ns: seq * MS,
            ..Header::default()
        }
    }

    #[test]
    fn stage_and_end_to_end_latency_match_cycles_by_seq() {
        // Cycle k stamped at origin 1000k µs; sensors out 10 µs later, state 50 µs after
        // that, force 30 µs, command 200 µs (cycle 2 has no force, cycle 3 no command).
        let us = 1_000;
        let o = |k: u64| k * 1_000 * us;
        let sensors: Vec<_> = (0..4).map(|k| header(k, o(k), o(k) + 10 * us)).collect();
        let state: Vec<_> = (0..4).map(|k| header(k, o(k), o(k) + 60 * us)).collect();
        let force: Vec<_> = [0, 1, 3]
            .iter()
            .map(|&k| header(k, o(k), o(k) + 90 * us))
            .collect();
        // Commands arrive out of order and cycle 1's twice: the first one counts.
        let command = vec![
            header(1, o(1), o(1) + 290 * us),
            header(0, o(0), o(0) + 290 * us),
            header(1, o(1), o(1) + 999 * us),
            header(2, o(2), o(2) + 400 * us),
        ];
        let p = Pipeline {
            sensors: &sensors,
            state: &state,
            force: &force,
            command: &command,
        };
        let s = latency(p, ALL);
        let names: Vec<_> = s.iter().map(|s| s.name).collect();
        assert_eq!(names.len(), 5, "{names:?}");
        assert_eq!(s[0].us, vec![10.0; 4]);
        assert_eq!(s[1].us, vec![50.0; 4]);
        assert_eq!(s[2].us, vec![30.0; 3]);
        // command − force: cycles 1 and 0 (cycle 2 has no force).
        assert_eq!(s[3].us, vec![200.0, 200.0]);
        // e2e = command publish − sensors origin of the same seq: 290, 290, 400.
        assert_eq!(s[4].us, vec![290.0, 290.0, 400.0]);
        // Without a force topic its two stages are left out; e2e stays.
        let s = latency(Pipeline { force: &[], ..p }, ALL);
        let names: Vec<_> = s.iter().map(|s| s.name).collect();
        assert_eq!(names.len(), 3, "{names:?}");
        assert_eq!(s[2].us, vec![290.0, 290.0, 400.0]);
    }

    #[test]
    fn histogram_counts_each_bin_and_what_falls_outside() {
        let v = [0.0, 0.5, 0.99, 1.0, 2.5, 3.99, 4.0, -1.0, f64::NAN];
        let (c, out) = histogram(&v, 0.0, 4.0, 4);
        assert_eq!(c, vec![3, 1, 1, 1]);
        assert_eq!(out, 3);
    }

    #[test]
    fn quantile_is_the_nearest_rank() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(quantile(&v, 0.5), Some(50.0));
        assert_eq!(quantile(&v, 0.99), Some(99.0));
        assert_eq!(quantile(&v, 1.0), Some(100.0));
        assert_eq!(quantile(&v, 0.0), Some(1.0));
        assert_eq!(quantile(&[], 0.5), None);
    }
}
