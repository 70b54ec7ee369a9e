//! The closed loop's cost: one E1 step under the first-step policy (a full continuation solve
//! of the two-step law plus one recorded step), a four-step run, and a small seeded
//! robustness study on the current rayon pool.
//!
//! `cargo bench --bench simulate`

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

use slipc::deadbeat::law::Perturbation;
use slipc::lower::TargetMap;
use slipc::sim::robust::{self, Noise, StudyConfig};
use slipc::sim::{Policy, RunConfig, Simulator};

fn simulator(steps: usize) -> Simulator {
    let path = format!("{}/specs/e1.slip", env!("CARGO_MANIFEST_DIR"));
    let source = std::fs::read_to_string(path).expect("spec exists");
    let spec = slipc::check::check_source(&source).expect("spec checks");
    let map = TargetMap::lower(&spec, &spec.problems[0]).expect("problem lowers");
    Simulator::new(&map, steps).expect("simulator")
}

fn bench(c: &mut Criterion) {
    let sim = simulator(4);
    let mut g = c.benchmark_group("simulate");
    g.sample_size(20);
    for (name, steps) in [("e1 first-step, 1 step", 1), ("e1 first-step, 4 steps", 4)] {
        let config = RunConfig {
            steps,
            policy: Policy::FirstStep,
            initial: Perturbation([0.0, -0.01, 0.02, 0.0, 0.0]),
            disturbances: vec![],
        };
        g.bench_function(name, |b| b.iter(|| sim.run(black_box(&config))));
    }
    let study = StudyConfig {
        steps: 4,
        runs: 16,
        seed: 1,
        noise: Noise([0.0, 0.005, 0.005, 0.0, 0.001]),
        initial: Perturbation::default(),
        disturbances: vec![],
        terrain: None,
    };
    g.bench_function("e1 study, 16 runs x 4 steps", |b| {
        b.iter(|| robust::study(&sim, black_box(&study), Policy::FirstStep, &|| {}))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
