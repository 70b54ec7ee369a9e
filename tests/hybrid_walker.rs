//! The bipedal spring-mass walker (`specs/models/walker.slip`; Geyer, Seyfarth & Blickhan,
//! Proc. R. Soc. B 2006), declared in the language (issue: models written in the language,
//! item 4): its declared state is a periodic walking gait near 1.1 m/s; over a stance its
//! vertical ground reaction force has the two humps the paper reports; its kinetic and
//! potential energy exchange out of phase; its Jacobians are Richardson differences.

use slipc::hybrid::Model;
use slipc::model::Accuracy;

fn model() -> Model {
    let text = std::fs::read_to_string("specs/models/walker.slip").expect("spec");
    let spec = slipc::check::check_source(&text).expect("checks");
    spec.hybrid("walker").expect("declared").clone()
}

/// Coordinates: xd, y, yd, z, zd, ax, ay.
const XD: usize = 0;
const Z: usize = 3;
const ZD: usize = 4;

/// Solve the periodic gait at the declared speed: the mid-stance height whose next mid-stance
/// has no vertical speed (run with `--ignored --nocapture` to print it).
#[test]
#[ignore]
fn solve_the_walking_gait() {
    let m = model();
    let mut x = m.reference_coords();
    for _ in 0..40 {
        let j = m
            .jacobian(&x, &m.controls, &Accuracy::default())
            .unwrap()
            .unwrap();
        let r = j.next[ZD];
        let d = j.d_coords[(ZD, Z)];
        let s = (r / d).clamp(-0.005, 0.005);
        x[Z] -= s;
        println!(
            "zd1 {r:e} -> z {:.14} (xd1 {:.14}, z1 {:.14})",
            x[Z], j.next[XD], j.next[Z]
        );
        if r.abs() < 1e-14 {
            break;
        }
    }
}

/// `(time, every state)` at each accepted integration step and event of a step.
type Samples = Vec<(f64, Vec<f64>)>;

/// Samples of one step and the event times.
fn samples(m: &Model) -> (Samples, Vec<(String, f64)>) {
    let mut out = Vec::new();
    let acc = Accuracy::default().refined(2).expect("refine");
    let (_, rec) = m
        .step_recorded(&m.reference_coords(), &m.controls, &acc, &mut |_, t, s| {
            out.push((t, s.to_vec()))
        })
        .expect("a step");
    (
        out,
        rec.events
            .iter()
            .map(|e| (e.event.clone(), e.time))
            .collect(),
    )
}

fn param(m: &Model, n: &str) -> f64 {
    m.params.iter().find(|(k, _, _)| k == n).expect("param").1
}

fn var(m: &Model, n: &str) -> usize {
    m.vars.iter().position(|v| v.name == n).expect("var")
}

/// The vertical force (N) of the leg whose foot is at `(fx, fy)` at state `s`.
fn leg_force(m: &Model, s: &[f64], fx: f64, fy: f64) -> f64 {
    let (k, leg) = (m.controls[2], param(m, "leg"));
    let (x, y, z) = (s[var(m, "x")], s[var(m, "y")], s[var(m, "z")]);
    let r = ((x - fx).powi(2) + (y - fy).powi(2) + z * z).sqrt();
    (k * (leg - r) * z / r).max(0.0)
}

#[test]
fn the_declared_state_is_a_periodic_walking_gait() {
    let m = model();
    let x0 = m.reference_coords();
    let x1 = m
        .step(&x0, &m.controls, &Accuracy::default())
        .expect("a step");
    for c in [XD, 1, 2, Z, ZD] {
        assert!(
            (x1[c] - x0[c]).abs() < 1e-9,
            "coordinate {c}: {} -> {}",
            x0[c],
            x1[c]
        );
    }
    // Walking near 1.1 m/s with a step of a little over half a metre and double support.
    let step = x1[5] - x0[5];
    assert!((0.5..0.65).contains(&step), "step length {step}");
}

