//! Terrain on a declared model (docs/models.md, "The ground"; docs/terrain.md): `ground` in a
//! model's equations is the height of the step's ground, a per-step input with exact
//! derivatives. The declared SLIP (`specs/models/slip3d.slip`) reads it where the built-in
//! SLIP meets the ground, so the two must agree on uneven ground too: the built-in by
//! vertical translation invariance (`model::step::step_on`), the declared model by its own
//! equations, two independent computations of the same step.

use slipc::hybrid::Model;
use slipc::lower::declared::DeclaredMap;
use slipc::model::{Accuracy, Apex, Chart};

use crate::hybrid_slip3d::builtin;

use crate::common::central;

const SPEC: &str = "specs/models/slip3d.slip";

/// A problem on the declared SLIP whose criterion reads `ground`: the apex height above the
/// ground just left, in one step.
const ABOVE: &str = "
problem above {
    gait = running
    horizon = 1
    correct {
        xd
        yd
        height: z - ground
    }
    synergies {
        kc[0] = kc*
    }
}
";

fn text() -> String {
    std::fs::read_to_string(SPEC).expect("spec")
}

fn model_of(text: &str) -> Model {
    let spec = slipc::check::check_source(text).expect("checks");
    spec.hybrid("slip3d").expect("declared").clone()
}

/// The same model with the ground taken out of its equations: the flat text it was before
/// it read `ground`.
fn flat_text() -> String {
    let t = text();
    assert!(
        t.contains("let height = z - ground"),
        "the spec's hip height"
    );
    t.replace("let height = z - ground", "let height = z")
}

/// Points around the gait: apex and controls moved by fixed fractions of wide spans (a
/// deterministic spread, so a failure names its point).
fn points(m: &Model) -> Vec<([f64; 5], [f64; 4])> {
    let x0 = m.reference_coords();
    let u0 = &m.controls;
    (0..24)
        .map(|k| {
            let f = |j: usize| ((k * 7 + j * 3) % 11) as f64 / 5.0 - 1.0;
            (
                [
                    x0[0] + 2.0 * f(0),
                    x0[1] + 1.0 * f(1),
                    x0[2] + 1.0 * f(2),
                    x0[3] + 0.4 * f(3),
                    x0[4] + 0.06 * f(4),
                ],
                [
                    u0[0] + 0.06 * f(5),
                    u0[1] + 0.2 * f(6),
                    u0[2] * (1.0 + 0.2 * f(7)),
                    u0[3] * (1.0 + 0.2 * f(8)),
                ],
            )
        })
        .collect()
}

const GROUNDS: [f64; 4] = [-0.15, -0.04, 0.03, 0.06];

/// On flat ground the model that reads `ground` is its flat text bit for bit: values and
/// Jacobians (`z - 0` is `z`), and the flat text has no ground direction at all.
#[test]
fn on_flat_ground_a_model_reading_ground_is_its_flat_text_bit_for_bit() {
    let m = model_of(&text());
    let flat = model_of(&flat_text());
    assert!(m.reads_ground && !flat.reads_ground);
    assert_eq!(m.directions(), flat.directions() + 1);
    let acc = Accuracy::default();
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let mut compared = 0;
    for (x, u) in points(&m) {
        let a = m.jacobian(&x, &u, &acc).expect("directions");
        let b = flat.jacobian(&x, &u, &acc).expect("directions");
        match (a, b) {
            (Ok(a), Ok(b)) => {
                assert_eq!(bits(&a.next), bits(&b.next), "at {x:?} {u:?}");
                assert_eq!(bits(a.d_coords.as_slice()), bits(b.d_coords.as_slice()));
                assert_eq!(bits(a.d_controls.as_slice()), bits(b.d_controls.as_slice()));
                assert!(b.d_ground.iter().all(|&v| v == 0.0));
                compared += 1;
            }
            (Err(a), Err(b)) => assert_eq!(a.code(), b.code()),
            (a, b) => panic!("at {x:?} {u:?}: {:?} against {:?}", a.is_ok(), b.is_ok()),
        }
    }
    assert!(compared >= 15, "{compared} points in the domain");
}

