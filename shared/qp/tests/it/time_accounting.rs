//! Clarabel's reported solve time, which is also what its `time_limit` is checked
//! against, must be the time of *this* solve. In clarabel 0.11.1 it silently includes the
//! set-up time and all earlier solves' post-processing unless reset (see `solver.rs`); a
//! solver updated in place for a few thousand cycles then hits any finite time limit at
//! iteration 0. This is checked without any timing threshold: the reported time of a
//! solve must lie inside the wall-clock window of that `solve()` call.

use crate::common;

use common::{Rng, id_clf_qp_structure, write_id_clf_qp_data};
use stance_qp::{DenseQp, QpProblem, QpSettings};
use std::time::Instant;

#[test]
fn reported_time_is_this_solves_own() {
    let settings = QpSettings::Tuned {
        max_iter: 50,
        time_limit_s: f64::INFINITY,
    };
    let mut rng = Rng::new(5);
    let mut p = QpProblem::new(&id_clf_qp_structure()).unwrap();
    write_id_clf_qp_data(&mut p, &mut rng);
    let mut qp = DenseQp::new(p, settings).unwrap();
    for k in 0..300 {
        write_id_clf_qp_data(qp.problem_mut(), &mut rng);
        let start = Instant::now();
        let r = qp.solve().unwrap();
        let wall = start.elapsed().as_secs_f64();
        assert!(r.status.is_usable(), "solve {k}: {r:?}");
        assert!(
            r.solve_time_s > 0.0 && r.solve_time_s <= wall,
            "solve {k}: {r:?}, wall {wall}"
        );
    }
}
