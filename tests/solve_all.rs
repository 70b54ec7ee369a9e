//! `slipc solve --all`: every distinct solution a stated global search finds at an apex
//! (docs/cli.md, "All solutions": Newton from the straight answer, the reference apex's other
//! solutions continued, deflated Newton from seeded starts). The search must find every
//! solution the 41×41 Fig. 7 domain map holds at the apexes named in issue 27 (and at others),
//! never list one solution twice (angles modulo whole turns, `(theta, phi)` = `(-theta, phi +
//! pi)`), re-check each at a finer accuracy, and give `slipc solve`'s answer as the straight one.

use crate::common;

use std::path::Path;
use std::sync::OnceLock;

use common::slipc;
use serde_json::Value;

fn json(args: &[&str]) -> (i32, Value, String) {
    let (status, out, err) = slipc(args);
    let v = serde_json::from_str(&out).unwrap_or(Value::Null);
    (status, v, err)
}

/// The 41×41 Fig. 7 map, made once.
fn fig7() -> &'static Value {
    static MAP: OnceLock<Value> = OnceLock::new();
    MAP.get_or_init(|| {
        let (status, v, err) = json(&[
            "domain",
            "specs/e1.slip",
            "--slice",
            "x=-4:4,y=-4:4",
            "--grid",
            "41x41",
            "--json",
        ]);
        assert_eq!(status, 0, "{err}");
        v
    })
}

fn map_distances(x: f64, y: f64) -> Vec<f64> {
    let point = fig7()["points"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["value"][0] == x && p["value"][1] == y)
        .unwrap_or_else(|| panic!("no grid point ({x}, {y})"));
    point["solutions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["one_step_distance"].as_f64().unwrap())
        .collect()
}

/// `solve --all` at `x, y` (deltas of E1's reference): its document, validated.
fn all_at(x: f64, y: f64) -> Value {
    let perturb = format!("x={x},y={y}");
    let (status, doc, err) = json(&[
        "solve",
        "specs/e1.slip",
        "--perturb",
        &perturb,
        "--all",
        "--json",
    ]);
    assert_eq!(status, 0, "{perturb}: {err}");
    let schema: Value = serde_json::from_str(
        &std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/schema/solve_all.json"),
        )
        .unwrap(),
    )
    .unwrap();
    let v = jsonschema::validator_for(&schema).unwrap();
    assert!(
        v.is_valid(&doc),
        "{:?}",
        v.iter_errors(&doc)
            .map(|e| e.to_string())
            .collect::<Vec<_>>()
    );
    doc
}

/// The controls of a solution as `(theta, phi)` per step, in degrees, with theta >= 0.
fn directions(s: &Value) -> Vec<(f64, f64)> {
    s["controls"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["theta"].as_f64().unwrap().to_degrees(),
                c["phi"].as_f64().unwrap().to_degrees(),
            )
        })
        .collect()
}

fn assert_distinct(doc: &Value) {
    let sols = doc["solutions"].as_array().unwrap();
    for (i, a) in sols.iter().enumerate() {
        assert!(
            a["residual"].as_f64().unwrap() < 1e-8,
            "re-checked residual: {a}"
        );
        for b in &sols[..i] {
            let same = directions(a).iter().zip(directions(b)).all(|(p, q)| {
                let dphi = (p.1 - q.1 + 540.0).rem_euclid(360.0) - 180.0;
                (p.0 - q.0).abs() < 1e-4 && (dphi.abs() < 1e-4 || p.0 < 1e-4)
            });
            assert!(!same, "listed twice: {a} and {b}");
        }
    }
}

#[test]
fn solve_all_finds_every_solution_the_fig_7_map_holds_at_the_named_apexes() {
    // (-1, -0.2): tongue and annulus; (0, -0.2): the straight path folds, the annulus holds a
    // solution; (-3, 0) was listed four times (phi = pi and -pi); (-2.6, 1.4) and (2, -2): far
    // points of the annulus; (-2, 0.8) lies in a hole of the map.
    for (x, y) in [
        (-1.0, -0.2),
        (0.0, -0.2),
        (-3.0, 0.0),
        (-2.6, 1.4),
        (2.0, -2.0),
        (-2.0, 0.8),
        (1.0, 0.6),
    ] {
        let doc = all_at(x, y);
        assert_distinct(&doc);
        let got: Vec<f64> = doc["solutions"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["one_step_distance"].as_f64().unwrap())
            .collect();
        for e in map_distances(x, y) {
            assert!(
                got.iter().any(|g| (g - e).abs() <= 1e-6 * e.max(1.0)),
                "({x}, {y}): the map's solution at one-step distance {e} is missing from {got:?}"
            );
        }
        assert!(!doc["search"]["exhausted"].as_bool().unwrap());
    }
}

#[test]
fn solve_all_reaches_the_annulus_where_the_straight_path_folds() {
    let doc = all_at(0.0, -0.2);
    assert!(
        doc["straight_error"]["message"]
            .as_str()
            .unwrap()
            .contains("folds")
    );
    let sols = doc["solutions"].as_array().unwrap();
    assert!(sols.iter().all(|s| s["straight"] == false));
    assert!(
        sols.iter()
            .any(|s| (s["one_step_distance"].as_f64().unwrap() - 17.2436).abs() < 1e-3),
        "{doc}"
    );
}