/// The leg's vertical ground reaction force over its whole contact (from its touchdown as the
/// leading leg, through single support, to its takeoff as the trailing leg) has two humps with
/// a dip at mid-stance between them, as Geyer et al. report for walking (their Fig. 2): both
/// peaks above body weight, the mid-stance force below it.
#[test]
fn the_walkers_ground_reaction_force_is_double_humped() {
    let m = model();
    let (s, events) = samples(&m);
    let at = |n: &str| events.iter().find(|(e, _)| e == n).expect(n).1;
    let (td, to, period) = (at("touchdown"), at("takeoff"), at("midstance"));
    let (ibx, iby, iax, iay) = (var(&m, "bx"), var(&m, "by"), var(&m, "ax"), var(&m, "ay"));
    // Leg b from its touchdown to mid-stance; then, by the gait's symmetry, the same leg from
    // mid-stance to its takeoff is leg a of the step, one period later.
    let mut profile: Vec<(f64, f64)> = s
        .iter()
        .filter(|(t, _)| *t > td && *t <= period)
        .map(|(t, st)| (*t, leg_force(&m, st, st[ibx], st[iby])))
        .collect();
    let (fa0, fa1) = (s[0].1[iax], s[0].1[iay]);
    profile.extend(
        s.iter()
            .filter(|(t, _)| *t > 0.0 && *t < to)
            .map(|(t, st)| (t + period, leg_force(&m, st, fa0, fa1))),
    );
    let weight = param(&m, "mass") * param(&m, "gravity");
    let mid = profile
        .iter()
        .min_by(|a, b| (a.0 - period).abs().total_cmp(&(b.0 - period).abs()))
        .expect("mid-stance")
        .1;
    let first = profile
        .iter()
        .filter(|p| p.0 < period)
        .map(|p| p.1)
        .fold(0.0, f64::max);
    let second = profile
        .iter()
        .filter(|p| p.0 > period)
        .map(|p| p.1)
        .fold(0.0, f64::max);
    eprintln!(
        "peaks {:.3} and {:.3}, mid-stance {:.3} body weights",
        first / weight,
        second / weight,
        mid / weight
    );
    assert!(
        first > 1.05 * weight && second > 1.05 * weight,
        "peaks {first}, {second} N, body weight {weight} N"
    );
    assert!(
        mid < 0.95 * weight,
        "mid-stance force {mid} N, body weight {weight} N"
    );
    // Symmetric gait: the two humps are mirror images.
    assert!(
        (first - second).abs() < 0.01 * weight,
        "peaks {first} and {second} N"
    );
}

/// Over a step the body's kinetic and potential energy exchange out of phase (Geyer et al.:
/// the spring-mass walker vaults over its stance leg like an inverted pendulum): the body is
/// highest and slowest at mid-stance, and the two energies are strongly anti-correlated.
#[test]
fn the_walkers_kinetic_and_potential_energy_are_out_of_phase() {
    let m = model();
    let (s, _) = samples(&m);
    let (mass, g) = (param(&m, "mass"), param(&m, "gravity"));
    let (iz, ixd, iyd, izd) = (var(&m, "z"), var(&m, "xd"), var(&m, "yd"), var(&m, "zd"));
    let ke: Vec<f64> = s
        .iter()
        .map(|(_, st)| 0.5 * mass * (st[ixd].powi(2) + st[iyd].powi(2) + st[izd].powi(2)))
        .collect();
    let pe: Vec<f64> = s.iter().map(|(_, st)| mass * g * st[iz]).collect();
    let n = ke.len() as f64;
    let (mk, mp) = (ke.iter().sum::<f64>() / n, pe.iter().sum::<f64>() / n);
    let cov: f64 = ke.iter().zip(&pe).map(|(a, b)| (a - mk) * (b - mp)).sum();
    let vk: f64 = ke.iter().map(|a| (a - mk).powi(2)).sum();
    let vp: f64 = pe.iter().map(|b| (b - mp).powi(2)).sum();
    let corr = cov / (vk * vp).sqrt();
    eprintln!("correlation of kinetic and potential energy {corr:.4}");
    assert!(
        corr < -0.9,
        "correlation of kinetic and potential energy {corr}"
    );
    // Highest and slowest at mid-stance (the step's ends), lowest and fastest in double support.
    let (kmax, pmin) = (
        ke.iter().cloned().fold(f64::MIN, f64::max),
        pe.iter().cloned().fold(f64::MAX, f64::min),
    );
    assert!(ke[0] < kmax && pe[0] > pmin);
}

/// The walker's Jacobians against Richardson central differences of its own values.
#[test]
fn the_walkers_jacobians_are_richardson_differences() {
    let m = model();
    let acc = Accuracy::new(1e-12).expect("accuracy");
    let x0 = m.reference_coords();
    let u0 = m.controls.clone();
    let j = m
        .jacobian(&x0, &u0, &acc)
        .expect("directions")
        .expect("a step");
    let f = |x: &[f64], u: &[f64]| m.step(x, u, &acc).expect("a step");
    let rich = |g: &dyn Fn(f64) -> Vec<f64>, h: f64| -> Vec<f64> {
        let (a, b, c, d) = (g(h), g(-h), g(h / 2.0), g(-h / 2.0));
        (0..a.len())
            .map(|i| (4.0 * (c[i] - d[i]) / h - (a[i] - b[i]) / (2.0 * h)) / 3.0)
            .collect()
    };
    for c in 0..x0.len() {
        let col = rich(
            &|h| {
                let mut x = x0.clone();
                x[c] += h;
                f(&x, &u0)
            },
            1e-4,
        );
        for (r, want) in col.iter().enumerate() {
            let got = j.d_coords[(r, c)];
            assert!(
                (got - want).abs() < 1e-6 * (1.0 + want.abs()),
                "d{r}/dx{c}: {got} vs {want}"
            );
        }
    }
    for (c, h) in [(0, 1e-5), (1, 1e-5), (2, 1.0)] {
        let col = rich(
            &|dh| {
                let mut u = u0.clone();
                u[c] += dh;
                f(&x0, &u)
            },
            h,
        );
        for (r, want) in col.iter().enumerate() {
            let got = j.d_controls[(r, c)];
            assert!(
                (got - want).abs() < 1e-6 * (1.0 + want.abs()),
                "d{r}/du{c}: {got} vs {want}"
            );
        }
    }
}
