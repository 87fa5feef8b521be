//! The ID-CLF-QP-sized QP (12 variables: 5 q̈, 2 u, 4 λ, 1 ζ; 5 equality rows; 1 CLF
//! row, 4 torque-bound rows, 1 ζ ≥ 0 row), updated in place and solved, with the tuned
//! settings beside Clarabel's defaults in one run. Data sets are generated outside the
//! timed closure; each iteration writes one of them into the solver and solves.

#![allow(missing_docs)]

#[path = "../tests/it/common/mod.rs"]
mod common;

use common::{Rng, id_clf_qp_structure, write_id_clf_qp_data};
use criterion::{Criterion, criterion_group, criterion_main};
use stance_qp::{DenseQp, QpProblem, QpSettings};

fn bench(c: &mut Criterion) {
    let structure = id_clf_qp_structure();
    let mut rng = Rng::new(42);
    let sets: Vec<QpProblem> = (0..256)
        .map(|_| {
            let mut p = QpProblem::new(&structure).unwrap();
            write_id_clf_qp_data(&mut p, &mut rng);
            p
        })
        .collect();
    let mut group = c.benchmark_group("id_clf_qp_12x11");
    for settings in [QpSettings::tuned(), QpSettings::ClarabelDefaults] {
        let mut qp = DenseQp::new(sets[0].clone(), settings).unwrap();
        let mut k = 0;
        let (mut iters, mut solves, mut unusable, mut t_sum) = (0u64, 0u64, 0u64, 0.0f64);
        group.bench_function(settings.name(), |b| {
            b.iter(|| {
                let d = &sets[k % sets.len()];
                k += 1;
                qp.problem_mut().copy_values_from(d).unwrap();
                let r = qp.solve().unwrap();
                iters += u64::from(r.iterations);
                solves += 1;
                t_sum += r.solve_time_s;
                unusable += u64::from(!r.status.is_usable());
                std::hint::black_box(qp.solution()[0])
            })
        });
        eprintln!(
            "{}: {solves} solves, mean {:.2} IP iterations, mean Clarabel-reported solve \
             time {:.2} µs, {unusable} not usable",
            settings.name(),
            iters as f64 / solves.max(1) as f64,
            1e6 * t_sum / solves.max(1) as f64
        );
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
