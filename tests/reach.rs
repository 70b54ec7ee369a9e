//! Appendix A as a computation: from a laterally shifted apex at rest, no control of one step
//! (foot placement, three stiffnesses, the rest-length change) reaches the target at rest,
//! while two steps change lanes exactly.

use crate::common;
use common::lowered;

use slipc::model::Apex;
use slipc::reach::{ReachConfig, reach};

#[test]
fn appendix_a_one_step_never_reaches_the_shifted_apex_at_rest_but_two_steps_do() {
    let map = lowered("lane_change_in_place_actuated");
    assert_eq!(map.slip.controls_per_step(), 6, "fx, fy, kc, kd, k2, dl");
    let x = map.reference_apexes[0];
    let start = Apex { y: x.y + 0.1, ..x };
    let config = ReachConfig {
        samples: 4000,
        seed: 7,
    };
    let r = reach(&map, &start, &map.reference_apexes[1], &config).unwrap();
    assert!(r.in_domain > 1000, "{} samples in the domain", r.in_domain);
    // The leg only pushes, away from a foot that cannot move: every apex displaced from the
    // start leaves with horizontal speed, growing with the displacement.
    let displaced: Vec<_> = r.reached.iter().filter(|p| p.displacement > 0.02).collect();
    assert!(displaced.len() > 500);
    for p in &displaced {
        assert!(
            p.speed > 0.5 * p.displacement,
            "displaced {:.4} m at {:.4} m/s: {:?}",
            p.displacement,
            p.speed,
            p.controls
        );
    }
    let least = r.least_speed_when_displaced.unwrap();
    assert!(least > 0.05, "{least}");
    // The nearest sample is a hop in place beside the target, never the target.
    let n = r.nearest.as_ref().unwrap();
    assert!(n.distance > 0.09, "{n:?}");
    // The same seed gives the same samples.
    let again = reach(&map, &start, &map.reference_apexes[1], &config).unwrap();
    assert_eq!(r, again);

    // Two steps: the maneuver's law at the reference moves the body 10 cm to the right and
    // brings it to rest there.
    let report = slipc::deadbeat::check(&map);
    assert!(report.holds, "{:?}", report.conditions);
    let s = slipc::deadbeat::solve(&map, &x, &slipc::deadbeat::law::config(&map)).unwrap();
    assert!(s.residual < 1e-9, "{}", s.residual);
    let end = s.apexes[2];
    assert!((end.y - (x.y - 0.1)).abs() < 1e-9, "{end:?}");
    assert!(end.xd.hypot(end.yd) < 1e-9, "{end:?}");
}

#[test]
fn reach_command_writes_its_figure_and_refuses_bad_arguments() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("reach.png");
    let csv = dir.path().join("reach.csv");
    let spec = "specs/lane_change_in_place_actuated.slip";
    let (code, out, err) = common::slipc(&[
        "reach",
        spec,
        "--perturb",
        "y=0.1",
        "--samples",
        "300",
        "--figure",
        png.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("least horizontal speed"), "{out}");
    assert!(std::fs::metadata(&png).unwrap().len() > 10_000);
    let rows = std::fs::read_to_string(&csv).unwrap();
    assert!(
        rows.starts_with("fx [m],fy [m],kc [N/m],kd [N/m],k2 [N/m],dl [m],x [m]"),
        "{rows}"
    );
    let (code, json, _) = common::slipc(&["reach", spec, "--samples", "50", "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["schema"], 1);
    assert_eq!(v["samples"], 50);
    for bad in [
        vec!["--samples", "0"],
        vec!["--figure", "reach.jpg"],
        vec!["--perturb", "q=1"],
    ] {
        let mut args = vec!["reach", spec];
        args.extend(bad.iter().copied());
        let (code, _, err) = common::slipc(&args);
        assert_eq!(code, 2, "{bad:?}: {err}");
        assert!(!err.is_empty());
    }
}
