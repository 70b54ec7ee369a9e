//! Robustness studies: the same numbers for a given seed whatever the thread count, and the
//! statistics they report.

use slipc::deadbeat::law::Perturbation;
use slipc::lower::TargetMap;
use slipc::sim::robust::{self, Noise, StudyConfig, Summary};
use slipc::sim::{Policy, Simulator};

fn simulator(name: &str, steps: usize) -> Simulator {
    let path = format!("{}/specs/{name}.slip", env!("CARGO_MANIFEST_DIR"));
    let source = std::fs::read_to_string(&path).expect("spec exists");
    let spec = slipc::check::check_source(&source).expect("spec checks");
    let map = TargetMap::lower(&spec, &spec.problems[0]).expect("problem lowers");
    Simulator::new(&map, steps).expect("simulator")
}

fn config(seed: u64) -> StudyConfig {
    StudyConfig {
        steps: 4,
        runs: 16,
        seed,
        noise: Noise::parse("y=0.004,xd=0.004,z=0.002").unwrap(),
        initial: Perturbation::default(),
        disturbances: Vec::new(),
        terrain: None,
    }
}

#[test]
fn a_seeded_study_gives_the_same_numbers_on_one_and_two_threads() {
    let sim = simulator("e2", 4);
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
    };
    for policy in [Policy::FirstStep, Policy::Schedule] {
        let one = pool(1).install(|| robust::study(&sim, &config(11), policy, &|| {}).unwrap());
        let two = pool(2).install(|| robust::study(&sim, &config(11), policy, &|| {}).unwrap());
        // Bit for bit, the per-run outcomes included.
        assert_eq!(one, two, "{policy:?}");
        assert_eq!(one.runs, 16);
        assert!(one.distance.is_some());
        let other = pool(2).install(|| robust::study(&sim, &config(12), policy, &|| {}).unwrap());
        assert_ne!(
            one.outcomes, other.outcomes,
            "another seed draws other numbers"
        );
    }
}

#[test]
fn each_run_draws_from_its_own_stream_whatever_the_order() {
    // The generator of a run depends on (seed, run index) only: not on the order runs are
    // scheduled in, nor on the policy (policies are compared on the same draws).
    let a: Vec<u64> = (0..3)
        .map(|r| rand::Rng::next_u64(&mut robust::rng(5, r)))
        .collect();
    let b: Vec<u64> = (0..3)
        .rev()
        .map(|r| rand::Rng::next_u64(&mut robust::rng(5, r)))
        .collect();
    assert_eq!(a, b.into_iter().rev().collect::<Vec<_>>());
    assert_ne!(a[0], a[1]);
}

#[test]
fn quantiles_are_nearest_rank() {
    let v: Vec<f64> = (1..=100).map(f64::from).collect();
    let s = Summary::of(&v).unwrap();
    assert_eq!((s.q50, s.q90, s.q99, s.max), (50.0, 90.0, 99.0, 100.0));
    assert!((s.mean - 50.5).abs() < 1e-12);
    assert_eq!(Summary::of(&[]), None);
    assert!(Noise::parse("-1").is_err() && Noise::parse("y=nan").is_err());
    assert_eq!(Noise::parse("0.01").unwrap().0, [0.01; 5]);
}
