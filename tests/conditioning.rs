//! Conditioning in words (issue 27, item 5): `slipc check` warns where condition 3 holds but
//! only just — `sigma_min / sigma_max` of the scaled `df/dU` below 1e-6 — and where that size of
//! singular value decides the least horizon; a well-conditioned problem gets no warning.

use crate::common;

use common::slipc;
use serde_json::Value;

#[test]
fn check_warns_when_condition_3_holds_only_just() {
    // Fifty steps of the sprinter: sigma_min / sigma_max = 3.5e-8 at the reference.
    let args = [
        "check",
        "specs/long_horizon.slip",
        "--set",
        "long_horizon.horizon=50",
    ];
    let (status, out, err) = slipc(&args);
    assert_eq!(status, 0, "{err}");
    assert!(out.contains("condition 3 holds"), "{out}");
    assert!(
        out.contains("warning: df/dU is ill-conditioned at the reference"),
        "{out}"
    );
    let (_, out, _) = slipc(&[&args[..], &["--json"]].concat());
    let doc: Value = serde_json::from_str(&out).unwrap();
    let warnings = doc["warnings"].as_array().unwrap();
    assert!(
        warnings
            .iter()
            .any(|w| w.as_str().unwrap().contains("3.54e-8 of the largest")),
        "{doc}"
    );
    let sv = doc["singular_values"].as_array().unwrap();
    let ratio = sv.last().unwrap().as_f64().unwrap() / sv[0].as_f64().unwrap();
    assert!(ratio < 1e-6, "{ratio}");
}

#[test]
fn a_well_conditioned_problem_gets_no_warning() {
    let (status, out, err) = slipc(&["check", "specs/e1.slip", "--json"]);
    assert_eq!(status, 0, "{err}");
    let doc: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(doc["warnings"], Value::Array(Vec::new()), "{doc}");
}

#[test]
fn solve_reports_each_row_in_its_own_units_within_what_the_tolerance_bounds() {
    let (status, out, err) = slipc(&["solve", "specs/e1.slip", "--perturb", "y=0.05", "--json"]);
    assert_eq!(status, 0, "{err}");
    let doc: Value = serde_json::from_str(&out).unwrap();
    let rows = doc["residuals"].as_array().unwrap();
    // E1: five criteria (x, xd, y, yd, z of the second apex) and three synergies.
    assert_eq!(rows.len(), 8, "{doc}");
    assert!(rows[..5].iter().all(|r| r["kind"] == "criterion"), "{doc}");
    assert!(rows[5..].iter().all(|r| r["kind"] == "synergy"), "{doc}");
    let mut largest: f64 = 0.0;
    for r in rows {
        let (v, bound) = (
            r["residual"].as_f64().unwrap(),
            r["bound"].as_f64().unwrap(),
        );
        // Within the bound, up to the finer re-evaluation's own difference (1e-11 m).
        assert!(v.abs() <= bound + 1e-11, "{r}");
        largest = largest.max(v.abs());
    }
    assert_eq!(largest, doc["residual"].as_f64().unwrap());
    // The x row's scale is 0.057: the default 1e-10 on the scaled row is 1.75e-9 m.
    let x = &rows[0];
    let bound = x["bound"].as_f64().unwrap();
    assert!((bound - 1.75e-9).abs() < 0.01e-9, "{x}");
    let (_, text, _) = slipc(&["solve", "specs/e1.slip", "--perturb", "y=0.05"]);
    assert!(
        text.contains("(the tolerance bounds it by 1.75e-9)"),
        "{text}"
    );
}
