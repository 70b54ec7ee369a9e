//! Boundaries where the branch ends (issue 27, item 3): an edge that Newton's failure or a
//! low margin would name is followed by arclength continuation, and where the branch turns
//! back it is a fold, at the place the arc turns. The compass edge towards −xd from the
//! reference was `no_convergence` on a 21×21 grid and `event_coincidence` on a finer one; it
//! is a fold on both, at the place `slipc solve` finds along the same ray.

mod common;

use common::slipc;
use serde_json::Value;

/// The failure of the reference point's first solution towards `direction` on the compass's
/// `xd, z` slice with `n × n` points: its class and its place (the delta of `xd` or `z`).
fn edge(n: usize, direction: &str) -> (String, f64) {
    let grid = format!("{n}x{n}");
    let (status, out, err) = slipc(&[
        "domain",
        "specs/compass.slip",
        "--slice",
        "xd=-1:1,z=-0.5:0.5",
        "--grid",
        &grid,
        "--json",
    ]);
    assert_eq!(status, 0, "{err}");
    let doc: Value = serde_json::from_str(&out).unwrap();
    let point = doc["points"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["value"][0] == 0.0 && p["value"][1] == 0.0)
        .expect("the reference is a grid point");
    let f = point["solutions"][0]["failures"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["direction"] == direction)
        .unwrap_or_else(|| panic!("no failure towards {direction}: {point}"));
    let spacing = if direction.ends_with("xd") { 2.0 } else { 1.0 } / (n - 1) as f64;
    (
        f["boundary"].as_str().unwrap().to_string(),
        f["reached"].as_f64().unwrap() * spacing,
    )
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
