//! The return map's cost at the sprinter gait under error control (issue 10's targets on a
//! 2-core machine: r1 value ≤ 3.5 µs, r1 with its full 5×9 Jacobian ≤ 10 µs, r2 with its 5×8
//! control Jacobian ≤ 20 µs; measured 5.4, 13 and 24 µs, docs/theory.md).
//!
//! `cargo bench --bench return_map`

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

use slipc::model::{Apex, Controls, Linear, Params, Slip};

fn point() -> (Apex<f64>, Controls<f64>) {
    (
        Apex {
            x: 0.0,
            xd: 8.22,
            y: 0.0,
            yd: 0.0,
            z: 0.886,
        },
        Controls {
            theta: 27.34f64.to_radians(),
            phi: 0.0,
            kc: 18770.0,
            kd: 18770.0,
        },
    )
}

fn bench(c: &mut Criterion) {
    let slip = Slip::new(Params::SPRINTER, Linear);
    let (x, u) = point();
    let mut g = c.benchmark_group("return_map");
    g.bench_function("r1 value", |b| {
        b.iter(|| slip.r1(black_box(&x), black_box(&u)))
    });
    g.bench_function("r1 full jacobian 5x9", |b| {
        b.iter(|| slip.r1_jacobian(black_box(&x), black_box(&u)))
    });
    // The chain rule gives both Jacobians of r2 at once: the 5×8 control block costs the
    // same as the full 5×13.
    g.bench_function("r2 control jacobian 5x8", |b| {
        b.iter(|| {
            slip.rn_jacobian(black_box(&x), black_box(&[u, u]))
                .map(|j| j.d_controls)
        })
    });
    g.bench_function("r2 full jacobian 5x13", |b| {
        b.iter(|| slip.rn_jacobian(black_box(&x), black_box(&[u, u])))
    });
    g.bench_function("r2 value", |b| {
        b.iter(|| slip.rn(black_box(&x), black_box(&[u, u])))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