#[test]
fn solve_all_lists_one_solution_once_whatever_its_angles_wrap_to() {
    // At (-3, 0) the straight answer and the far one, each once (they were listed as four:
    // phi = 0 and -0, phi1 = pi and -pi + 4e-15).
    let doc = all_at(-3.0, 0.0);
    let mut d: Vec<f64> = doc["solutions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["one_step_distance"].as_f64().unwrap())
        .collect();
    d.sort_by(f64::total_cmp);
    assert_eq!(d.len(), 2, "{d:?}");
    assert!(
        (d[0] - 1.514247).abs() < 1e-5 && (d[1] - 8.3514).abs() < 1e-3,
        "{d:?}"
    );
    // At (-2, 0.8), in a hole of Fig. 7's map, one solution (it was listed twice, equal to
    // 1.9e-15), with its middle apex 4.32 m high.
    let doc = all_at(-2.0, 0.8);
    let sols = doc["solutions"].as_array().unwrap();
    assert_eq!(sols.len(), 1, "{doc}");
    assert!((sols[0]["apexes"][1]["z"].as_f64().unwrap() - 4.3199).abs() < 1e-3);
}

#[test]
fn solve_all_at_the_reference_finds_its_second_maneuver_and_the_straight_is_solve_s() {
    let (status, out, err) = slipc(&["solve", "specs/e1.slip", "--all"]);
    assert_eq!(status, 0, "{err}");
    assert!(!out.contains("in )"), "{out}");
    let doc = all_at(0.0, 0.0);
    assert_distinct(&doc);
    let sols = doc["solutions"].as_array().unwrap();
    assert_eq!(sols[0]["straight"], true);
    assert_eq!(sols[0]["parity"], 1);
    assert!(sols[0]["one_step_distance"].as_f64().unwrap() < 1e-9);
    // At the reference each solution is its own sheet: 1 the reference controls, then the
    // others by one-step distance.
    let named: Vec<u64> = sols.iter().map(|s| s["sheet"].as_u64().unwrap()).collect();
    assert_eq!(named, [1, 2, 3], "{doc}");
    let d: Vec<f64> = sols
        .iter()
        .map(|s| s["one_step_distance"].as_f64().unwrap())
        .collect();
    assert!(d[1] < d[2], "{d:?}");
    // Fig. 7's annulus under the reference: the dark maneuver, 17.26 from one-step correction.
    assert!(
        sols.iter()
            .any(|s| (s["one_step_distance"].as_f64().unwrap() - 17.257).abs() < 1e-3),
        "{doc}"
    );

    // Away from the reference the straight one is `slipc solve`'s, to the last digits.
    let doc = all_at(-1.0, -0.2);
    let (status, one, _) = json(&[
        "solve",
        "specs/e1.slip",
        "--perturb",
        "x=-1,y=-0.2",
        "--json",
    ]);
    assert_eq!(status, 0);
    assert_eq!(one["branch"], "straight");
    let first = &doc["solutions"][0];
    assert_eq!(first["straight"], true);
    for (a, b) in one["controls"]
        .as_array()
        .unwrap()
        .iter()
        .zip(first["controls"].as_array().unwrap())
    {
        for k in ["theta", "phi", "kc", "kd"] {
            let (a, b) = (a[k].as_f64().unwrap(), b[k].as_f64().unwrap());
            assert!((a - b).abs() <= 1e-9 * (1.0 + a.abs()), "{k}: {a} vs {b}");
        }
    }
}

/// Beyond the straight path's fold the law still has a solution, which `--all` finds (the
/// straight path's failure is reported beside it), and the text says which one `solve` gives.
#[test]
fn solve_all_reaches_past_the_straight_path_s_fold() {
    let (status, out, err) = slipc(&["solve", "specs/e1.slip", "--perturb", "x=1,y=0.5", "--all"]);
    assert_eq!(status, 0, "{err}");
    assert!(
        out.contains("the straight path failed: the solution branch folds"),
        "{out}"
    );
    assert!(out.contains("solution 1 of"), "{out}");
    assert!(out.contains("sheet parity"), "{out}");
    let (status, out, _) = slipc(&["solve", "specs/e1.slip", "--perturb", "y=0.05"]);
    assert_eq!(status, 0);
    assert!(
        out.contains("branch: continued along the straight path from the reference"),
        "{out}"
    );
}

#[test]
fn solve_all_starts_are_bounded_and_belong_to_all() {
    let (status, _, err) = slipc(&["solve", "specs/e1.slip", "--all", "--starts", "100000"]);
    assert_eq!(status, 2, "{err}");
    assert!(err.contains("beyond the limit of 10000"), "{err}");
    let (status, _, err) = slipc(&["solve", "specs/e1.slip", "--starts", "10"]);
    assert_eq!(status, 2, "{err}");
    // No seeded starts at the apex: the straight answer, the reference apex's other
    // solutions (its own search names the sheets and never depends on --starts) and Newton
    // from the reference controls.
    let (status, doc, err) = json(&["solve", "specs/e1.slip", "--all", "--starts", "0", "--json"]);
    assert_eq!(status, 0, "{err}");
    assert_eq!(doc["search"]["starts"], 0);
    assert_eq!(doc["search"]["reference"], 2);
    assert_eq!(doc["solutions"][0]["straight"], true);
}