/// On uneven ground the declared SLIP's step, from its own equations, is the built-in's from
/// translation invariance: apexes to 1e-11 (m, m/s) and `d x_1 / d h` to 1e-9 of its
/// largest entry, at every point and height where either takes the step (then both do).
#[test]
fn on_uneven_ground_the_declared_slip_is_the_builtin_slip() {
    let m = model_of(&text());
    let acc = Accuracy::default();
    let slip = builtin(&m, acc);
    let mut compared = 0;
    for (x, u) in points(&m) {
        for h in GROUNDS {
            let b = slip.rn_jacobian_on(Chart::Angles, &Apex::from_array(x), &[u], &[h]);
            let d = m.jacobian_on(&x, &u, h, &acc).expect("directions");
            match (b, d) {
                (Ok(b), Ok(d)) => {
                    let bx = b.apexes[1].to_array();
                    let dv = bx
                        .iter()
                        .zip(&d.next)
                        .map(|(a, c)| (a - c).abs())
                        .fold(0.0, f64::max);
                    assert!(dv <= 1e-11, "apex differs by {dv:e} at {x:?} {u:?} h {h}");
                    let scale = b.d_ground.amax().max(1e-300);
                    for r in 0..5 {
                        let e = (b.d_ground[(r, 0)] - d.d_ground[r]).abs() / scale;
                        assert!(
                            e <= 1e-9,
                            "d/dh row {r} differs by {e:e} at {x:?} {u:?} h {h}"
                        );
                    }
                    compared += 1;
                }
                (Err(_), Err(_)) => {}
                (b, d) => panic!(
                    "at {x:?} {u:?} h {h} one model takes the step and the other not: built-in {:?}, declared {:?}",
                    b.map(|j| j.apexes[1]),
                    d.map(|j| j.next)
                ),
            }
        }
    }
    assert!(compared >= 60, "{compared} steps compared");
}

/// `d x_1 / d h` of the dual pass is the Richardson-extrapolated central difference of the
/// step in the height, run at a tighter accuracy.
#[test]
fn ground_derivatives_of_a_declared_step_are_richardson_differences() {
    let m = model_of(&text());
    let acc = Accuracy::new(1e-12).expect("accuracy");
    for (x, u) in points(&m).into_iter().take(6) {
        for h in [-0.08, 0.02] {
            let Ok(j) = m.jacobian_on(&x, &u, h, &acc).expect("directions") else {
                continue;
            };
            let f = |g: &[f64]| -> [f64; 5] {
                let n = m.step_on(&x, &u, g[0], &acc).expect("in the domain");
                std::array::from_fn(|r| n[r])
            };
            let fd = central(&f, &[h], 0, 1e-4);
            let scale = j.d_ground.amax().max(1.0);
            for (r, d) in fd.iter().enumerate() {
                let e = (d - j.d_ground[r]).abs() / scale;
                assert!(
                    e <= 1e-7,
                    "row {r}: dual {} against {d} at {x:?} {u:?} h {h}",
                    j.d_ground[r],
                );
            }
        }
    }
}

/// The target map's `F_h` (`df/dh`, every step's height, and in `above` the criterion's own
/// reading of the last one) is the central difference of its values on the heights.
#[test]
fn a_declared_maps_ground_columns_are_differences_of_its_values() {
    let text = text() + ABOVE;
    let spec = slipc::check::check_source(&text).expect("checks");
    for name in ["e1", "above"] {
        let p = spec.declared_problem(name).expect("problem");
        let map = DeclaredMap::lower(&spec, p).expect("lowers");
        let x0 = map.reference_sections[0].clone();
        let ground: Vec<f64> = (0..map.horizon).map(|j| -0.03 + 0.02 * j as f64).collect();
        // At the law's solution on that ground: a point where every step is taken.
        let on = map.on_ground(&ground).expect("reads ground");
        let u = slipc::deadbeat::declared::solve(&on, &x0, &slipc::deadbeat::declared::config(&on))
            .expect("solves")
            .unknowns;
        let j = map.jacobians_on(&x0, &u, &ground).expect("in the domain");
        assert_eq!(j.f_g.ncols(), map.horizon);
        let acc = Accuracy::new(1e-12).expect("accuracy");
        let rows = map.equations.len();
        for step in 0..map.horizon {
            let f = |g: &[f64]| -> [f64; 8] {
                let (v, _) = map.values_on(&acc, &x0, &u, g).expect("in the domain");
                std::array::from_fn(|r| v.get(r).copied().unwrap_or(0.0))
            };
            let fd = central(&f, &ground, step, 1e-4);
            let scale = j.f_g.amax().max(1.0);
            for (r, d) in fd.iter().enumerate().take(rows) {
                let e = (d - j.f_g[(r, step)]).abs() / scale;
                assert!(
                    e <= 1e-7,
                    "{name}: row {r} step {step}: {} against {d}",
                    j.f_g[(r, step)],
                );
            }
        }
    }
}

