//! The expression IR as lowering will use it: evaluation over `f64` and multi-direction
//! duals (exact gradients), spring laws written in a spec, and the readable form.
//!
//! Owns the IR's contract with the solver; it must not test parsing details.

use nalgebra::SVector;
use num_dual::{DualSVec64, gradient};
use slipc::check::{Spring, check_source};
use slipc::expr::{ApexVar, Control, GaitConst, Slot};
use slipc::model::{Linear, SpringLaw};

fn spec(name: &str) -> slipc::check::Spec {
    let path = format!("{}/specs/{name}.slip", env!("CARGO_MANIFEST_DIR"));
    let src = std::fs::read_to_string(path).unwrap_or_default();
    match check_source(&src) {
        Ok(s) => s,
        Err(d) => panic!("{}", d.render(&src, name, false)),
    }
}

#[test]
fn nonlinear_synergy_has_exact_gradient() {
    let s = spec("vertical_s3");
    let residual = &s.problems[0].synergies[0].residual;
    let (value, grad) = gradient(
        |u: SVector<DualSVec64<2>, 2>| {
            residual.eval(&|slot| match slot {
                Slot::Control {
                    var: Control::Kc,
                    step: 0,
                } => u[0],
                Slot::Control {
                    var: Control::Kd,
                    step: 0,
                } => u[1],
                _ => DualSVec64::from(f64::NAN),
            })
        },
        &SVector::from([15.0, 15.0]),
    );
    // kd + 0.4 (kc - 10)^2 - 25 at (15, 15): 0; gradient (0.8 (kc - 10), 1) = (4, 1).
    assert_eq!(value, 0.0);
    assert!((grad[0] - 4.0).abs() < 1e-12 && (grad[1] - 1.0).abs() < 1e-12);
}

#[test]
fn a_written_spring_law_matches_the_builtin() {
    let src = std::fs::read_to_string(format!("{}/specs/e1.slip", env!("CARGO_MANIFEST_DIR")))
        .unwrap_or_default()
        .replace("spring = linear", "spring = k * (leg - r)");
    let s = check_source(&src).ok();
    let model = s.as_ref().and_then(|s| s.models.first());
    let Some(model) = model else {
        panic!("e1 with a written law does not check")
    };
    assert!(matches!(model.spring, Spring::Expr(_)));
    let leg = model.params.leg();
    for r in [0.3, 0.6, 0.9] {
        let a: f64 = model.spring.force(r, 2.0e4, leg);
        let b: f64 = Linear.force(r, 2.0e4, leg);
        assert!((a - b).abs() < 1e-9, "{a} != {b}");
    }
    let (f, g) = gradient(
        |v: SVector<DualSVec64<2>, 2>| model.spring.force(v[0], v[1], leg),
        &SVector::from([0.5, 2.0e4]),
    );
    assert!((f - 2.0e4 * 0.47).abs() < 1e-9);
    assert!((g[0] + 2.0e4).abs() < 1e-9 && (g[1] - 0.47).abs() < 1e-12);
    // The default quadrature of the energy agrees with the closed form.
    let e = model.spring.energy(0.5, 2.0e4, leg);
    assert!((e - Linear.energy(0.5, 2.0e4, leg)).abs() < 1e-6 * e);
}

#[test]
fn circle_criteria_evaluate_on_the_apex() {
    let s = spec("circle");
    let p = &s.problems[0];
    let names: Vec<&str> = p.criteria.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(
        names,
        ["height", "radial_speed", "tangential_speed", "distance"]
    );
    // Apex at (3, 4) from a centre at the origin, moving tangentially at 5 m/s.
    let apex = |slot: Slot| -> f64 {
        match slot {
            Slot::Apex(ApexVar::X) => 3.0,
            Slot::Apex(ApexVar::Y) => 4.0,
            Slot::Apex(ApexVar::Xd) => -4.0,
            Slot::Apex(ApexVar::Yd) => 3.0,
            Slot::Apex(ApexVar::Z) => 1.0,
            Slot::Gait(GaitConst::CentreX | GaitConst::CentreY) => 0.0,
            _ => f64::NAN,
        }
    };
    let values: Vec<f64> = p.criteria.iter().map(|c| c.expr.eval(&apex)).collect();
    assert_eq!(values, [1.0, 0.0, 5.0, 5.0]);
}

#[test]
fn the_readable_form_is_valid_syntax() {
    for name in ["e1", "g", "circle", "vertical_s3", "lane_change_in_place"] {
        let s = spec(name);
        let p = &s.problems[0];
        let exprs = p
            .criteria
            .iter()
            .map(|c| c.expr.to_string())
            .chain(p.synergies.iter().map(|y| y.residual.to_string()));
        for text in exprs {
            let src = format!("let a = {text}\n");
            assert!(
                slipc::syntax::parse(&src).is_ok(),
                "{name}: `{text}` does not parse"
            );
        }
    }
}

#[test]
fn unknowns_are_step_major_in_chart_order() {
    let s = spec("lane_change_in_place");
    let p = &s.problems[0];
    assert_eq!(p.chart, slipc::check::Chart::Foot);
    let first: Vec<String> = p.unknowns.iter().take(4).map(|u| u.to_string()).collect();
    assert_eq!(first, ["fx[0]", "fy[0]", "kc[0]", "kd[0]"]);
    assert_eq!(p.unknowns.len(), 8);
    for (i, u) in p.unknowns.iter().enumerate() {
        assert_eq!(p.unknown_index(*u), Some(i));
    }
    let v = spec("vertical_s1");
    let kd0 = Slot::Control {
        var: Control::Kd,
        step: 0,
    };
    let theta0 = Slot::Control {
        var: Control::Theta,
        step: 0,
    };
    assert_eq!(
        (
            v.problems[0].unknown_index(kd0),
            v.problems[0].unknown_index(theta0)
        ),
        (Some(1), None)
    );
}
