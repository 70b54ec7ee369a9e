//! The paper's claims, each a test named after it, computed from the specs in `specs/`
//! through the whole pipeline (parse, check, lower, solve).

use slipc::deadbeat::law::{self, Perturbation, Solution};
use slipc::deadbeat::{CheckReport, check};
use slipc::lower::TargetMap;
use slipc::solve::Stop;

fn lower(name: &str) -> TargetMap {
    let path = format!("{}/specs/{name}.slip", env!("CARGO_MANIFEST_DIR"));
    let source = std::fs::read_to_string(&path).expect("spec exists");
    let spec = slipc::check::check_source(&source).expect("spec checks");
    let problem = &spec.problems[0];
    TargetMap::lower(&spec, problem).expect("problem lowers")
}

fn checked(name: &str) -> CheckReport {
    check(&lower(name))
}

fn solve(map: &TargetMap, perturb: &str) -> Solution {
    let x0 = Perturbation::parse(perturb)
        .unwrap()
        .apply(&map.reference_apexes[0]);
    law::solve(map, &x0, &law::config(map)).unwrap_or_else(|e| panic!("{perturb}: {e}"))
}

fn condition(r: &CheckReport, n: u8) -> bool {
    r.conditions
        .iter()
        .find(|c| c.number == n)
        .map(|c| c.holds)
        .unwrap()
}

#[test]
fn one_step_trajectory_correction_fails_condition_1() {
    // §3.1: five criteria, four controls.
    let r = checked("one_step_trajectory");
    assert!(!condition(&r, 1));
    assert!(!r.holds);
    assert_eq!((r.unknowns, r.criteria), (4, 5));
}

#[test]
fn one_step_path_correction_fails_condition_3_in_the_mediolateral_block() {
    // Appendix B: y and yd depend on phi alone, a 2×1 block.
    let r = checked("one_step_path");
    assert!(condition(&r, 1) && condition(&r, 2));
    assert!(!condition(&r, 3));
    assert_eq!(r.rank, Some(3));
    let b = r.blame.expect("the failure is located");
    assert_eq!(b.rows, ["y", "yd"]);
    assert_eq!(b.columns, ["phi[0]"]);
    assert!(b.message.contains("2×1"), "{}", b.message);
}

#[test]
fn two_step_laws_e1_e2_g_and_path_satisfy_all_three_conditions() {
    for name in ["e1", "e2", "g", "path"] {
        let r = checked(name);
        assert!(r.holds, "{name}: {:?}", r.conditions);
        assert_eq!(r.rank, Some(8), "{name}");
    }
}

#[test]
fn compass_correction_needs_one_step() {
    // §3.5: compass correction is possible in one step with one synergy.
    let r = checked("compass");
    assert!(r.holds, "{:?}", r.conditions);
    assert_eq!(r.least_horizon, Some(1));
}

#[test]
fn two_steps_are_needed_for_lateral_perturbations() {
    // §2.4, §3.1: the least horizon from controllability is 2 for trajectory and path.
    for name in ["e1", "one_step_trajectory", "path", "one_step_path"] {
        assert_eq!(checked(name).least_horizon, Some(2), "{name}");
    }
}

#[test]
fn synergies_g_are_greedy_for_sagittal_perturbations() {
    // §3.4, Appendix C: G corrects sagittal perturbations in one step, the second step
    // on the reference; E1 does not.
    let g = lower("g");
    let e1 = lower("e1");
    for perturb in ["x=0.05", "xd=-0.02", "z=0.005", "x=-0.03,xd=0.01,z=-0.003"] {
        let s = solve(&g, perturb);
        assert!(
            s.one_step_distance <= 1e-9,
            "G, {perturb}: distance {}",
            s.one_step_distance
        );
        let u1 = &s.chart_controls[1];
        let r1 = &g.reference_controls[1];
        for i in 0..4 {
            assert!(
                (u1[i] - r1[i]).abs() <= 1e-8 * r1[i].abs().max(1.0),
                "G second step {u1:?} vs {r1:?}"
            );
        }
        let s = solve(&e1, perturb);
        assert!(
            s.one_step_distance > 1e-3,
            "E1, {perturb}: distance {}",
            s.one_step_distance
        );
    }
}

