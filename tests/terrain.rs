//! Uneven ground (docs/terrain.md): the ground height of each step in the model, its exact
//! derivatives against Richardson differences, today's bits on a flat profile, the deadbeat
//! law on known terrain checked by re-integration, and the errors of terrain input.

use crate::common;

use common::{central, lowered};
use nalgebra::DVector;
use num_dual::DualSVec64;
use slipc::lower::TargetMap;
use slipc::model::step::step_in;
use slipc::model::{Apex, Leave};

/// Each entry of `analytic` agrees with `numeric` to `relative` of the larger of itself and
/// 1e-6 of its row's largest entry.
fn assert_close(analytic: &[Vec<f64>], numeric: &[Vec<f64>], what: &str, relative: f64) {
    for (r, (a_row, n_row)) in analytic.iter().zip(numeric).enumerate() {
        let row_max = n_row.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (c, (a, n)) in a_row.iter().zip(n_row).enumerate() {
            let tol = relative * n.abs().max(1e-6 * row_max);
            assert!(
                (a - n).abs() <= tol,
                "{what}[{r},{c}]: exact {a:.12e} vs differences {n:.12e}"
            );
        }
    }
}

/// The e1 map's reference controls and a ground profile two steps long.
fn e1() -> (TargetMap, Vec<Vec<f64>>) {
    let map = lowered("e1");
    let cs = map.reference_controls.clone();
    (map, cs)
}

#[test]
fn ground_derivatives_of_the_map_match_richardson_differences() {
    let (map, cs) = e1();
    let x0 = map.reference_apexes[0];
    // Two steps down (a step up of more than the ~2.4 cm of flight above touchdown would be
    // out of the reference leg's reach).
    let ground = [-0.05, -0.06];
    let jac = map
        .slip
        .rn_jacobian_on(map.chart, &x0, &cs, &ground)
        .unwrap();
    let f =
        |g: &[f64]| -> [f64; 5] { map.slip.rn_on(map.chart, &x0, &cs, g).unwrap()[2].to_array() };
    let mut analytic = vec![vec![0.0; 2]; 5];
    let mut numeric = vec![vec![0.0; 2]; 5];
    for c in 0..2 {
        // The touchdown height is ~2.4 cm below the apex: the step of the apex's z.
        let d = central(&f, &ground, c, 1e-4);
        for r in 0..5 {
            numeric[r][c] = d[r];
            analytic[r][c] = jac.d_ground[(r, c)];
        }
    }
    assert_close(&analytic, &numeric, "d x_2 / d h", 1e-7);

    // The same columns from a dual pass with the heights in the caller's scalar: the
    // invariance the Jacobian uses is exact, not a second model.
    type D2 = DualSVec64<2>;
    let xd = x0.map(D2::from_re);
    let csd: Vec<Vec<D2>> = cs
        .iter()
        .map(|c| c.iter().map(|v| D2::from_re(*v)).collect())
        .collect();
    let gd = [
        D2::from_re(ground[0]).derivative(0),
        D2::from_re(ground[1]).derivative(1),
    ];
    let out = map.slip.rn_on(map.chart, &xd, &csd, &gd).unwrap()[2];
    for (r, v) in out.to_array().iter().enumerate() {
        let eps = v.eps.0.as_ref().expect("the apex depends on the ground");
        for c in 0..2 {
            let (a, b) = (eps[c], jac.d_ground[(r, c)]);
            assert!(
                (a - b).abs() <= 1e-9 * b.abs().max(1e-6),
                "dual d x_2[{r}] / d h_{c} = {a:e}, Jacobian {b:e}"
            );
        }
        assert_eq!(v.re.to_bits(), jac.apexes[2].to_array()[r].to_bits());
    }
}

