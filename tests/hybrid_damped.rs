//! The SLIP with a damped leg (`specs/models/damped_slip.slip`, issue: models written in the
//! language, item 4): a model whose accelerations read the velocities, integrated by the
//! general DOP853 pass. Its energy balance over a step holds as a conservation law with the
//! damper's work (integrated as a declared first-order state) and the spring energy switched at
//! the bottom; its declared state and controls are a periodic gait; its Jacobians are Richardson
//! differences.

use nalgebra::{Matrix2, Vector2};
use slipc::hybrid::Model;
use slipc::model::Accuracy;

fn model() -> Model {
    let text = std::fs::read_to_string("specs/models/damped_slip.slip").expect("spec");
    let spec = slipc::check::check_source(&text).expect("checks");
    spec.hybrid("damped_slip").expect("declared").clone()
}

fn param(m: &Model, n: &str) -> f64 {
    m.params.iter().find(|(k, _, _)| k == n).expect("param").1
}

fn var(m: &Model, n: &str) -> usize {
    m.vars.iter().position(|v| v.name == n).expect("var")
}

/// Over one step: E(apex 1) - E(apex 0) = (kd - kc) (l - r_b)^2 / 2 at the bottom, minus the
/// damper's work, minus the spring energy kd (l - r_lo)^2 / 2 the massless leg keeps at
/// liftoff. Each term from the step's own records; the balance to 1e-8 J of a 630 J apex.
#[test]
fn the_damped_step_balances_its_energy() {
    let m = model();
    let (mass, leg, g) = (param(&m, "mass"), param(&m, "leg"), param(&m, "gravity"));
    let (ix, iy, iz, iw) = (
        var(&m, "x"),
        var(&m, "y"),
        var(&m, "z"),
        var(&m, "dissipated"),
    );
    let (ifx, ify) = (var(&m, "fx"), var(&m, "fy"));
    let energy = |s: &[f64]| {
        0.5 * mass * (s[ix + 1].powi(2) + s[iy + 1].powi(2) + s[iz + 1].powi(2)) + mass * g * s[iz]
    };
    let length =
        |s: &[f64]| ((s[ix] - s[ifx]).powi(2) + (s[iy] - s[ify]).powi(2) + s[iz].powi(2)).sqrt();
    let x0 = m.reference_coords();
    for (kc, kd) in [(m.controls[2], m.controls[3]), (18e3, 26e3), (25e3, 19e3)] {
        let u = [m.controls[0], 0.05, kc, kd];
        let (_, rec) = m
            .step_recorded(&x0, &u, &Accuracy::default(), &mut |_, _, _| {})
            .expect("a step");
        let at = |name: &str| {
            &rec.events
                .iter()
                .find(|e| e.event == name)
                .expect(name)
                .state
        };
        let start = {
            let mut s = m.reference.clone();
            for (k, &i) in m.coords.iter().enumerate() {
                s[i] = x0[k];
            }
            s
        };
        let end = at("apex");
        let rb = length(at("bottom"));
        let rlo = length(at("liftoff"));
        let injected = 0.5 * (kd - kc) * (leg - rb).powi(2);
        let kept = 0.5 * kd * (leg - rlo).powi(2);
        let lost = end[iw];
        assert!(lost > 1.0, "the damper takes work: {lost} J");
        let balance = energy(end) - energy(&start) - injected + lost + kept;
        assert!(
            balance.abs() < 1e-8,
            "energy balance off by {balance:e} J at kc {kc}, kd {kd}"
        );
    }
}

