//! Deadbeat problems on declared hybrid models (docs/models.md; issue: models written in the
//! language, item 5): periodic gaits solved from the model's own step, the three conditions
//! with blame in the declared names, and laws at perturbed sections, checked against the
//! built-in SLIP where the declared model is the paper's, against central differences of the
//! map, and against an independent re-integration of the model at a finer accuracy.

mod common;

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
fn slip3d_at_builtin_gait(builtin: &TargetMap) -> Spec {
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

/// The commands that do not take a declared model's problem yet say so, in words, with the
/// usage status; none takes it for a built-in problem or answers "no problem".
#[test]
fn commands_without_declared_problems_say_so() {
    for args in [
        vec!["compile", "specs/models/walker.slip"],
        vec!["simulate", "specs/models/walker.slip", "--steps", "2"],
        vec!["reach", "specs/models/walker.slip", "--perturb", "xd=0.01"],
        vec![
            "compile",
            "specs/models/walker.slip",
            "--problem",
            "lateral",
        ],
        vec!["synergies", "specs/models/walker.slip"],
        vec!["fit", "specs/models/walker.slip", "--synthesize", "2"],
    ] {
        let (status, out, err) = common::slipc(&args);
        assert_eq!(status, 2, "{args:?}: {out}{err}");
        assert!(
            err.contains("is on the declared model `walker`"),
            "{args:?}: {err}"
        );
    }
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
