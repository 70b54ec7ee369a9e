//! The paper's SLIP written in the language (`specs/models/slip3d.slip`) equals the built-in
//! model (issue: models written in the language, item 3): apexes and Jacobians at random
//! points around the sprinter's gait, out to the domain's edges.

use proptest::prelude::*;
use slipc::hybrid::Model;
use slipc::model::{Accuracy, Apex, Controls, Linear, Params, Slip};

fn declared() -> Model {
    let text = std::fs::read_to_string("specs/models/slip3d.slip").expect("spec");
    let spec = slipc::check::check_source(&text).expect("checks");
    spec.hybrid("slip3d").expect("declared").clone()
}

pub(crate) fn builtin(m: &Model, acc: Accuracy) -> Slip<Linear> {
    let p = |n: &str| m.params.iter().find(|(k, _, _)| k == n).expect("param").1;
    Slip::new(
        Params::new(p("mass"), p("leg"), p("gravity")).expect("params"),
        Linear,
    )
    .with_accuracy(acc)
}

/// Both models at one point: the largest apex difference (m, m/s) and the largest relative
/// Jacobian difference, or `None` where either leaves the domain (then both must).
fn compare(m: &Model, x: [f64; 5], u: [f64; 4], acc: Accuracy) -> Option<(f64, f64)> {
    let slip = builtin(m, acc);
    let b = slip.r1_jacobian(&Apex::from_array(x), &Controls::from_array(u));
    let d = m.jacobian(&x, &u, &acc).expect("directions");
    match (b, d) {
        (Ok(b), Ok(d)) => {
            let bx = b.apex.to_array();
            let dv = bx
                .iter()
                .zip(&d.next)
                .map(|(a, c)| (a - c).abs())
                .fold(0.0, f64::max);
            let scale = b.d_apex.amax().max(b.d_controls.amax());
            let mut dj: f64 = 0.0;
            for r in 0..5 {
                for c in 0..5 {
                    dj = dj.max((b.d_apex[(r, c)] - d.d_coords[(r, c)]).abs() / scale);
                }
                for c in 0..4 {
                    dj = dj.max((b.d_controls[(r, c)] - d.d_controls[(r, c)]).abs() / scale);
                }
            }
            Some((dv, dj))
        }
        (Err(_), Err(_)) => None,
        (b, d) => panic!(
            "at {x:?} {u:?} one model leaves the domain and the other not: built-in {:?}, declared {:?}",
            b.map(|s| s.apex),
            d.map(|s| s.next)
        ),
    }
}

/// The reference point, and a point perturbed by fractions `f` (each in [-1, 1]) of wide
/// spans: the apex speed and height and the controls far enough to reach the domain's edges
/// (an apex too low to touch down, a leg that collapses, a stance without apex).
fn point(m: &Model, f: [f64; 9]) -> ([f64; 5], [f64; 4]) {
    let x0 = m.reference_coords();
    let u0 = &m.controls;
    let x = [
        x0[0] + 3.0 * f[0],
        x0[1] + 2.5 * f[1],
        x0[2] + 3.0 * f[2],
        x0[3] + 1.5 * f[3],
        x0[4] + 0.15 * f[4],
    ];
    let u = [
        u0[0] + 0.2 * f[5],
        u0[1] + 0.6 * f[6],
        u0[2] * (1.0 + 0.6 * f[7]),
        u0[3] * (1.0 + 0.6 * f[8]),
    ];
    (x, u)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, failure_persistence: None, ..ProptestConfig::default() })]

    /// At 1000 random points the declared SLIP gives the built-in's apex to 1e-11 (m, m/s)
    /// and its Jacobians to 1e-9 of their largest entry; where one leaves the domain, so does
    /// the other.
    #[test]
    fn the_declared_slip_gives_the_builtin_apexes_and_jacobians(f in proptest::array::uniform9(-1.0f64..1.0)) {
        let m = declared();
        let (x, u) = point(&m, f);
        if let Some((dv, dj)) = compare(&m, x, u, Accuracy::default()) {
            prop_assert!(dv <= 1e-11, "apex differs by {dv:e} at {x:?} {u:?}");
            prop_assert!(dj <= 1e-9, "Jacobian differs by {dj:e} (relative) at {x:?} {u:?}");
        }
    }
}

/// Where the built-in leaves the domain, the declared model leaves it for the same reason in
/// its own names: the apex too low to touch down, or a liftoff without an apex, is the body
/// reaching the ground in flight (margin `body_height`).
fn same_verdict(builtin: &str, declared: &slipc::model::Leave) -> bool {
    match (builtin, declared) {
        ("touchdown_unreachable" | "no_apex", slipc::model::Leave::Declared(e)) => matches!(
            e.as_ref(),
            slipc::model::DeclaredExit::Margin { margin, phase, .. }
                if margin == "body_height" && phase == "flight"
        ),
        (b, d) => b == d.code(),
    }
}

