//! The spec commands as a user runs them: `check` reports for every spec (snapshots and exit
//! codes), `gait`, `solve` (answers, folds, errors), `fmt --check`, and spec errors in text
//! and JSON.

use crate::common;
use common::{rounded, slipc};

use serde_json::Value;

/// Every spec, and whether all three conditions hold for its (first) problem.
const SPECS: &[(&str, bool)] = &[
    ("alternating", true),
    ("circle", true),
    ("compass", true),
    ("e1", true),
    ("e2", true),
    ("g", true),
    ("lane_change", true),
    ("lane_change_in_place", true),
    ("one_step_path", false),
    ("one_step_trajectory", false),
    ("path", true),
    ("vertical_s1", true),
    ("vertical_s2", true),
    ("vertical_s3", true),
];

#[test]
fn check_reports_every_spec_with_the_right_exit_status() {
    for &(name, holds) in SPECS {
        let path = format!("specs/{name}.slip");
        let (status, text, err) = slipc(&["check", &path]);
        assert_eq!(status, if holds { 0 } else { 1 }, "{name}: {err}");
        insta::assert_snapshot!(format!("check_{name}"), text);
        let (status, json, _) = slipc(&["check", &path, "--json"]);
        assert_eq!(status, if holds { 0 } else { 1 }, "{name} --json");
        let doc: Value = serde_json::from_str(&json).unwrap();
        assert_eq!(doc["schema"], 1);
        assert_eq!(doc["holds"], holds);
        for key in [
            "problem",
            "conditions",
            "rank",
            "singular_values",
            "least_horizon",
        ] {
            assert!(doc.get(key).is_some(), "{name}: {key}");
        }
        let numbers: Vec<u64> = doc["conditions"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["number"].as_u64().unwrap())
            .collect();
        assert_eq!(numbers, [1, 2, 3]);
    }
}

#[test]
fn gait_reports_the_sprinter_fit() {
    let (status, json, _) = slipc(&["gait", "specs/e1.slip", "--json"]);
    assert_eq!(status, 0);
    let doc: Value = serde_json::from_str(&json).unwrap();
    let g = &doc["gaits"][0];
    for key in [
        "controls",
        "apex",
        "contact_time",
        "flight_time",
        "step_length",
        "leg_compression",
        "peak_force",
    ] {
        assert!(g.get(key).is_some(), "{key}");
    }
    insta::assert_json_snapshot!("gait_sprinter", rounded(doc));
    let (status, text, _) = slipc(&["gait", "specs/e1.slip"]);
    assert_eq!(status, 0);
    assert!(text.contains("27.34055"), "{text}");
}