#[test]
fn ground_derivatives_of_the_target_map_match_richardson_differences() {
    let (map, _) = e1();
    let x0 = map.reference_apexes[0];
    let u = map.reference_unknowns.clone();
    let ground = [-0.04, -0.05];
    let j = map.jacobians_on(&x0, &u, &ground).unwrap();
    let n = map.equations.len();
    let rows: Vec<usize> = (0..n).collect();
    // f has as many rows as equations; `central` wants a fixed size: the 5 criteria of e1
    // (its 3 synergies do not depend on the ground, their columns are exactly zero).
    assert_eq!(map.problem.criteria.len(), 5);
    let f = |g: &[f64]| -> [f64; 5] {
        let (v, _) = map.values_on(&map.slip.accuracy, &x0, &u, g).unwrap();
        std::array::from_fn(|i| v[i])
    };
    let mut analytic = vec![vec![0.0; 2]; 5];
    let mut numeric = vec![vec![0.0; 2]; 5];
    for c in 0..2 {
        let d = central(&f, &ground, c, 1e-4);
        for r in 0..5 {
            numeric[r][c] = d[r];
            analytic[r][c] = j.f_g[(r, c)];
        }
    }
    assert_close(&analytic, &numeric, "df/dh", 1e-7);
    for r in 5..n {
        assert!(rows.contains(&r));
        assert_eq!(
            j.f_g.row(r).amax(),
            0.0,
            "a synergy does not read the ground"
        );
    }

    // In the solver's parameters the heights come after the targets: F_p's last columns are
    // S df/dh, and the gains dU/dh = -(F_U)^-1 F_h exist at the reference.
    let p = map.parameters_on(&x0, &ground);
    assert_eq!(p.len(), 5 + n + 2);
    let lin = slipc::solve::ParametrisedMap::linearise(&map, &p, &u).unwrap();
    let s = map.row_scales();
    for r in 0..n {
        for c in 0..2 {
            assert_eq!(lin.f_p[(r, 5 + n + c)], s[r] * j.f_g[(r, c)]);
        }
    }
    let dudh = lin
        .f_u
        .clone()
        .lu()
        .solve(&-lin.f_p.columns(5 + n, 2))
        .unwrap();
    assert!(dudh.iter().all(|v| v.is_finite()) && dudh.amax() > 0.0);
}

#[test]
fn a_flat_profile_gives_todays_bits() {
    let (map, cs) = e1();
    let x0 = map.reference_apexes[0];
    let slip = &map.slip;
    // Today's path: the flat kernel `step_in`, composed step by step.
    let mut today = vec![x0];
    for c in &cs {
        let x = *today.last().unwrap();
        let s = step_in(
            &slip.params,
            &slip.law,
            map.chart,
            &slip.actuation,
            &x,
            c,
            &slip.accuracy,
            None,
        )
        .unwrap();
        today.push(s.apex);
    }
    let bits = |a: &[Apex<f64>]| -> Vec<u64> {
        a.iter()
            .flat_map(|x| x.to_array())
            .map(f64::to_bits)
            .collect()
    };
    let flat = slip.rn_on(map.chart, &x0, &cs, &[0.0, 0.0]).unwrap();
    assert_eq!(bits(&flat), bits(&today));
    assert_eq!(
        bits(&slip.rn_in(map.chart, &x0, &cs).unwrap()),
        bits(&today)
    );

    // Today's Jacobians: the chain rule over the flat steps' Jacobians, as `r_N` composed
    // them before the ground existed.
    let mut d_apex = nalgebra::SMatrix::<f64, 5, 5>::identity();
    let mut x = x0;
    let mut blocks: Vec<nalgebra::DMatrix<f64>> = Vec::new();
    for c in &cs {
        let s = slip.r1_jacobian_in(map.chart, &x, c).unwrap();
        for b in blocks.iter_mut() {
            let next = s.d_apex * &*b;
            b.copy_from(&next);
        }
        blocks.push(s.d_controls.clone());
        d_apex = s.d_apex * d_apex;
        x = s.apex;
    }
    let on = slip
        .rn_jacobian_on(map.chart, &x0, &cs, &[0.0, 0.0])
        .unwrap();
    let b = |m: &[f64]| m.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(b(on.d_apex.as_slice()), b(d_apex.as_slice()));
    let m = slip.controls_per_step();
    for (k, block) in blocks.iter().enumerate() {
        let got = on.d_controls.columns(m * k, m).clone_owned();
        assert_eq!(b(got.as_slice()), b(block.as_slice()));
    }
    assert_eq!(bits(&on.apexes), bits(&today));

    // The records (events, stance samples) likewise.
    let rec_today = slip.records_in(map.chart, &x0, &cs).unwrap();
    let rec_flat = slip.records_on(map.chart, &x0, &cs, &[0.0, 0.0]).unwrap();
    assert_eq!(rec_today, rec_flat);

    // The target map on a flat profile: the same parameters, residual and linearisation.
    let flat_map = map.on_ground(&[0.0, 0.0]).unwrap();
    let p = map.parameters(&x0);
    assert_eq!(b(p.as_slice()), b(flat_map.parameters(&x0).as_slice()));
    let u = &map.reference_unknowns;
    let l1 = slipc::solve::ParametrisedMap::linearise(&map, &p, u).unwrap();
    let l2 = slipc::solve::ParametrisedMap::linearise(&flat_map, &p, u).unwrap();
    assert_eq!(b(l1.f.as_slice()), b(l2.f.as_slice()));
    assert_eq!(b(l1.f_u.as_slice()), b(l2.f_u.as_slice()));
    // The reference linearisation kept by lowering is `linearise` there, bit for bit.
    let kept = map.reference_linearisation().unwrap();
    let at_ref = slipc::solve::ParametrisedMap::linearise(
        &map,
        &map.reference_parameters(),
        &map.reference_unknowns,
    )
    .unwrap();
    assert_eq!(b(kept.f_p.as_slice()), b(at_ref.f_p.as_slice()));
    let _ = DVector::<f64>::zeros(0);
}

