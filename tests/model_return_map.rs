//! The return map against independent truths: the closed form of vertical hopping, energy and
//! angular-momentum conservation, central differences for every Jacobian entry, the scheme's
//! order of accuracy, and one constructed input for every way of leaving the domain.

use num_dual::{DualNum, DualSVec64};
use slipc::model::*;

use crate::common;
use common::central;

const DEG: f64 = std::f64::consts::PI / 180.0;

fn sprinter() -> Slip<Linear> {
    Slip::new(Params::SPRINTER, Linear)
}

/// The sprinter-scale reference point (paper §3.4, rounded).
fn sprinter_point() -> (Apex<f64>, Controls<f64>) {
    (
        Apex {
            x: 0.0,
            xd: 8.22,
            y: 0.0,
            yd: 0.0,
            z: 0.886,
        },
        Controls {
            theta: 27.34 * DEG,
            phi: 0.0,
            kc: 18770.0,
            kd: 18770.0,
        },
    )
}

/// Off the sagittal plane, with kc != kd: every Jacobian entry is exercised.
fn lateral_point() -> (Apex<f64>, Controls<f64>) {
    (
        Apex {
            x: 0.1,
            xd: 7.9,
            y: -0.05,
            yd: 0.3,
            z: 0.9,
        },
        Controls {
            theta: 26.0 * DEG,
            phi: 4.0 * DEG,
            kc: 18000.0,
            kd: 19500.0,
        },
    )
}

fn unit() -> Slip<Linear> {
    Slip::new(Params::new(1.0, 1.0, 1.0).unwrap(), Linear)
}

fn vertical(kc: f64, kd: f64) -> Controls<f64> {
    Controls {
        theta: 0.0,
        phi: 0.0,
        kc,
        kd,
    }
}

fn apex_z(z: f64) -> Apex<f64> {
    Apex {
        x: 0.0,
        xd: 0.0,
        y: 0.0,
        yd: 0.0,
        z,
    }
}

/// Closed form of vertical hopping with m = l = g = 1: energy `h0 = zb + kc (1 - zb)^2 / 2`
/// fixes the bottom, `h1 = zb + kd (1 - zb)^2 / 2`. Returns h1 and (dh1/dh0, dh1/dkc, dh1/dkd).
fn vertical_closed_form(h0: f64, kc: f64, kd: f64) -> (f64, [f64; 3]) {
    // d = 1 - zb solves kc d^2 / 2 - d - (h0 - 1) = 0.
    let d = (1.0 + (1.0 + 2.0 * kc * (h0 - 1.0)).sqrt()) / kc;
    let h1 = 1.0 - d + kd * d * d / 2.0;
    let dd_dh0 = 1.0 / (kc * d - 1.0);
    let dd_dkc = -d * d / (2.0 * (kc * d - 1.0));
    let dh1_dd = -1.0 + kd * d;
    (h1, [dh1_dd * dd_dh0, dh1_dd * dd_dkc, d * d / 2.0])
}

#[test]
fn vertical_hopping_matches_its_closed_form() {
    // The tightest tolerance puts the integrator well below the 1e-12 asked of the closed
    // form.
    let slip = unit().with_accuracy(Accuracy::new(1e-13).unwrap());
    for &h0 in &[1.2, 1.3, 1.4] {
        for &(kc, kd) in &[(15.0, 15.0), (14.0, 16.5), (16.0, 13.5)] {
            let (h1, [d_h0, d_kc, d_kd]) = vertical_closed_form(h0, kc, kd);
            let j = slip.r1_jacobian(&apex_z(h0), &vertical(kc, kd)).unwrap();
            assert!((j.apex.z - h1).abs() <= 1e-12, "h1 {} vs {}", j.apex.z, h1);
            for (got, want, what) in [
                (j.d_apex[(4, 4)], d_h0, "dh1/dh0"),
                (j.d_controls[(4, 2)], d_kc, "dh1/dkc"),
                (j.d_controls[(4, 3)], d_kd, "dh1/dkd"),
            ] {
                assert!(
                    (got - want).abs() <= 1e-10 * want.abs(),
                    "{what} at h0 {h0}, kc {kc}, kd {kd}: {got} vs closed form {want}"
                );
            }
            // Vertical hopping stays vertical.
            assert_eq!(
                (j.apex.x, j.apex.y, j.apex.xd, j.apex.yd),
                (0.0, 0.0, 0.0, 0.0)
            );
        }
    }
}

