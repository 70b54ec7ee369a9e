//! Boundaries where the branch ends (issue 27, item 3): an edge that Newton's failure, a low
//! margin or a trial point's model exit would name is followed by arclength continuation;
//! where the branch turns back it is a fold, at the place the arc turns, and where the arc
//! runs out it is named by what runs out at its last solution, there. The compass edge
//! towards −xd from the reference was `no_convergence` on a 21×21 grid and
//! `event_coincidence` on a finer one; the path slice's was `no_convergence` on 41×41 (the arc
//! strayed through the fold to another branch); G's towards −x at (−4.65, −0.04) was
//! `body_reaches_ground`, from a trial point past the branch's end. Each is now classed and
//! placed as `slipc solve` finds along the same ray, on two grids; where the arc's steps fall
//! below `arc_min` it goes on in shorter ones until the model's quantity reaches the model's
//! own limit (G's leg at its collapse, E1's flight height above touchdown at 0), not a
//! percentage of `l`.

use crate::common;

use common::slipc;
use serde_json::Value;

/// The failure towards `direction` of the first solution at the grid point `at` of a map of
/// `spec` over `slice` with `grid` points: its class and how far towards the neighbour it
/// got, as a fraction of the grid spacing.
fn failure(spec: &str, slice: &str, grid: &str, at: [f64; 2], direction: &str) -> (String, f64) {
    let (class, reached, _) = failure_detail(spec, slice, grid, at, direction);
    (class, reached)
}

/// [`failure`] with its detail.
fn failure_detail(
    spec: &str,
    slice: &str,
    grid: &str,
    at: [f64; 2],
    direction: &str,
) -> (String, f64, String) {
    let (status, out, err) = slipc(&["domain", spec, "--slice", slice, "--grid", grid, "--json"]);
    assert_eq!(status, 0, "{err}");
    let doc: Value = serde_json::from_str(&out).unwrap();
    let point = doc["points"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| {
            (p["value"][0].as_f64().unwrap() - at[0]).abs() < 1e-9
                && (p["value"][1].as_f64().unwrap() - at[1]).abs() < 1e-9
        })
        .unwrap_or_else(|| panic!("{at:?} is not a grid point of {slice} {grid}"));
    let f = point["solutions"][0]["failures"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["direction"] == direction)
        .unwrap_or_else(|| panic!("no failure towards {direction}: {point}"));
    (
        f["boundary"].as_str().unwrap().to_string(),
        f["reached"].as_f64().unwrap(),
        f["detail"].as_str().unwrap().to_string(),
    )
}

/// The failure of the reference point's first solution towards `direction` on the compass's
/// `xd, z` slice with `n × n` points: its class and its place (the delta of `xd` or `z`).
fn edge(n: usize, direction: &str) -> (String, f64) {
    let grid = format!("{n}x{n}");
    let (class, reached) = failure(
        "specs/compass.slip",
        "xd=-1:1,z=-0.5:0.5",
        &grid,
        [0.0, 0.0],
        direction,
    );
    let spacing = if direction.ends_with("xd") { 2.0 } else { 1.0 } / (n - 1) as f64;
    (class, reached * spacing)
}

#[test]
fn the_compass_edge_towards_slower_speeds_is_a_fold_on_every_grid_where_solve_finds_it() {
    // `slipc solve` along the same ray: the fold 6.1234% of the way to xd = -0.1.
    let (status, _, err) = slipc(&["solve", "specs/compass.slip", "--perturb", "xd=-0.1"]);
    assert_eq!(status, 1);
    assert!(err.contains("folds 6.12"), "{err}");
    let along = 0.061234 * 0.1;
    for n in [21, 41] {
        let (class, place) = edge(n, "-xd");
        assert_eq!(class, "fold", "{n}x{n}");
        // Within a thousandth of the coarse grid's spacing (0.1 m/s) of solve's place.
        assert!(
            (place - along).abs() < 1e-4,
            "{n}x{n}: the fold at xd -{place} vs solve's -{along}"
        );
    }
    // Towards lower apexes the edge is a fold too, at the same place on both grids to a
    // small fraction (1/200) of the coarse grid's spacing (0.05 m): the place is the last arc
    // step before the turn, not the turning point itself.
    let (c21, z21) = edge(21, "-z");
    let (c41, z41) = edge(41, "-z");
    assert_eq!((c21.as_str(), c41.as_str()), ("fold", "fold"));
    assert!((z21 - z41).abs() < 0.05 / 200.0, "{z21} vs {z41}");
}

#[test]
fn the_path_edge_towards_slower_speeds_is_the_fold_solve_finds_on_two_grids() {
    // `slipc solve` along the same ray: the fold 6.1234% of the way to xd = -0.1.
    let (status, _, err) = slipc(&["solve", "specs/path.slip", "--perturb", "xd=-0.1"]);
    assert_eq!(status, 1);
    assert!(err.contains("folds 6.12"), "{err}");
    let along = 0.061234 * 0.1;
    // Grid spacings of 0.1 and 0.05 m/s (the 21×21 and 41×41 maps of xd, yd = -1:1 have
    // them; a small window keeps the test short). The 41×41 map's step got lost in the fold
    // (`no_convergence`, its arc strayed through the fold to another branch).
    for (n, spacing) in [(5, 0.1), (9, 0.05)] {
        let grid = format!("{n}x{n}");
        let (class, reached) = failure(
            "specs/path.slip",
            "xd=-0.2:0.2,yd=-0.2:0.2",
            &grid,
            [0.0, 0.0],
            "-xd",
        );
        assert_eq!(class, "fold", "{grid}");
        let place = reached * spacing;
        assert!(
            (place - along).abs() < 1e-4,
            "{grid}: the fold at xd -{place} vs solve's -{along}"
        );
    }
}

