//! Domain maps of problems on declared hybrid models (docs/models.md, "Domain maps"; issue:
//! models written in the language, item 5): the explorer of the built-in maps on a slice of
//! the model's own section coordinates. Checked against the built-in SLIP's map where the
//! declared model is the paper's, by integrating every solution again at a finer accuracy,
//! across windows and thread counts, and for the words of a wrong slice.

use crate::common;

use common::slipc;
use nalgebra::DVector;
use serde_json::Value;
use slipc::lower::declared::DeclaredMap;

fn map_json(args: &[&str]) -> Value {
    let (code, out, err) = slipc(args);
    assert_eq!(code, 0, "{args:?}: {err}");
    serde_json::from_str(&out).expect("a JSON document")
}

fn lowered(path: &str, problem: &str) -> DeclaredMap {
    let text = std::fs::read_to_string(path).expect(path);
    let spec = slipc::check::check_source(&text).expect("the spec checks");
    let p = spec.declared_problem(problem).expect("a declared problem");
    DeclaredMap::lower(&spec, p).expect("lowers")
}

/// A solution's leg directions, one unit vector per step: `(theta, phi)` and
/// `(-theta, phi + pi)` are one direction, written two ways.
fn legs(controls: &Value) -> Vec<[f64; 3]> {
    controls
        .as_array()
        .expect("controls per step")
        .iter()
        .map(|c| {
            // By name (maps, the built-in documents) or in the model's order (a declared
            // problem's `solve`: theta, phi, kc, kd).
            let at = |name: &str, k: usize| c.get(name).or_else(|| c.get(k));
            let (t, p) = (at("theta", 0), at("phi", 1));
            let (t, p) = (t.unwrap().as_f64().unwrap(), p.unwrap().as_f64().unwrap());
            [t.sin() * p.cos(), t.sin() * p.sin(), t.cos()]
        })
        .collect()
}

