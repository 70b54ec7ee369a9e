//! More leg actuation (paper Appendices A and B): stiffness schedules and a rest-length change
//! at bottom, against independent truths: Richardson central differences of every Jacobian
//! column (each schedule stiffness, the switch events, the rest-length change), the closed
//! form of the work a linear spring's schedule does, the paper's Appendix B claim, and a typed
//! exit for every schedule the stance cannot follow.

use slipc::model::*;

use crate::common;
use common::{central, lowered};

const DEG: f64 = std::f64::consts::PI / 180.0;

/// kd, then k2 from half re-extension, k3 from 45 ms after bottom, and a rest-length change.
fn full_actuation() -> Actuation {
    Actuation::new(
        vec![
            Switch::Extension { fraction: 0.5 },
            Switch::After { time: 0.045 },
        ],
        true,
    )
    .unwrap()
}

fn actuated() -> Slip<Linear> {
    Slip::new(Params::SPRINTER, Linear).with_actuation(full_actuation())
}

/// The sprinter's reference point with every extra control away from its neutral value.
fn sprinter_point() -> (Apex<f64>, Vec<f64>) {
    (
        Apex {
            x: 0.0,
            xd: 8.22,
            y: 0.0,
            yd: 0.0,
            z: 0.886,
        },
        vec![27.34 * DEG, 0.0, 18770.0, 17000.0, 21000.0, 19500.0, 0.02],
    )
}

/// Off the sagittal plane, kc != kd, the leg shortening at bottom.
fn lateral_point() -> (Apex<f64>, Vec<f64>) {
    (
        Apex {
            x: 0.1,
            xd: 7.9,
            y: -0.05,
            yd: 0.3,
            z: 0.9,
        },
        vec![
            26.0 * DEG,
            4.0 * DEG,
            18000.0,
            19500.0,
            16000.0,
            22000.0,
            -0.01,
        ],
    )
}

/// Every entry of `d x_1 / d (x_0, c_0)` against differences, to 1e-7 relative (to the larger
/// of the entry and 1e-6 of its row's largest scaled entry).
fn check_jacobian(slip: &Slip<Linear>, x: Apex<f64>, c: Vec<f64>) {
    check_jacobian_steps(slip, x, c, 1.0, 1e-7);
}

/// [`check_jacobian`] with the difference steps scaled by `scale_steps`, to relative `tol`.
fn check_jacobian_steps(
    slip: &Slip<Linear>,
    x: Apex<f64>,
    c: Vec<f64>,
    scale_steps: f64,
    tol: f64,
) {
    let m = c.len();
    let mut p: Vec<f64> = x.to_array().to_vec();
    p.extend(&c);
    let f = |q: &[f64]| -> [f64; 5] {
        let x = Apex::from_array([q[0], q[1], q[2], q[3], q[4]]);
        slip.rn_in(Chart::Angles, &x, &[q[5..].to_vec()]).unwrap()[1].to_array()
    };
    let names: Vec<&str> = ["theta", "phi", "kc", "kd"]
        .into_iter()
        .chain(slip.actuation.names())
        .collect();
    // Stiffness columns are scaled by their value, the rest by one.
    let is_stiffness = |col: usize| col >= 7 && names[col - 5].starts_with('k');
    let jac = slip.r1_jacobian_in(Chart::Angles, &x, &c).unwrap();
    assert_eq!(jac.d_controls.ncols(), m);
    for col in 0..5 + m {
        let stiffness = is_stiffness(col);
        let scale = if stiffness { p[col] } else { 1.0 };
        let step = scale_steps
            * match col {
                4 => 1e-4,
                _ if stiffness => 1e-3 * p[col],
                _ if col >= 5 && names[col - 5] == "dl" => 1e-4,
                _ => 1e-3,
            };
        let d = central(&f, &p, col, step);
        for (r, dr) in d.iter().enumerate() {
            let exact = if col < 5 {
                jac.d_apex[(r, col)]
            } else {
                jac.d_controls[(r, col - 5)]
            } * scale;
            let row_max = (0..5 + m)
                .map(|k| {
                    let s = if is_stiffness(k) { p[k] } else { 1.0 };
                    (if k < 5 {
                        jac.d_apex[(r, k)]
                    } else {
                        jac.d_controls[(r, k - 5)]
                    } * s)
                        .abs()
                })
                .fold(0.0, f64::max);
            let numeric = dr * scale;
            let tol = tol * numeric.abs().max(1e-6 * row_max);
            let what = if col < 5 {
                Apex::<f64>::NAMES[col]
            } else {
                names[col - 5]
            };
            assert!(
                (exact - numeric).abs() <= tol,
                "d {}/d {what}: exact {exact:.12e} vs differences {numeric:.12e}",
                Apex::<f64>::NAMES[r]
            );
        }
    }
}

