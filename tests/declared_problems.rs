//! Deadbeat problems on declared hybrid models (docs/models.md; issue: models written in the
//! language, item 5): periodic gaits solved from the model's own step, the three conditions
//! with blame in the declared names, and laws at perturbed sections, checked against the
//! built-in SLIP where the declared model is the paper's, against central differences of the
//! map, and against an independent re-integration of the model at a finer accuracy.

use crate::common;

use nalgebra::DVector;
use slipc::check::spec::Spec;
use slipc::deadbeat::declared::{self, DeclaredSolution};
use slipc::lower::TargetMap;
use slipc::lower::declared::DeclaredMap;
use slipc::model::Accuracy;

fn spec_of(text: &str) -> Spec {
    match slipc::check::check_source(text) {
        Ok(s) => s,
        Err(d) => panic!("the spec does not check: {:?}", d.0),
    }
}

fn read(path: &str) -> String {
    std::fs::read_to_string(path).expect(path)
}

fn map(spec: &Spec, problem: &str) -> DeclaredMap {
    let p = spec.declared_problem(problem).expect("a declared problem");
    DeclaredMap::lower(spec, p).expect("lowers")
}

/// The law at the reference section plus `delta`.
fn solve(map: &DeclaredMap, delta: &[f64]) -> (Vec<f64>, DeclaredSolution) {
    let x0: Vec<f64> = map.reference_sections[0]
        .iter()
        .zip(delta)
        .map(|(a, b)| a + b)
        .collect();
    let s = declared::solve(map, &x0, &declared::config(map)).expect("solves");
    (x0, s)
}

/// The declared SLIP with its gait's start written as the built-in E1 gait's own values (all
/// digits), and E1 on it.
pub(crate) fn slip3d_at_builtin_gait(builtin: &TargetMap) -> Spec {
    let a = builtin.reference_apexes[0];
    let c = &builtin.reference_controls[0];
    let spec = read("specs/models/slip3d.slip");
    let model = &spec[..spec.find("\ngait running").expect("the gait")];
    spec_of(&format!(
        "{model}
gait exact = periodic slip3d {{
    xd = {xd:e} m/s
    z = {z:e} m
    theta = {theta:e} rad
    kc = {kc:e} N/m
    kd = {kd:e} N/m
    periodic = z, xd
}}
problem e1 {{
    gait = exact
    horizon = 2
    correct = trajectory
    synergies {{
        kc[0] = kc[1] = kd[1] = kc*
    }}
}}
",
        xd = a.xd,
        z = a.z,
        theta = c[0],
        kc = c[2],
        kd = c[3],
    ))
}

/// Item 3: the paper's SLIP written in the language gives E1 the built-in's verdict, singular
/// values and laws (the declared model integrates the same equations with its own integrator;
/// they agree to the integrators' accuracy).
#[test]
fn e1_on_the_declared_slip_is_e1_on_the_builtin() {
    let (_, built) = {
        let text = read("specs/e1.slip");
        let spec = spec_of(&text);
        let p = spec.problem("e1").expect("e1").clone();
        let m = TargetMap::lower(&spec, &p).expect("lowers");
        (spec, m)
    };
    let spec = slip3d_at_builtin_gait(&built);
    let decl = map(&spec, "e1");
    let (a, b) = (slipc::deadbeat::check(&built), declared::check(&decl));
    assert!(a.holds && b.holds, "{a:?}\n{b:?}");
    assert_eq!(a.rank, b.rank);
    assert_eq!(a.least_horizon, b.least_horizon);
    for (x, y) in a.singular_values.iter().zip(&b.singular_values) {
        assert!((x - y).abs() <= 1e-7 * x, "singular values {x} vs {y}");
    }
    // Laws at perturbations far from the reference.
    for delta in [
        [0.0, 0.1, 0.0, 0.0, -0.01],
        [0.0, -0.05, 0.02, 0.05, 0.0],
        [0.0, 0.05, 0.0, -0.02, 0.005],
    ] {
        let x0 = slipc::model::Apex::from_array(std::array::from_fn(|i| {
            built.reference_apexes[0].to_array()[i] + delta[i]
        }));
        let s1 = slipc::deadbeat::law::solve(&built, &x0, &slipc::deadbeat::law::config(&built))
            .expect("the built-in solves");
        let (_, s2) = solve(&decl, &delta);
        for (c1, c2) in s1.chart_controls.iter().zip(&s2.controls) {
            for i in 0..4 {
                let scale = if i < 2 { 1.0 } else { c1[i] };
                assert!(
                    (c1[i] - c2[i]).abs() <= 1e-8 * scale,
                    "delta {delta:?}: control {i}: {} vs {}",
                    c1[i],
                    c2[i]
                );
            }
        }
        let (xn1, xn2) = (s1.apexes[2].to_array(), &s2.sections[2]);
        for i in 0..5 {
            assert!(
                (xn1[i] - xn2[i]).abs() < 1e-9,
                "final apex {i}: {} vs {}",
                xn1[i],
                xn2[i]
            );
        }
    }
}

