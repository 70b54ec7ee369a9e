//! What a domain map says about existence holds in every window (issue 27): a point's
//! solutions and their sheets are the same in every map that holds the point, because sheets
//! are seeded by the global search on a lattice of the grid and named by their straight path
//! back to the reference, never by how continuation reached them inside the window. The truth
//! they are checked against is `slipc solve` (sheet 1 is what it continues) and `slipc solve
//! --all` (each solution's own path back).

use crate::common;

use std::collections::BTreeMap;

use common::slipc;
use serde_json::Value;

const E1: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/specs/e1.slip");

fn json(args: &[&str]) -> Value {
    let (status, out, err) = slipc(args);
    assert_eq!(status, 0, "{err}{out}");
    serde_json::from_str(&out).unwrap()
}

/// A slice value on the 0.1 m lattice, as an integer key.
fn key(v: &Value) -> (i64, i64) {
    let k = |x: f64| (x * 10.0).round() as i64;
    (k(v[0].as_f64().unwrap()), k(v[1].as_f64().unwrap()))
}

/// Per point, the sheets of its solutions (unnamed as 0), sorted.
fn sheets(map: &Value) -> BTreeMap<(i64, i64), Vec<u64>> {
    map["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let mut s: Vec<u64> = p["solutions"]
                .as_array()
                .unwrap()
                .iter()
                .map(|s| s["sheet"].as_u64().unwrap_or(0))
                .collect();
            s.sort_unstable();
            (key(&p["value"]), s)
        })
        .collect()
}

fn map(slice: &str, grid: &str) -> Value {
    json(&["domain", E1, "--slice", slice, "--grid", grid, "--json"])
}

/// Fig. 7's slice at 0.2 m: the map every window is compared with.
fn fig7() -> &'static Value {
    static MAP: std::sync::OnceLock<Value> = std::sync::OnceLock::new();
    MAP.get_or_init(|| map("x=-4:4,y=-4:4", "41x41"))
}

#[test]
fn windows_and_grids_of_fig7_agree_on_every_shared_point() {
    let big = sheets(fig7());
    // Windows on the 0.2 m lattice, drawn by a fixed linear congruential sequence (so the
    // test is the same on every run), with steps of one or two lattice spacings; and one
    // finer grid (0.1 m) whose every other point is on the lattice.
    let mut state: u64 = 27;
    let mut draw = |n: i64| {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 33) % n as u64) as i64
    };
    let mut windows = Vec::new();
    for _ in 0..5 {
        let step = 1 + draw(2);
        let (nx, ny) = (3 + draw(6), 3 + draw(6));
        let x0 = -20 + draw(41 - step * (nx - 1));
        let y0 = -20 + draw(41 - step * (ny - 1));
        let r =
            |a: i64, n: i64| format!("{}:{}", a as f64 / 5.0, (a + step * (n - 1)) as f64 / 5.0);
        windows.push((
            format!("x={},y={}", r(x0, nx), r(y0, ny)),
            format!("{nx}x{ny}"),
        ));
    }
    windows.push(("x=-1:0.6,y=-0.4:0.4".into(), "17x9".into()));
    let mut compared = 0;
    for (slice, grid) in &windows {
        let small = sheets(&map(slice, grid));
        for (k, s) in &small {
            if let Some(b) = big.get(k) {
                compared += 1;
                assert_eq!(
                    s,
                    b,
                    "{slice} {grid}: at ({}, {}) the window's sheets {s:?}, Fig. 7's {b:?}",
                    k.0 as f64 / 10.0,
                    k.1 as f64 / 10.0
                );
            }
        }
    }
    assert!(compared > 150, "only {compared} shared points");
}

#[test]
fn the_small_default_window_finds_what_the_wide_map_holds() {
    // The case: the default 11x11 window marked 35 of 121 points, and (0, -0.5) was
    // "outside" there while the wide map held a solution.
    let small = sheets(&map("x=-0.4:0.4,y=-0.4:0.4", "5x5"));
    let big = sheets(fig7());
    for (k, s) in &small {
        assert_eq!(Some(s), big.get(k), "at {k:?}");
        assert!(
            !s.is_empty(),
            "at {k:?}: every point of this window has a solution"
        );
    }
}