#[test]
fn jacobian_through_every_schedule_event_matches_central_differences_at_the_sprinter_point() {
    let (x, c) = sprinter_point();
    check_jacobian(&actuated(), x, c);
}

#[test]
fn jacobian_through_every_schedule_event_matches_central_differences_off_the_sagittal_plane() {
    let (x, c) = lateral_point();
    check_jacobian(&actuated(), x, c);
}

#[test]
fn jacobian_through_the_schedule_matches_central_differences_near_a_collapsing_leg() {
    // G's law at x = -4.9 (Fig. 9B), where the leg compresses to 1.1% of its length, with a
    // switch at half re-extension and the leg lengthening 2 mm at bottom. As for the paper's
    // step there (tests/model_return_map.rs), steps a hundred times shorter and 1e-6.
    let slip = Slip::new(Params::SPRINTER, Linear)
        .with_actuation(Actuation::new(vec![Switch::Extension { fraction: 0.5 }], true).unwrap());
    let x = Apex {
        x: -4.9,
        xd: 8.2215297685,
        y: 0.0,
        yd: 0.0,
        z: 0.8860227091,
    };
    let k = 6587.743609459976;
    let c = vec![1.1469947150169262, 0.0, k, k, 1.1 * k, 0.002];
    check_jacobian_steps(&slip, x, c, 1e-2, 1e-6);
}

#[test]
fn neutral_extra_controls_give_the_papers_step() {
    // Every later stiffness equal to kd and no rest-length change is the paper's step: the
    // same apex to the integrator's accuracy (the split phases take other grids).
    let paper = Slip::new(Params::SPRINTER, Linear);
    for (x, c) in [sprinter_point(), lateral_point()] {
        let kd = c[3];
        let neutral = vec![c[0], c[1], c[2], kd, kd, kd, 0.0];
        let a = actuated().rn_in(Chart::Angles, &x, &[neutral]).unwrap()[1];
        let u = Controls::from_array([c[0], c[1], c[2], kd]);
        let b = paper.r1(&x, &u).unwrap();
        assert!(a.distance(&b) < 1e-9, "{a:?} vs {b:?}");
    }
}