fn energy(p: &Params, a: &Apex<f64>) -> f64 {
    p.mass() * a.specific_energy(p.gravity())
}

#[test]
fn energy_is_conserved_when_kc_equals_kd() {
    let slip = sprinter();
    let (x, mut u) = lateral_point();
    u.kd = u.kc;
    let next = slip.r1(&x, &u).unwrap();
    let (e0, e1) = (energy(&slip.params, &x), energy(&slip.params, &next));
    assert!(
        ((e1 - e0) / e0).abs() <= 1e-11,
        "relative drift {}",
        (e1 - e0) / e0
    );
}

#[test]
fn energy_jumps_at_bottom_by_the_change_of_spring() {
    for slip in [
        sprinter(),
        sprinter().with_accuracy(Accuracy::default().fine()),
    ] {
        let (x, u) = lateral_point();
        let rec = &slip.records(&x, &[u]).unwrap()[0];
        let b = rec.bottom.pos;
        let rb =
            ((b[0] - rec.foot[0]).powi(2) + (b[1] - rec.foot[1]).powi(2) + b[2].powi(2)).sqrt();
        let l = slip.params.leg();
        let jump = (u.kd - u.kc) * (l - rb).powi(2) / 2.0;
        let change = energy(&slip.params, &rec.apex) - energy(&slip.params, &x);
        assert!(
            (change - jump).abs() <= 1e-11 * energy(&slip.params, &x),
            "energy change {change} vs (kd - kc)(l - r_b)^2/2 = {jump}"
        );
    }
}

#[test]
fn energy_jump_holds_for_the_air_spring_too() {
    let slip = Slip::new(Params::SPRINTER, Air);
    let (x, mut u) = lateral_point();
    u.kc = 17000.0;
    u.kd = 18500.0;
    let rec = &slip.records(&x, &[u]).unwrap()[0];
    let b = rec.bottom.pos;
    let rb = ((b[0] - rec.foot[0]).powi(2) + (b[1] - rec.foot[1]).powi(2) + b[2].powi(2)).sqrt();
    let l = slip.params.leg();
    let jump = Air.energy(rb, u.kd, l) - Air.energy(rb, u.kc, l);
    let change = energy(&slip.params, &rec.apex) - energy(&slip.params, &x);
    assert!((change - jump).abs() <= 1e-10 * energy(&slip.params, &x));
    // The default (Simpson) potential agrees with the closed form.
    struct Numeric;
    impl SpringLaw for Numeric {
        fn force<D: DualNum<Primitive = f64> + Copy>(&self, r: D, k: D, leg: f64) -> D {
            Air.force(r, k, leg)
        }
        fn describe(&self) -> String {
            "numeric air".into()
        }
    }
    let (a, b) = (Numeric.energy(0.8, 9000.0, l), Air.energy(0.8, 9000.0, l));
    assert!((a - b).abs() <= 1e-9 * b, "{a} vs {b}");
}

#[test]
fn angular_momentum_about_the_foot_vertical_is_conserved_in_stance() {
    let slip = sprinter();
    let (x, u) = lateral_point();
    let rec = &slip.records(&x, &[u]).unwrap()[0];
    let h = |s: &BodyState<f64>| {
        let (xh, yh) = (s.pos[0] - rec.foot[0], s.pos[1] - rec.foot[1]);
        xh * s.vel[1] - yh * s.vel[0]
    };
    let h0 = h(&rec.touchdown);
    assert!(
        h0.abs() > 1e-3,
        "the lateral point must have angular momentum"
    );
    for s in rec.stance.iter().chain([&rec.bottom, &rec.liftoff]) {
        assert!((h(s) - h0).abs() <= 1e-11 * h0.abs(), "{} vs {}", h(s), h0);
    }
}