#[test]
fn a_ground_out_of_reach_says_so_in_words() {
    let (map, cs) = e1();
    let x0 = map.reference_apexes[0];
    // The sprinter's foot is ~2.4 cm above the ground at apex: a 10 cm step up is out of
    // reach at the first step's reference angle.
    let e = map
        .slip
        .rn_on(map.chart, &x0, &cs, &[0.1, 0.0])
        .unwrap_err();
    assert_eq!(e.step, 0);
    assert!(matches!(e.leave, Leave::GroundOutOfReach { .. }), "{e}");
    let text = e.to_string();
    assert!(
        text.contains("higher than the leg can meet it") && text.contains("0.100000 m"),
        "{text}"
    );
    assert_eq!(e.leave.code(), "ground_out_of_reach");
    // A ground above the apex itself.
    let e = map
        .slip
        .rn_on(map.chart, &x0, &cs, &[x0.z + 0.5, 0.0])
        .unwrap_err();
    assert!(matches!(e.leave, Leave::ApexBelowGround { .. }), "{e}");
    assert!(e.to_string().contains("in the ground"), "{e}");
}

#[test]
fn a_step_down_of_10_cm_is_corrected_in_the_least_horizon_checked_by_re_integration() {
    use slipc::deadbeat::{conditions, law};
    let map = lowered("e1");
    // E1 corrects the whole trajectory in two steps, the least horizon that can.
    assert_eq!(conditions::least_horizon(&map, 6), Some(map.horizon));
    assert_eq!(map.horizon, 2);
    // `ground[0] = -10 cm`: the ground of the first step and every later one is 10 cm down.
    let on = map.on_ground(&[-0.1]).unwrap();
    assert_eq!(on.ground(), &[-0.1, -0.1]);
    let x0 = map.reference_apexes[0];
    let sol = law::solve(&on, &x0, &law::config(&on)).unwrap();

    // Independent re-integration: the model itself, at a finer accuracy than the solver's,
    // on the same ground, from the solved controls.
    let mut slip = map.slip.clone();
    slip.accuracy = slip.accuracy.fine();
    let records = slip
        .records_on(map.chart, &x0, &sol.chart_controls, &[-0.1, -0.1])
        .unwrap();
    let l = slip.params.leg();
    for (j, r) in records.iter().enumerate() {
        // The foot meets the ground of its step: touchdown at z - l cos(theta) = -0.1.
        let foot_z = r.touchdown.pos[2] - l * r.controls.theta.cos();
        assert!((foot_z + 0.1).abs() < 1e-12, "step {j}: foot at {foot_z}");
        assert!(r.stance.iter().all(|s| s.pos[2] > -0.1));
    }
    let reached = records[1].apex.to_array();
    let target = map.target_apex.to_array();
    // Every criterion (all five final-apex components) to the solver's bound in its units.
    for (i, row) in sol.residuals.iter().take(5).enumerate() {
        let miss = reached[i] - target[i];
        assert!(
            miss.abs() <= row.bound,
            "{}: missed by {miss:e}, bound {:e}",
            row.equation,
            row.bound
        );
    }
    // The terrain matters: on flat ground the same controls cannot even touch down (the leg
    // is set for a ground 10 cm lower).
    let flat = slip.rn_in(map.chart, &x0, &sol.chart_controls).unwrap_err();
    assert!(
        matches!(flat.leave, Leave::TouchdownUnreachable { .. }),
        "{flat}"
    );
}

