//! Reference evaluation of 2 outputs with derivatives plus the phase variable.

use criterion::{Criterion, criterion_group, criterion_main};
use stance_gait::{Bezier, BuildOptions, DesiredOutput, build_from_gait_csv};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let csv = include_str!("../../../config/gait/winter_gait_angles.csv");
    let (r, _) = build_from_gait_csv(csv, &BuildOptions::default()).unwrap();
    let q = [0.0, 0.9, 0.1, 0.3, 0.05];
    let qd = [1.0, 0.0, -1.2, 0.8, 0.3];
    let mut out = [DesiredOutput::default(); 2];
    c.bench_function("stance reference: phase + 2 outputs (degree 7)", |b| {
        b.iter(|| {
            let p = r.stance.evaluate(black_box(&q), black_box(&qd), &mut out);
            black_box((p, out))
        })
    });
    c.bench_function("swing reference: phase + 2 outputs (degree 7)", |b| {
        b.iter(|| {
            let p = r.swing.evaluate(black_box(&q), black_box(&qd), &mut out);
            black_box((p, out))
        })
    });
    let curve = Bezier::new(&[0.1, -0.3, 0.7, 0.2, 0.9, -0.4, 0.3, 0.5]).unwrap();
    c.bench_function("bezier eval degree 7 (value, d1, d2)", |b| {
        b.iter(|| black_box(curve.eval(black_box(0.37))))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
