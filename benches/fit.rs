//! `slipc fit` on 1000 and on 10,000 observed two-step maneuvers with three parameters
//! (specs/fit_e1_three.slip; issue target: ≤ 2 s on 2 cores for 1000), and one
//! observation's prediction with its implicit sensitivities, the unit the fit is made of.
//! The 100,000-row fit (the data limit) is a documented command in docs/fitting.md: at
//! ~16 s an iteration it does not fit criterion's ten samples.
//!
//! `cargo bench --bench fit` (rayon uses every core; `RAYON_NUM_THREADS=2` for the target's).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use slipc::fit::predict::predict;
use slipc::fit::report::{FitOptions, fit};
use slipc::fit::synth::{SynthSpec, all_controls, synthesize};
use slipc::lower::TargetMap;

fn three() -> TargetMap {
    let source = include_str!("../specs/fit_e1_three.slip");
    // The spec ships with the crate and is checked by the tests.
    let spec = slipc::check::check_source(source).expect("specs/fit_e1_three.slip checks");
    TargetMap::lower(&spec, &spec.problems[0]).expect("specs/fit_e1_three.slip lowers")
}

fn bench(c: &mut Criterion) {
    let map = three();
    let quantities = all_controls(2);
    let noise: Vec<f64> = quantities
        .iter()
        .map(|q| match q {
            slipc::fit::Quantity::Control { var: 0 | 1, .. } => 0.002,
            _ => 200.0,
        })
        .collect();
    let data = |count: usize| {
        synthesize(
            &map,
            &SynthSpec {
                count,
                params: vec![0.3, 0.1, 0.1],
                spread: [0.0, 0.03, 0.02, 0.03, 0.005],
                quantities: quantities.clone(),
                noise: noise.clone(),
                seed: 7,
            },
        )
        .expect("synthesized")
    };
    let obs = data(1000);
    let large = data(10_000);
    let mut g = c.benchmark_group("fit");
    g.sample_size(10);
    g.bench_function("1000 two-step maneuvers, 3 parameters, 3 starts", |b| {
        b.iter(|| fit(black_box(&map), black_box(&obs), &FitOptions::default()))
    });
    g.bench_function("10000 two-step maneuvers, 3 parameters, 3 starts", |b| {
        b.iter(|| fit(black_box(&map), black_box(&large), &FitOptions::default()))
    });
    let m = map.with_params(&[0.3, 0.1, 0.1]).expect("family holds");
    let x0 = slipc::model::Apex::from_array(obs.rows[0].x0);
    g.bench_function("one prediction with dU/da, from the reference", |b| {
        b.iter(|| predict(black_box(&m), black_box(&x0), &quantities, None))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