/// The declared state and controls are a periodic sagittal gait: the apex speed and height
/// return after one step to 1e-9 (Newton on (theta, kd) from them moves them by less than
/// 1e-9).
#[test]
fn the_declared_state_is_a_periodic_gait() {
    let m = model();
    let x0 = m.reference_coords();
    let acc = Accuracy::default();
    let j = m
        .jacobian(&x0, &m.controls, &acc)
        .expect("directions")
        .expect("a step");
    let r = Vector2::new(j.next[1] - x0[1], j.next[4] - x0[4]);
    assert!(r.amax() < 1e-9, "not periodic: {r:?}");
    // The Newton step in (xd, kd) that would make it periodic is tiny as well, and the
    // system is regular there: the gait is an isolated solution.
    let a = Matrix2::new(
        j.d_coords[(1, 1)] - 1.0,
        j.d_controls[(1, 3)],
        j.d_coords[(4, 1)],
        j.d_controls[(4, 3)],
    );
    let step = a.lu().solve(&r).expect("regular");
    assert!(step[0].abs() < 1e-9 && step[1].abs() < 1e-5, "{step:?}");
    // Energy is put back by a decompression stiffer than the compression.
    assert!(m.controls[3] > m.controls[2]);
}

/// The damped model's Jacobians against Richardson central differences of its own values.
#[test]
fn the_damped_jacobians_are_richardson_differences() {
    let m = model();
    let acc = Accuracy::new(1e-12).expect("accuracy");
    let x0 = m.reference_coords();
    let u0 = m.controls.clone();
    let j = m
        .jacobian(&x0, &u0, &acc)
        .expect("directions")
        .expect("a step");
    let f = |x: &[f64], u: &[f64]| m.step(x, u, &acc).expect("a step");
    let steps_x = [1e-3, 1e-3, 1e-3, 1e-3, 1e-4];
    let steps_u = [1e-4, 1e-4, 1.0, 1.0];
    let rich = |g: &dyn Fn(f64) -> Vec<f64>, h: f64| -> Vec<f64> {
        let (a, b, c, d) = (g(h), g(-h), g(h / 2.0), g(-h / 2.0));
        (0..a.len())
            .map(|i| (4.0 * (c[i] - d[i]) / h - (a[i] - b[i]) / (2.0 * h)) / 3.0)
            .collect()
    };
    let scale = j.d_coords.amax().max(j.d_controls.amax() * 1e4);
    for c in 0..5 {
        let col = rich(
            &|h| {
                let mut x = x0.clone();
                x[c] += h;
                f(&x, &u0)
            },
            steps_x[c],
        );
        for (r, want) in col.iter().enumerate() {
            let err = (j.d_coords[(r, c)] - want).abs();
            assert!(
                err < 1e-7 * scale.max(1.0),
                "dx{r}/dx{c}: {} vs {want}",
                j.d_coords[(r, c)]
            );
        }
    }
    for c in 0..4 {
        let col = rich(
            &|h| {
                let mut u = u0.clone();
                u[c] += h;
                f(&x0, &u)
            },
            steps_u[c],
        );
        for (r, want) in col.iter().enumerate() {
            let err = (j.d_controls[(r, c)] - want).abs();
            let tol = 1e-7 * (1.0 + j.d_controls.column(c).amax());
            assert!(err < tol, "dx{r}/du{c}: {} vs {want}", j.d_controls[(r, c)]);
        }
    }
}

/// Solve the periodic gait (run with `--ignored --nocapture` to print the declared values):
/// the apex speed and the decompression stiffness, at the declared height, angle and `kc`.
#[test]
#[ignore]
fn solve_the_periodic_gait() {
    let m = model();
    let mut x0 = m.reference_coords();
    let mut u = m.controls.clone();
    for _ in 0..30 {
        let j = m.jacobian(&x0, &u, &Accuracy::default()).unwrap().unwrap();
        let r = Vector2::new(j.next[1] - x0[1], j.next[4] - x0[4]);
        let a = Matrix2::new(
            j.d_coords[(1, 1)] - 1.0,
            j.d_controls[(1, 3)],
            j.d_coords[(4, 1)],
            j.d_controls[(4, 3)],
        );
        let s = a.lu().solve(&r).unwrap();
        let s = s * (1.0 / (s[0].abs() / 0.2).max(s[1].abs() / 2000.0)).min(1.0);
        x0[1] -= s[0];
        u[3] -= s[1];
        println!("{r:?} -> xd {:.14} kd {:.12}", x0[1], u[3]);
        if r.amax() < 1e-13 {
            break;
        }
    }
}