/// A step down of 10 cm, corrected by E1 on the declared SLIP, is the built-in's law there:
/// the same controls (to 1e-8), and re-integrated on that ground the final section is the
/// target to the solver's tolerance.
#[test]
fn a_step_down_on_the_declared_slip_is_corrected_as_the_builtin_corrects_it() {
    let spec = slipc::check::check_source(&text()).expect("checks");
    let p = spec.declared_problem("e1").expect("problem");
    let map = DeclaredMap::lower(&spec, p)
        .expect("lowers")
        .on_ground(&[-0.1])
        .expect("reads ground");
    assert_eq!(map.ground(), &[-0.1, -0.1]);
    let x0 = map.reference_sections[0].clone();
    let d = slipc::deadbeat::declared::solve(&map, &x0, &slipc::deadbeat::declared::config(&map))
        .expect("solves");
    let b_map = crate::common::lowered("e1")
        .on_ground(&[-0.1])
        .expect("ground");
    let b = slipc::deadbeat::law::solve(
        &b_map,
        &b_map.reference_apexes[0],
        &slipc::deadbeat::law::config(&b_map),
    )
    .expect("solves");
    for (step, (dc, bc)) in d.controls.iter().zip(&b.controls).enumerate() {
        let bc = bc.to_array();
        for k in 0..4 {
            let scale = bc[k].abs().max(1.0);
            assert!(
                (dc[k] - bc[k]).abs() <= 1e-8 * scale,
                "step {step} control {k}: declared {} built-in {}",
                dc[k],
                bc[k]
            );
        }
    }
    // Re-integrated at a tighter accuracy on the ground it was solved for.
    let fine = Accuracy::new(1e-12).expect("accuracy");
    let again = map
        .sections_on(&fine, &x0, &d.controls, &[-0.1])
        .expect("in the domain");
    let target = &map.reference_sections[2];
    for (a, t) in again[2].iter().zip(target) {
        assert!(
            (a - t).abs() <= 1e-9,
            "final section {a} against target {t}"
        );
    }
    // The step down lowers the middle apex by the height, as the built-in's does.
    assert!((again[1][4] - b.apexes[1].z).abs() <= 1e-9);
}