/// `df/dU` and `df/dx0` of a declared problem are central differences of its values.
#[test]
fn declared_jacobians_are_central_differences() {
    for (path, problem, delta) in [
        (
            "specs/models/walker.slip",
            "speed",
            vec![0.05, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0],
        ),
        (
            "specs/models/damped_slip.slip",
            "e1",
            vec![0.0, 0.2, 0.03, 0.0, -0.01],
        ),
        ("specs/models/rimless_wheel.slip", "speed", vec![0.1]),
    ] {
        let spec = spec_of(&read(path));
        let m = map(&spec, problem);
        let x0: Vec<f64> = m.reference_sections[0]
            .iter()
            .zip(&delta)
            .map(|(a, b)| a + b)
            .collect();
        let u = m.reference_unknowns.clone();
        let j = m.jacobians(&x0, &u).expect("jacobians");
        let acc = Accuracy::new(1e-13).expect("tolerance");
        let f = |x: &[f64], u: &DVector<f64>| m.values_at(&acc, x, u).expect("values").0;
        for k in 0..u.len() {
            let h = 1e-5;
            let (mut up, mut dn) = (u.clone(), u.clone());
            up[k] += h;
            dn[k] -= h;
            let d = (f(&x0, &up) - f(&x0, &dn)) / (2.0 * h);
            for r in 0..d.len() {
                let scale = j.f_u.row(r).amax().max(1e-12);
                assert!(
                    (d[r] - j.f_u[(r, k)]).abs() <= 2e-5 * scale,
                    "{path}: df{r}/dU{k}: {} vs {}",
                    j.f_u[(r, k)],
                    d[r]
                );
            }
        }
        for c in 0..x0.len() {
            let h = 1e-6 * (1.0 + x0[c].abs());
            let (mut up, mut dn) = (x0.clone(), x0.clone());
            up[c] += h;
            dn[c] -= h;
            let d = (f(&up, &u) - f(&dn, &u)) / (2.0 * h);
            for r in 0..d.len() {
                let scale = j.f_x.row(r).amax().max(1e-12);
                assert!(
                    (d[r] - j.f_x[(r, c)]).abs() <= 2e-5 * scale,
                    "{path}: df{r}/dx{c}: {} vs {}",
                    j.f_x[(r, c)],
                    d[r]
                );
            }
        }
    }
}