/// Compare an analytic Jacobian with differences, column by column. Columns are scaled by
/// `scale` (stiffness by its value), and each entry must agree to 1e-7 relative to the
/// larger of itself and 1e-6 of its row's largest scaled entry.
fn assert_jacobian(
    analytic: &nalgebra::DMatrix<f64>,
    numeric: &nalgebra::DMatrix<f64>,
    what: &str,
    relative: f64,
) {
    for r in 0..analytic.nrows() {
        let row_max = (0..analytic.ncols())
            .map(|c| numeric[(r, c)].abs())
            .fold(0.0, f64::max);
        for c in 0..analytic.ncols() {
            let (a, n) = (analytic[(r, c)], numeric[(r, c)]);
            let tol = relative * n.abs().max(1e-6 * row_max);
            assert!(
                (a - n).abs() <= tol,
                "{what}[{r},{c}]: exact {a:.12e} vs differences {n:.12e}"
            );
        }
    }
}

/// The full Jacobian `d x_N / d (x_0, u_0..u_{N-1})` of `r_N` against differences.
fn check_rn_jacobian(slip: &Slip<Linear>, x: Apex<f64>, us: Vec<Controls<f64>>) {
    check_rn_jacobian_steps(slip, x, us, 1.0, 1e-7);
}

/// [`check_rn_jacobian`] with the difference steps scaled by `step`, to relative `tol`.
fn check_rn_jacobian_steps(
    slip: &Slip<Linear>,
    x: Apex<f64>,
    us: Vec<Controls<f64>>,
    step: f64,
    tol: f64,
) {
    let n = us.len();
    let mut p: Vec<f64> = x.to_array().to_vec();
    for u in &us {
        p.extend(u.to_array());
    }
    let f = |q: &[f64]| -> [f64; 5] {
        let x = Apex::from_array([q[0], q[1], q[2], q[3], q[4]]);
        let us: Vec<_> = (0..n)
            .map(|j| Controls::from_array([q[5 + 4 * j], q[6 + 4 * j], q[7 + 4 * j], q[8 + 4 * j]]))
            .collect();
        slip.rn(&x, &us).unwrap()[n].to_array()
    };
    let cols = 5 + 4 * n;
    let scale: Vec<f64> = (0..cols)
        .map(|c| {
            if c >= 5 && (c - 5) % 4 >= 2 {
                p[c]
            } else {
                1.0
            }
        })
        .collect();
    let steps: Vec<f64> = (0..cols)
        // z sits only ~2.4 cm above touchdown height, where the descent time's higher
        // derivatives grow like that distance to negative powers: a finer step for z.
        .map(|c| {
            step * match c {
                4 => 1e-4,
                c if c < 5 || (c - 5) % 4 < 2 => 1e-3,
                c => 1e-3 * p[c],
            }
        })
        .collect();
    let jac = slip.rn_jacobian(&x, &us).unwrap();
    let mut analytic = nalgebra::DMatrix::zeros(5, cols);
    let mut numeric = nalgebra::DMatrix::zeros(5, cols);
    for c in 0..cols {
        let d = central(&f, &p, c, steps[c]);
        for r in 0..5 {
            numeric[(r, c)] = d[r] * scale[c];
            analytic[(r, c)] = scale[c]
                * if c < 5 {
                    jac.d_apex[(r, c)]
                } else {
                    jac.d_controls[(r, c - 5)]
                };
        }
    }
    assert_jacobian(&analytic, &numeric, &format!("r{n}"), tol);
}

#[test]
fn jacobian_of_r1_matches_central_differences_at_the_sprinter_point() {
    let (x, u) = sprinter_point();
    check_rn_jacobian(&sprinter(), x, vec![u]);
}

#[test]
fn jacobian_of_r1_matches_central_differences_off_the_sagittal_plane() {
    let (x, u) = lateral_point();
    check_rn_jacobian(&sprinter(), x, vec![u]);
}

#[test]
fn jacobian_of_r2_matches_central_differences() {
    let (x, u) = sprinter_point();
    let (_, v) = lateral_point();
    check_rn_jacobian(&sprinter(), x, vec![u, u]);
    let (x, _) = lateral_point();
    check_rn_jacobian(&sprinter(), x, vec![v, u]);
}

