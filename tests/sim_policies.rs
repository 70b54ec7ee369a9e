//! The closed-loop claims of §3.2–3.3 and Appendix C, computed through the whole pipeline
//! from the specs: iterating the first-step policy against following whole schedules.

use slipc::deadbeat::law::Perturbation;
use slipc::lower::TargetMap;
use slipc::sim::{Disturbance, Policy, Run, RunConfig, Simulator};

fn simulator(name: &str, steps: usize) -> Simulator {
    let path = format!("{}/specs/{name}.slip", env!("CARGO_MANIFEST_DIR"));
    let source = std::fs::read_to_string(&path).expect("spec exists");
    let spec = slipc::check::check_source(&source).expect("spec checks");
    let map = TargetMap::lower(&spec, &spec.problems[0]).expect("problem lowers");
    Simulator::new(&map, steps).expect("simulator")
}

fn run(sim: &Simulator, policy: Policy, perturb: &str, disturb: &[&str], steps: usize) -> Run {
    let config = RunConfig {
        steps,
        policy,
        initial: Perturbation::parse(perturb).unwrap(),
        disturbances: disturb
            .iter()
            .map(|d| Disturbance::parse(d).unwrap())
            .collect(),
    };
    let r = sim.run(&config).unwrap();
    assert!(r.completed, "{perturb} {disturb:?}: {:?}", r.stopped);
    r
}

fn distances(r: &Run) -> Vec<f64> {
    r.steps.iter().map(|s| s.distance).collect()
}

/// Exact correction up to the solver's tolerance (1e-10 on scaled residuals).
const EXACT: f64 = 1e-8;

#[test]
fn e1_and_g_first_step_iteration_corrects_in_two_steps_and_equals_the_schedule() {
    // §3.3, Appendix C: two iterations of the first step of E1 (and of G) are the two-step
    // law itself; with no further perturbation the runs coincide step by step.
    for name in ["e1", "g"] {
        let sim = simulator(name, 4);
        let perturb = "y=0.04,xd=-0.01,z=0.003";
        let first = run(&sim, Policy::FirstStep, perturb, &[], 4);
        let schedule = run(&sim, Policy::Schedule, perturb, &[], 4);
        let d = distances(&first);
        assert!(
            d[0] > 1e-3,
            "{name}: a lateral perturbation takes two steps: {d:?}"
        );
        assert!(d[1..].iter().all(|v| *v < EXACT), "{name}: {d:?}");
        assert!(first.steps.iter().all(|s| s.planned));
        assert_eq!(
            schedule.steps.iter().map(|s| s.planned).collect::<Vec<_>>(),
            [true, false, true, false]
        );
        for (a, b) in first.steps.iter().zip(&schedule.steps) {
            for (u, v) in a.chart_controls.iter().zip(&b.chart_controls) {
                assert!(
                    (u - v).abs() <= 1e-7 * v.abs().max(1.0),
                    "{name} step {}: {:?} vs {:?}",
                    a.step,
                    a.chart_controls,
                    b.chart_controls
                );
            }
            assert!(a.apex.distance(&b.apex) < EXACT, "{name} step {}", a.step);
        }
    }
}

#[test]
fn g_corrects_a_sagittal_perturbation_in_one_step_of_the_closed_loop() {
    // §3.4: G is greedy.
    let sim = simulator("g", 3);
    let r = run(&sim, Policy::FirstStep, "x=-0.05,xd=0.01", &[], 3);
    assert!(
        distances(&r).iter().all(|d| *d < EXACT),
        "{:?}",
        distances(&r)
    );
}

#[test]
fn e2_first_step_iteration_never_corrects_an_energy_perturbation() {
    // §3.3: E2 conserves energy on its first step, so iterating that step never restores it;
    // the whole E2 schedule does, on its second step.
    let steps = 8;
    let sim = simulator("e2", steps);
    let g = sim.map().slip.params.gravity();
    let first = run(&sim, Policy::FirstStep, "z=0.003", &[], steps);
    let reference_energy = sim.references()[0].specific_energy(g);
    let energy0 = first.initial.specific_energy(g);
    assert!(energy0 - reference_energy > 0.02);
    for s in &first.steps {
        let dz = s.apex.z - s.reference.z;
        assert!(
            dz.abs() > 1e-5,
            "step {}: apex height corrected ({dz:+e})",
            s.step
        );
        assert!(
            s.distance > 1e-3,
            "step {}: distance {}",
            s.step,
            s.distance
        );
        let e = s.apex.specific_energy(g);
        assert!(
            (e - energy0).abs() < 1e-9,
            "step {}: energy changed",
            s.step
        );
    }
    let schedule = run(&sim, Policy::Schedule, "z=0.003", &[], 2);
    assert!(schedule.steps[1].distance < EXACT);
}

#[test]
fn after_a_second_disturbance_first_step_needs_two_more_steps_and_schedule_three() {
    // §3.3: with a disturbance at apex 1, re-planning there corrects by apex 3; following
    // the old schedule and re-planning at apex 2 corrects by apex 4.
    let sim = simulator("e1", 5);
    let (perturb, disturb) = ("y=0.02,xd=-0.01", ["1:y=0.01,xd=0.005"]);
    let d = distances(&run(&sim, Policy::FirstStep, perturb, &disturb, 5));
    assert!(d[1] > 1e-3, "first-step, apex 2: {d:?}");
    assert!(d[2..].iter().all(|v| *v < EXACT), "first-step: {d:?}");
    let d = distances(&run(&sim, Policy::Schedule, perturb, &disturb, 5));
    assert!(
        d[1] > 1e-3 && d[2] > 1e-3,
        "schedule, apexes 2 and 3: {d:?}"
    );
    assert!(d[3..].iter().all(|v| *v < EXACT), "schedule: {d:?}");
}

#[test]
fn a_stale_schedule_or_an_unsolvable_law_ends_the_run_and_keeps_the_steps_taken() {
    // ARCHITECTURE.md, "Hazards already met": the sprinter gait has about 2.4 cm of flight above touchdown; a disturbance
    // of 5 cm in height at apex 1 puts the next apex below the leg's reach or out of the law's
    // domain. The run stops there with a reason and the first step kept.
    let sim = simulator("e1", 4);
    let config = RunConfig {
        steps: 4,
        policy: Policy::FirstStep,
        initial: Perturbation::parse("y=0.01").unwrap(),
        disturbances: vec![Disturbance::parse("1:z=-0.05").unwrap()],
    };
    let r = sim.run(&config).unwrap();
    assert!(!r.completed);
    assert_eq!(r.steps.len(), 1);
    let stop = r.stopped.expect("a reason");
    assert_eq!(stop.step, 2);
    assert!(!stop.reason.code().is_empty());
    assert!(r.steps.iter().all(|s| s.distance.is_finite()));
}

#[test]
fn an_in_place_lane_change_arrives_in_the_new_lane_after_two_steps() {
    // Fig. 5: the target moves 10 cm to the right from apex 2 on.
    let sim = simulator("lane_change_in_place", 4);
    let r = run(&sim, Policy::FirstStep, "", &[], 4);
    let d = distances(&r);
    assert!(d[1..].iter().all(|v| *v < EXACT), "{d:?}");
    assert!((r.steps[3].apex.y - sim.references()[4].y).abs() < 1e-9);
    assert!(r.steps[0].record.foot[1] > 0.0 && r.steps[1].record.foot[1] < -0.1);
}