/// Every law `solve` returns meets its criteria when the model is integrated again from the
/// perturbed section under the law's controls, at a tolerance a hundred times tighter: an
/// independent check of the answer, not of the solver's own residual.
#[test]
fn declared_laws_meet_their_criteria_when_integrated_again() {
    for (path, problem, delta) in [
        (
            "specs/models/walker.slip",
            "speed",
            vec![0.05, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        ),
        (
            "specs/models/walker.slip",
            "speed",
            vec![0.1, 0.0, 0.0, 0.0, 0.02, 0.0, 0.0],
        ),
        (
            "specs/models/walker.slip",
            "lateral",
            vec![0.0, 0.01, 0.05, 0.0, 0.0, 0.0, 0.0],
        ),
        (
            "specs/models/damped_slip.slip",
            "e1",
            vec![0.0, 0.05, 0.0, 0.0, -0.005],
        ),
        ("specs/models/rimless_wheel.slip", "speed", vec![-0.1]),
        (
            "specs/models/slip3d.slip",
            "e1",
            vec![0.0, 0.1, 0.02, 0.0, -0.01],
        ),
    ] {
        let spec = spec_of(&read(path));
        let m = map(&spec, problem);
        let (x0, s) = solve(&m, &delta);
        assert!(
            s.residual < 1e-8,
            "{path} {problem}: residual {}",
            s.residual
        );
        let fine = Accuracy::new(1e-12)
            .expect("tolerance")
            .refined(2)
            .expect("refine");
        let mut x = x0.clone();
        for c in &s.controls {
            x = m.model().step(&x, c, &fine).expect("the step");
        }
        for (i, e) in m
            .equations
            .iter()
            .enumerate()
            .filter(|(_, e)| e.kind == "criterion")
        {
            let v = m.criterion_value(i, &x);
            assert!(
                (v - e.target).abs() < 1e-9 * (1.0 + e.target.abs()),
                "{path} {problem}: criterion {}: {v} vs {}",
                e.text,
                e.target
            );
        }
        // The synergies hold exactly in the controls returned.
        let (f, _) = m.values_at(&fine, &x0, &s.unknowns).expect("values");
        for (i, e) in m
            .equations
            .iter()
            .enumerate()
            .filter(|(_, e)| e.kind == "synergy")
        {
            assert!(
                f[i].abs() < 1e-9 * (1.0 + e.scale.recip()),
                "{}: {}",
                e.text,
                f[i]
            );
        }
    }
}

/// The walking question (issue item 4): a speed perturbation at mid-stance cannot be corrected
/// in one step by the touchdown angle and stiffness (the rows of speed and vertical speed are
/// dependent: energy), and can in two when the stiffness is changed only on the second step.
#[test]
fn a_walkers_speed_needs_two_steps_and_the_stiffness_changed_on_the_second() {
    let text = read("specs/models/walker.slip")
        + "
problem one_step {
    gait = walk
    horizon = 1
    free = theta, k
    correct {
        speed: xd
        zd
    }
}
problem k_first {
    gait = walk
    horizon = 2
    free = theta, k
    correct {
        speed: xd
        zd
    }
    synergies {
        k[1] = k*
        theta[1] = theta*
    }
}
";
    let spec = spec_of(&text);
    let one = declared::check(&map(&spec, "one_step"));
    assert!(!one.holds && !one.conditions[2].holds, "{one:?}");
    let blame = one.blame.as_ref().expect("blame");
    assert_eq!(blame.rows, ["speed", "zd"]);
    assert_eq!(one.least_horizon, Some(2));
    let first = declared::check(&map(&spec, "k_first"));
    assert!(!first.conditions[2].holds, "{first:?}");
    let second = declared::check(&map(&spec, "speed"));
    assert!(second.holds, "{second:?}");
}

/// A periodic gait solved from a start away from it comes back to the model's declared gait
/// (the damped SLIP's declared state is periodic with its declared apex speed and `kd`).
#[test]
fn a_declared_gait_is_found_from_a_start_away_from_it() {
    let text = read("specs/models/damped_slip.slip")
        + "
gait away = periodic damped_slip {
    xd = 9.6 m/s
    kd = 24000 N/m
    free = xd, kd
    periodic = xd, z
}
";
    let spec = spec_of(&text);
    let g = slipc::lower::declared::solve_declared_gait(&spec, "away", &Accuracy::default())
        .expect("solves");
    let m = spec.hybrid("damped_slip").expect("model");
    let xd = m.coord_names().iter().position(|c| *c == "xd").expect("xd");
    assert!(
        (g.coordinates[xd] - 9.70025516937046).abs() < 1e-7,
        "{:?}",
        g.coordinates
    );
    assert!(
        (g.controls[3] - 24126.80445183118).abs() < 1e-4,
        "{:?}",
        g.controls
    );
    assert!(g.residual < 1e-11);
    assert!(g.iterations > 0);
}

/// A gait that is not periodic near its start is a located spec error, never a guess.
#[test]
fn a_gait_without_a_periodic_state_near_its_start_is_located() {
    let text = read("specs/models/walker.slip")
        + "
gait none = periodic walker {
    z = 0.5 m
    periodic = zd
}
problem p {
    gait = none
    horizon = 1
    free = phi
    correct {
        y
    }
}
";
    let spec = spec_of(&text);
    let p = spec.declared_problem("p").expect("p");
    let e = DeclaredMap::lower(&spec, p).expect_err("no gait");
    let slipc::lower::LowerError::Spec(d) = e else {
        panic!("not located: {e:?}")
    };
    assert!(d.message.contains("gait `none`"), "{}", d.message);
    assert_eq!(&text[d.span.clone()], "none");
}

/// A command that does not take a declared model's problem (`timelaw`, the built-in SLIP's
/// time-based law) says so, in words, with the usage status; it does not take it for a
/// built-in problem or answer "no problem". (`reach` takes one: tests/reach.rs; `fit` too:
/// tests/fit_declared.rs.)
#[test]
fn commands_without_declared_problems_say_so() {
    let args = [
        "timelaw",
        "specs/models/walker.slip",
        "--ground",
        "0:0.01:0.01",
    ];
    let (status, out, err) = common::slipc(&args);
    assert_eq!(status, 2, "{args:?}: {out}{err}");
    assert!(
        err.contains("is on the declared model `walker`"),
        "{args:?}: {err}"
    );
    // `synergies` takes declared problems (tests/synergy_search_declared.rs); one without a
    // family is told so.
    let (status, _, err) = common::slipc(&["synergies", "specs/models/walker.slip"]);
    assert_eq!(status, 2);
    assert!(err.contains("problem `speed` declares no `family"), "{err}");
}

/// The gains `dU/dx0` of a declared problem are the central differences of its law: the
/// controls `solve` returns at sections a little either side of the reference.
#[test]
fn declared_gains_are_differences_of_the_law() {
    for (path, problem) in [
        ("specs/models/walker.slip", "speed"),
        ("specs/models/walker.slip", "lateral"),
        ("specs/models/rimless_wheel.slip", "speed"),
    ] {
        let spec = spec_of(&read(path));
        let m = map(&spec, problem);
        let g = declared::gains(
            &m,
            &m.reference_sections[0],
            &m.reference_unknowns,
            slipc::deadbeat::gains::GainsAt::Reference,
        )
        .expect("gains");
        let n = m.reference_sections[0].len();
        // Richardson's extrapolation of central differences at h and h/2 (error O(h^4)).
        let diff = |c: usize, h: f64| -> Vec<f64> {
            let mut d = vec![0.0; n];
            d[c] = h;
            let (_, up) = solve(&m, &d);
            d[c] = -h;
            let (_, dn) = solve(&m, &d);
            m.unknowns
                .iter()
                .map(|u| (up.controls[u.step][u.index] - dn.controls[u.step][u.index]) / (2.0 * h))
                .collect()
        };
        for c in 0..n {
            let (d1, d2) = (diff(c, 1e-4), diff(c, 5e-5));
            for (k, unk) in m.unknowns.iter().enumerate() {
                let fd = (4.0 * d2[k] - d1[k]) / 3.0;
                let row = &g.rows[k].gains;
                let scale = row.iter().fold(1e-9f64, |a, v| a.max(v.abs()));
                assert!(
                    (fd - row[c]).abs() <= 1e-5 * scale,
                    "{path} {problem}: d{}/d{}: {} vs {fd}",
                    unk.name,
                    g.coordinate_names[c],
                    row[c]
                );
            }
        }
    }
}

/// Past a fold the declared law ends and says so: the walker's speed law folds on the way to
/// a 0.1 m/s loss (about a quarter of the way), and `solve` reports the fold with the
/// singular value that shows it, never an answer from another branch.
#[test]
fn a_declared_law_that_folds_says_where() {
    let spec = spec_of(&read("specs/models/walker.slip"));
    let m = map(&spec, "speed");
    let mut x0 = m.reference_sections[0].clone();
    x0[0] -= 0.1;
    let e = declared::solve(&m, &x0, &declared::config(&m)).expect_err("folds");
    let slipc::deadbeat::SolveFailure::Continuation(c) = e else {
        panic!("not a continuation failure: {e:?}")
    };
    assert!(
        matches!(c.stop, slipc::solve::continuation::Stop::Fold { .. }),
        "{:?}",
        c.stop
    );
    assert!((0.1..0.6).contains(&c.reached), "reached {}", c.reached);
    // Just inside the fold the law exists and meets its criteria.
    let mut inside = m.reference_sections[0].clone();
    inside[0] -= 0.1 * c.reached * 0.9;
    let s = declared::solve(&m, &inside, &declared::config(&m)).expect("inside the fold");
    assert!(s.residual < 1e-8, "{}", s.residual);
}

/// `simulate` on the declared SLIP is `simulate` on the built-in (docs/models.md, "Corrected
/// runs"): the same closed loop, planning at the gait's own section at every step (the
/// declared section's `x` moves on with the gait, eq. 24), gives the same sections and
/// controls to the two integrators' accuracy, with a disturbance after step 2.
#[test]
fn a_closed_loop_on_the_declared_slip_is_the_builtin_closed_loop() {
    use slipc::deadbeat::law::Perturbation;
    use slipc::sim::declared::{DeclaredDisturbance, DeclaredRunConfig};
    use slipc::sim::{Disturbance, Policy, RunConfig, Simulator};
    let built = {
        let spec = spec_of(&read("specs/e1.slip"));
        let p = spec.problem("e1").expect("e1").clone();
        TargetMap::lower(&spec, &p).expect("lowers")
    };
    let spec = slip3d_at_builtin_gait(&built);
    let decl = map(&spec, "e1");
    let delta = [0.0, 0.08, 0.02, -0.03, -0.01];
    let kick = [0.0, 0.0, 0.01, 0.0, 0.0];
    let steps = 5;
    for policy in [Policy::FirstStep, Policy::Schedule] {
        let b = Simulator::new(&built, steps)
            .expect("simulator")
            .run(&RunConfig {
                steps,
                policy,
                initial: Perturbation(delta),
                disturbances: vec![Disturbance {
                    step: 2,
                    delta: Perturbation(kick),
                }],
            })
            .expect("runs");
        let d = slipc::sim::declared::run(
            &decl,
            &DeclaredRunConfig {
                steps,
                policy,
                initial: delta.to_vec(),
                disturbances: vec![DeclaredDisturbance {
                    step: 2,
                    delta: kick.to_vec(),
                }],
                ground: vec![],
            },
        )
        .expect("runs");
        assert!(
            b.completed && d.completed,
            "{:?} {:?}",
            b.stopped,
            d.stopped
        );
        assert_eq!(b.steps.len(), d.steps.len());
        for (sb, sd) in b.steps.iter().zip(&d.steps) {
            assert_eq!(sb.planned, sd.planned, "{policy:?} step {}", sb.step);
            for (i, (a, x)) in sb.apex.to_array().iter().zip(&sd.section).enumerate() {
                assert!(
                    (a - x).abs() < 1e-8,
                    "{policy:?} step {}: apex {i}: {a} vs {x}",
                    sb.step
                );
            }
            for i in 0..4 {
                let c = sb.chart_controls[i];
                let scale = if i < 2 { 1.0 } else { c };
                assert!(
                    (c - sd.controls[i]).abs() <= 1e-8 * scale,
                    "{policy:?} step {}: control {i}: {c} vs {}",
                    sb.step,
                    sd.controls[i]
                );
            }
            assert!((sb.distance - sd.distance).abs() < 1e-8);
        }
        // E1 corrects in two steps: the sections after the plan's second step are the gait's.
        assert!(d.steps[1].distance < 1e-8, "{:?}", d.steps[1].distance);
    }
}

/// The walker's speed law as a schedule meets its criteria at the end of every schedule,
/// checked by integrating each recorded step again at a finer accuracy from its start and
/// controls (an independent pass of the model) and evaluating the criteria there.
#[test]
fn a_walkers_schedule_meets_its_criteria_at_every_nth_section_when_integrated_again() {
    use slipc::sim::Policy;
    use slipc::sim::declared::DeclaredRunConfig;
    let spec = spec_of(&read("specs/models/walker.slip"));
    let m = map(&spec, "speed");
    let mut delta = vec![0.0; m.model().dim()];
    delta[0] = 0.03;
    let run = slipc::sim::declared::run(
        &m,
        &DeclaredRunConfig {
            steps: 4,
            policy: Policy::Schedule,
            initial: delta,
            disturbances: vec![],
            ground: vec![],
        },
    )
    .expect("runs");
    assert!(run.completed, "{:?}", run.stopped);
    let fine = m.accuracy.fine();
    let mut reference = m.reference_sections[0].clone();
    for s in &run.steps {
        let again = m
            .model()
            .step(&s.start, &s.controls, &fine)
            .expect("the step again");
        for (a, b) in again.iter().zip(&s.section) {
            assert!((a - b).abs() < 1e-8, "step {}: {a} vs {b}", s.step);
        }
        // The gait's own section there, one reference step on from the last.
        reference = m
            .model()
            .step(&reference, &m.reference_controls[0], &m.accuracy)
            .expect("the gait steps");
        for (a, b) in reference.iter().zip(&s.reference) {
            assert!(
                (a - b).abs() < 1e-9,
                "step {}: reference {a} vs {b}",
                s.step
            );
        }
        if s.step % m.horizon == 0 {
            for i in 0..m.problem.criteria.len() {
                let (h, h_ref) = (
                    m.criterion_value(i, &again),
                    m.criterion_value(i, &reference),
                );
                assert!(
                    (h - h_ref).abs() < 1e-8,
                    "step {}: criterion {i}: {h} vs {h_ref}",
                    s.step
                );
            }
        } else if s.step == 1 {
            // Half way through the first schedule the speed is not corrected yet (once
            // corrected, a schedule planned there keeps it so).
            assert!(s.criteria_distance.is_some_and(|d| d > 1e-4), "{s:?}");
        }
    }
}

/// A declared run that cannot go on keeps the steps it took and says why (exit 1), in text
/// and in the JSON document; what it cannot take (a study, terrain, `both`) is refused in
/// words (exit 2).
#[test]
fn a_declared_run_that_cannot_go_on_keeps_its_steps_and_says_why() {
    let p = "specs/models/walker.slip";
    let (status, out, err) = common::slipc(&[
        "simulate",
        p,
        "--problem",
        "speed",
        "--perturb",
        "xd=0.6",
        "--steps",
        "3",
        "--json",
    ]);
    assert_eq!(status, 1, "{out}{err}");
    let doc: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    assert_eq!(doc["completed"], false);
    let stop = &doc["stop"];
    assert!(stop["step"].as_u64().is_some_and(|s| s >= 1), "{stop}");
    assert!(stop["error"]["code"].as_str().is_some(), "{stop}");
    let taken = doc["steps"].as_array().expect("steps").len() as u64;
    assert_eq!(taken + 1, stop["step"].as_u64().unwrap_or(0));
    for (args, words) in [
        (
            vec!["--terrain", "random:uniform:0.1"],
            "model `walker` never reads `ground`",
        ),
        (vec!["--policy", "both"], "both is for robustness studies"),
        (
            vec!["--perturb", "q=1"],
            "is not a section coordinate of model `walker`",
        ),
        (vec!["--disturb", "9:xd=0.01"], "reaches sections 1 to 6"),
    ] {
        let mut a = vec!["simulate", p, "--problem", "speed"];
        a.extend(args.iter().copied());
        let (status, out, err) = common::slipc(&a);
        assert_eq!(status, 2, "{a:?}: {out}{err}");
        assert!(err.contains(words), "{a:?}: {err}");
    }
}

/// The figure of a declared run has a panel for every section coordinate the run or the
/// gait moves (the walker's lateral ones stay at zero in a speed correction) and is written
/// as PNG and SVG; the step and trajectory CSVs carry the model's names and units.
#[test]
fn a_declared_runs_files_name_the_models_coordinates() {
    let dir = std::env::temp_dir().join(format!("slipc-declared-sim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch");
    let png = dir.join("run.png");
    let svg = dir.join("run.svg");
    let csv = dir.join("steps.csv");
    let traj = dir.join("traj.csv");
    let (status, out, err) = common::slipc(&[
        "simulate",
        "specs/models/walker.slip",
        "--problem",
        "speed",
        "--perturb",
        "xd=0.02",
        "--steps",
        "2",
        "--figure",
        png.to_str().unwrap_or_default(),
        "--figure",
        svg.to_str().unwrap_or_default(),
        "--csv",
        csv.to_str().unwrap_or_default(),
        "--trajectory-csv",
        traj.to_str().unwrap_or_default(),
    ]);
    assert_eq!(status, 0, "{out}{err}");
    let bytes = std::fs::read(&png).expect("png");
    assert_eq!(&bytes[1..4], b"PNG");
    let text = std::fs::read_to_string(&svg).expect("svg");
    assert!(text.contains("xd [m/s]") && text.contains("ax [m]") && !text.contains(">ay [m]<"));
    assert!(
        text.contains("y, yd, ay constant"),
        "the caption names the flat coordinates"
    );
    let steps = std::fs::read_to_string(&csv).expect("csv");
    assert!(
        steps.starts_with("step,planned,start_time [s],duration [s],xd [m/s],"),
        "{steps}"
    );
    assert_eq!(steps.lines().count(), 3);
    let samples = std::fs::read_to_string(&traj).expect("trajectory");
    assert!(
        samples.starts_with("step,time [s],phase,x [m],xd [m/s],"),
        "{samples}"
    );
    assert!(samples.contains(",single,") && samples.contains(",double,"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A delta beyond the request limits names the declared coordinate's own unit, not the
/// SLIP's "m or m/s".
#[test]
fn a_declared_delta_beyond_the_limits_is_told_in_its_coordinates_unit() {
    let (status, out, err) = common::slipc(&[
        "solve",
        "specs/models/rimless_wheel.slip",
        "--perturb",
        "angled=1000",
    ]);
    assert_eq!(status, 2, "{out}{err}");
    assert!(
        err.contains("angled = 1e3 is beyond the limit of ±100 (1/s)") && !err.contains("m/s"),
        "{err}"
    );
}

/// A problem on a declared model may name expressions with `let`: one of the final section
/// for its criteria, one of the controls for its synergies. The law is the one with the
/// expressions written out, bit for bit; a `let` of the final section in a synergy, one of
/// the controls in a criterion and one that hides a control are located errors.
#[test]
fn lets_in_a_declared_problem_are_their_expressions() {
    let walker = read("specs/models/walker.slip");
    let model = &walker[..walker
        .find("\n# A speed perturbation")
        .expect("the problem")];
    let problem = |body: &str| {
        format!(
            "{model}\nproblem p {{\n    gait = walk\n    horizon = 2\n    free = theta, k\n{body}\n}}\n"
        )
    };
    let written = spec_of(&problem(
        "    correct {\n        speed: xd * (1 + 0 * z)\n        zd\n    }\n    synergies {\n        k[0] - k* = 0\n        theta[1] = theta*\n    }",
    ));
    let with_lets = spec_of(&problem(
        "    let forward = xd * (1 + 0 * z)\n    let stiffer = k[0] - k*\n    correct {\n        speed: forward\n        zd\n    }\n    synergies {\n        stiffer = 0\n        theta[1] = theta*\n    }",
    ));
    let (a, b) = (map(&written, "p"), map(&with_lets, "p"));
    assert_eq!(a.target(), b.target());
    let delta = [0.04, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let ((_, sa), (_, sb)) = (solve(&a, &delta), solve(&b, &delta));
    assert_eq!(sa.unknowns, sb.unknowns);
    assert!(sa.residual < 1e-9);

    for (body, says, at) in [
        (
            "    let height = z\n    correct {\n        xd\n        zd\n    }\n    synergies {\n        k[0] = k*\n        theta[1] = theta* + 0 * height\n    }",
            "`height` uses `z`: `z` is a coordinate of the final section, which only criteria can use",
            "0 * height",
        ),
        (
            "    let change = k[1] - k*\n    correct {\n        xd + 0 * change\n        zd\n    }\n    synergies {\n        k[0] = k*\n        theta[1] = theta*\n    }",
            "can only be used in synergies",
            "change\n",
        ),
        (
            "    let k = 1 N/m\n    correct {\n        xd\n        zd\n    }\n    synergies {\n        k[0] = k*\n        theta[1] = theta*\n    }",
            "`let k` would hide control `k` of model `walker`",
            "k = 1 N/m",
        ),
    ] {
        let text = problem(body);
        let d = slipc::check::check_source(&text).expect_err(body).0;
        let found = d
            .iter()
            .find(|d| d.message.contains(says))
            .unwrap_or_else(|| {
                panic!(
                    "{body}: {:?}",
                    d.iter().map(|d| &d.message).collect::<Vec<_>>()
                )
            });
        let start = text.rfind(at).expect("the use");
        assert!(
            found.span.start >= start && found.span.start < start + at.len(),
            "{body}: located at {:?}, not at `{at}`",
            found.span
        );
    }
}

/// A robustness study on a declared model (`simulate --noise` on a declared problem): on the
/// paper's SLIP declared, the built-in E1 study's numbers, policy for policy (the same draws:
/// each run's stream, the sections in order, the coordinates in order); on the walker, run `r`
/// is the closed loop under its own draws; the document follows its schema, and is the same
/// on one and two threads.
#[test]
fn a_declared_study_is_the_builtin_one_on_the_declared_slip() {
    let study = |args: &[&str], threads: &str| -> serde_json::Value {
        let (status, out, err) = common::slipc_env(args, &[("RAYON_NUM_THREADS", threads)]);
        assert_eq!(status, 0, "{err}");
        serde_json::from_str(&out).unwrap()
    };
    let tail = [
        "--noise", "0.01", "--runs", "20", "--steps", "4", "--seed", "3", "--json",
    ];
    let declared: Vec<&str> = ["simulate", "specs/models/slip3d.slip", "--problem", "e1"]
        .into_iter()
        .chain(tail)
        .collect();
    let builtin: Vec<&str> = ["simulate", "specs/e1.slip"]
        .into_iter()
        .chain(tail)
        .collect();
    let (d, b) = (study(&declared, "2"), study(&builtin, "2"));
    assert_eq!(d, study(&declared, "1"));
    for (pd, pb) in d["policies"]
        .as_array()
        .unwrap()
        .iter()
        .zip(b["policies"].as_array().unwrap())
    {
        for k in [
            "policy",
            "runs",
            "completed",
            "fraction_completed",
            "mean_steps",
        ] {
            assert_eq!(pd[k], pb[k], "{k}: {pd} {pb}");
        }
        for k in ["distance", "final_distance", "criteria_distance"] {
            for q in ["count", "mean", "q50", "q90", "max"] {
                let (x, y) = (pd[k][q].as_f64().unwrap(), pb[k][q].as_f64().unwrap());
                assert!(
                    (x - y).abs() <= 1e-6 * y.abs().max(1e-3),
                    "{k}.{q}: {x} {y}"
                );
            }
        }
    }

    // The walker: run r is the closed loop from its own draws.
    use slipc::sim::declared::{self as run, DeclaredDisturbance, DeclaredRunConfig};
    use slipc::sim::declared_robust::{self, DeclaredStudyConfig};
    let spec = spec_of(&read("specs/models/walker.slip"));
    let m = map(&spec, "speed");
    let n = m.coordinate_names().len();
    let mut noise = vec![0.0; n];
    noise[0] = 0.004;
    noise[4] = 0.002;
    let config = DeclaredStudyConfig {
        steps: 3,
        runs: 4,
        seed: 9,
        noise: noise.clone(),
        initial: vec![0.0; n],
        disturbances: vec![],
        terrain: None,
    };
    let s = declared_robust::study(&m, &config, slipc::sim::Policy::Schedule, &|| {}).unwrap();
    use rand_distr::Distribution;
    for (r, outcome) in s.outcomes.iter().enumerate() {
        let mut g = slipc::sim::robust::rng(9, r);
        let mut draw = || -> Vec<f64> {
            noise
                .iter()
                .map(|sd| {
                    sd * <rand_distr::StandardNormal as Distribution<f64>>::sample(
                        &rand_distr::StandardNormal,
                        &mut g,
                    )
                })
                .collect()
        };
        let initial = draw();
        let disturbances = (1..=3)
            .map(|step| DeclaredDisturbance {
                step,
                delta: draw(),
            })
            .collect();
        let one = run::run(
            &m,
            &DeclaredRunConfig {
                steps: 3,
                policy: slipc::sim::Policy::Schedule,
                initial,
                disturbances,
                ground: vec![],
            },
        )
        .unwrap();
        let distances: Vec<f64> = one.steps.iter().map(|st| st.distance).collect();
        assert_eq!(outcome.distances, distances, "run {r}");
        assert_eq!(outcome.completed, one.completed);
    }
}

/// A declared study's requests that cannot be honoured are refused in words (exit 2).
#[test]
fn a_declared_study_refuses_what_it_cannot_do() {
    let base = [
        "simulate",
        "specs/models/walker.slip",
        "--problem",
        "speed",
        "--steps",
        "2",
    ];
    for (extra, says) in [
        (
            vec!["--noise", "xd=-0.01"],
            "a standard deviation must be finite and at least 0",
        ),
        (
            vec!["--noise", "q=0.01"],
            "`q` is not a section coordinate of model `walker`",
        ),
        (
            vec!["--noise", "0.01", "--runs", "0"],
            "--runs must be from 1",
        ),
        (
            vec!["--noise", "0.01", "--csv", "never.csv"],
            "describe one run",
        ),
        (vec!["--policy", "both"], "both is for robustness studies"),
    ] {
        let mut args: Vec<&str> = base.to_vec();
        args.extend(extra.iter().copied());
        let (status, _, err) = common::slipc(&args);
        assert_eq!(status, 2, "{extra:?}: {err}");
        assert!(err.contains(says), "{extra:?}: {err}");
    }
    assert!(!std::path::Path::new("never.csv").exists());
}

/// A `fit { … }` block in a problem on a declared model (the first part of `slipc fit` on
/// declared models): the parameter enters the synergies and criteria like a number, so the
/// map at `a = 0.3` is the map with `0.3` written in, bit for bit, and `dF/da` is the central
/// difference of the map in `a` at fixed section and unknowns.
#[test]
fn a_declared_problems_fit_parameters_are_numbers_in_its_synergies_and_criteria() {
    let base = read("specs/models/slip3d.slip");
    let family = |synergy: &str, criterion: &str, fit: &str| {
        format!(
            "{base}\nproblem fam {{\n    gait = running\n    horizon = 2\n    {fit}\n    correct {{\n        {criterion}\n        xd\n        y\n        yd\n        z\n    }}\n    synergies {{\n        {synergy}\n        kc[1] = kd[1] = kc*\n    }}\n}}\n"
        )
    };
    let fitted = spec_of(&family(
        "kc[0] - kc* = a * (kd[0] - kc*)",
        "x + b * xd",
        "fit {\n        a = bounded(0, -2, 2)\n        b = 0 s\n    }",
    ));
    let written = spec_of(&family(
        "kc[0] - kc* = 0.3 * (kd[0] - kc*)",
        "x + 0.02 s * xd",
        "",
    ));
    let p = fitted.declared_problem("fam").unwrap();
    assert_eq!(
        p.params.iter().map(|q| q.name.as_str()).collect::<Vec<_>>(),
        ["a", "b"]
    );
    let at = map(&fitted, "fam").with_params(&[0.3, 0.02]).unwrap();
    let same = map(&written, "fam");
    assert_eq!(at.params(), [0.3, 0.02]);
    assert_eq!(at.target(), same.target());
    let delta = [0.01, 0.05, -0.02, 0.03, 0.01];
    let x0: Vec<f64> = at.reference_sections[0]
        .iter()
        .zip(delta)
        .map(|(a, b)| a + b)
        .collect();
    let u = at.reference_unknowns.clone() * 1.01;
    let (ja, jw) = (
        at.jacobians(&x0, &u).unwrap(),
        same.jacobians(&x0, &u).unwrap(),
    );
    assert_eq!((&ja.f, &ja.f_u, &ja.f_x), (&jw.f, &jw.f_u, &jw.f_x));
    // dF/da against central differences of the map in a (targets moved with a).
    let cs = at.step_controls(&u);
    let fa = at.param_jacobian(ja.sections.last().unwrap(), &cs);
    for k in 0..2 {
        let h = 1e-6;
        let value = |d: f64| {
            let mut v = vec![0.3, 0.02];
            v[k] += d;
            let m = map(&fitted, "fam").with_params(&v).unwrap();
            m.jacobians(&x0, &u).unwrap().f - m.target()
        };
        let d = (value(h) - value(-h)) / (2.0 * h);
        for r in 0..d.len() {
            let scale = d[r].abs().max(fa[(r, k)].abs()).max(1e-9);
            assert!(
                (d[r] - fa[(r, k)]).abs() <= 1e-6 * scale,
                "d f{r} / d {}: {} vs {}",
                p.params[k].name,
                fa[(r, k)],
                d[r]
            );
        }
    }
    assert!(fa[(0, 1)].abs() > 0.0 && fa[(5, 0)].abs() > 0.0, "{fa}");
    // A family member off the reference is refused where the synergy is written.
    let off = spec_of(&family(
        "kc[0] = a * kd[0]",
        "x",
        "fit {\n        a = 1\n    }",
    ));
    let e = map(&off, "fam").with_params(&[0.5]).unwrap_err();
    assert!(
        format!("{e}").contains("does not hold at the gait's controls"),
        "{e}"
    );
}