#[test]
fn the_bottom_time_carries_its_derivative_in_kc() {
    // A hazard of ARCHITECTURE.md: without the dual correction of the bottom time, dz/dkc came
    // out 3% wrong while values were exact. Check the event time's own derivative.
    let slip = sprinter();
    let (x, u) = lateral_point();
    type D1 = DualSVec64<1>;
    let xd = x.map(D1::from_re);
    let mut ud = u.map(D1::from_re);
    ud.kc = D1::from_re(u.kc).derivative(0);
    let s = step::step(&slip.params, &slip.law, &xd, &ud, &slip.accuracy, None).unwrap();
    let dt = s
        .bottom
        .t
        .eps
        .unwrap_generic(nalgebra::Const::<1>, nalgebra::U1)[0];
    let t = |kc: f64| {
        slip.records(&x, &[Controls { kc, ..u }]).unwrap()[0]
            .bottom
            .t
    };
    let h = 1e-3 * u.kc;
    let fd =
        (8.0 * (t(u.kc + h / 2.0) - t(u.kc - h / 2.0)) - (t(u.kc + h) - t(u.kc - h))) / (6.0 * h);
    assert!(
        (dt - fd).abs() <= 1e-7 * fd.abs(),
        "dt_bottom/dkc {dt} vs {fd}"
    );
}

#[test]
fn observed_order_matches_the_eighth_order_scheme() {
    let (x, u) = sprinter_point();
    let truth = sprinter()
        .with_accuracy(Accuracy::tightest())
        .r1(&x, &u)
        .unwrap();
    // The loosest tolerance never refines here: the grid is 2 steps per quarter period times
    // the multiplier, so doubling the multiplier halves the step.
    let err = |n| {
        let acc = Accuracy::new(1e-3).unwrap().refined(n).unwrap();
        let a = sprinter().with_accuracy(acc).r1(&x, &u).unwrap();
        a.distance(&truth)
    };
    let (e2, e4) = (err(2), err(4));
    let order = (e2 / e4).log2();
    assert!(
        (order - tableau::ORDER as f64).abs() < 1.0,
        "observed order {order} ({e2:e} -> {e4:e})"
    );
}

#[test]
fn the_default_tolerance_holds_at_the_sprinter_gait() {
    let (x, u) = sprinter_point();
    let fine = sprinter()
        .with_accuracy(Accuracy::tightest())
        .rn(&x, &[u, u])
        .unwrap();
    let default = sprinter().rn(&x, &[u, u]).unwrap();
    // 1e-10 m per step on positions, 1e-10 / sqrt(l / g) on speeds; two steps.
    let speed = 1e-10 / (0.97f64 / 9.81).sqrt();
    for (a, b) in default.iter().zip(&fine) {
        for (i, (p, q)) in a.to_array().iter().zip(b.to_array()).enumerate() {
            let bound = 2.0 * if i == 1 || i == 3 { speed } else { 1e-10 };
            assert!((p - q).abs() <= bound, "component {i}: {p} vs {q}");
        }
    }
}

#[test]
fn the_tableau_is_consistent() {
    for i in 0..tableau::STAGES {
        let row: f64 = tableau::A[i].iter().map(|&(_, a)| a).sum();
        assert!((row - tableau::C[i]).abs() < 1e-14, "row {i}");
    }
    let b: f64 = tableau::B.iter().map(|&(_, b)| b).sum();
    assert!((b - 1.0).abs() < 1e-14);
}

#[test]
fn the_real_part_of_a_dual_evaluation_is_the_f64_evaluation() {
    let slip = sprinter();
    for (x, u) in [sprinter_point(), lateral_point()] {
        let value = slip.rn(&x, &[u, u]).unwrap();
        let j = slip.rn_jacobian(&x, &[u, u]).unwrap();
        // One code path: the same operations in the same order (quotients of two scalars are
        // written as products with reciprocals, as num-dual rounds them), so the same bits.
        assert_eq!(value, j.apexes);
    }
}

fn leave<L: SpringLaw>(slip: &Slip<L>, x: Apex<f64>, u: Controls<f64>) -> Leave {
    let e = slip.r1(&x, &u).expect_err("the step must leave the domain");
    // The dual path fails the same way.
    let ed = slip
        .r1_jacobian(&x, &u)
        .expect_err("the dual step must leave the domain too");
    assert_eq!((e.step, e.leave.code()), (ed.step, ed.leave.code()));
    e.leave
}

