//! Declared hybrid models (docs/models.md) against closed forms: the vertical hopper of
//! docs/models.md (ballistic flight, a linear spring in stance: touchdown, liftoff and apex
//! times and the apex height in closed form, its Jacobians against Richardson differences),
//! and a first-order oscillator (`state`, `der`) whose half period and sign flip are exact.
//! The numbers docs/models.md prints are the hopper's own.

use slipc::hybrid::Model;
use slipc::model::Accuracy;

/// The first fenced block of docs/models.md that declares `model NAME`.
fn doc_model(name: &str) -> (String, Model) {
    let doc = std::fs::read_to_string("docs/models.md").expect("docs/models.md");
    let start = doc
        .find(&format!("```\nmodel {name} {{"))
        .expect("the model's block")
        + 4;
    let end = start + doc[start..].find("```").expect("its end");
    let text = doc[start..end].to_string();
    let spec = slipc::check::check_source(&text).expect("the documented model checks");
    let m = spec.hybrid(name).expect("declared").clone();
    (doc, m)
}

fn param(m: &Model, name: &str) -> f64 {
    m.params
        .iter()
        .find(|(n, _, _)| n == name)
        .expect("parameter")
        .1
}

/// The hopper's step in closed form from apex height `z0` under stiffness `k`: touchdown,
/// liftoff and apex times.
fn hopper_times(m: &Model, z0: f64, k: f64) -> (f64, f64, f64) {
    let (mass, leg, g) = (param(m, "mass"), param(m, "leg"), param(m, "gravity"));
    let t1 = (2.0 * (z0 - leg) / g).sqrt();
    let v0 = g * t1;
    let w = (k / mass).sqrt();
    // z - z_eq = (m g / k) cos(w t) - (v0 / w) sin(w t) = R cos(w t + p) from touchdown; the
    // spring gives back the leg's rest length at w t = 2 pi - 2 p.
    let p = (v0 / w).atan2(mass * g / k);
    let ts = (2.0 * std::f64::consts::PI - 2.0 * p) / w;
    (t1, t1 + ts, 2.0 * t1 + ts)
}

#[test]
fn the_hopper_gives_its_closed_form_times_and_apex() {
    let (_, m) = doc_model("hopper");
    assert_eq!(m.coord_names(), ["z"]);
    for (z0, k) in [(1.1, 20e3), (1.3, 8e3), (1.02, 50e3)] {
        let (x1, rec) = m
            .step_recorded(&[z0], &[k], &Accuracy::default(), &mut |_, _, _| {})
            .expect("a step");
        let (td, lo, apex) = hopper_times(&m, z0, k);
        let times: Vec<f64> = rec.events.iter().map(|e| e.time).collect();
        assert_eq!(rec.events.len(), 3);
        for (got, want) in times.iter().zip([td, lo, apex]) {
            assert!(
                (got - want).abs() < 1e-11,
                "event at {got} s, closed form {want} s"
            );
        }
        // Elastic: the apex returns to its height.
        assert!((x1[0] - z0).abs() < 1e-11, "apex {} from {z0}", x1[0]);
    }
}

#[test]
fn the_hopper_jacobians_are_richardson_differences_and_its_elastic_closed_form() {
    let (_, m) = doc_model("hopper");
    // The hopper is elastic: its apex returns whatever the stiffness, so dz1/dz0 = 1 and
    // dz1/dk = 0 exactly, though the event times move with both (their exact derivatives
    // must cancel in the apex).
    let acc = Accuracy::new(1e-12).expect("accuracy");
    let (z0, k) = (1.1, 20e3);
    let j = m
        .jacobian(&[z0], &[k], &acc)
        .expect("directions")
        .expect("inside");
    let f = |z: f64, k: f64| m.step(&[z], &[k], &acc).expect("inside")[0];
    let rich = |g: &dyn Fn(f64) -> f64, h: f64| {
        let d1 = (g(h) - g(-h)) / (2.0 * h);
        let d2 = (g(h / 2.0) - g(-h / 2.0)) / h;
        (4.0 * d2 - d1) / 3.0
    };
    let dz = rich(&|h| f(z0 + h, k), 1e-4);
    let dk = rich(&|h| f(z0, k + h), 1.0);
    assert!(
        (j.d_coords[(0, 0)] - dz).abs() < 1e-7,
        "{} vs {dz}",
        j.d_coords[(0, 0)]
    );
    assert!(
        (j.d_controls[(0, 0)] - dk).abs() < 1e-10,
        "{} vs {dk}",
        j.d_controls[(0, 0)]
    );
    assert!((j.d_coords[(0, 0)] - 1.0).abs() < 1e-9);
    assert!(j.d_controls[(0, 0)].abs() < 1e-12);
}

#[test]
fn the_step_times_docs_models_md_prints_are_the_hoppers() {
    let (doc, m) = doc_model("hopper");
    let (_, rec) = m
        .step_recorded(
            &m.reference_coords(),
            &m.controls,
            &Accuracy::default(),
            &mut |_, _, _| {},
        )
        .expect("a step");
    for e in &rec.events {
        let line = format!("{:<14} at {:.10} s", e.event, e.time);
        assert!(doc.contains(&line), "docs/models.md should print `{line}`");
    }
    assert!(doc.contains(&format!("({:.10} s):", rec.duration)));
}

/// `der` states: a harmonic oscillator in first-order form, `a' = w b`, `b' = -w a`, from
/// `(a, b) = (A, 0)`; the section where `b` crosses zero upward comes after half a period
/// `pi / w` with `a = -A`, whatever `w`: `da1/da0 = -1`, `da1/dw = 0`.
#[test]
fn a_first_order_oscillator_flips_in_half_a_period() {
    let text = "model oscillator {
        state a = 1 m
        state b = 0 m
        control w = 3 s^-1
        phase turning {
            der a = w * b
            der b = -w * a
        }
        section half {
            from = turning
            guard = b
            direction = up
            set b = 0 m
        }
    }";
    let spec = slipc::check::check_source(text).expect("checks");
    let m = spec.hybrid("oscillator").expect("declared");
    assert_eq!(m.coord_names(), ["a"]);
    for (a0, w) in [(1.0, 3.0), (0.25, 0.5), (2.0, 10.0)] {
        let (x, rec) = m
            .step_recorded(&[a0], &[w], &Accuracy::default(), &mut |_, _, _| {})
            .expect("a step");
        let t = rec.duration;
        assert!(
            (t - std::f64::consts::PI / w).abs() < 1e-11 * (1.0 + t),
            "{t}"
        );
        assert!((x[0] + a0).abs() < 1e-10 * a0, "{} from {a0}", x[0]);
        let j = m
            .jacobian(&[a0], &[w], &Accuracy::default())
            .expect("directions")
            .expect("inside");
        assert!((j.d_coords[(0, 0)] + 1.0).abs() < 1e-9);
        assert!(j.d_controls[(0, 0)].abs() < 1e-9 * a0);
    }
}

/// A step given the wrong number of coordinates or controls is refused in words, never a
/// panic (the library takes any slices).
#[test]
fn a_step_with_the_wrong_lengths_is_refused() {
    let (_, m) = doc_model("hopper");
    for (x, u) in [
        (vec![], vec![20e3]),
        (vec![1.1, 0.0], vec![20e3]),
        (vec![1.1], vec![]),
    ] {
        let e = m.step(&x, &u, &Accuracy::default()).expect_err("refused");
        assert_eq!(e.code(), "dimensions", "{e}");
        assert!(
            m.jacobian(&x, &u, &Accuracy::default())
                .expect("directions")
                .is_err()
        );
    }
}
