//! A deadbeat solve from the reference (issue target: median ≤ 1 ms for `y + 0.05 m` with
//! synergies E1), and the pieces it is made of; every solution at one apex of the Fig. 7 slice
//! (`solve --all`, issue 27 target: ≤ 0.3 s), with and without the reference apex's own search.
//!
//! `cargo bench --bench solve`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use slipc::deadbeat::law::{self, Perturbation};
use slipc::domain::solutions::{AllConfig, all_solutions, reference_sheets};
use slipc::lower::TargetMap;
use slipc::solve::ParametrisedMap;

fn e1() -> TargetMap {
    let source = include_str!("../specs/e1.slip");
    // The spec ships with the crate and is checked by the tests.
    let spec = slipc::check::check_source(source).expect("specs/e1.slip checks");
    TargetMap::lower(&spec, &spec.problems[0]).expect("specs/e1.slip lowers")
}

fn bench(c: &mut Criterion) {
    let map = e1();
    let config = law::config(&map);
    let x0 = Perturbation::parse("y=0.05")
        .unwrap_or_default()
        .apply(&map.reference_apexes[0]);
    let mut g = c.benchmark_group("solve");
    g.bench_function("e1 y+0.05 from the reference", |b| {
        b.iter(|| law::solve(black_box(&map), black_box(&x0), &config))
    });
    let p = map.parameters(&x0);
    let u = map.reference_unknowns.clone();
    g.bench_function("e1 target map with Jacobians (8x8, 8x10)", |b| {
        b.iter(|| map.linearise(black_box(&p), black_box(&u)))
    });
    g.bench_function("e1 target map residual", |b| {
        b.iter(|| map.residual(black_box(&p), black_box(&u)))
    });
    g.finish();

    let mut g = c.benchmark_group("solve --all");
    g.sample_size(10);
    let cfg = AllConfig::default();
    let far = Perturbation::parse("x=-1,y=-0.2")
        .unwrap_or_default()
        .apply(&map.reference_apexes[0]);
    g.bench_function("e1 x-1 y-0.2, the reference's search included", |b| {
        b.iter(|| {
            let reference = reference_sheets(black_box(&map));
            all_solutions(&map, black_box(&far), &reference, &[], &cfg)
        })
    });
    let reference = reference_sheets(&map);
    g.bench_function("e1 x-1 y-0.2, the reference's solutions given", |b| {
        b.iter(|| all_solutions(black_box(&map), black_box(&far), &reference, &[], &cfg))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
