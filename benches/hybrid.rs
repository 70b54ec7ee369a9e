//! A declared model's cost against the built-in's at the sprinter gait (issue: models written
//! in the language, item 3: the declared SLIP's r1 value and its 5×9 Jacobian cost at most
//! twice the built-in's). Both at the default accuracy, from `specs/models/slip3d.slip`.
//!
//! `cargo bench --bench hybrid`

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

use slipc::model::{Accuracy, Apex, Controls, Linear, Params, Slip};

fn bench(c: &mut Criterion) {
    let text =
        std::fs::read_to_string("specs/models/slip3d.slip").expect("specs/models/slip3d.slip");
    let spec = slipc::check::check_source(&text).expect("it checks");
    let m = spec.hybrid("slip3d").expect("declared").clone();
    let x = m.reference_coords();
    let u = m.controls.clone();
    let slip = Slip::new(Params::SPRINTER, Linear);
    let (ax, au) = (
        Apex::from_array([x[0], x[1], x[2], x[3], x[4]]),
        Controls::from_array([u[0], u[1], u[2], u[3]]),
    );
    let acc = Accuracy::default();
    let mut g = c.benchmark_group("hybrid");
    g.bench_function("built-in r1 value", |b| {
        b.iter(|| slip.r1(black_box(&ax), black_box(&au)))
    });
    g.bench_function("declared r1 value", |b| {
        b.iter(|| m.step(black_box(&x), black_box(&u), &acc))
    });
    g.bench_function("built-in r1 jacobian 5x9", |b| {
        b.iter(|| slip.r1_jacobian(black_box(&ax), black_box(&au)))
    });
    g.bench_function("declared r1 jacobian 5x9", |b| {
        b.iter(|| m.jacobian(black_box(&x), black_box(&u), &acc))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
