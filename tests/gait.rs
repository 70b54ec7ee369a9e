//! Reference gaits: the sprinter fit of §3.4 against an independent computation, periodicity
//! (up to a rotation for circle hopping), the alternating gait's two-step period, and clear
//! failures for gaits that cannot exist.

use slipc::gait::{Gait, GaitError, GaitParams};
use slipc::model::{Linear, Params, Slip};

fn sprinter() -> Slip<Linear> {
    Slip::new(Params::SPRINTER, Linear)
}

fn sprinter_fit() -> Gait {
    Gait::solve(
        &sprinter(),
        &GaitParams::Fit {
            contact_time: 0.110,
            flight_time: 0.141,
            contact_speed: 8.1,
        },
    )
    .expect("the sprinter gait exists")
}

fn close(got: f64, want: f64, rel: f64) -> bool {
    (got - want).abs() <= rel * want.abs()
}

#[test]
fn the_sprinter_fit_matches_an_independent_computation() {
    let g = sprinter_fit();
    let u = g.controls[0];
    // Independent values: theta* ≈ 27.34°, k* ≈ 18.77 kN/m, z* ≈ 0.886 m, xd* ≈ 8.22 m/s.
    assert!(
        close(u.theta.to_degrees(), 27.34, 5e-4),
        "theta* = {}",
        u.theta.to_degrees()
    );
    assert!(close(u.kc, 18_770.0, 5e-4), "k* = {}", u.kc);
    assert!(close(g.apex.z, 0.886, 5e-4), "z* = {}", g.apex.z);
    assert!(close(g.apex.xd, 8.22, 5e-4), "xd* = {}", g.apex.xd);
    assert_eq!((u.phi, u.kc), (0.0, u.kd), "neutral: phi* = 0, kc* = kd*");
    assert_eq!((g.apex.y, g.apex.yd), (0.0, 0.0));
    // The fit meets its own conditions.
    let s = g.summary(&sprinter()).unwrap();
    assert!((s.contact_time - 0.110).abs() < 1e-12, "{}", s.contact_time);
    assert!((s.flight_time - 0.141).abs() < 1e-12, "{}", s.flight_time);
    assert!((s.contact_speed - 8.1).abs() < 1e-11, "{}", s.contact_speed);
    // About 2.4 cm of flight above touchdown (ARCHITECTURE.md, "Hazards already met").
    assert!(
        (s.flight_height - 0.0244).abs() < 1e-3,
        "{}",
        s.flight_height
    );
    println!(
        "sprinter: theta* = {:.10}°, k* = {:.10} N/m, z* = {:.10} m, xd* = {:.10} m/s",
        u.theta.to_degrees(),
        u.kc,
        g.apex.z,
        g.apex.xd
    );
}

#[test]
fn the_fitted_gait_is_periodic_over_five_steps() {
    let g = sprinter_fit();
    let (xs, us) = g.reference(&sprinter(), 5).unwrap();
    let step = xs[1].x - xs[0].x;
    for (j, x) in xs.iter().enumerate() {
        let shifted = slipc::model::Apex {
            x: x.x - step * j as f64,
            ..*x
        };
        assert!(shifted.distance(&g.apex) <= 1e-10, "apex {j}: {x:?}");
    }
    assert!(us.iter().all(|u| *u == g.controls[0]));
}

#[test]
fn a_neutral_gait_solves_its_one_missing_value() {
    let slip = sprinter();
    let fit = sprinter_fit();
    let u = fit.controls[0];
    for missing in 0..4 {
        let mut v = [
            Some(u.theta),
            Some(u.kc),
            Some(fit.apex.z),
            Some(fit.apex.xd),
        ];
        v[missing] = None;
        let g = Gait::solve(
            &slip,
            &GaitParams::Neutral {
                theta: v[0],
                k: v[1],
                apex_height: v[2],
                speed: v[3],
            },
        )
        .unwrap();
        let got = [g.controls[0].theta, g.controls[0].kc, g.apex.z, g.apex.xd];
        let want = [u.theta, u.kc, fit.apex.z, fit.apex.xd];
        assert!(
            close(got[missing], want[missing], 1e-8),
            "value {missing}: {got:?}"
        );
    }
    let two_missing = GaitParams::Neutral {
        theta: None,
        k: None,
        apex_height: Some(0.9),
        speed: Some(8.0),
    };
    assert!(matches!(
        Gait::solve(&slip, &two_missing),
        Err(GaitError::Invalid(_))
    ));
}

