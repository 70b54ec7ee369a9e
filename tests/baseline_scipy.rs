//! slipc against the independent scipy integration of `benches/baseline/slip_scipy.py`
//! (adaptive DOP853 with event location, rtol 1e-13) at points far from the reference: a
//! nearly collapsed leg (G's retarded end), a grazing touchdown and a vanishing flight.
//!
//! Needs a Python with scipy: `SLIPC_PYTHON` names it (`.ci/run` makes a virtual environment
//! and sets it), else `python3`. Without scipy the test says so and passes, except in CI
//! (`CI=true`, which `.ci/run` sets), where it fails: CI must not be green with the only
//! independent-integrator test skipped.

use std::process::Command;

use serde_json::{Value, json};
use slipc::model::{Apex, Controls, Linear, Params, Slip};

/// Whether this is a CI run (`CI` set to `true`, `1` or `yes`, as `.ci/run` and the usual CI
/// services set it).
fn in_ci() -> bool {
    std::env::var("CI")
        .is_ok_and(|v| matches!(v.to_ascii_lowercase().as_str(), "true" | "1" | "yes"))
}

fn python() -> Option<String> {
    let exe = std::env::var("SLIPC_PYTHON").unwrap_or_else(|_| "python3".into());
    let ok = Command::new(&exe)
        .args(["-c", "import scipy, numpy"])
        .output()
        .is_ok_and(|o| o.status.success());
    ok.then_some(exe)
}

#[test]
fn far_from_the_reference_slipc_agrees_with_an_independent_scipy_integration() {
    let Some(exe) = python() else {
        assert!(
            !in_ci(),
            "no Python with scipy in CI (CI=true): set SLIPC_PYTHON to one (`.ci/run` makes it)"
        );
        eprintln!("skipped: no Python with scipy (set SLIPC_PYTHON, or pip install scipy numpy)");
        return;
    };
    let deg = std::f64::consts::PI / 180.0;
    let apex = [0.0, 8.2215297685, 0.0, 0.0, 0.8860227091];
    let theta = 27.3405505789 * deg;
    let points = json!([
        // G's law at x = -4.9: the leg compresses to 1.1% of its length.
        {"name": "near_collapse", "apex": apex,
         "controls": [1.1469947150169262, 0.0, 6587.743609459976, 6587.743609460241]},
        // The apex 1e-7 m above touchdown height: a touchdown 0.14 ms after the apex.
        {"name": "grazing_touchdown", "apex": [0.0, 8.22, 0.0, 0.0, 0.97 * theta.cos() + 1e-7],
         "controls": [theta, 0.0, 18773.0, 18773.0]},
        // A soft decompression: liftoff at 1.9 cm/s upwards, an ascent of 2 ms.
        {"name": "vanishing_flight", "apex": apex, "controls": [theta, 0.0, 18773.0, 8500.0]},
        // Lateral and turning, for good measure.
        {"name": "lateral", "apex": [0.1, 7.9, -0.05, 0.3, 0.9],
         "controls": [26.0 * deg, 4.0 * deg, 18000.0, 19500.0]},
    ]);
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("points.json");
    std::fs::write(&file, points.to_string()).unwrap();
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/benches/baseline/slip_scipy.py"
    );
    let out = Command::new(&exe)
        .arg(script)
        .arg("--points")
        .arg(&file)
        .output()
        .expect("python runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let theirs: Value = serde_json::from_slice(&out.stdout).unwrap();
    let slip = Slip::new(Params::SPRINTER, Linear);
    for p in theirs.as_array().unwrap() {
        let v = |k: &str| -> Vec<f64> {
            p[k].as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        };
        let (x, u, next) = (v("apex"), v("controls"), v("next"));
        let x = Apex::from_array([x[0], x[1], x[2], x[3], x[4]]);
        let u = Controls::from_array([u[0], u[1], u[2], u[3]]);
        let ours = slip.r1(&x, &u).unwrap().to_array();
        let name = p["name"].as_str().unwrap();
        for (i, (a, b)) in ours.iter().zip(&next).enumerate() {
            // slipc's bound is 1e-10 m (speeds 3.2e-10 m/s); scipy's rtol 1e-13 adds its own
            // error of a few 1e-12.
            assert!(
                (a - b).abs() <= 1e-10,
                "{name}: component {i}: slipc {a} vs scipy {b}"
            );
        }
        eprintln!(
            "{name}: max difference {:.1e}",
            ours.iter()
                .zip(&next)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
        );
    }
}

/// The declared damped-leg SLIP (`specs/models/damped_slip.slip`, integrated by slipc's
/// general DOP853 pass with declared events) against an independent scipy integration of its
/// physics (`benches/baseline/models_scipy.py`): at its periodic gait, with a stiffer and a
/// softer decompression, a turn, and an apex 1e-6 m above touchdown height.
#[test]
fn the_declared_damped_slip_agrees_with_an_independent_scipy_integration() {
    let Some(exe) = python() else {
        assert!(
            !in_ci(),
            "no Python with scipy in CI (CI=true): set SLIPC_PYTHON to one (`.ci/run` makes it)"
        );
        eprintln!("skipped: no Python with scipy (set SLIPC_PYTHON, or pip install scipy numpy)");
        return;
    };
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/specs/models/damped_slip.slip"
    ))
    .unwrap();
    let spec = slipc::check::check_source(&text).unwrap();
    let m = spec.hybrid("damped_slip").unwrap();
    let p = |n: &str| m.params.iter().find(|(k, _, _)| k == n).unwrap().1;
    let params = json!({"mass": p("mass"), "leg": p("leg"), "gravity": p("gravity"), "damping": p("damping")});
    let x0 = m.reference_coords();
    let u0 = m.controls.clone();
    let low = p("leg") * u0[0].cos() + 1e-6;
    let points = json!([
        {"name": "periodic", "apex": x0, "controls": u0},
        {"name": "stiff_push", "apex": x0, "controls": [u0[0], 0.0, u0[2], 1.4 * u0[3]]},
        {"name": "soft_push", "apex": [0.0, 8.0, 0.0, 0.0, 0.9], "controls": [u0[0], 0.0, 21000.0, 15000.0]},
        {"name": "turning", "apex": [0.2, 8.5, -0.1, 0.6, 0.95], "controls": [0.5, 0.1, 20000.0, 26000.0]},
        {"name": "grazing_touchdown", "apex": [0.0, x0[1], 0.0, 0.0, low], "controls": u0},
    ]);
    let points: Vec<Value> = points
        .as_array()
        .unwrap()
        .iter()
        .map(|q| {
            let mut q = q.clone();
            q["model"] = json!("damped_slip");
            q["params"] = params.clone();
            q
        })
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("points.json");
    std::fs::write(&file, Value::from(points).to_string()).unwrap();
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/benches/baseline/models_scipy.py"
    );
    let out = Command::new(&exe)
        .arg(script)
        .arg("--points")
        .arg(&file)
        .output()
        .expect("python runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let theirs: Value = serde_json::from_slice(&out.stdout).unwrap();
    for q in theirs.as_array().unwrap() {
        let v = |k: &str| -> Vec<f64> {
            q[k].as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        };
        let (x, u, next) = (v("apex"), v("controls"), v("next"));
        let ours = m.step(&x, &u, &slipc::model::Accuracy::default()).unwrap();
        let name = q["name"].as_str().unwrap();
        let worst = ours
            .iter()
            .zip(&next)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            worst <= 1e-9,
            "{name}: slipc {ours:?} vs scipy {next:?} ({worst:e})"
        );
        eprintln!("{name}: max difference {worst:.1e}");
    }
}