#[test]
fn out_of_the_domain_both_models_say_why_in_the_same_words() {
    use rand::{RngExt, SeedableRng};
    let m = declared();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let (mut inside, mut outside) = (0, 0);
    for _ in 0..1000 {
        let f: [f64; 9] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        let (x, u) = point(&m, f);
        let slip = builtin(&m, Accuracy::default());
        let b = slip.r1(&Apex::from_array(x), &Controls::from_array(u));
        let d = m.step(&x, &u, &Accuracy::default());
        match (&b, &d) {
            (Err(e), Err(l)) => {
                outside += 1;
                assert!(
                    same_verdict(e.leave.code(), l),
                    "at {x:?} {u:?}: built-in {}, declared {l}",
                    e.leave
                );
            }
            (Ok(_), Ok(_)) => inside += 1,
            _ => panic!("at {x:?} {u:?} the verdicts differ: {b:?} vs {d:?}"),
        }
    }
    // Both sides of the edge are sampled.
    assert!(
        inside > 300 && outside > 300,
        "{inside} inside, {outside} outside"
    );
}

/// On 60 random rays from the reference, the last point inside the domain (bisected to 1e-7
/// of the ray) gives the same apex and Jacobians in both models: accuracy at the edge, where
/// the flight above touchdown or the apex vanishes. There the Jacobians are conditioned by
/// the vanishing height itself: the touchdown time's derivative is `1 / sqrt(2 g h)` of the
/// flight height `h = z - l cos(theta)`, whose rounding is `eps z`, so both models' Jacobians
/// carry a relative rounding error of about `eps z / h` (2e-8 at h = 2.8e-9 m, in both alike,
/// while each agrees with its own 1e-13 m run to 1e-12). The bounds are 1e-11 m and 1e-9
/// plus those rounding errors.
#[test]
fn at_the_domain_edges_the_declared_slip_gives_the_builtin_apexes_and_jacobians() {
    use rand::{RngExt, SeedableRng};
    let m = declared();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let acc = Accuracy::default();
    let inside = |f: [f64; 9]| {
        let (x, u) = point(&m, f);
        builtin(&m, acc)
            .r1(&Apex::from_array(x), &Controls::from_array(u))
            .is_ok()
    };
    let mut edges = 0;
    for _ in 0..60 {
        let dir: [f64; 9] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        let at = |s: f64| dir.map(|d| d * s);
        if inside(at(1.0)) {
            continue;
        }
        let (mut lo, mut hi) = (0.0, 1.0);
        while hi - lo > 1e-7 {
            let mid = 0.5 * (lo + hi);
            if inside(at(mid)) { lo = mid } else { hi = mid }
        }
        let (x, u) = point(&m, at(lo));
        let (dv, dj) = compare(&m, x, u, acc).expect("inside the domain");
        let leg = m.params.iter().find(|(n, _, _)| n == "leg").expect("leg").1;
        let height = x[4] - leg * u[0].cos();
        // The touchdown time's rounding, eps z / sqrt(2 g h), moves the apex by the speed
        // times it (and the stance amplifies that a few times): 1.1e-11 m at h = 8.3e-10 m.
        let speed = x[1].hypot(x[3]);
        let value_bound = 1e-11 + 10.0 * speed * f64::EPSILON * x[4] / (2.0 * 9.81 * height).sqrt();
        assert!(
            dv <= value_bound,
            "apex differs by {dv:e} > {value_bound:e} at the edge {x:?} {u:?}"
        );
        let conditioning = x[4] / height;
        let bound = 1e-9 + 10.0 * f64::EPSILON * conditioning;
        assert!(
            dj <= bound,
            "Jacobian differs by {dj:e} > {bound:e} at the edge {x:?} {u:?}"
        );
        edges += 1;
    }
    assert!(edges >= 30, "only {edges} rays reach an edge");
}

/// docs/language.md shows the paper's SLIP written out: the very model of
/// `specs/models/slip3d.slip`, so the two cannot drift apart.
#[test]
fn docs_language_md_shows_the_declared_slip_as_the_spec_has_it() {
    let doc = std::fs::read_to_string("docs/language.md").expect("docs/language.md");
    let spec = std::fs::read_to_string("specs/models/slip3d.slip").expect("spec");
    let from = spec.find("model slip3d").expect("the model");
    // The model block: up to its closing brace at the start of a line (the gait and the
    // problem on it follow in the spec).
    let to = from + spec[from..].find("\n}\n").expect("the model's end") + 3;
    let model = &spec[from..to];
    assert!(
        doc.contains(model),
        "docs/language.md's declared SLIP differs from specs/models/slip3d.slip"
    );
}