#[test]
fn every_way_of_leaving_the_domain_is_reported() {
    let unit = unit();
    let (x, u) = sprinter_point();
    let sprinter = sprinter();

    // The leg cannot reach down from a low apex.
    let l = leave(&unit, apex_z(0.5), vertical(15.0, 15.0));
    assert!(matches!(l, Leave::TouchdownUnreachable { .. }), "{l}");
    assert!(l.to_string().contains("touchdown unreachable"));

    // Apex exactly at touchdown height: the touchdown event is tangent.
    let z = 0.97 * (27.34 * DEG).cos() * (1.0 + 1e-14);
    let l = leave(&sprinter, Apex { z, ..x }, u);
    assert!(
        matches!(
            l,
            Leave::Grazing {
                event: Event::Touchdown,
                ..
            }
        ),
        "{l}"
    );

    // Foot behind a fast body with no vertical speed: the leg extends at touchdown.
    let z = 0.97 * (27.34 * DEG).cos() + 1e-6;
    let l = leave(
        &sprinter,
        Apex { z, ..x },
        Controls {
            phi: std::f64::consts::PI,
            ..u
        },
    );
    assert!(matches!(l, Leave::NotCompressing { .. }), "{l}");

    // A spring far too weak for the body's weight: the leg collapses.
    let l = leave(&unit, apex_z(1.2), vertical(0.05, 15.0));
    assert!(matches!(l, Leave::LegCollapse { .. }), "{l}");

    // A leg nearly horizontal: the body hits the ground away from the foot.
    let th = 80.0 * DEG;
    let l = leave(
        &unit,
        Apex {
            xd: 0.5,
            ..apex_z(th.cos() + 0.01)
        },
        Controls {
            theta: th,
            ..vertical(0.5, 0.5)
        },
    );
    assert!(matches!(l, Leave::BodyReachesGround { .. }), "{l}");

    // A law that balances gravity exactly never stops the slow descent: no bottom.
    struct Balance;
    impl SpringLaw for Balance {
        fn force<D: DualNum<Primitive = f64> + Copy>(&self, r: D, k: D, _leg: f64) -> D {
            k * r / r
        }
        fn describe(&self) -> String {
            "constant".into()
        }
    }
    let balance = Slip::new(Params::new(1.0, 1.0, 1.0).unwrap(), Balance);
    let l = leave(&balance, apex_z(1.0 + 1e-10), vertical(1.0, 1.0));
    assert!(matches!(l, Leave::NoBottom { .. }), "{l}");

    // A decompression spring weaker than the weight: the leg compresses again.
    let l = leave(&unit, apex_z(1.2), vertical(15.0, 0.5));
    assert!(matches!(l, Leave::NoLiftoff { .. }), "{l}");

    // A soft, steep vault over the foot: liftoff while descending.
    let l = leave(
        &sprinter,
        x,
        Controls {
            theta: 40.0 * DEG,
            kc: 6000.0,
            kd: 4000.0,
            ..u
        },
    );
    assert!(matches!(l, Leave::NoApex { .. }), "{l}");

    // Bad numbers are refused, never propagated as NaN.
    let l = leave(&sprinter, x, Controls { kc: -1.0, ..u });
    assert!(matches!(l, Leave::InvalidParameter(_)), "{l}");
    let l = leave(&sprinter, Apex { yd: f64::NAN, ..x }, u);
    assert!(matches!(l, Leave::InvalidParameter(_)), "{l}");
    assert!(Params::new(-72.7, 0.97, 9.81).is_err());
    assert!(Params::new(72.7, 0.0, 9.81).is_err());
    assert!(Params::new(72.7, 0.97, f64::INFINITY).is_err());
}