#[test]
fn e1_and_e2_coincide_for_position_perturbations_with_mirror_symmetric_paths() {
    // §3.4: for perturbations of x and y alone (energy conserved) E1 and E2 give the same
    // maneuver, point-symmetric about the middle apex (Figs. 7, 8).
    let (e1, e2) = (lower("e1"), lower("e2"));
    for perturb in ["y=0.05", "x=0.04,y=-0.03"] {
        let (a, b) = (solve(&e1, perturb), solve(&e2, perturb));
        for (ua, ub) in a.chart_controls.iter().zip(&b.chart_controls) {
            for i in 0..4 {
                assert!(
                    (ua[i] - ub[i]).abs() <= 1e-8 * ua[i].abs().max(1.0),
                    "{perturb}: {ua:?} vs {ub:?}"
                );
            }
        }
        let recs = e1
            .slip
            .records_in(e1.chart, &a.apexes[0], &a.chart_controls)
            .unwrap();
        let mid = a.apexes[1];
        let mirror = |p: [f64; 3]| [2.0 * mid.x - p[0], 2.0 * mid.y - p[1], p[2]];
        // The second half is the first, point-reflected through the middle apex and reversed
        // in time: apex 2 mirrors apex 0, the second foot the first, touchdown liftoff.
        let a0 = a.apexes[0];
        let m0 = mirror([a0.x, a0.y, a0.z]);
        assert!((m0[0] - a.apexes[2].x).abs() < 1e-9 && (m0[1] - a.apexes[2].y).abs() < 1e-9);
        let f = mirror([recs[0].foot[0], recs[0].foot[1], 0.0]);
        assert!(
            (f[0] - recs[1].foot[0]).abs() < 1e-9 && (f[1] - recs[1].foot[1]).abs() < 1e-9,
            "feet"
        );
        let lo = mirror(recs[0].liftoff.pos);
        let td = recs[1].touchdown.pos;
        for i in 0..3 {
            assert!(
                (lo[i] - td[i]).abs() < 1e-9,
                "{perturb}: liftoff {lo:?} vs touchdown {td:?}"
            );
        }
    }
}

#[test]
fn e1_and_g_are_expressible_as_iterations_of_their_first_step() {
    // Appendix C: solving again at the middle apex returns (u_1, u*).
    for name in ["e1", "g"] {
        let map = lower(name);
        let s = solve(&map, "y=0.04,xd=-0.01,z=0.003");
        let next = map.at_step(1).unwrap();
        let again = law::solve(&next, &s.apexes[1], &law::config(&next)).unwrap();
        let want = [
            s.chart_controls[1].clone(),
            next.reference_controls[1].clone(),
        ];
        for (got, want) in again.chart_controls.iter().zip(want) {
            for i in 0..4 {
                assert!(
                    (got[i] - want[i]).abs() <= 1e-7 * want[i].abs().max(1.0),
                    "{name}: {got:?} vs {want:?}"
                );
            }
        }
    }
}

#[test]
fn an_in_place_lane_change_steps_toward_the_perturbation_then_away() {
    // Fig. 5 and Appendix A: the body is left of its lane (the maneuver moves the target
    // 10 cm to the right); the first foot lands on the left, the second on the right, and
    // the middle apex is half-way.
    let map = lower("lane_change_in_place");
    let x0 = map.reference_apexes[0];
    let s = law::solve(&map, &x0, &law::config(&map)).unwrap();
    let recs = map
        .slip
        .records_in(map.chart, &x0, &s.chart_controls)
        .unwrap();
    let target_y = map.target_apex.y;
    assert!((s.apexes[2].y - target_y).abs() < 1e-9);
    assert!(target_y < x0.y - 0.05, "the target is to the right");
    assert!(
        recs[0].foot[1] > x0.y,
        "first foot to the left of the body: {:?}",
        recs[0].foot
    );
    assert!(
        recs[1].foot[1] < s.apexes[1].y,
        "second foot to the right: {:?}",
        recs[1].foot
    );
    assert!(
        (s.apexes[1].y - 0.5 * (x0.y + target_y)).abs() < 1e-9,
        "middle apex half-way: {}",
        s.apexes[1].y
    );
    assert!(s.apexes[1].yd < 0.0 && s.apexes[2].yd.abs() < 1e-9);
}

/// Fig. 4 closed forms for m = l = g = 1, target apex 1.3: the bottom depth `d` from
/// energy, `kd` from the target, `kc` from the initial height.
fn depth_from_target(kd: f64) -> f64 {
    (1.0 + (1.0 + 2.0 * kd * 0.3).sqrt()) / kd
}

