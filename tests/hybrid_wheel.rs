//! McGeer's rimless wheel (`specs/models/rimless_wheel.slip`), declared in the language: an
//! inverted pendulum between impacts, a self-looping impact event with a reset. Its
//! step-to-step map of the angular speed at the vertical is in closed form (energy between
//! impacts, angular momentum at them), and so are its fixed point, the wheel's steady rolling,
//! and its derivatives (`dw1/dw0 = cos^2(2 alpha) w0 / w1`).

use slipc::hybrid::Model;
use slipc::model::Accuracy;

fn model() -> Model {
    let text = std::fs::read_to_string("specs/models/rimless_wheel.slip").expect("spec");
    let spec = slipc::check::check_source(&text).expect("checks");
    spec.hybrid("rimless_wheel").expect("declared").clone()
}

fn param(m: &Model, n: &str) -> f64 {
    m.params.iter().find(|(k, _, _)| k == n).expect("param").1
}

/// The closed-form map at the vertical: from `w0`, speeding up downhill to the impact at
/// `slope + alpha`, `cos(2 alpha)` of the speed kept, slowing to the vertical from
/// `slope - alpha`. With its derivatives by `w0` and `alpha`.
fn map(m: &Model, w0: f64, alpha: f64) -> (f64, f64, f64) {
    let (g, l, s) = (param(m, "gravity"), param(m, "leg"), param(m, "slope"));
    let k = 2.0 * g / l;
    let c = (2.0 * alpha).cos();
    let before = w0 * w0 + k * (1.0 - (s + alpha).cos());
    let w1sq = c * c * before - k * (1.0 - (alpha - s).cos());
    let w1 = w1sq.sqrt();
    let dc = -2.0 * (2.0 * alpha).sin();
    let dw1sq_da = 2.0 * c * dc * before + c * c * k * (s + alpha).sin() - k * (alpha - s).sin();
    (w1, c * c * w0 / w1, dw1sq_da / (2.0 * w1))
}

#[test]
fn the_wheel_follows_its_closed_form_map() {
    let m = model();
    for (w0, alpha) in [(1.3, 0.3), (0.9, 0.25), (2.0, 0.35), (1.2276, 0.3)] {
        let (w1, dw, da) = map(&m, w0, alpha);
        let x1 = m
            .step(&[w0], &[alpha], &Accuracy::default())
            .expect("a step");
        assert!(
            (x1[0] - w1).abs() < 1e-11,
            "w1 {} vs closed form {w1}",
            x1[0]
        );
        let j = m
            .jacobian(&[w0], &[alpha], &Accuracy::default())
            .expect("directions")
            .expect("a step");
        assert!(
            (j.d_coords[(0, 0)] - dw).abs() < 1e-9,
            "{} vs {dw}",
            j.d_coords[(0, 0)]
        );
        assert!(
            (j.d_controls[(0, 0)] - da).abs() < 1e-9,
            "{} vs {da}",
            j.d_controls[(0, 0)]
        );
    }
}

/// The declared speed is the steady rolling `w*^2 = K (c^2 (1 - cos(s + a)) - (1 - cos(a - s)))
/// / (1 - c^2)`, a stable fixed point: the map's slope there is `cos^2(2 alpha) < 1`.
#[test]
fn the_declared_speed_is_the_wheels_steady_rolling() {
    let m = model();
    let w = m.reference_coords()[0];
    let alpha = m.controls[0];
    let (g, l, s) = (param(&m, "gravity"), param(&m, "leg"), param(&m, "slope"));
    let (k, c) = (2.0 * g / l, (2.0 * alpha).cos());
    let closed = (k * (c * c * (1.0 - (s + alpha).cos()) - (1.0 - (alpha - s).cos()))
        / (1.0 - c * c))
        .sqrt();
    assert!(
        (w - closed).abs() < 1e-12,
        "declared {w}, closed form {closed}"
    );
    let j = m
        .jacobian(&[w], &[alpha], &Accuracy::default())
        .expect("directions")
        .expect("a step");
    assert!(
        (j.next[0] - w).abs() < 1e-11,
        "one step from steady rolling: {}",
        j.next[0]
    );
    assert!((j.d_coords[(0, 0)] - c * c).abs() < 1e-9);
}

/// Too slow to pass the vertical after an impact with wide spokes (alpha = 0.5 keeps
/// cos^2(1) = 29% of the speed), the wheel stops and rocks back: the step leaves the domain
/// at the model's own margin `rolls_on`, after the impact, where the closed form says it must
/// (`c^2 (w0^2 + K (1 - cos(s + a))) < K (1 - cos(a - s))`).
#[test]
fn a_wheel_too_slow_to_pass_the_vertical_says_so() {
    let m = model();
    let (g, l, s) = (param(&m, "gravity"), param(&m, "leg"), param(&m, "slope"));
    let (k, a) = (2.0 * g / l, 0.5f64);
    let c2 = (2.0 * a).cos().powi(2);
    let w0 = 0.2;
    assert!(c2 * (w0 * w0 + k * (1.0 - (s + a).cos())) < k * (1.0 - (a - s).cos()));
    let err = m
        .step(&[w0], &[a], &Accuracy::default())
        .expect_err("rocks back");
    match &err {
        slipc::model::Leave::Declared(e) => assert!(
            matches!(e.as_ref(), slipc::model::DeclaredExit::Margin { margin, .. } if margin == "rolls_on"),
            "{err}"
        ),
        _ => panic!("{err}"),
    }
    // With the narrower spokes it passes.
    assert!(m.step(&[w0], &[0.3], &Accuracy::default()).is_ok());
}
