//! `check --gains` and `solve --gains`: the linearised law `dU/dx0 = -(dF/dU)^-1 dF/dx0`
//! against central differences of solved laws, and the three renderings (text, JSON, CSV).

use crate::common;

use common::slipc;
use serde_json::Value;
use slipc::deadbeat::gains::{self, GainsAt};
use slipc::deadbeat::law;
use slipc::lower::TargetMap;
use slipc::model::Apex;

fn lowered(path: &str) -> TargetMap {
    let source = std::fs::read_to_string(path).unwrap();
    let spec = slipc::check::check_source(&source).unwrap();
    TargetMap::lower(&spec, &spec.problems[0]).unwrap()
}

/// Central differences of the solved controls (SI, chart units) with step `h` in every apex
/// component, at `x0`.
fn differences(map: &TargetMap, x0: &Apex<f64>, h: f64) -> Vec<[f64; 5]> {
    let solve = |c: usize, s: f64| {
        let mut a = x0.to_array();
        a[c] += s;
        let sol = law::solve(map, &Apex::from_array(a), &law::config(map)).unwrap();
        map.unknowns
            .iter()
            .map(|u| sol.chart_controls[u.step][u.index])
            .collect::<Vec<_>>()
    };
    let mut rows = vec![[0.0; 5]; map.dim()];
    for c in 0..5 {
        let (p, m) = (solve(c, h), solve(c, -h));
        for (k, row) in rows.iter_mut().enumerate() {
            row[c] = (p[k] - m[k]) / (2.0 * h);
        }
    }
    rows
}

fn agree(g: &gains::Gains, fd: &[[f64; 5]], what: &str) {
    for (r, d) in g.rows.iter().zip(fd) {
        let scale = r.gains.iter().chain(d).fold(0.0f64, |m, v| m.max(v.abs()));
        for (c, dc) in d.iter().enumerate() {
            // h = 1e-4: truncation ~1e-8 relative, the solver's tolerance / h a little more.
            assert!(
                (r.gains[c] - dc).abs() <= 2e-5 * scale.max(1e-6),
                "{what}: d {} / d {}: exact {} against differences {}",
                r.unknown,
                g.components[c],
                r.gains[c],
                dc
            );
        }
    }
}

#[test]
fn gains_match_central_differences_at_the_reference_and_at_a_solution() {
    let map = lowered("specs/e1.slip");
    let g = gains::at_reference(&map).unwrap();
    assert_eq!(g.at, GainsAt::Reference);
    agree(
        &g,
        &differences(&map, &map.reference_apexes[0], 1e-4),
        "e1 reference",
    );
    // Nonzero somewhere in every free column block: theta, phi and kd[0] move.
    assert!(
        g.rows
            .iter()
            .any(|r| r.unknown == "kd[0]" && r.gains[1].abs() > 1e3)
    );

    let x0 = law::Perturbation([0.0, -0.02, 0.05, 0.0, 0.0]).apply(&map.reference_apexes[0]);
    let sol = law::solve(&map, &x0, &law::config(&map)).unwrap();
    let g = gains::gains(&map, &x0, &sol.unknowns, GainsAt::Solution).unwrap();
    agree(&g, &differences(&map, &x0, 1e-4), "e1 solution");
}

#[test]
fn gains_in_the_foot_chart_are_metres_per_metre() {
    // A maneuver: the law at the gait's own apex aims at the shifted targets, a different
    // point from the reference (which meets the gait's); the gains are taken at that solution.
    let map = lowered("specs/lane_change_in_place.slip");
    let x0 = map.reference_apexes[0];
    let sol = law::solve(&map, &x0, &law::config(&map)).unwrap();
    let g = gains::gains(&map, &x0, &sol.unknowns, GainsAt::Solution).unwrap();
    let fx = g.rows.iter().find(|r| r.unknown.starts_with("fx")).unwrap();
    assert_eq!(
        (fx.unit, fx.units[0].as_str(), fx.units[1].as_str()),
        ("m", "1", "s")
    );
    agree(&g, &differences(&map, &x0, 1e-4), "lane change in place");
}

#[test]
fn a_singular_problem_has_no_gains_and_says_why() {
    let (status, out, _) = slipc(&["check", "specs/one_step_path.slip", "--gains", "--json"]);
    assert_eq!(status, 1);
    let doc: Value = serde_json::from_str(&out).unwrap();
    assert!(doc["gains"].is_null());
    assert_eq!(doc["gains_error"]["detail"]["kind"], "singular");
    let (status, _, err) = slipc(&[
        "check",
        "specs/one_step_path.slip",
        "--gains-csv",
        "/tmp/slipc-never-written.csv",
    ]);
    assert_eq!(status, 1);
    assert!(err.contains("df/dU is singular"), "{err}");
}

#[test]
fn text_json_and_csv_say_the_same() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("g.csv");
    let name = file.to_str().unwrap();
    let args = ["solve", "specs/e1.slip", "--perturb", "y=0.05", "--gains"];
    let (status, text, _) = slipc(&args);
    assert_eq!(status, 0);
    let table = &text[text.find("gains dU/dx0").unwrap()..];
    insta::assert_snapshot!("gains_solve_e1_y005", table);
    let mut json_args = args.to_vec();
    json_args.extend(["--json", "--gains-csv", name]);
    let (status, out, _) = slipc(&json_args);
    assert_eq!(status, 0);
    let doc: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(doc["gains"]["at"], "solution");
    assert_eq!(doc["gains"]["rows"][0]["units"][1], "rad s/m");
    let mut reader = csv::Reader::from_path(&file).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(
        header,
        [
            "unknown",
            "unit",
            "x [unit/m]",
            "xd [unit s/m]",
            "y [unit/m]",
            "yd [unit s/m]",
            "z [unit/m]",
            "ground[0] [unit/m]",
            "ground[1] [unit/m]"
        ]
    );
    assert_eq!(doc["gains"]["ground_components"][1], "ground[1]");
    for (rec, row) in reader
        .records()
        .zip(doc["gains"]["rows"].as_array().unwrap())
    {
        let rec = rec.unwrap();
        assert_eq!(&rec[0], row["unknown"].as_str().unwrap());
        for c in 0..5 {
            let v: f64 = rec[2 + c].parse().unwrap();
            let j = row["gains"][c].as_f64().unwrap();
            assert!((v - j).abs() <= 4.0 * f64::EPSILON * j.abs(), "{v} {j}");
        }
        for c in 0..2 {
            let v: f64 = rec[7 + c].parse().unwrap();
            let j = row["ground"][c].as_f64().unwrap();
            assert_eq!(v, j, "{} per ground[{c}]", row["unknown"]);
        }
    }
    // The text is in degrees: theta[0] per y, rad in JSON.
    let rad = doc["gains"]["rows"][0]["gains"][2].as_f64().unwrap();
    let line = table.lines().find(|l| l.starts_with("theta[0]")).unwrap();
    let deg: f64 = line.split_whitespace().nth(4).unwrap().parse().unwrap();
    assert!((deg - rad.to_degrees()).abs() < 1e-5 * deg.abs());
}
