//! The one-step distance in the problem's terms (`one_step_criteria_distance`, and
//! `criteria_distance` per simulated step and in robustness studies), against the closed form
//! of the presets: `trajectory` measures all five components, `path` all but `x`.

use crate::common;

use common::slipc;
use serde_json::Value;

fn json(args: &[&str]) -> Value {
    let mut a = args.to_vec();
    a.push("--json");
    let (status, out, err) = slipc(&a);
    assert_eq!(status, 0, "{args:?}: {err}");
    serde_json::from_str(&out).unwrap()
}

/// `sqrt(sum (a_k - b_k)^2)` over the named components.
fn over(a: &Value, b: &Value, names: &[&str]) -> f64 {
    names
        .iter()
        .map(|n| (a[n].as_f64().unwrap() - b[n].as_f64().unwrap()).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[test]
fn simulated_steps_measure_the_criteria_of_the_preset() {
    let all = ["x", "xd", "y", "yd", "z"];
    for (spec, names) in [
        ("specs/e1.slip", &all[..]),
        ("specs/path.slip", &["xd", "y", "yd", "z"][..]),
    ] {
        let doc = json(&[
            "simulate",
            spec,
            "--perturb",
            "y=0.01,xd=-0.003",
            "--steps",
            "4",
        ]);
        for s in doc["steps"].as_array().unwrap() {
            let expected = over(&s["apex"], &s["reference"], names);
            let got = s["criteria_distance"].as_f64().unwrap();
            assert!(
                (got - expected).abs() <= 1e-12 * expected.max(1.0),
                "{spec}: {got} {expected}"
            );
            let full = over(&s["apex"], &s["reference"], &all);
            assert!((s["distance"].as_f64().unwrap() - full).abs() <= 1e-12 * full.max(1.0));
        }
        if spec.contains("path") {
            // Past the horizon the path is corrected exactly while the runner has drifted
            // along the track: the criteria distance is 0 to the tolerances, the full one not.
            let last = doc["steps"].as_array().unwrap().last().unwrap();
            assert!(last["criteria_distance"].as_f64().unwrap() < 1e-9);
            assert!(last["distance"].as_f64().unwrap() > 1e-3);
        }
    }
}

#[test]
fn solve_reports_both_distances() {
    let doc = json(&["solve", "specs/path.slip", "--perturb", "xd=-0.003"]);
    let a1 = &doc["apexes"][1];
    let r1 = &doc["reference_apexes"][1];
    let h = over(a1, r1, &["xd", "y", "yd", "z"]);
    assert!((doc["one_step_criteria_distance"].as_f64().unwrap() - h).abs() < 1e-12);
    let full = over(a1, r1, &["x", "xd", "y", "yd", "z"]);
    assert!((doc["one_step_distance"].as_f64().unwrap() - full).abs() < 1e-12);
    assert!(
        full > 1e-3,
        "the path problem leaves the along-track position free"
    );
}

#[test]
fn robustness_studies_summarise_the_criteria_distance() {
    let doc = json(&[
        "simulate",
        "specs/path.slip",
        "--noise",
        "0.0005",
        "--runs",
        "8",
        "--steps",
        "3",
        "--policy",
        "first-step",
    ]);
    let p = &doc["policies"][0];
    let (c, d) = (&p["criteria_distance"], &p["distance"]);
    assert_eq!(c["count"], d["count"]);
    // Dropping a component can only shrink a Euclidean distance.
    assert!(c["max"].as_f64().unwrap() <= d["max"].as_f64().unwrap());
    assert!(c["mean"].as_f64().unwrap() < d["mean"].as_f64().unwrap());
}