/// The paper's energy bookkeeping with a schedule: stance conserves the body's energy plus the
/// spring's (`V = k (l' - r)² / 2`, `l'` the rest length of the phase), so the apex-to-apex
/// change of the body's energy is the spring energy the switches add: at bottom
/// `kd (l + dl - r_b)² / 2 - kc (l - r_b)² / 2`, at each switch `(k_new - k_old)(l + dl - r_s)² / 2`.
#[test]
fn apex_energy_change_equals_the_work_of_the_schedule_in_closed_form() {
    let slip = actuated();
    let p = slip.params;
    let (m, g, l) = (p.mass(), p.gravity(), p.leg());
    for (x, c) in [sprinter_point(), lateral_point()] {
        let rec = &slip
            .records_in(Chart::Angles, &x, std::slice::from_ref(&c))
            .unwrap()[0];
        assert_eq!(rec.switches.len(), 2);
        let length = |b: &BodyState<f64>| {
            let r = [b.pos[0] - rec.foot[0], b.pos[1] - rec.foot[1], b.pos[2]];
            (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt()
        };
        let (kc, kd, k2, k3, dl) = (c[2], c[3], c[4], c[5], c[6]);
        let rest = l + dl;
        let rb = length(&rec.bottom);
        let (r2, r3) = (length(&rec.switches[0]), length(&rec.switches[1]));
        // The first switch is at half re-extension, exactly where the schedule says.
        assert!((r2 - (rb + 0.5 * (rest - rb))).abs() < 1e-9, "r2 {r2}");
        // The second 45 ms after bottom.
        assert!((rec.switches[1].t - rec.bottom.t - 0.045).abs() < 1e-12);
        let work = 0.5 * kd * (rest - rb).powi(2) - 0.5 * kc * (l - rb).powi(2)
            + 0.5 * (k2 - kd) * (rest - r2).powi(2)
            + 0.5 * (k3 - k2) * (rest - r3).powi(2);
        let de = m * (rec.apex.specific_energy(g) - x.specific_energy(g));
        // The integrator keeps apex positions to 1e-10 m: m g 1e-10 is 7e-8 J.
        assert!(
            (de - work).abs() < 1e-6,
            "apex energy change {de:.9} J vs work of the schedule {work:.9} J"
        );
        assert!(work.abs() > 1.0, "the test must exercise real work: {work}");
    }
}

#[test]
fn a_switch_after_liftoff_is_a_typed_exit() {
    let slip = Slip::new(Params::SPRINTER, Linear)
        .with_actuation(Actuation::new(vec![Switch::After { time: 0.5 }], false).unwrap());
    let (x, c) = sprinter_point();
    let e = slip
        .rn_in(Chart::Angles, &x, &[c[..5].to_vec()])
        .unwrap_err();
    assert!(
        matches!(e.leave, Leave::SwitchAfterLiftoff { control: "k2", .. }),
        "{e}"
    );
    assert_eq!(e.leave.code(), "switch_after_liftoff");
    assert!(e.to_string().contains("comes after liftoff"), "{e}");
}

#[test]
fn a_switch_before_the_previous_one_is_a_typed_exit() {
    let slip = Slip::new(Params::SPRINTER, Linear).with_actuation(
        Actuation::new(
            vec![
                Switch::Extension { fraction: 0.8 },
                Switch::Extension { fraction: 0.3 },
            ],
            false,
        )
        .unwrap(),
    );
    let (x, c) = sprinter_point();
    let e = slip
        .rn_in(Chart::Angles, &x, &[c[..6].to_vec()])
        .unwrap_err();
    assert!(
        matches!(
            e.leave,
            Leave::SwitchOutOfOrder {
                control: "k3",
                previous: "k2"
            }
        ),
        "{e}"
    );
}

#[test]
fn a_rest_length_change_that_leaves_no_decompression_is_a_typed_exit() {
    let slip =
        Slip::new(Params::SPRINTER, Linear).with_actuation(Actuation::new(vec![], true).unwrap());
    let (x, c) = sprinter_point();
    // Shorter than the leg at bottom (about 0.83 m): nothing pushes.
    for dl in [-0.2, 0.9] {
        let cs = vec![c[0], c[1], c[2], c[3], dl];
        let e = slip.rn_in(Chart::Angles, &x, &[cs]).unwrap_err();
        assert!(matches!(e.leave, Leave::RestLength { .. }), "dl {dl}: {e}");
        assert!(e.to_string().contains("leaves no decompression"), "{e}");
    }
    // A wrong number of controls is refused, never read as another schedule.
    let e = slip
        .rn_in(Chart::Angles, &x, &[c[..4].to_vec()])
        .unwrap_err();
    assert!(matches!(e.leave, Leave::InvalidParameter(_)), "{e}");
}

#[test]
fn invalid_schedules_are_refused() {
    assert!(Actuation::new(vec![Switch::Extension { fraction: 1.0 }], false).is_err());
    assert!(Actuation::new(vec![Switch::After { time: 0.0 }], false).is_err());
    assert!(Actuation::new(vec![Switch::After { time: f64::NAN }], false).is_err());
    assert!(Actuation::new(vec![Switch::After { time: 0.01 }; 5], false).is_err());
}

/// Appendix B: with five controls (and with the rest-length change), one-step trajectory and
/// path correction of the neutral gait meet condition 1 but not condition 3: df/dU is block
/// diagonal (eq. 26), its rank one short, the 2×1 mediolateral block to blame.
#[test]
fn appendix_b_one_step_correction_with_five_controls_fails_condition_3_on_the_mediolateral_block() {
    for spec in ["one_step_actuated", "one_step_path_actuated"] {
        let map = lowered(spec);
        assert_eq!(map.dim(), 5, "{spec}: five controls");
        let r = slipc::deadbeat::check(&map);
        let holds: Vec<bool> = r.conditions.iter().map(|c| c.holds).collect();
        assert_eq!(holds, [true, true, false], "{spec}: {:?}", r.conditions);
        // Rank deficient by exactly one.
        assert_eq!(r.rank, Some(4), "{spec}");
        let sv = &r.singular_values;
        assert!(
            sv[3] > 1e-2 * sv[0],
            "{spec}: only one singular value vanishes: {sv:?}"
        );
        assert!(sv[4] <= 1e-12 * sv[0], "{spec}: {sv:?}");
        let b = r.blame.as_ref().unwrap();
        assert_eq!(b.rows, ["y", "yd"], "{spec}");
        assert_eq!(b.columns, ["phi[0]"], "{spec}");
        let k = r.blocks.as_ref().unwrap();
        assert!(k.block_diagonal, "{spec}");
        // Zero to rounding on the sagittally symmetric gait.
        assert!(
            k.j_ms <= 1e-12 && k.j_sm <= 1e-12,
            "{spec}: {} {}",
            k.j_ms,
            k.j_sm
        );
        assert_eq!(k.mediolateral_rows, ["y", "yd"]);
        assert_eq!(k.mediolateral_columns, ["phi[0]"]);
        assert_eq!(k.mediolateral_rank, 1);
        assert_eq!(
            k.sagittal_rank,
            k.sagittal_rows.len(),
            "{spec}: the sagittal block is full"
        );
        assert!(k.message.contains("2×1"), "{}", k.message);
    }
    // The same actuation over two steps passes all three conditions and corrects a lateral
    // perturbation exactly.
    let map = lowered("two_step_actuated");
    let r = slipc::deadbeat::check(&map);
    assert!(r.holds, "{:?}", r.conditions);
    let x0 = Apex {
        y: map.reference_apexes[0].y + 0.05,
        ..map.reference_apexes[0]
    };
    let s = slipc::deadbeat::solve(&map, &x0, &slipc::deadbeat::law::config(&map)).unwrap();
    assert!(s.residual < 1e-9, "{}", s.residual);
    assert_eq!(s.chart_controls[0].len(), 5, "k2 follows the chart's four");
}

/// Beyond symmetry (circle and alternating gaits): the numbers `slipc check` reports for
/// one-step correction with the extra actuation, and how far the one-step law reaches
/// sideways before a stiffness turns negative.
#[test]
fn one_step_actuated_on_gaits_without_sagittal_symmetry() {
    let mut out = String::new();
    for spec in ["circle_actuated", "alternating_actuated"] {
        let file = format!("specs/{spec}.slip");
        let (code, text, err) = common::slipc(&["check", &file]);
        assert_eq!(code, 0, "{spec}: {err}");
        out += &text;
        let map = lowered(spec);
        let r = slipc::deadbeat::check(&map);
        let sv = &r.singular_values;
        let ratio = sv[sv.len() - 1] / sv[0];
        // Full rank, but barely: about 1e-5 of the largest.
        assert!(ratio > 1e-7 && ratio < 1e-4, "{spec}: {ratio:e}");
        let k = r.blocks.as_ref().unwrap();
        assert!(!k.block_diagonal && k.j_ms > 0.1, "{spec}: {}", k.message);
        // A lane change of 10 cm is out of reach: the law stops within a tenth of a
        // millimetre.
        let x0 = Apex {
            y: map.reference_apexes[0].y + 0.1,
            ..map.reference_apexes[0]
        };
        let e = slipc::deadbeat::solve(&map, &x0, &slipc::deadbeat::law::config(&map)).unwrap_err();
        let slipc::deadbeat::SolveFailure::Continuation(c) = e else {
            panic!("{spec}: {e}");
        };
        let reached = c.reached * 0.1;
        assert!(reached < 1e-4, "{spec}: reached {reached} m");
        out += &format!(
            "{spec}: the one-step law reaches y + {reached:.2e} m of a 0.1 m lane change\n\n"
        );
    }
    insta::assert_snapshot!("one_step_actuated_without_symmetry", out);
}

/// Every report shows the extra controls: solve's and simulate's text, simulate's CSV.
#[test]
fn reports_show_the_actuation_controls() {
    let spec = "specs/two_step_actuated.slip";
    let (code, out, err) = common::slipc(&["solve", spec, "--perturb", "y=0.05"]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("actuation (Appendix B):") && out.contains("k2 [N/m]"),
        "{out}"
    );
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("run.csv");
    let (code, out, err) = common::slipc(&[
        "simulate",
        spec,
        "--perturb",
        "y=0.05",
        "--steps",
        "2",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("actuation (Appendix B):"), "{out}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert!(lines.next().unwrap().ends_with(",disturbed,k2 [N/m]"));
    for row in lines {
        let k2: f64 = row.rsplit(',').next().unwrap().parse().unwrap();
        assert!(k2 > 1e4 && k2 < 3e4, "{row}");
    }
}

/// A switch the leg never reaches: hopping in place, the decompression spring is too weak to
/// lift the body against gravity, so after bottom the leg compresses again at once.
#[test]
fn a_switch_the_leg_never_reaches_is_a_typed_exit() {
    let slip = Slip::new(Params::SPRINTER, Linear)
        .with_actuation(Actuation::new(vec![Switch::Extension { fraction: 0.5 }], false).unwrap());
    let x = Apex {
        x: 0.0,
        xd: 0.0,
        y: 0.0,
        yd: 0.0,
        z: 1.0,
    };
    for kd in [300.0, 1000.0] {
        let cs = vec![0.0, 0.0, 20000.0, kd, 20000.0];
        let e = slip.rn_in(Chart::Angles, &x, &[cs]).unwrap_err();
        assert!(
            matches!(e.leave, Leave::SwitchUnreached { control: "k2", .. }),
            "kd {kd}: {e}"
        );
        assert_eq!(e.leave.code(), "switch_unreached");
        assert!(e.to_string().contains("never reached"), "{e}");
    }
}