#[test]
fn a_liftoff_that_barely_reaches_rest_length_is_grazing() {
    // Between a decompression spring too weak to lift off and one that does, the liftoff
    // becomes tangent: bisect for the boundary and look at the lifting side.
    let slip = unit();
    let x = apex_z(1.2);
    let ok = |kd: f64| slip.r1(&x, &vertical(15.0, kd));
    let (mut lo, mut hi) = (0.5, 15.0);
    assert!(ok(lo).is_err() && ok(hi).is_ok());
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if matches!(
            ok(mid),
            Err(DomainError {
                leave: Leave::NoLiftoff { .. },
                ..
            })
        ) {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-15 * hi {
            break;
        }
    }
    let e = ok(hi).expect_err("at the boundary the liftoff is tangent");
    assert!(
        matches!(
            e.leave,
            Leave::Grazing {
                event: Event::Liftoff,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn step_errors_name_their_step() {
    let slip = sprinter();
    let (x, u) = sprinter_point();
    let bad = Controls { theta: 1.5, ..u };
    let e = slip.rn(&x, &[u, bad]).unwrap_err();
    assert_eq!(e.step, 1);
    assert!(e.to_string().starts_with("step 1: "), "{e}");
}

#[test]
fn the_foot_chart_is_the_same_map_and_regular_at_theta_zero() {
    let slip = sprinter();
    let (x, u) = lateral_point();
    let l = slip.params.leg();
    let c = Chart::Foot.from_angles(&u, l);
    let by_angles = slip.r1(&x, &u).unwrap();
    let by_foot = slip.rn_in(Chart::Foot, &x, &[c]).unwrap()[1];
    assert!(
        by_angles.distance(&by_foot) <= 1e-12,
        "{by_angles:?} vs {by_foot:?}"
    );
    // The foot-chart Jacobian against central differences in the foot chart.
    let j = slip.r1_jacobian_in(Chart::Foot, &x, &c).unwrap();
    for col in 0..2 {
        let h = 1e-4;
        let f = |d: f64| {
            let mut cc = c;
            cc[col] += d;
            slip.rn_in(Chart::Foot, &x, &[cc]).unwrap()[1].to_array()
        };
        let (p, m) = (f(h), f(-h));
        let (p2, m2) = (f(h / 2.0), f(-h / 2.0));
        for row in 0..5 {
            let d1 = (p[row] - m[row]) / (2.0 * h);
            let d2 = (p2[row] - m2[row]) / h;
            let fd = (4.0 * d2 - d1) / 3.0;
            assert!(
                (j.d_controls[(row, col)] - fd).abs() <= 1e-7 * fd.abs().max(1e-3),
                "[{row},{col}]"
            );
        }
    }
    // In-place hopping: the foot under the body. The angle chart loses a direction there
    // (phi does nothing at theta = 0); the foot chart does not.
    let unit = unit();
    let hop = apex_z(1.3);
    let ja = unit.r1_jacobian(&hop, &vertical(15.0, 15.0)).unwrap();
    assert_eq!(
        ja.d_controls.column(1).norm(),
        0.0,
        "d/dphi vanishes at theta = 0"
    );
    let jf = unit
        .r1_jacobian_in(Chart::Foot, &hop, &[0.0, 0.0, 15.0, 15.0])
        .unwrap();
    assert!(
        jf.d_controls[(1, 0)].abs() > 0.1 && jf.d_controls[(3, 1)].abs() > 0.1,
        "{}",
        jf.d_controls
    );
    // A foot beyond the leg's reach is refused in words.
    let e = slip
        .rn_in(Chart::Foot, &x, &[[1.0, 0.2, 18000.0, 18000.0]])
        .unwrap_err();
    assert!(matches!(e.leave, Leave::FootOutOfReach { .. }), "{e}");
}

#[test]
fn jacobian_of_r1_matches_central_differences_near_a_collapsing_leg() {
    // G's law at x = -4.9 (Fig. 9B): the leg compresses to 1.1% of its length, the body
    // passes a centimetre above the foot.
    let x = Apex {
        x: -4.9,
        xd: 8.2215297685,
        y: 0.0,
        yd: 0.0,
        z: 0.8860227091,
    };
    let u = Controls {
        theta: 1.1469947150169262,
        phi: 0.0,
        kc: 6587.743609459976,
        kd: 6587.743609460241,
    };
    // The map is far more curved here: 1e-3 rad differences are 70% off in dx/dtheta, so the
    // steps are a hundred times shorter; and rounding is amplified (the event times move
    // thousands of times faster than the apex), which leaves the differences a few 1e-7
    // noisy. A missing event-time correction would be off by percents.
    check_rn_jacobian_steps(&sprinter(), x, vec![u], 1e-2, 1e-6);
}