#[test]
fn solve_prints_the_law_and_exits_0() {
    let (status, text, _) = slipc(&["solve", "specs/e1.slip", "--perturb", "y=0.05"]);
    assert_eq!(status, 0);
    // The re-checked residual is integrator noise: assert its size, snapshot the rest.
    let residual: f64 = text
        .lines()
        .find_map(|l| l.strip_prefix("residual max |f - f*| = "))
        .and_then(|r| r.split_whitespace().next())
        .and_then(|r| r.parse().ok())
        .expect("the report states the residual");
    assert!(residual < 1e-10, "{residual}");
    let text: String = text
        .lines()
        .map(|l| {
            if l.starts_with("residual max") {
                "residual max |f - f*| = [below 1e-10]"
            } else {
                l
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    insta::assert_snapshot!("solve_e1_lateral", text);
    let (status, json, _) = slipc(&[
        "solve",
        "specs/e1.slip",
        "--perturb",
        "y=0.05,xd=-0.01",
        "--json",
    ]);
    assert_eq!(status, 0);
    let doc: Value = serde_json::from_str(&json).unwrap();
    assert_eq!(doc["controls"].as_array().map(Vec::len), Some(2));
    assert_eq!(doc["apexes"].as_array().map(Vec::len), Some(3));
    assert!(doc["residual"].as_f64().unwrap() < 1e-9);
    assert!(doc["one_step_distance"].as_f64().unwrap() > 0.0);
}

#[test]
fn a_perturbation_beyond_a_fold_is_reported_as_one() {
    let (status, _, err) = slipc(&["solve", "specs/path.slip", "--perturb", "xd=-0.3"]);
    assert_eq!(status, 1);
    assert!(err.contains("beyond a fold"), "{err}");
    let (status, json, _) = slipc(&["solve", "specs/path.slip", "--perturb", "xd=-0.3", "--json"]);
    assert_eq!(status, 1);
    let doc: Value = serde_json::from_str(&json).unwrap();
    assert_eq!(doc["error"]["code"], "solve.fold");
    let reached = doc["error"]["detail"]["reached"].as_f64().unwrap();
    assert!(reached > 0.0 && reached < 0.05, "{reached}");
}

#[test]
fn solve_rejects_a_non_square_problem_and_bad_perturbations() {
    let (status, _, err) = slipc(&[
        "solve",
        "specs/one_step_trajectory.slip",
        "--perturb",
        "y=0.01",
    ]);
    assert_eq!(status, 1, "{err}");
    assert!(err.contains("condition 1"), "{err}");
    for bad in ["w=0.1", "y=abc", "y"] {
        let (status, _, err) = slipc(&["solve", "specs/e1.slip", "--perturb", bad]);
        assert_eq!(status, 2, "{bad}: {err}");
        assert!(err.contains("--perturb"), "{err}");
    }
    let (status, _, err) = slipc(&["solve", "specs/e1.slip", "--problem", "e9"]);
    assert_eq!(status, 2);
    assert!(err.contains("it has: e1"), "{err}");
}

#[test]
fn spec_errors_point_at_line_and_column_in_text_and_json() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.slip");
    std::fs::write(
        &path,
        "model m {\n    mass = 0.97 m\n    leg = 1 m\n    gravity = 9.81 m/s^2\n}\n",
    )
    .unwrap();
    let p = path.to_string_lossy().into_owned();
    for cmd in ["check", "compile", "gait"] {
        let (status, out, err) = slipc(&[cmd, &p]);
        assert_eq!(status, 2, "{cmd}");
        assert!(out.is_empty());
        assert!(err.contains("mass") && err.contains("2:"), "{cmd}: {err}");
        let (status, out, _) = slipc(&[cmd, &p, "--json"]);
        assert_eq!(status, 2);
        let doc: Value = serde_json::from_str(&out).unwrap();
        assert_eq!(doc["schema"], 1);
        assert_eq!(doc["error"]["line"], 2);
        assert!(doc["error"]["code"].as_str().unwrap().starts_with('E'));
    }
    let (status, _, err) = slipc(&["check", "no/such/file.slip"]);
    assert_eq!(status, 2);
    assert!(err.contains("cannot read"), "{err}");
}

#[test]
fn fmt_check_accepts_every_spec() {
    let mut args = vec!["fmt".to_string(), "--check".to_string()];
    for &(name, _) in SPECS {
        args.push(format!("specs/{name}.slip"));
    }
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let (status, _, err) = slipc(&refs);
    assert_eq!(status, 0, "{err}");
}

#[test]
fn an_impossible_gait_is_a_spec_error_that_says_which_condition_fails() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fast.slip");
    let text = std::fs::read_to_string("specs/e1.slip")
        .unwrap()
        .replace("contact_speed = 8.1 m/s", "contact_speed = 50 m/s");
    std::fs::write(&path, text).unwrap();
    let p = path.to_string_lossy().into_owned();
    let (status, out, err) = slipc(&["check", &p]);
    assert_eq!(status, 2, "{out}");
    assert!(
        err.contains("gait `running`") && err.contains("could not"),
        "{err}"
    );
    assert!(!err.contains("NaN"), "{err}");
    let (status, out, _) = slipc(&["gait", &p, "--json"]);
    assert_eq!(status, 2);
    let doc: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(doc["error"]["code"], "gait");
}