#[test]
fn the_g_edge_towards_retarded_apexes_is_a_collapsing_leg_where_solve_ends_on_two_grids() {
    // `slipc solve` on the line y = -0.04: the law exists at x = -4.8775 and not at -4.878,
    // where the leg collapses at bottom.
    let solve = |x: &str| {
        slipc(&[
            "solve",
            "specs/g.slip",
            "--perturb",
            &format!("x={x},y=-0.04"),
        ])
    };
    let (status, _, err) = solve("-4.8775");
    assert_eq!(status, 0, "{err}");
    let (status, _, err) = solve("-4.878");
    assert_eq!(status, 1);
    assert!(err.contains("leg collapse"), "{err}");
    let end = -4.87775;
    // x spacings of 0.35 m and 0.175 m (21 and 41 points over -5:2), towards -x from the
    // grid point 0.35 m inside x = -5: on 21 points it was `body_reaches_ground`, named by a
    // trial point that went past the branch's end.
    let mut places = Vec::new();
    for (grid, from, spacing) in [("21x5", -4.65, 0.35), ("41x9", -4.825, 0.175)] {
        let (class, reached, detail) = failure_detail(
            "specs/g.slip",
            "x=-5:2,y=-0.04:0.04",
            grid,
            [from, -0.04],
            "-x",
        );
        assert_eq!(class, "leg_collapse", "{grid}");
        assert!(
            detail.contains("the leg length left at bottom reaches 9.700e-4 m, the model's limit"),
            "{grid}: {detail}"
        );
        let place = from - reached * spacing;
        // The arc follows the branch until the leg at bottom is the model's collapse,
        // 1e-3 l = 0.97 mm (it stopped at 4.6 mm with steps below a thousandth of the
        // spacing, before the end phase): x = -4.8777583, 3.6e-5 m beyond where solve's
        // own steps stop (-4.877722, its trial points collapsing the leg), a ten-thousandth
        // of the coarse spacing.
        assert!(
            (place - end).abs() < 0.35 / 5000.0,
            "{grid}: the edge at x {place} vs solve's {end}"
        );
        places.push(place);
    }
    // The two grids' places agree to 2.5e-11 m.
    assert!(
        (places[0] - places[1]).abs() < 1e-8,
        "the two grids' edges {places:?}"
    );
}

#[test]
fn the_e1_edge_ahead_is_the_apex_meeting_touchdown_where_solve_ends_on_three_grids() {
    // `slipc solve` along y = 0: the law exists at x = 1.97801 and is continued up to
    // x = 1.978063 (from x = 1.9781 and from 1.979), where touchdown grazes.
    let (status, _, err) = slipc(&["solve", "specs/e1.slip", "--perturb", "x=1.97801"]);
    assert_eq!(status, 0, "{err}");
    for x in ["1.9781", "1.979"] {
        let (status, _, err) = slipc(&["solve", "specs/e1.slip", "--perturb", &format!("x={x}")]);
        assert_eq!(status, 1);
        assert!(
            err.contains("grazing touchdown") && err.contains("continued up to x +1.97806"),
            "{err}"
        );
    }
    let end = 1.978063;
    // Spacings 0.2, 0.1 and 0.05 m: the margin rule (flight height below 2% of l) placed
    // this edge where the grid's steps stopped; the arc now follows the branch until the
    // flight height above touchdown is within the model's resolution of 0 (the integrator's
    // bound, 1e-10 m).
    let mut places = Vec::new();
    for (grid, from, spacing) in [("4x3", 1.8, 0.2), ("7x5", 1.9, 0.1), ("13x9", 1.95, 0.05)] {
        let (class, reached, detail) = failure_detail(
            "specs/e1.slip",
            "x=1.6:2.2,y=-0.2:0.2",
            grid,
            [from, 0.0],
            "+x",
        );
        assert_eq!(class, "event_coincidence", "{grid}: {detail}");
        assert!(
            detail
                .contains("the flight height above touchdown reaches 0.000e0 m, the model's limit"),
            "{grid}: {detail}"
        );
        let place = from + reached * spacing;
        // Within 1e-5 of the coarse spacing of solve's end.
        assert!(
            (place - end).abs() < 0.2 * 1e-5,
            "{grid}: the edge at x {place} vs solve's {end}"
        );
        places.push(place);
    }
    let spread = places.iter().cloned().fold(f64::MIN, f64::max)
        - places.iter().cloned().fold(f64::MAX, f64::min);
    assert!(spread < 0.2 * 1e-5, "the three grids' edges {places:?}");
}
