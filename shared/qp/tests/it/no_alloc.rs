//! Per-cycle writes and in-place solves, counted by a global allocator that wraps the
//! system allocator and counts allocations made on this thread while armed.
//!
//! Measured finding (clarabel 0.11.1): the writers and Clarabel's `update_*` functions
//! allocate nothing, but every `solve()` makes exactly one heap allocation (~400 bytes,
//! freed again in the next solve) inside Clarabel's own timers: `Info::reset` calls
//! `Timers::reset_timer("solve")`, which clears the "solve" sub-timer map and so drops the
//! nested "IP iteration" map; the first nested `timeit!` of the next solve re-creates it
//! (`src/timers/timers.rs`, `SubTimersMap::start_subtimer`). It cannot be switched off
//! from the settings. The test pins that number so any further allocation fails it.

use crate::common;

use common::{Rng, id_clf_qp_structure, write_id_clf_qp_data};
use stance_qp::{DenseQp, QpProblem, QpSettings};

use stance_testkit::allocations_in;

/// Allocations per solve made by Clarabel's internal timers (see the module docs).
const CLARABEL_TIMER_ALLOCS_PER_SOLVE: u64 = 1;

#[test]
fn writes_and_solves_do_not_allocate_after_warm_up() {
    assert!(allocations_in(|| drop(std::hint::black_box(vec![1u8; 64]))) > 0);
    for settings in [
        common::TUNED_NO_TIME_LIMIT,
        QpSettings::tuned(),
        QpSettings::ClarabelDefaults,
    ] {
        let mut p = QpProblem::new(&id_clf_qp_structure()).unwrap();
        let mut rng = Rng::new(7);
        write_id_clf_qp_data(&mut p, &mut rng);
        let mut qp = DenseQp::new(p, settings).unwrap();
        for _ in 0..3 {
            write_id_clf_qp_data(qp.problem_mut(), &mut rng);
            qp.solve().unwrap();
        }
        // Data sets made outside the counted section (the fixture itself allocates).
        let mut sets = Vec::new();
        for _ in 0..50 {
            let mut d = QpProblem::new(&id_clf_qp_structure()).unwrap();
            write_id_clf_qp_data(&mut d, &mut rng);
            sets.push(d);
        }
        let mut write_allocs = 0;
        let mut solve_allocs = 0;
        let mut iterations = 0;
        for d in &sets {
            write_allocs += allocations_in(|| {
                let pr = qp.problem_mut();
                pr.fill_p(|i, j| d.p(i, j).unwrap_or(0.0)).unwrap();
                for i in 0..pr.n() {
                    let _ = pr.set_q(i, 0.1 * i as f64);
                }
            });
            write_allocs += allocations_in(|| qp.problem_mut().copy_values_from(d).unwrap());
            solve_allocs += allocations_in(|| {
                let r = qp.solve().unwrap();
                iterations += r.iterations;
            });
        }
        eprintln!(
            "{}: allocations in 50 cycles: writes {write_allocs}, solves {solve_allocs} \
             ({iterations} IP iterations)",
            settings.name()
        );
        assert_eq!(write_allocs, 0, "writers allocated");
        assert!(
            solve_allocs <= CLARABEL_TIMER_ALLOCS_PER_SOLVE * sets.len() as u64,
            "in-place update + solve allocated {solve_allocs} times in {} solves",
            sets.len()
        );
    }
}