#[test]
fn circle_hopping_apexes_lie_on_a_circle_and_turn_by_the_declared_angle() {
    let slip = sprinter();
    let turn = 8f64.to_radians();
    let g = Gait::solve(
        &slip,
        &GaitParams::Circle {
            speed: 5.0,
            apex_height: 1.0,
            turn,
            k: 20_000.0,
        },
    )
    .unwrap();
    let c = g.centre.unwrap();
    let (xs, _) = g.reference(&slip, 4).unwrap();
    let radius = |x: &slipc::model::Apex<f64>| ((x.x - c[0]).powi(2) + (x.y - c[1]).powi(2)).sqrt();
    let r0 = radius(&xs[0]);
    for w in xs.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        assert!(
            (radius(b) - r0).abs() <= 1e-9 * r0,
            "radius {} vs {r0}",
            radius(b)
        );
        let turned = b.yd.atan2(b.xd) - a.yd.atan2(a.xd);
        assert!((turned - turn).abs() <= 1e-10, "turned {turned}");
        assert!((b.z - a.z).abs() <= 1e-10);
        assert!(((b.xd.hypot(b.yd)) - 5.0).abs() <= 1e-10);
    }
}

#[test]
fn back_and_forth_hopping_reverses_every_step() {
    let slip = sprinter();
    let g = Gait::solve(
        &slip,
        &GaitParams::BackAndForth {
            speed: 1.0,
            apex_height: 1.0,
            k: 20_000.0,
        },
    )
    .unwrap();
    let (xs, _) = g.reference(&slip, 2).unwrap();
    assert!(
        (xs[1].xd + 1.0).abs() <= 1e-10 && (xs[2].xd - 1.0).abs() <= 1e-10,
        "{xs:?}"
    );
    assert!(xs[2].distance(&xs[0]) <= 1e-10);
}

#[test]
fn the_alternating_gait_repeats_after_two_steps() {
    let slip = sprinter();
    let g = Gait::solve(
        &slip,
        &GaitParams::Alternating {
            speed: 5.0,
            apex_height: 1.0,
            sway: 0.05,
            k: 20_000.0,
        },
    )
    .unwrap();
    assert_eq!(g.period(), 2);
    let (xs, us) = g.reference(&slip, 4).unwrap();
    // Mirror image after one step, the same state (advanced) after two.
    assert!((xs[1].yd + xs[0].yd).abs() <= 1e-10);
    assert!(xs[0].yd.abs() > 1e-3, "the body sways");
    let stride = xs[2].x - xs[0].x;
    for j in 0..2 {
        let a = xs[j + 2];
        let shifted = slipc::model::Apex {
            x: a.x - stride,
            ..a
        };
        assert!(
            shifted.distance(&xs[j]) <= 1e-10,
            "{:?} vs {:?}",
            xs[j + 2],
            xs[j]
        );
    }
    assert_eq!(us[0].phi, -us[1].phi);
    // The feet are `2 sway` apart.
    let recs = slip.records(&xs[0], &us[..2]).unwrap();
    assert!(((recs[0].foot[1] - recs[1].foot[1]).abs() - 0.1).abs() <= 1e-10);
}

#[test]
fn an_impossible_gait_says_which_condition_fails() {
    // 50 m/s over 0.11 s of contact is 5.5 m of stance for a 0.97 m leg.
    let e = Gait::solve(
        &sprinter(),
        &GaitParams::Fit {
            contact_time: 0.110,
            flight_time: 0.141,
            contact_speed: 50.0,
        },
    )
    .unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("could not"), "{msg}");
    assert!(!msg.contains("NaN"), "{msg}");
    let negative = Gait::solve(
        &sprinter(),
        &GaitParams::Fit {
            contact_time: -0.1,
            flight_time: 0.141,
            contact_speed: 8.1,
        },
    );
    assert!(matches!(negative, Err(GaitError::Invalid(_))));
}

fn fit(contact_time: f64, flight_time: f64, contact_speed: f64) -> Result<Gait, GaitError> {
    Gait::solve(
        &sprinter(),
        &GaitParams::Fit {
            contact_time,
            flight_time,
            contact_speed,
        },
    )
}

