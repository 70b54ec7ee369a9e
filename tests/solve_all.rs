//! `slipc solve --all` (issue 12, item 6): every solution the domain machinery reaches at an
//! apex. At `x = -1 m, y = -0.2 m` the sprinter's E1 law has two solutions on the Fig. 7 slice
//! (the near sheet of the tongue and the far sheet of the annulus); `--all` must find both,
//! with the one-step distances `slipc domain` records there, the straight path's first and
//! equal to what `slipc solve` returns, each re-checked at a finer accuracy.

mod common;

use std::path::Path;

use common::slipc;
use serde_json::Value;

#[test]
fn solve_all_finds_both_sheets_of_fig_7_where_the_domain_map_has_them() {
    let (status, out, err) = slipc(&[
        "solve",
        "specs/e1.slip",
        "--perturb",
        "x=-1,y=-0.2",
        "--all",
        "--json",
    ]);
    assert_eq!(status, 0, "{err}");
    let doc: Value = serde_json::from_str(&out).unwrap();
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

    let sols = doc["solutions"].as_array().unwrap();
    assert_eq!(sols.len(), 2, "{out}");
    assert_eq!(sols[0]["straight"], true);
    assert_eq!(sols[1]["straight"], false);
    for s in sols {
        assert!(
            s["residual"].as_f64().unwrap() < 1e-8,
            "re-checked residual: {s}"
        );
    }

    // The same distances as the domain map at that grid point (x = -1, y = -0.2 on a 41×41
    // grid of the Fig. 7 slice)...
    let (_, out, _) = slipc(&[
        "domain",
        "specs/e1.slip",
        "--slice",
        "x=-4:4,y=-4:4",
        "--grid",
        "41x41",
        "--json",
    ]);
    let map: Value = serde_json::from_str(&out).unwrap();
    let point = map["points"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["value"][0] == -1.0 && p["value"][1] == -0.2)
        .expect("the grid point x = -1, y = -0.2");
    let mut expected: Vec<f64> = point["solutions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["one_step_distance"].as_f64().unwrap())
        .collect();
    expected.sort_by(f64::total_cmp);
    let mut got: Vec<f64> = sols
        .iter()
        .map(|s| s["one_step_distance"].as_f64().unwrap())
        .collect();
    got.sort_by(f64::total_cmp);
    assert_eq!(expected.len(), 2);
    for (g, e) in got.iter().zip(&expected) {
        assert!(
            (g - e).abs() <= 1e-6 * e,
            "one-step distance {g} vs the domain map's {e}"
        );
    }
    assert!(got[1] > 10.0 * got[0], "two different sheets: {got:?}");

    // ...and the straight one is `slipc solve`'s.
    let (status, out, _) = slipc(&[
        "solve",
        "specs/e1.slip",
        "--perturb",
        "x=-1,y=-0.2",
        "--json",
    ]);
    assert_eq!(status, 0);
    let one: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(one["branch"], "straight");
    for (a, b) in one["controls"]
        .as_array()
        .unwrap()
        .iter()
        .zip(sols[0]["controls"].as_array().unwrap())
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
    let (status, out, _) = slipc(&["solve", "specs/e1.slip", "--perturb", "y=0.05"]);
    assert_eq!(status, 0);
    assert!(
        out.contains("branch: continued along the straight path from the reference"),
        "{out}"
    );
}