/// The solutions of `solve --all` at a slice value, as (sheet, controls).
fn all_at(x: f64, y: f64) -> Vec<(u64, Vec<f64>)> {
    let v = json(&[
        "solve",
        E1,
        "--perturb",
        &format!("x={x},y={y}"),
        "--all",
        "--json",
    ]);
    v["solutions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| (s["sheet"].as_u64().unwrap_or(0), controls(&s["controls"])))
        .collect()
}

fn controls(c: &Value) -> Vec<f64> {
    c.as_array()
        .unwrap()
        .iter()
        .flat_map(|step| {
            ["theta", "phi", "kc", "kd"]
                .map(|n| step[n].as_f64().unwrap())
                .into_iter()
        })
        .collect()
}

/// The same controls: angles modulo whole turns, stiffnesses relative.
fn same(a: &[f64], b: &[f64]) -> bool {
    a.chunks(4).zip(b.chunks(4)).all(|(x, y)| {
        (x[0] - y[0]).abs() < 1e-6
            && (x[1] - y[1])
                .rem_euclid(std::f64::consts::TAU)
                .min((y[1] - x[1]).rem_euclid(std::f64::consts::TAU))
                < 1e-6
            && (x[2] - y[2]).abs() < 1e-6 * y[2].abs()
            && (x[3] - y[3]).abs() < 1e-6 * y[3].abs()
    })
}

#[test]
fn each_point_has_the_solutions_and_sheets_solve_all_finds() {
    let points: BTreeMap<(i64, i64), Value> = fig7()["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| (key(&p["value"]), p.clone()))
        .collect();
    // Inside the tongue, on the annulus, in the holes' shadows, far out on each side.
    for (x, y) in [
        (0.0, 0.0),
        (-0.4, -0.2),
        (-2.0, 0.8),
        (-3.0, 1.2),
        (2.0, -2.0),
        (-3.8, 3.8),
    ] {
        let p = &points[&((x * 10.0) as i64, (y * 10.0) as i64)];
        let map_solutions: Vec<(u64, Vec<f64>)> = p["solutions"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| (s["sheet"].as_u64().unwrap_or(0), controls(&s["controls"])))
            .collect();
        let all = all_at(x, y);
        assert_eq!(
            map_solutions.len(),
            all.len(),
            "at ({x}, {y}): the map {map_solutions:?}, solve --all {all:?}"
        );
        for (sheet, c) in &map_solutions {
            let m = all.iter().find(|(_, d)| same(c, d));
            assert!(
                m.is_some_and(|(s, _)| s == sheet),
                "at ({x}, {y}): the map's solution on sheet {sheet} {c:?} is not solve --all's {all:?}"
            );
        }
    }
}

#[test]
fn sheet_one_is_where_solve_continues_the_law() {
    let points = fig7()["points"].as_array().unwrap();
    // Every 37th point: about 45 of them, inside and outside the tongue.
    for p in points.iter().step_by(37) {
        let [x, y] = [0, 1].map(|k| p["value"][k].as_f64().unwrap());
        let on_one: Vec<Vec<f64>> = p["solutions"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|s| s["sheet"] == 1)
            .map(|s| controls(&s["controls"]))
            .collect();
        let (status, out, _) =
            slipc(&["solve", E1, "--perturb", &format!("x={x},y={y}"), "--json"]);
        if status == 0 {
            let v: Value = serde_json::from_str(&out).unwrap();
            let c = controls(&v["controls"]);
            assert!(
                on_one.len() == 1 && same(&on_one[0], &c),
                "at ({x}, {y}): solve continues to {c:?}, the map's sheet 1 holds {on_one:?}"
            );
        } else {
            assert!(
                on_one.is_empty(),
                "at ({x}, {y}): solve finds no law, the map's sheet 1 holds {on_one:?}"
            );
        }
    }
}

#[test]
fn fig7_is_sheets_one_and_three_and_the_summary_counts_them() {
    let s = &fig7()["summary"];
    let by: BTreeMap<u64, u64> = s["sheets"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| {
            (
                x["sheet"].as_u64().unwrap_or(0),
                x["points"].as_u64().unwrap(),
            )
        })
        .collect();
    // The tongue (sheet 1), the sheet found by the global search over the whole slice
    // (sheet 2), the paper's annulus (sheet 3).
    assert!(by[&1] > 100 && by[&1] < 300, "{by:?}");
    assert_eq!(by[&2], 41 * 41, "{by:?}");
    assert!(by[&3] > 1300, "{by:?}");
    // Fig. 7's darkest green, 17.33, is on the annulus.
    let far = fig7()["points"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|p| p["solutions"].as_array().unwrap())
        .filter(|s| s["sheet"] == 3)
        .map(|s| s["one_step_distance"].as_f64().unwrap())
        .fold(0.0, f64::max);
    assert!((far - 17.33).abs() < 0.05, "{far}");
}

/// Per solution at the slice value `(x, y)` of `map`: its sheet (unnamed as 0) and controls.
fn solutions_at(map: &Value, x: f64, y: f64) -> Vec<(u64, Vec<f64>)> {
    let p = map["points"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| key(&p["value"]) == ((x * 10.0).round() as i64, (y * 10.0).round() as i64))
        .unwrap_or_else(|| panic!("({x}, {y}) is not a point of the map"));
    p["solutions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| (s["sheet"].as_u64().unwrap_or(0), controls(&s["controls"])))
        .collect()
}

#[test]
fn a_solution_continued_from_a_reference_solution_is_named_by_it_in_maps_and_in_solve_all() {
    // At (-1.5, ±1) and (-1.6, 1.1) the map named the far solution sheet 3 (by its
    // neighbours) and `solve --all` left it unnamed (its own path back gave up at 1e-3 of the
    // path, though the continuation out from reference solution 3, with `solve`'s rule, had
    // reached it: its middle apex is 3e-5 m above touchdown at (-1.5, 1)); at (-2.6, 1.8)
    // both left it unnamed. Now both follow the path back with `solve`'s own rule.
    let window = map("x=-2:-1,y=0.5:1.5", "11x11");
    let cases = [
        (&window, -1.5, 1.0),
        (&window, -1.6, 1.1),
        (fig7(), -1.6, -1.0),
        (fig7(), -2.6, 1.8),
        (fig7(), -2.6, -1.8),
    ];
    let mirrored = map("x=-2:-1,y=-1.5:-0.5", "11x11");
    for (m, x, y) in cases.into_iter().chain([(&mirrored, -1.5, -1.0)]) {
        let in_map = solutions_at(m, x, y);
        let all = all_at(x, y);
        assert_eq!(
            in_map.len(),
            all.len(),
            "at ({x}, {y}): the map {in_map:?}, solve --all {all:?}"
        );
        for (sheet, c) in &in_map {
            let m = all.iter().find(|(_, d)| same(c, d));
            assert!(
                m.is_some_and(|(s, _)| s == sheet),
                "at ({x}, {y}): the map's solution on sheet {sheet} {c:?} is not solve --all's {all:?}"
            );
        }
        // Each is on a named sheet: 2 (the maneuver over the whole window) and 3.
        let mut sheets: Vec<u64> = all.iter().map(|(s, _)| *s).collect();
        sheets.sort_unstable();
        let expected: &[u64] = if (x, y) == (-1.6, -1.0) {
            &[2]
        } else {
            &[2, 3]
        };
        assert_eq!(sheets, expected, "at ({x}, {y}): {all:?}");
    }
}

/// A striped map names as the one-stripe map does: a stripe sees only its own points, so where
/// a solution's path back crosses another stripe its own path decides. Taking the neighbour's
/// answer there named sheet 3, across Fig. 7's hole, solutions that `solve --all` leaves
/// unnamed (26 points of this map, 549 at 201×201).
#[test]
fn four_stripes_name_the_sheets_of_one_stripe() {
    let one = sheets(fig7());
    let four = sheets(&json(&[
        "domain",
        E1,
        "--slice",
        "x=-4:4,y=-4:4",
        "--grid",
        "41x41",
        "--stripes",
        "4",
        "--json",
    ]));
    assert_eq!(one.len(), four.len());
    let differ: Vec<_> = one
        .iter()
        .filter(|(point, s)| four.get(*point) != Some(*s))
        .collect();
    assert!(differ.len() <= 2, "{} points: {differ:?}", differ.len());
}