/// Issue 27: at 6.0 m/s of contact speed the default starting guess cannot touch down, and the
/// gait is reached by continuation from the sprinter's. Independent facts: theta* ≈ 19.89°,
/// k* ≈ 29.5 kN/m; and the neutral gait given those values (and the apex height) solves its
/// speed with the same contact and flight times and contact speed.
#[test]
fn the_sprinter_family_reaches_six_metres_per_second_by_continuation() {
    let slip = sprinter();
    let g = fit(0.110, 0.141, 6.0).expect("the gait at 6.0 m/s exists");
    let u = g.controls[0];
    assert!(
        (u.theta.to_degrees() - 19.89).abs() <= 0.01,
        "theta* = {}",
        u.theta.to_degrees()
    );
    assert!((u.kc - 29_500.0).abs() <= 100.0, "k* = {}", u.kc);
    let s = g.summary(&slip).unwrap();
    assert!((s.contact_time - 0.110).abs() < 1e-9, "{}", s.contact_time);
    assert!((s.flight_time - 0.141).abs() < 1e-9, "{}", s.flight_time);
    assert!((s.contact_speed - 6.0).abs() < 1e-9, "{}", s.contact_speed);
    let n = Gait::solve(
        &slip,
        &GaitParams::Neutral {
            theta: Some(u.theta),
            k: Some(u.kc),
            apex_height: Some(g.apex.z),
            speed: None,
        },
    )
    .unwrap();
    assert!(
        (n.apex.xd - g.apex.xd).abs() <= 1e-9 * g.apex.xd,
        "{}",
        n.apex.xd
    );
    let m = n.summary(&slip).unwrap();
    assert!((m.contact_time - 0.110).abs() < 1e-9 && (m.contact_speed - 6.0).abs() < 1e-9);
}

/// Where the direct solve converges, the continued gait is the same gait (to the solver's
/// tolerance): continuation only starts, it never answers differently.
#[test]
fn a_continued_gait_equals_the_direct_solve() {
    let slip = sprinter();
    let start = sprinter_fit();
    for v in [7.0, 9.0, 10.0] {
        let target = GaitParams::Fit {
            contact_time: 0.110,
            flight_time: 0.141,
            contact_speed: v,
        };
        let direct = Gait::solve_from(&slip, &target, None).expect("direct");
        let continued = slipc::gait::continuation::continue_to(
            &slip,
            &start,
            &target,
            0.125,
            slipc::gait::continuation::Origin::Sprinter,
        )
        .expect("continued");
        let (a, b) = (direct.controls[0], continued.controls[0]);
        assert!((a.theta - b.theta).abs() <= 1e-10, "{v}: {a:?} {b:?}");
        assert!((a.kc - b.kc).abs() <= 1e-10 * a.kc, "{v}: {a:?} {b:?}");
        assert!(direct.apex.distance(&continued.apex) <= 1e-10, "{v}");
        assert_eq!(continued.spec, target);
    }
}

/// A neutral gait at 6 m/s (directly or continued from the sprinter's values) is the fit's.
#[test]
fn a_neutral_gait_at_six_metres_per_second_is_the_fits() {
    let slip = sprinter();
    let spec = GaitParams::Neutral {
        theta: Some(19.8894365027f64.to_radians()),
        k: Some(29_534.887),
        apex_height: None,
        speed: Some(6.0858935138),
    };
    let g = Gait::solve(&slip, &spec).expect("neutral gait");
    assert!((g.apex.z - 0.93652).abs() < 1e-4, "{}", g.apex.z);
}

/// A jogger whose numbers admit no gait: 7 m/s over 0.3 s of contact is 2.1 m of stance for a
/// 0.97 m leg (at most 1.94 m from touchdown to liftoff). The message says how far the family
/// from the sprinter got, which margin ran out, which condition could not be met, what to
/// change, and no longer the starting guess's domain.
#[test]
fn no_gait_says_which_conditions_cannot_hold_together() {
    let e = fit(0.3, 0.1, 7.0).unwrap_err();
    let GaitError::NoGait(end) = &e else {
        panic!("{e:?}")
    };
    assert!(end.fraction > 0.5 && end.fraction < 1.0, "{}", end.fraction);
    let msg = e.to_string();
    for words in [
        "no gait with contact time 0.3 s, flight time 0.1 s and contact speed 7 m/s",
        "continued from the sprinter's gait",
        "of the way",
        "leg length at bottom",
        "compressed to collapse",
        "the periodicity (next apex height) condition could not be met",
        "cannot hold together",
        "keep contact time at most",
    ] {
        assert!(msg.contains(words), "`{words}` in {msg}");
    }
    assert!(!msg.contains("starting guess leaves"), "{msg}");
    assert!(!msg.contains("NaN") && !msg.contains("inf"), "{msg}");
}