/// The declared SLIP (specs/models/slip3d.slip, the paper's model written in the language)
/// and the built-in E1 give the same map on the sheets both search: the same points on sheets
/// 1 and 2, each solution the same leg directions, stiffnesses and one-step distance. (The
/// built-in search also finds sheet 3, the dark annulus, whose azimuths turn the leg by about
/// 180 degrees: outside the declared search region of one radian about the reference.)
#[test]
fn the_declared_slip_maps_as_the_builtin_slip_on_the_sheets_both_search() {
    let slice = [
        "--slice",
        "x=-0.5:0.5,y=-0.5:0.5",
        "--grid",
        "5x5",
        "--json",
    ];
    let declared = map_json(&[&["domain", "specs/models/slip3d.slip"][..], &slice].concat());
    let builtin = map_json(&[&["domain", "specs/e1.slip"][..], &slice].concat());
    let mut compared = [0usize; 2];
    for (p, q) in declared["points"]
        .as_array()
        .unwrap()
        .iter()
        .zip(builtin["points"].as_array().unwrap())
    {
        assert_eq!((&p["i"], &p["j"]), (&q["i"], &q["j"]));
        for sheet in [1u64, 2] {
            let on = |v: &Value| -> Vec<Value> {
                v["solutions"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .filter(|s| s["sheet"].as_u64() == Some(sheet))
                    .cloned()
                    .collect()
            };
            let (a, b) = (on(p), on(q));
            assert_eq!(
                a.len(),
                b.len(),
                "sheet {sheet} at ({}, {}): declared {a:?}, built-in {b:?}",
                p["i"],
                p["j"]
            );
            for (s, t) in a.iter().zip(&b) {
                compared[sheet as usize - 1] += 1;
                let (ds, dt) = (
                    s["one_step_distance"].as_f64().unwrap(),
                    t["one_step_distance"].as_f64().unwrap(),
                );
                assert!((ds - dt).abs() <= 1e-8, "distance {ds} vs {dt}");
                for (u, v) in legs(&s["controls"]).iter().zip(legs(&t["controls"])) {
                    for k in 0..3 {
                        assert!((u[k] - v[k]).abs() <= 1e-8, "leg {u:?} vs {v:?}");
                    }
                }
                for (cs, ct) in s["controls"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .zip(t["controls"].as_array().unwrap())
                {
                    for k in ["kc", "kd"] {
                        let (x, y) = (cs[k].as_f64().unwrap(), ct[k].as_f64().unwrap());
                        assert!((x - y).abs() <= 1e-9 * y.abs(), "{k} {x} vs {y}");
                    }
                }
            }
        }
    }
    // Sheet 1 (the tongue) at the x = 0 column's five points, sheet 2 everywhere.
    assert_eq!(compared, [5, 25], "solutions compared on sheets 1 and 2");
}

/// Every solution of a declared map meets its criteria when the model integrates its controls
/// again at a tenth of the tolerance (an independent run of the integrator on a finer grid):
/// the damped SLIP's map on `x, xd`.
#[test]
fn every_declared_map_solution_meets_its_criteria_integrated_again() {
    let doc = map_json(&[
        "domain",
        "specs/models/damped_slip.slip",
        "--slice",
        "x=-0.2:0.2,xd=-0.2:0.2",
        "--grid",
        "5x5",
        "--json",
    ]);
    let map = lowered("specs/models/damped_slip.slip", "e1");
    let names = map.model().control_names();
    let coords = map.coordinate_names();
    let (ax, bx) = (
        coords.iter().position(|c| *c == "x").unwrap(),
        coords.iter().position(|c| *c == "xd").unwrap(),
    );
    let fine = map.accuracy.fine();
    let mut checked = 0;
    for p in doc["points"].as_array().unwrap() {
        let value = p["value"].as_array().unwrap();
        let mut x0 = map.reference_sections[0].clone();
        x0[ax] += value[0].as_f64().unwrap();
        x0[bx] += value[1].as_f64().unwrap();
        for s in p["solutions"].as_array().unwrap() {
            let cs: Vec<Vec<f64>> = s["controls"]
                .as_array()
                .unwrap()
                .iter()
                .map(|c| names.iter().map(|n| c[*n].as_f64().unwrap()).collect())
                .collect();
            let u = DVector::from_iterator(
                map.dim(),
                map.unknowns.iter().map(|k| cs[k.step][k.index] / k.scale),
            );
            let (f, sections) = map.values_at(&fine, &x0, &u).expect("integrates");
            let r = f - map.target();
            // Criteria in m and m/s: the integrator's bound is 1e-10 m per step.
            assert!(
                r.amax() <= 1e-8,
                "point {value:?}: criteria missed by {:e}",
                r.amax()
            );
            let d: f64 = sections[1]
                .iter()
                .zip(&map.reference_sections[1])
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                .sqrt();
            let printed = s["one_step_distance"].as_f64().unwrap();
            assert!((d - printed).abs() <= 1e-8, "distance {d} vs {printed}");
            checked += 1;
        }
    }
    // Every solution the map holds (on this slice, the damped leg's tongue alone).
    assert_eq!(doc["summary"]["solutions"], checked);
    assert!(checked >= 5, "only {checked} solutions checked");
}

/// A point's solutions do not depend on the window: the 5x5 map of x, y in ±0.5 and the 9x9
/// one in ±1 share those 25 points, with the same solutions and sheets; and the thread count
/// never changes the bytes.
#[test]
fn a_declared_map_holds_in_every_window_and_on_any_thread_count() {
    let small = |threads: &str| {
        map_json(&[
            "domain",
            "specs/models/slip3d.slip",
            "--slice",
            "x=-0.5:0.5,y=-0.5:0.5",
            "--grid",
            "5x5",
            "--threads",
            threads,
            "--json",
        ])
    };
    let one = small("1");
    assert_eq!(one, small("2"), "1 and 2 threads");
    let large = map_json(&[
        "domain",
        "specs/models/slip3d.slip",
        "--slice",
        "x=-1:1,y=-1:1",
        "--grid",
        "9x9",
        "--json",
    ]);
    let at = |doc: &Value, v: &Value| -> Vec<(Option<u64>, f64)> {
        let p = doc["points"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| &p["value"] == v)
            .unwrap_or_else(|| panic!("{v} on the grid"));
        let mut s: Vec<(Option<u64>, f64)> = p["solutions"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| {
                (
                    s["sheet"].as_u64(),
                    s["one_step_distance"].as_f64().unwrap(),
                )
            })
            .collect();
        s.sort_by(|a, b| a.1.total_cmp(&b.1));
        s
    };
    for p in one["points"].as_array().unwrap() {
        let (a, b) = (at(&one, &p["value"]), at(&large, &p["value"]));
        assert_eq!(a.len(), b.len(), "at {}: {a:?} vs {b:?}", p["value"]);
        for (s, t) in a.iter().zip(&b) {
            assert_eq!(s.0, t.0, "sheets at {}", p["value"]);
            assert!(
                (s.1 - t.1).abs() <= 1e-8,
                "at {}: {a:?} vs {b:?}",
                p["value"]
            );
        }
    }
}

/// A declared model's slice is read in its own coordinates and units: a name it does not have
/// is refused with its names listed; a bound in a unit of another dimension is refused; one
/// in the coordinate's unit is taken.
#[test]
fn a_declared_slice_is_read_in_the_models_names_and_units() {
    let (code, _, err) = slipc(&[
        "domain",
        "specs/models/walker.slip",
        "--slice",
        "x=-0.1:0.1,y=-0.1:0.1",
        "--grid",
        "3x3",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("`x=-0.1:0.1` is not `name=from:to` (names: xd, y, yd, z, zd, ax, ay)"),
        "{err}"
    );
    let (code, _, err) = slipc(&[
        "domain",
        "specs/models/walker.slip",
        "--slice",
        "xd=-1cm:1cm,z=-1cm:1cm",
        "--grid",
        "3x3",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--slice: xd:"), "{err}");
    let (code, _, err) = slipc(&[
        "domain",
        "specs/models/slip3d.slip",
        "--slice",
        "x=-1cm:1cm",
        "--grid",
        "3x3",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("must name two section coordinates of model `slip3d`"),
        "{err}"
    );
    let doc = map_json(&[
        "domain",
        "specs/models/slip3d.slip",
        "--slice",
        "x=-1cm:1cm,yd=-2cm/s:2cm/s",
        "--grid",
        "3x1",
        "--json",
    ]);
    assert_eq!(doc["axes"][1]["from"], -0.02);
    assert_eq!(doc["summary"]["in_domain"], 3);
}

/// `solve --all` on a declared problem: at `y = 0.1` the declared SLIP's E1 has the built-in
/// E1's solutions on sheets 1 and 2 (the same leg directions and one-step distances to
/// 1e-8), each once, the straight one first and equal to `slipc solve`'s, each meeting its
/// criteria at the finer accuracy it was re-checked at.
#[test]
fn solve_all_on_a_declared_problem_finds_the_builtin_sheets_each_once() {
    let declared = map_json(&[
        "solve",
        "specs/models/slip3d.slip",
        "--perturb",
        "y=0.1",
        "--all",
        "--json",
    ]);
    let builtin = map_json(&[
        "solve",
        "specs/e1.slip",
        "--perturb",
        "y=0.1",
        "--all",
        "--json",
    ]);
    let straight = map_json(&[
        "solve",
        "specs/models/slip3d.slip",
        "--perturb",
        "y=0.1",
        "--json",
    ]);
    let found = declared["solutions"].as_array().unwrap();
    assert!(found[0]["straight"].as_bool().unwrap());
    assert_eq!(found[0]["controls"], straight["controls"]);
    for sheet in [1u64, 2] {
        let on = |doc: &Value| -> Vec<Value> {
            doc["solutions"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|s| s["sheet"].as_u64() == Some(sheet))
                .cloned()
                .collect()
        };
        let (a, b) = (on(&declared), on(&builtin));
        assert_eq!((a.len(), b.len()), (1, 1), "sheet {sheet}: {a:?} vs {b:?}");
        let (da, db) = (
            a[0]["one_step_distance"].as_f64().unwrap(),
            b[0]["one_step_distance"].as_f64().unwrap(),
        );
        assert!((da - db).abs() <= 1e-8, "sheet {sheet}: {da} vs {db}");
        let (la, lb) = (legs(&a[0]["controls"]), legs(&b[0]["controls"]));
        for (u, v) in la.iter().zip(&lb) {
            for k in 0..3 {
                assert!((u[k] - v[k]).abs() <= 1e-8, "sheet {sheet}: {u:?} vs {v:?}");
            }
        }
    }
    for s in found {
        assert!(s["residual"].as_f64().unwrap() <= 1e-9, "{s}");
    }
    // Distinct: no two solutions' controls within 1e-6 of each other.
    let flat = |s: &Value| -> Vec<f64> {
        s["controls"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|c| c.as_array().unwrap().iter().map(|v| v.as_f64().unwrap()))
            .collect()
    };
    for (i, s) in found.iter().enumerate() {
        for t in &found[i + 1..] {
            let d = flat(s)
                .iter()
                .zip(flat(t))
                .map(|(a, b)| (a - b).abs() / a.abs().max(1.0))
                .fold(0.0, f64::max);
            assert!(d > 1e-6, "two solutions the same: {s} and {t}");
        }
    }
}

/// The declared SLIP's leg angles are read only through `sin` and `cos`, so a solution and the
/// same solution with an angle turned by whole turns are one step (`Model::control_periods`);
/// the stiffnesses have no period, nor has an angle read any other way.
#[test]
fn angles_read_only_through_sin_and_cos_have_a_period_of_a_whole_turn() {
    let text = std::fs::read_to_string("specs/models/slip3d.slip").expect("spec");
    let spec = slipc::check::check_source(&text).expect("checks");
    let tau = Some(std::f64::consts::TAU);
    let m = spec.hybrid("slip3d").expect("declared");
    assert_eq!(m.control_periods(), vec![tau, tau, None, None]);
    // The same model with the azimuth also read as a number (a torque-like term that grows
    // with it): no period.
    let read = text.replace(
        "        accel x = 0 m/s^2\n",
        "        accel x = 0 m/s^2 + 0 m/s^2 * phi\n",
    );
    assert_ne!(read, text);
    let spec = slipc::check::check_source(&read).expect("checks");
    let m = spec.hybrid("slip3d").expect("declared");
    assert_eq!(m.control_periods(), vec![tau, None, None, None]);
}

/// The paper's Fig. 7 window on the declared SLIP: the map ends within seconds, and no point
/// holds one solution twice. (The explorer once compared solutions without the azimuth's
/// period: a fold arc that turned `phi[1]` by whole turns added each turn as a new solution,
/// and a 3×3 map of this window ran for hours, its nodes growing without end.)
#[test]
fn the_declared_fig7_window_ends_and_holds_each_solution_once() {
    use std::process::{Command, Stdio};
    use std::time::Duration;
    use wait_timeout::ChildExt;
    let mut child = Command::new(env!("CARGO_BIN_EXE_slipc"))
        .args([
            "domain",
            "specs/models/slip3d.slip",
            "--slice",
            "x=-4:4,y=-4:4",
            "--grid",
            "3x3",
            "--json",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("runs");
    let mut out = child.stdout.take().expect("piped");
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut out, &mut s).map(|_| s)
    });
    // About 2 s on a loaded 2-core machine; the bug it guards against never ended.
    let status = match child.wait_timeout(Duration::from_secs(120)).expect("waits") {
        Some(s) => s,
        None => {
            let _ = child.kill();
            panic!("the 3x3 map of the Fig. 7 window did not end within 120 s");
        }
    };
    assert!(status.success());
    let doc: Value = serde_json::from_str(&reader.join().expect("reads").expect("stdout"))
        .expect("a JSON document");
    let mut solutions = 0;
    for p in doc["points"].as_array().expect("points") {
        let sols = p["solutions"].as_array().expect("solutions");
        solutions += sols.len();
        for (a, s) in sols.iter().enumerate() {
            for t in &sols[a + 1..] {
                let same_legs = legs(&s["controls"])
                    .iter()
                    .zip(legs(&t["controls"]))
                    .all(|(u, v)| u.iter().zip(v).all(|(x, y)| (x - y).abs() < 1e-6));
                let k = |c: &Value| -> Vec<f64> {
                    c.as_array()
                        .expect("steps")
                        .iter()
                        .flat_map(|step| [step["kc"].as_f64(), step["kd"].as_f64()])
                        .map(|v| v.expect("stiffness"))
                        .collect()
                };
                let same_k = k(&s["controls"])
                    .iter()
                    .zip(k(&t["controls"]))
                    .all(|(x, y)| (x - y).abs() <= 1e-6 * y.abs());
                assert!(
                    !(same_legs && same_k),
                    "point ({}, {}) holds one solution twice:\n{s}\n{t}",
                    p["i"],
                    p["j"]
                );
            }
        }
    }
    assert!(solutions >= 9, "{solutions} solutions on 9 points");
}