/// A model whose equations never read `ground` cannot feel a height: asked for one, slipc
/// says so in words (never solves it as flat ground).
#[test]
fn a_model_that_never_reads_ground_is_refused_a_height() {
    let text = std::fs::read_to_string("specs/models/damped_slip.slip").expect("spec");
    let spec = slipc::check::check_source(&text).expect("checks");
    let p = spec.declared_problem("e1").expect("problem");
    let map = DeclaredMap::lower(&spec, p).expect("lowers");
    assert!(!map.model().reads_ground);
    let e = map.on_ground(&[-0.05]).expect_err("refused");
    let msg = e.to_string();
    assert!(msg.contains("never reads `ground`"), "{msg}");
    // Flat ground is every model's.
    assert!(map.on_ground(&[0.0]).is_ok());
    let (code, _, err) = crate::common::slipc(&[
        "solve",
        "specs/models/damped_slip.slip",
        "--problem",
        "e1",
        "--perturb",
        "ground[0]=-5cm",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("never reads `ground`"), "{err}");
}

/// `ground` is a built-in name of a model's equations: declaring it is refused, and a
/// synergy (controls only) cannot read it.
#[test]
fn ground_is_a_built_in_name_of_a_model() {
    let declared = text().replace(
        "discrete fy = 0 m",
        "discrete fy = 0 m\n    discrete ground = 0 m",
    );
    let e = slipc::check::check_source(&declared).expect_err("refused");
    assert!(
        format!("{e:?}").contains("`ground` is the height of the step's ground"),
        "{e:?}"
    );
    let synergy = text()
        + "
problem bad {
    gait = running
    horizon = 2
    correct = trajectory
    synergies {
        kc[0] = kc* + 1000 N/m^2 * ground
        kc[1] = kd[1] = kc*
    }
}
";
    let e = slipc::check::check_source(&synergy).expect_err("refused");
    assert!(
        format!("{e:?}").contains("which only criteria can use"),
        "{e:?}"
    );
}

/// A domain map over (ground height, lateral offset) on the declared SLIP holds the
/// built-in's law: where either names a point of the reference's sheet, both do, with the
/// same controls and one-step distance.
#[test]
fn a_domain_over_the_ground_on_the_declared_slip_is_the_builtins() {
    let dir = std::env::temp_dir().join(format!("slipc-terrain-declared-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch");
    let run = |spec: &str, problem: &[&str], out: &str| -> Vec<Vec<String>> {
        let csv = dir.join(out);
        let csv = csv.to_str().expect("utf-8");
        let mut args = vec!["domain", spec];
        args.extend_from_slice(problem);
        args.extend_from_slice(&[
            "--slice",
            "ground[0]=-0.2:0.1,y=-0.3:0.3",
            "--grid",
            "7x7",
            "--csv",
            csv,
        ]);
        let (code, _, err) = crate::common::slipc(&args);
        assert_eq!(code, 0, "{err}");
        std::fs::read_to_string(csv)
            .expect("csv")
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect()
    };
    let declared = run(SPEC, &["--problem", "e1"], "declared.csv");
    let builtin = run("specs/e1.slip", &[], "builtin.csv");
    let sheet_one = |rows: &[Vec<String>]| -> Vec<(String, String, f64, f64, f64)> {
        rows.iter()
            .filter(|r| r[6] == "1")
            .map(|r| {
                let v = |k: usize| r[k].parse::<f64>().expect("number");
                (r[0].clone(), r[1].clone(), v(7), v(8), v(11))
            })
            .collect()
    };
    let (d, b) = (sheet_one(&declared), sheet_one(&builtin));
    assert!(d.len() >= 10, "{} points of sheet 1", d.len());
    assert_eq!(
        d.iter().map(|p| (&p.0, &p.1)).collect::<Vec<_>>(),
        b.iter().map(|p| (&p.0, &p.1)).collect::<Vec<_>>(),
        "the points of the reference's sheet"
    );
    for (p, q) in d.iter().zip(&b) {
        assert!(
            (p.2 - q.2).abs() <= 1e-7,
            "one-step distance at {:?}",
            (&p.0, &p.1)
        );
        assert!((p.3 - q.3).abs() <= 1e-8, "theta0 at {:?}", (&p.0, &p.1));
        assert!((p.4 - q.4).abs() <= 1e-8 * q.4, "kd0 at {:?}", (&p.0, &p.1));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// docs/models.md ("The ground") shows what its command prints, and the refusal it quotes.
#[test]
fn docs_models_md_shows_the_declared_step_down_as_slipc_prints_it() {
    let doc = std::fs::read_to_string("docs/models.md").expect("docs/models.md");
    let command = "slipc solve specs/models/slip3d.slip --problem e1 --perturb 'ground[0]=-10cm'";
    let (code, out, err) = crate::common::slipc(&[
        "solve",
        SPEC,
        "--problem",
        "e1",
        "--perturb",
        "ground[0]=-10cm",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        doc.contains(&format!("```sh\n{command}\n```\n\n```text\n{out}```")),
        "docs/models.md's step down differs from what slipc prints:\n{out}"
    );
    let (_, _, err) = crate::common::slipc(&[
        "solve",
        "specs/models/damped_slip.slip",
        "--problem",
        "e1",
        "--perturb",
        "ground[0]=-5cm",
    ]);
    let quoted =
        "model `damped_slip` never reads\n  `ground`, so its steps cannot feel a ground height";
    assert!(doc.contains(quoted), "the quoted refusal");
    assert!(err.contains(&quoted.replace("\n  ", " ")), "{err}");
}

/// `simulate --terrain` on the declared SLIP is the built-in's run over the same profile: the
/// plan of every step sees the heights of the steps it plans, each step is taken on its own
/// height, and the sections and controls are the built-in's to the integrators' accuracy.
#[test]
fn a_run_over_a_known_profile_on_the_declared_slip_is_the_builtins() {
    use slipc::deadbeat::law::Perturbation;
    use slipc::sim::declared::DeclaredRunConfig;
    use slipc::sim::{Policy, RunConfig, Simulator};
    let built = crate::common::lowered("e1");
    let spec = crate::declared_problems::slip3d_at_builtin_gait(&built);
    let p = spec.declared_problem("e1").expect("problem");
    let decl = DeclaredMap::lower(&spec, p).expect("lowers");
    let steps = 6;
    // Schedules on heights that change where a schedule starts. (E1 cannot correct much of
    // a change between its two steps, nor re-plan from a middle apex far below the flat
    // reference along the straight path: both models stop at the same point of the same
    // continuation there, as `tests/terrain.rs` runs the built-in.)
    let policy = Policy::Schedule;
    for profile in [vec![-0.1], vec![-0.08, -0.08, -0.04, -0.04, 0.02, 0.02]] {
        let b = Simulator::new(&built, steps)
            .expect("simulator")
            .with_terrain(profile.clone())
            .run(&RunConfig {
                steps,
                policy,
                initial: Perturbation([0.0; 5]),
                disturbances: vec![],
            })
            .expect("runs");
        let d = slipc::sim::declared::run(
            &decl,
            &DeclaredRunConfig {
                steps,
                policy,
                initial: vec![0.0; 5],
                disturbances: vec![],
                ground: profile.clone(),
            },
        )
        .expect("runs");
        assert!(
            b.completed && d.completed,
            "{:?} {:?}",
            b.stopped,
            d.stopped
        );
        for (sb, sd) in b.steps.iter().zip(&d.steps) {
            assert_eq!(
                sd.ground,
                slipc::model::map::ground_at(&profile, sd.step - 1)
            );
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
        }
        // Seen ground is corrected: two steps after the last change the gait's apex height.
        let last = d.steps.last().expect("steps");
        assert!((last.section[4] - decl.reference_sections[0][4]).abs() < 1e-8);
    }
    // Re-sampled for figures on the same ground: the dense samples of the first step are
    // the step on its height, not on flat ground.
    let run = slipc::sim::declared::run(
        &decl,
        &DeclaredRunConfig {
            steps: 3,
            policy: Policy::FirstStep,
            initial: vec![0.0; 5],
            disturbances: vec![],
            ground: vec![-0.05],
        },
    )
    .expect("runs");
    let t = slipc::sim::declared::trajectory(&decl, &run).expect("samples");
    let z = t.names.iter().position(|n| n == "z").expect("z");
    let lowest = |it: &mut dyn Iterator<Item = f64>| it.fold(f64::INFINITY, f64::min);
    let sampled = lowest(&mut t.samples.iter().filter(|s| s.step == 1).map(|s| s.state[z]));
    let first = &run.steps[0];
    let m = decl.model();
    let acc = decl
        .accuracy
        .refined(slipc::sim::declared::DENSE)
        .expect("refined");
    let on = |h: f64| {
        let mut zs = Vec::new();
        m.step_recorded_on(&first.start, &first.controls, h, &acc, &mut |_, _, s| {
            zs.push(s[z])
        })
        .expect("the step");
        lowest(&mut zs.into_iter())
    };
    assert_eq!(sampled.to_bits(), on(-0.05).to_bits());
    assert!((on(0.0) - sampled).abs() > 1e-3, "the flat step differs");
}

/// `reach` on a step down: every apex the built-in's sampling reaches from the reference on a
/// ground 10 cm lower is the declared SLIP's step on that ground under the same controls (an
/// independent integration of the same step), and none is the flat step's.
#[test]
fn reach_on_a_step_down_samples_the_step_on_that_ground() {
    let map = crate::common::lowered("e1");
    let start = map.reference_apexes[0];
    let config = slipc::reach::ReachConfig {
        samples: 300,
        seed: 5,
        ground: -0.1,
    };
    let r = slipc::reach::reach(&map, &start, &map.reference_apexes[1], &config).expect("samples");
    assert_eq!(r.ground, -0.1);
    assert!(r.reached.len() >= 20, "{} in the domain", r.reached.len());
    let m = model_of(&text());
    let acc = Accuracy::default();
    let x = start.to_array();
    for q in r.reached.iter().take(40) {
        let on = m
            .step_on(&x, &q.controls, -0.1, &acc)
            .expect("the declared step");
        let a = q.apex.to_array();
        for (i, (p, d)) in a.iter().zip(&on).enumerate() {
            assert!(
                (p - d).abs() <= 1e-9,
                "component {i}: built-in {p}, declared {d}"
            );
        }
        if let Ok(flat) = m.step(&x, &q.controls, &acc) {
            let moved = flat
                .iter()
                .zip(&a)
                .map(|(f, p)| (f - p).abs())
                .fold(0.0, f64::max);
            assert!(moved > 1e-3, "the flat step reaches the same apex");
        }
    }
    let (code, _, err) =
        crate::common::slipc(&["reach", "specs/e1.slip", "--perturb", "ground[1]=-10cm"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("`reach` takes one step, on ground[0]"),
        "{err}"
    );
}

/// A robustness study of the declared SLIP on random terrain (each run its own draw) is the
/// built-in's study on it, policy for policy: the same noise draws, the same profiles (run `r`
/// on stream `r` of the terrain's seed), the same closed loops; the document says its ground.
#[test]
fn a_declared_study_on_terrain_is_the_builtin_one() {
    let study = |args: &[&str]| -> serde_json::Value {
        let (status, out, err) = crate::common::slipc(args);
        assert_eq!(status, 0, "{err}");
        serde_json::from_str(&out).expect("JSON")
    };
    let tail = [
        "--noise",
        "0.005",
        "--runs",
        "12",
        "--steps",
        "4",
        "--seed",
        "3",
        "--terrain",
        "random:uniform:3cm:seed=4",
        "--json",
    ];
    let d = study(
        &["simulate", SPEC, "--problem", "e1"]
            .into_iter()
            .chain(tail)
            .collect::<Vec<_>>(),
    );
    let b = study(
        &["simulate", "specs/e1.slip"]
            .into_iter()
            .chain(tail)
            .collect::<Vec<_>>(),
    );
    assert_eq!(d["terrain"], b["terrain"]);
    assert_eq!(d["terrain"]["kind"], "drawn");
    let (pd, pb) = (
        d["policies"].as_array().expect("policies"),
        b["policies"].as_array().expect("policies"),
    );
    assert_eq!(pd.len(), pb.len());
    for (x, y) in pd.iter().zip(pb) {
        for k in ["policy", "runs", "completed", "mean_steps"] {
            assert_eq!(x[k], y[k], "{k}: {x} {y}");
        }
        for q in ["count", "mean", "q50", "max"] {
            let (a, c) = (
                x["distance"][q].as_f64().expect("number"),
                y["distance"][q].as_f64().expect("number"),
            );
            assert!(
                (a - c).abs() <= 1e-6 * c.abs().max(1e-3),
                "distance.{q}: {a} {c}"
            );
        }
    }
    // The ground matters: the same study on flat ground is another study.
    let flat = study(&[
        "simulate",
        SPEC,
        "--problem",
        "e1",
        "--noise",
        "0.005",
        "--runs",
        "12",
        "--steps",
        "4",
        "--seed",
        "3",
        "--json",
    ]);
    assert!(flat.get("terrain").is_none());
    assert_ne!(
        flat["policies"][0]["distance"],
        d["policies"][0]["distance"]
    );
}

/// A run's `criteria_distance` reads `ground` as the criterion does: on a held step down,
/// `above` (the apex height above the ground just left) is met at every step, so its
/// distance is 0 there although the absolute apex is lower.
#[test]
fn a_runs_criteria_distance_reads_the_ground_each_step_left() {
    use slipc::sim::Policy;
    use slipc::sim::declared::DeclaredRunConfig;
    let spec = slipc::check::check_source(&(text() + ABOVE)).expect("checks");
    let map = DeclaredMap::lower(&spec, spec.declared_problem("above").expect("problem"))
        .expect("lowers");
    let run = slipc::sim::declared::run(
        &map,
        &DeclaredRunConfig {
            steps: 3,
            policy: Policy::FirstStep,
            initial: vec![0.0; 5],
            disturbances: vec![],
            ground: vec![-0.05],
        },
    )
    .expect("runs");
    assert!(run.completed, "{:?}", run.stopped);
    let z0 = map.reference_sections[0][4];
    for s in &run.steps {
        assert!(
            (s.section[4] - (z0 - 0.05)).abs() < 1e-8,
            "step {}: z {}",
            s.step,
            s.section[4]
        );
        let d = s.criteria_distance.expect("finite");
        assert!(d < 1e-8, "step {}: criteria distance {d}", s.step);
    }
}