/// A scratch file of this test binary (removed by the caller's `remove_file`).
fn scratch(name: &str, text: &str) -> std::path::PathBuf {
    let path = std::env::temp_dir().join(format!("slipc-terrain-{}-{name}", std::process::id()));
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn a_bad_terrain_file_gets_a_located_error() {
    let path = scratch("bad.txt", "# heights\n0\n  -10 kg\n");
    let p = path.to_str().unwrap();
    let (status, out, _) = common::slipc(&["simulate", "specs/e1.slip", "--terrain", p, "--json"]);
    std::fs::remove_file(&path).unwrap();
    assert_eq!(status, 2, "{out}");
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    let e = &doc["error"];
    assert_eq!(e["code"], "terrain");
    assert_eq!(
        (e["line"].as_u64(), e["column"].as_u64()),
        (Some(3), Some(3))
    );
    let message = e["message"].as_str().unwrap();
    assert!(
        message.contains("line 3, column 3: expected one height per line")
            && message.contains("found `-10 kg`"),
        "{message}"
    );
    // A distribution that is not one, in words, before anything runs.
    let (status, _, err) = common::slipc(&[
        "simulate",
        "specs/e1.slip",
        "--terrain",
        "random:cauchy:1cm",
    ]);
    assert_eq!(status, 2);
    assert!(
        err.contains("not a distribution of a random profile"),
        "{err}"
    );
}

#[test]
fn a_ground_higher_than_the_body_can_reach_says_so() {
    let (status, out, _) = common::slipc(&[
        "solve",
        "specs/e1.slip",
        "--perturb",
        "ground[0]=10cm",
        "--json",
    ]);
    assert_eq!(status, 1, "{out}");
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    let message = doc["error"]["message"].as_str().unwrap();
    assert!(
        message.contains("is higher than the leg can meet it"),
        "{message}"
    );
    // A height for a step beyond the horizon is refused in words.
    let (status, _, err) =
        common::slipc(&["solve", "specs/e1.slip", "--perturb", "ground[2]=-1cm"]);
    assert_eq!(status, 2);
    assert!(err.contains("has a horizon of 2 steps"), "{err}");
}

#[test]
fn simulate_runs_on_a_known_step_down_and_corrects_it() {
    let path = scratch("down.txt", "# a step down of 10 cm that stays\n-10cm\n");
    let p = path.to_str().unwrap();
    let (status, out, err) = common::slipc(&[
        "simulate",
        "specs/e1.slip",
        "--terrain",
        p,
        "--policy",
        "schedule",
        "--steps",
        "4",
        "--json",
    ]);
    std::fs::remove_file(&path).unwrap();
    assert_eq!(status, 0, "{err}");
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    let steps = doc["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 4);
    for s in steps {
        assert_eq!(s["ground"], -0.1);
    }
    // Two steps after the step down the run is back on its reference apex (absolute).
    assert!(
        steps[1]["distance"].as_f64().unwrap() < 1e-8,
        "{}",
        steps[1]
    );
    assert!(
        steps[3]["distance"].as_f64().unwrap() < 1e-8,
        "{}",
        steps[3]
    );
    // A seeded random profile is the same profile every time.
    let run = || {
        common::slipc(&[
            "simulate",
            "specs/e1.slip",
            "--terrain",
            "random:uniform:5mm:seed=7",
            "--steps",
            "3",
            "--json",
        ])
    };
    let (a, b) = (run(), run());
    assert_eq!(a.0, 0, "{}", a.2);
    assert_eq!(a.1, b.1);
    let doc: serde_json::Value = serde_json::from_str(&a.1).unwrap();
    assert!(
        doc["steps"]
            .as_array()
            .unwrap()
            .iter()
            .all(|s| s["ground"].as_f64().unwrap().abs() <= 0.005)
    );
}

#[test]
fn a_domain_slice_over_a_ground_height_holds_the_law_solve_gives() {
    let (status, out, err) = common::slipc(&[
        "domain",
        "specs/e1.slip",
        "--slice",
        "ground[0]=-0.1:0.02,y=-0.05:0.05",
        "--grid",
        "7x3",
        "--json",
    ]);
    assert_eq!(status, 0, "{err}");
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(doc["axes"][0]["name"], "ground[0]");
    // The point (ground[0] = -0.1, y = 0) on the reference's sheet: the controls `solve
    // --perturb ground[0]=-0.1` continues to.
    let point = doc["points"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["i"] == 0 && p["j"] == 1)
        .unwrap();
    let on_sheet_1 = point["solutions"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["sheet"] == 1)
        .expect("the step down is on the reference's sheet");
    let (status, out, err) = common::slipc(&[
        "solve",
        "specs/e1.slip",
        "--perturb",
        "ground[0]=-0.1",
        "--json",
    ]);
    assert_eq!(status, 0, "{err}");
    let solved: serde_json::Value = serde_json::from_str(&out).unwrap();
    for (a, b) in on_sheet_1["controls"]
        .as_array()
        .unwrap()
        .iter()
        .zip(solved["controls"].as_array().unwrap())
    {
        let t = |v: &serde_json::Value| v["theta"].as_f64().unwrap();
        assert!((t(a) - t(b)).abs() < 1e-8, "{a} vs {b}");
    }
    // A ground axis beyond the horizon is refused in words.
    let (status, _, err) = common::slipc(&[
        "domain",
        "specs/e1.slip",
        "--slice",
        "ground[2]=-0.1:0,y=-0.05:0.05",
        "--grid",
        "3x3",
    ]);
    assert_eq!(status, 2);
    assert!(err.contains("has a horizon of 2 steps"), "{err}");
}

/// E1 with the final apex's height measured above the ground the last step left.
const ABOVE_GROUND: &str = r#"
model sprinter {
    mass = 72.7 kg
    leg = 0.97 m
    gravity = 9.81 m/s^2
    spring = linear
}

gait running = fit sprinter {
    contact_time = 0.110 s
    flight_time = 0.141 s
    contact_speed = 8.1 m/s
}

problem above {
    gait = running
    horizon = 2
    correct {
        x
        xd
        y
        yd
        height: z - ground
    }
    synergies {
        kc[0] = kc[1] = kd[1] = k*
    }
}
"#;

#[test]
fn a_criterion_reads_the_ground_just_left_with_exact_derivatives() {
    let spec = slipc::check::check_source(ABOVE_GROUND).unwrap();
    let map = TargetMap::lower(&spec, &spec.problems[0]).unwrap();
    let x0 = map.reference_apexes[0];
    let u = map.reference_unknowns.clone();
    let ground = [-0.04, -0.05];
    let j = map.jacobians_on(&x0, &u, &ground).unwrap();
    let f = |g: &[f64]| -> [f64; 5] {
        let (v, _) = map.values_on(&map.slip.accuracy, &x0, &u, g).unwrap();
        std::array::from_fn(|i| v[i])
    };
    let mut analytic = vec![vec![0.0; 2]; 5];
    let mut numeric = vec![vec![0.0; 2]; 5];
    for c in 0..2 {
        let d = central(&f, &ground, c, 1e-4);
        for r in 0..5 {
            numeric[r][c] = d[r];
            analytic[r][c] = j.f_g[(r, c)];
        }
    }
    assert_close(&analytic, &numeric, "d(z - ground)/dh", 1e-7);
    // The height row is the apex's z less the last step's ground.
    let (v, apexes) = map.values_on(&map.slip.accuracy, &x0, &u, &ground).unwrap();
    assert_eq!(v[4], apexes[2].z - (-0.05));

    // A step down that stays: the law keeps the height above the new ground, so the final
    // apex is 2 cm lower in absolute terms than the reference's (the energy it loses goes
    // into the first step's decompression; 10 cm is beyond this law's domain).
    let on = map.on_ground(&[-0.02]).unwrap();
    let sol = slipc::deadbeat::law::solve(&on, &x0, &slipc::deadbeat::law::config(&on)).unwrap();
    let z = sol.apexes[2].z;
    assert!((z - (map.reference_apexes[2].z - 0.02)).abs() < 1e-9, "{z}");

    // `ground` is a criterion's name only, and a length.
    let bad = ABOVE_GROUND.replace(
        "kc[0] = kc[1] = kd[1] = k*",
        "kc[0] = kc[1] = kd[1] = k* + ground",
    );
    let e = slipc::check::check_source(&bad).unwrap_err();
    assert!(
        format!("{e:?}").contains("only criteria can use")
            || format!("{e:?}").contains("only be used in criteria"),
        "{e:?}"
    );
    let bad = ABOVE_GROUND.replace("height: z - ground", "height: z - ground * 1 s");
    assert!(slipc::check::check_source(&bad).is_err());
}

#[test]
fn the_laws_gains_with_respect_to_the_ground_match_differences_of_solved_laws() {
    use slipc::deadbeat::{gains, law};
    let map = lowered("e1");
    let x0 = map.reference_apexes[0];
    let at = [-0.03];
    let on = map.on_ground(&at).unwrap();
    let sol = law::solve(&on, &x0, &law::config(&on)).unwrap();
    let g = gains::ground_gains(&on, &x0, &sol.unknowns).unwrap();
    assert_eq!((g.nrows(), g.ncols()), (map.dim(), 2));
    // The solved law at the step's heights h0 = h1 = -0.03 ± 1e-4, both columns moved
    // together (the step that stays): dU/dh0 + dU/dh1.
    let solve = |h: f64| {
        let m = map.on_ground(&[h]).unwrap();
        let s = law::solve(&m, &x0, &law::config(&m)).unwrap();
        map.unknowns
            .iter()
            .map(|u| s.chart_controls[u.step][u.index])
            .collect::<Vec<_>>()
    };
    let h = 1e-4;
    let (p, q) = (solve(at[0] + h), solve(at[0] - h));
    for k in 0..map.dim() {
        let fd = (p[k] - q[k]) / (2.0 * h);
        let exact = g[(k, 0)] + g[(k, 1)];
        // The solver's tolerance (1e-10 of the unknown's scale) over h: the differences'
        // noise floor, 1e-6 of the scale.
        let scale = fd.abs().max(exact.abs());
        assert!(
            (exact - fd).abs() <= 2e-5 * scale + 1e-6 * map.unknowns[k].scale,
            "d {} / d h: exact {exact} against differences {fd}",
            map.unknowns[k].name
        );
    }
    assert!(g.amax() > 1.0, "the angles move with the ground");
}

#[test]
fn docs_terrain_prints_what_the_tool_prints() {
    let doc =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/terrain.md")).unwrap();
    let (status, out, _) =
        common::slipc(&["solve", "specs/e1.slip", "--perturb", "ground[0]=-10cm"]);
    assert_eq!(status, 0);
    for line in out.lines().take_while(|l| !l.starts_with("  criterion")) {
        assert!(doc.contains(line), "docs/terrain.md lacks `{line}`");
    }
    let (status, _, err) =
        common::slipc(&["solve", "specs/e1.slip", "--perturb", "ground[0]=10cm"]);
    assert_eq!(status, 1);
    assert!(
        doc.contains(err.trim()),
        "docs/terrain.md lacks `{}`",
        err.trim()
    );
    let (_, out, _) = common::slipc(&[
        "domain",
        "specs/e1.slip",
        "--slice",
        "ground[0]=-0.1:0.02,y=-0.05:0.05",
        "--grid",
        "9x5",
    ]);
    for line in out.lines().take(3) {
        assert!(doc.contains(line), "docs/terrain.md lacks `{line}`");
    }
    let (status, out, _) = common::slipc(&[
        "solve",
        "specs/e1.slip",
        "--perturb",
        "ground[0]=-10cm",
        "--all",
    ]);
    assert_eq!(status, 0);
    let heights = out.lines().find(|l| l.contains("ground heights")).unwrap();
    assert!(doc.contains(heights), "docs/terrain.md lacks `{heights}`");
    let count = out
        .lines()
        .find(|l| l.contains("distinct solutions"))
        .unwrap();
    let head = count.split(':').next().unwrap();
    assert!(doc.contains(head), "docs/terrain.md lacks `{head}`");
}

/// A robustness study on a random terrain: each run meets its own draw (stream `r` of the
/// terrain's seed), and is the closed loop on that profile run alone. Run 0's profile is the
/// one `simulate --terrain` draws for one run of the same text; the study's document says
/// what ground its runs met.
#[test]
fn a_study_on_random_terrain_runs_each_run_on_its_own_draw() {
    use slipc::sim::robust::{self, Noise, StudyConfig, StudyTerrain};
    use slipc::sim::terrain::RandomTerrain;
    use slipc::sim::{Policy, RunConfig, Simulator};
    let map = lowered("lane_change");
    let steps = 4;
    let sim = Simulator::new(&map, steps).unwrap();
    let terrain = RandomTerrain::parse("random:uniform:2cm:seed=5", &|t: &str| {
        slipc::check::units::si_value(t, slipc::check::units::Dim::LENGTH)
            .map_err(|e| e.to_string())
    })
    .unwrap()
    .unwrap();
    assert_eq!(terrain.heights_of_run(steps, 0), terrain.heights(steps));
    assert_ne!(terrain.heights_of_run(steps, 1), terrain.heights(steps));
    let config = StudyConfig {
        steps,
        runs: 6,
        seed: 3,
        noise: Noise([0.0; 5]),
        initial: Default::default(),
        disturbances: Vec::new(),
        terrain: Some(StudyTerrain::Drawn { terrain }),
    };
    for policy in [Policy::FirstStep, Policy::Schedule] {
        let study = robust::study(&sim, &config, policy, &|| {}).unwrap();
        let mut ends = std::collections::BTreeSet::new();
        for (r, o) in study.outcomes.iter().enumerate() {
            let alone = sim
                .clone()
                .with_terrain(terrain.heights_of_run(steps, r))
                .run(&RunConfig {
                    steps,
                    policy,
                    initial: Default::default(),
                    disturbances: Vec::new(),
                })
                .unwrap();
            let distances: Vec<f64> = alone.steps.iter().map(|s| s.distance).collect();
            assert_eq!(o.distances, distances, "run {r} under {policy:?}");
            assert_eq!(o.completed, alone.completed);
            ends.insert(o.steps);
        }
        // The draws differ enough that runs end at different steps: not one ground six times.
        assert!(ends.len() > 1, "{policy:?}: every run took {ends:?} steps");
    }
    let (status, out, _) = common::slipc(&[
        "simulate",
        "specs/lane_change.slip",
        "--terrain",
        "random:uniform:2cm:seed=5",
        "--noise",
        "0",
        "--runs",
        "6",
        "--seed",
        "3",
        "--steps",
        "4",
        "--json",
    ]);
    assert_eq!(status, 0);
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(doc["terrain"]["kind"], "drawn");
    assert_eq!(doc["terrain"]["distribution"], "uniform");
    assert_eq!(doc["terrain"]["amplitude"], 0.02);
    assert_eq!(doc["terrain"]["seed"], 5);
    let first = robust::study(&sim, &config, Policy::FirstStep, &|| {}).unwrap();
    assert_eq!(
        doc["policies"][0]["completed"].as_u64(),
        Some(first.completed as u64)
    );
}

/// docs/terrain.md's table of the lateral two-step strategy on rough ground is the tool's:
/// every count is a 100-run study with the ground the only perturbation.
#[test]
fn docs_terrain_table_of_runs_over_rough_ground_is_the_tools() {
    let doc =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/terrain.md")).unwrap();
    let head = "| amplitude | E1, first-step | E1, schedule | lane change, first-step | lane change, schedule |";
    let at = doc.find(head).expect("the table is on the page");
    let rows: Vec<Vec<String>> = doc[at..]
        .lines()
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .map(|l| {
            l.trim_matches('|')
                .split('|')
                .map(|c| c.trim().to_string())
                .collect()
        })
        .collect();
    assert_eq!(rows.len(), 5);
    for row in &rows {
        let amplitude = row[0].replace(' ', "");
        let mut counts = Vec::new();
        for spec in ["specs/e1.slip", "specs/lane_change.slip"] {
            let terrain = format!("random:uniform:{amplitude}");
            let (status, out, err) = common::slipc(&[
                "simulate",
                spec,
                "--terrain",
                &terrain,
                "--noise",
                "0",
                "--runs",
                "100",
                "--steps",
                "6",
                "--json",
            ]);
            assert_eq!(status, 0, "{err}");
            let d: serde_json::Value = serde_json::from_str(&out).unwrap();
            for p in d["policies"].as_array().unwrap() {
                counts.push(p["completed"].as_u64().unwrap().to_string());
            }
        }
        assert_eq!(&row[1..], &counts[..], "the {amplitude} row");
    }
}

#[test]
fn solve_all_on_uneven_ground_finds_every_solution_the_map_holds_and_names_their_sheets() {
    // `solve --all` with ground heights searches on the map on that ground and names each
    // solution by its path back, in apex and heights together, to the reference on flat
    // ground: the domain map's rule, so both say the same at every point of a ground slice.
    let (status, out, err) = common::slipc(&[
        "domain",
        "specs/e1.slip",
        "--slice",
        "ground[0]=-0.1:0.02,y=-0.05:0.05",
        "--grid",
        "5x3",
        "--json",
    ]);
    assert_eq!(status, 0, "{err}");
    let map_doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    let theta = |s: &serde_json::Value| s["controls"][0]["theta"].as_f64().unwrap();
    let sheets = |list: &serde_json::Value| {
        let mut v: Vec<(i64, f64)> = list
            .as_array()
            .unwrap()
            .iter()
            .map(|s| (s["sheet"].as_i64().unwrap_or(0), theta(s)))
            .collect();
        v.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
        v
    };
    for p in map_doc["points"].as_array().unwrap() {
        let (g, y) = (
            p["value"][0].as_f64().unwrap(),
            p["value"][1].as_f64().unwrap(),
        );
        let perturb = format!("ground[0]={g:?},y={y:?}");
        let (status, out, err) = common::slipc(&[
            "solve",
            "specs/e1.slip",
            "--perturb",
            &perturb,
            "--all",
            "--json",
        ]);
        assert_eq!(status, 0, "{perturb}: {err}");
        let all: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(all["ground"], serde_json::json!([g, g]), "{perturb}");
        let (a, b) = (sheets(&p["solutions"]), sheets(&all["solutions"]));
        assert_eq!(a.len(), b.len(), "{perturb}: map {a:?}, --all {b:?}");
        for ((sa, ta), (sb, tb)) in a.iter().zip(&b) {
            assert_eq!(sa, sb, "{perturb}: map {a:?}, --all {b:?}");
            assert!((ta - tb).abs() < 1e-8, "{perturb}: theta {ta} vs {tb}");
        }
    }
    // Every solution at a 10 cm step down meets the criteria re-integrated at a finer
    // accuracy on that ground with the foot on it at each touchdown (an independent truth),
    // and the straight one is `solve`'s.
    use slipc::deadbeat::law;
    let map = lowered("e1");
    let on = map.on_ground(&[-0.1]).unwrap();
    let x0 = map.reference_apexes[0];
    let (status, out, err) = common::slipc(&[
        "solve",
        "specs/e1.slip",
        "--perturb",
        "ground[0]=-10cm",
        "--all",
        "--json",
    ]);
    assert_eq!(status, 0, "{err}");
    let all: serde_json::Value = serde_json::from_str(&out).unwrap();
    let found = all["solutions"].as_array().unwrap();
    assert_eq!(found.len(), 3, "{all}");
    let straight = law::solve(&on, &x0, &law::config(&on)).unwrap();
    let mut slip = map.slip.clone();
    slip.accuracy = slip.accuracy.fine();
    let l = slip.params.leg();
    let target = map.target_apex.to_array();
    for s in found {
        let controls: Vec<Vec<f64>> = s["chart_controls"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| {
                c.as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_f64().unwrap())
                    .collect()
            })
            .collect();
        if s["straight"] == true {
            assert_eq!(s["sheet"], 1);
            for (a, b) in controls
                .iter()
                .flatten()
                .zip(straight.chart_controls.iter().flatten())
            {
                assert!((a - b).abs() <= 1e-9 * b.abs().max(1.0), "{a} vs {b}");
            }
        }
        let records = slip
            .records_on(map.chart, &x0, &controls, &[-0.1, -0.1])
            .unwrap();
        for r in &records {
            let foot_z = r.touchdown.pos[2] - l * r.controls.theta.cos();
            assert!((foot_z + 0.1).abs() < 1e-12, "foot at {foot_z}");
        }
        let reached = records[1].apex.to_array();
        for (i, row) in straight.residuals.iter().take(5).enumerate() {
            let miss = reached[i] - target[i];
            assert!(
                miss.abs() <= row.bound,
                "sheet {}: {} missed by {miss:e}",
                s["sheet"],
                row.equation
            );
        }
    }
    // A height beyond the horizon is refused by --all as by `solve`.
    let (status, _, err) = common::slipc(&[
        "solve",
        "specs/e1.slip",
        "--perturb",
        "ground[2]=-1cm",
        "--all",
    ]);
    assert_eq!(status, 2);
    assert!(err.contains("has a horizon of 2 steps"), "{err}");
}
