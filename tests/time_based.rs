//! The start of the time-based law (Wu & Geyer 2013; docs/terrain.md): the first step's
//! controls tabulated against the touchdown time over a range of ground heights, the check
//! that the time tells the heights apart, and the interpolation's error bound.

mod common;

use common::lowered;
use slipc::deadbeat::law;
use slipc::deadbeat::time_based::{self, TimeLawError};

#[test]
fn the_time_based_table_inverts_the_touchdown_time_and_bounds_its_error() {
    let map = lowered("e1");
    let x0 = map.reference_apexes[0];
    // From 5 cm down to 1 cm up (the sprinter's foot is 2.4 cm above the ground at apex).
    let grounds: Vec<f64> = (0..=12).map(|k| -0.05 + 0.005 * k as f64).collect();
    let table = time_based::tabulate(&map, &x0, &grounds).unwrap();
    assert_eq!(table.rows.len(), grounds.len());
    // A lower ground is met later.
    assert!(
        table
            .rows
            .windows(2)
            .all(|w| w[1].touchdown_time < w[0].touchdown_time)
    );
    // Each row's time gives back its own controls.
    for r in &table.rows {
        let c = table.controls_at(r.touchdown_time).unwrap();
        for (a, b) in c.iter().zip(&r.controls) {
            assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{a} vs {b}");
        }
    }
    // Between the rows: the law solved at a height between two of them, against the policy
    // at the time that height touches down; within the table's own bound.
    let h = -0.0225;
    let on = map.on_ground(&[h]).unwrap();
    let sol = law::solve(&on, &x0, &law::config(&on)).unwrap();
    let rec = on
        .slip
        .records_on(on.chart, &x0, &sol.chart_controls[..1], &[h])
        .unwrap();
    let policy = table.controls_at(rec[0].touchdown.t).unwrap();
    assert!(table.error_bound.len() == 4);
    for (c, (p, s)) in policy.iter().zip(&sol.chart_controls[0]).enumerate() {
        assert!(
            (p - s).abs() <= table.error_bound[c].max(1e-9),
            "control {c}: policy {p} against the law {s}, bound {}",
            table.error_bound[c]
        );
    }
    // The angle moves with the ground, and the bound is small against the angle's range.
    let theta: Vec<f64> = table.rows.iter().map(|r| r.controls[0]).collect();
    let range = theta.iter().cloned().fold(f64::MIN, f64::max)
        - theta.iter().cloned().fold(f64::MAX, f64::min);
    assert!(
        range > 0.01 && table.error_bound[0] < 0.01 * range,
        "{range} {:?}",
        table.error_bound
    );
    // Outside the table's times there is no policy.
    assert!(
        table
            .controls_at(table.rows[0].touchdown_time + 1e-3)
            .is_none()
    );
}

#[test]
fn a_table_needs_heights_the_law_can_reach() {
    let map = lowered("e1");
    let x0 = map.reference_apexes[0];
    assert!(matches!(
        time_based::tabulate(&map, &x0, &[0.0]),
        Err(TimeLawError::Heights { got: 1 })
    ));
    let e = time_based::tabulate(&map, &x0, &[0.0, 0.1]).unwrap_err();
    assert!(
        matches!(e, TimeLawError::Law { ground, .. } if ground == 0.1),
        "{e}"
    );
    assert!(
        e.to_string().contains("higher than the leg can meet it"),
        "{e}"
    );
}