#[test]
fn vertical_hopping_synergies_match_the_closed_form() {
    for h0 in [1.2, 1.25, 1.35, 1.4] {
        let dz = format!("z={}", h0 - 1.3);
        // Synergy 1: kd = 15; the bottom is fixed by the target, kc by the initial energy.
        let s = solve(&lower("vertical_s1"), &dz);
        let d = depth_from_target(15.0);
        let kc = 2.0 * (h0 - 1.0 + d) / (d * d);
        let u = s.controls[0];
        assert!(
            (u.kd - 15.0).abs() < 1e-9 && (u.kc - kc).abs() <= 1e-8 * kc,
            "s1 {h0}: {u:?} vs kc {kc}"
        );
        // Synergy 2: kc = 15; the bottom is fixed by the initial energy, kd by the target.
        let s = solve(&lower("vertical_s2"), &dz);
        let d = (1.0 + (1.0 + 2.0 * 15.0 * (h0 - 1.0)).sqrt()) / 15.0;
        let kd = 2.0 * (0.3 + d) / (d * d);
        let u = s.controls[0];
        assert!(
            (u.kc - 15.0).abs() < 1e-9 && (u.kd - kd).abs() <= 1e-8 * kd,
            "s2 {h0}: {u:?} vs kd {kd}"
        );
        // Synergy 3: kd + 0.4 (kc - 10)^2 = 25 with both closed forms.
        let s = solve(&lower("vertical_s3"), &dz);
        let u = s.controls[0];
        let d = (1.0 + (1.0 + 2.0 * u.kc * (h0 - 1.0)).sqrt()) / u.kc;
        let kd = 2.0 * (0.3 + d) / (d * d);
        assert!((u.kd - kd).abs() <= 1e-8 * kd, "s3 {h0}: {u:?} vs kd {kd}");
        assert!((u.kd + 0.4 * (u.kc - 10.0).powi(2) - 25.0).abs() < 1e-9);
        assert!((s.apexes[1].z - 1.3).abs() < 1e-10);
    }
}

#[test]
fn path_correction_reports_the_fold_instead_of_a_disconnected_branch() {
    // ARCHITECTURE.md, "Hazards already met": at xd - 0.3 m/s Newton from the whole segment converges (first-step
    // theta ≈ 36.7°) on a branch not connected to the reference, which folds near
    // -0.006 m/s. The solver must report the fold.
    let map = lower("path");
    let x0 = Perturbation::parse("xd=-0.3")
        .unwrap()
        .apply(&map.reference_apexes[0]);
    let e = law::solve(&map, &x0, &law::config(&map)).unwrap_err();
    let law::SolveFailure::Continuation(c) = e else {
        panic!("{e}")
    };
    assert!(matches!(c.stop, Stop::Fold { .. }), "{c}");
    let fold_at = -0.3 * c.reached;
    assert!(
        (-0.0075..-0.0045).contains(&fold_at),
        "fold at xd {fold_at:+.5} m/s"
    );
    // Just inside the fold the law exists.
    let s = solve(&map, "xd=-0.004");
    assert!(s.residual < 1e-9);
}

/// The spec `name` with horizon 1 and no synergies: the one-step version of its problem.
fn one_step_variant(name: &str) -> TargetMap {
    let path = format!("{}/specs/{name}.slip", env!("CARGO_MANIFEST_DIR"));
    let source = std::fs::read_to_string(&path).unwrap();
    let mut out = String::new();
    let mut in_synergies = false;
    for line in source.lines() {
        let t = line.trim();
        if t.starts_with("synergies {") {
            in_synergies = true;
            continue;
        }
        if in_synergies {
            in_synergies = t != "}";
            continue;
        }
        out.push_str(&line.replace("horizon = 2", "horizon = 1"));
        out.push('\n');
    }
    let spec = slipc::check::check_source(&out).expect("the one-step variant checks");
    TargetMap::lower(&spec, &spec.problems[0]).unwrap()
}

#[test]
fn one_step_control_is_impossible_for_circle_hopping_too() {
    // §3.1, §3.6: without the sagittal symmetry of a straight gait, one-step correction of the
    // circle gait's height, radial and tangential speed and distance to the centre still
    // fails condition 3; two steps suffice.
    let r = check(&one_step_variant("circle"));
    assert!(condition(&r, 1) && condition(&r, 2));
    assert!(!condition(&r, 3), "{:?}", r.conditions);
    let two = checked("circle");
    assert!(
        two.holds && two.least_horizon == Some(2),
        "{:?}",
        two.conditions
    );
}

#[test]
fn the_alternating_gait_still_needs_two_steps_for_path_correction() {
    // §3.6: breaking the sagittal symmetry with an alternating gait does not make one-step
    // path correction possible.
    let r = check(&one_step_variant("alternating"));
    assert!(condition(&r, 1) && !condition(&r, 3), "{:?}", r.conditions);
    let two = checked("alternating");
    assert!(
        two.holds && two.least_horizon == Some(2),
        "{:?}",
        two.conditions
    );
}
