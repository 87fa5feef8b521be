//! Packing a force result into the `force` sample: a failed step publishes zeros with
//! `valid = 0`, never the numbers of a rejected input.

use stance_model::Coords;
use stance_msgs::{Force, ForceSource, Header, N_DOF};

/// The `force` sample for cycle `header.seq`. `force` is the estimate (or `None` while
/// warming up / on a rejected input); `estimate_seq` the cycle it refers to (k−1 for the
/// residual method, k for the sensed one); `window` the N averaged (1 for sensed).
pub fn force_sample(
    header: Header,
    estimate_seq: u64,
    force: Option<&Coords<N_DOF>>,
    window: u32,
    source: ForceSource,
) -> Force {
    let mut out = Force {
        header,
        estimate_seq,
        window,
        source: source.to_raw(),
        ..Force::default()
    };
    if let Some(f) = force.filter(|f| f.iter().all(|v| v.is_finite())) {
        for (o, v) in out.joint_force.iter_mut().zip(f.iter()) {
            *o = *v;
        }
        out.valid = 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use stance_msgs::Role;

    #[test]
    fn invalid_or_non_finite_force_is_zero_and_flagged() {
        let h = Header::new(7, 7_000, Role::ForceEst);
        let f = Coords::<N_DOF>::from([1.0, 2.0, 3.0, 4.0, 5.0]);
        let s = force_sample(h, 6, Some(&f), 10, ForceSource::Estimated);
        assert_eq!(
            (s.valid, s.joint_force, s.window, s.estimate_seq),
            (1, [1.0, 2.0, 3.0, 4.0, 5.0], 10, 6)
        );
        assert_eq!(s.source(), Some(ForceSource::Estimated));
        let mut bad = f;
        bad[2] = f64::NAN;
        let s = force_sample(h, 6, Some(&bad), 10, ForceSource::Estimated);
        assert_eq!((s.valid, s.joint_force), (0, [0.0; N_DOF]));
        assert_eq!(force_sample(h, 6, None, 1, ForceSource::Sensed).valid, 0);
    }
}
