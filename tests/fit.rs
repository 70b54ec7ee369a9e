//! `slipc fit`: the paper's Discussion proposes that deadbeat controllers "can be described
//! by a parametrized family of control synergies and correction criteria, which can
//! themselves be directly fitted to data". These tests check that the fit does so: exact
//! recovery from noise-free maneuvers, calibrated error bars, model choice by AIC, an
//! unidentifiable parameter named as such, and the implicit sensitivities `dU/da` against
//! central differences of re-solved laws.

use slipc::fit::Observations;
use slipc::fit::data::{self, Quantity};
use slipc::fit::predict::predict;
use slipc::fit::report::{FitOptions, fit};
use slipc::fit::synth::{SynthSpec, all_controls, synthesize};
use slipc::lower::TargetMap;
use slipc::model::Apex;

fn map_of(text: &str) -> TargetMap {
    let spec = slipc::check::check_source(text).expect("spec checks");
    TargetMap::lower(&spec, &spec.problems[0]).expect("spec lowers")
}

fn map(path: &str) -> TargetMap {
    map_of(&std::fs::read_to_string(path).expect("spec readable"))
}

/// Noise of 0.1 deg in the angles and 1% of k* in the spring constants.
const NOISE: [f64; 4] = [0.00175, 0.00175, 190.0, 190.0];

fn synth(map: &TargetMap, truth: &[f64], count: usize, noisy: bool, seed: u64) -> Observations {
    let quantities = all_controls(map.horizon);
    let noise = quantities
        .iter()
        .map(|q| match q {
            Quantity::Control { var, .. } if noisy => NOISE[*var],
            _ => 0.0,
        })
        .collect();
    let s = SynthSpec {
        count,
        params: truth.to_vec(),
        spread: [0.0, 0.04, 0.02, 0.04, 0.006],
        quantities,
        noise,
        seed,
    };
    let obs = synthesize(map, &s).expect("synthesized");
    // Through the CSV, as `slipc fit` reads it: the format loses nothing.
    let text = data::write(&obs);
    data::parse("synthetic.csv", &text, map.horizon, None).expect("own CSV parses")
}

#[test]
fn noise_free_maneuvers_of_the_e1_family_give_back_a_to_1e_8() {
    let m = map("specs/fit_e1_family.slip");
    assert_eq!(m.params(), &[0.0], "the declared start is a = 0 (E1)");
    let obs = synth(&m, &[0.3], 8, false, 11);
    let r = fit(&m, &obs, &FitOptions::default()).expect("fits");
    let a = r.parameters[0].value;
    assert!((a - 0.3).abs() <= 1e-8, "a = {a}");
    assert_eq!(r.used, 8);
    assert!(r.outside.is_empty());
}

#[test]
fn two_standard_errors_cover_the_true_a_in_at_least_90_percent_of_50_seeds() {
    let m = map("specs/fit_e1_family.slip");
    let opts = FitOptions {
        starts: 1,
        ..FitOptions::default()
    };
    let mut covered = 0;
    let mut z2 = 0.0;
    for seed in 0..50 {
        let obs = synth(&m, &[0.3], 3, true, 1000 + seed);
        let r = fit(&m, &obs, &opts).expect("fits");
        let p = &r.parameters[0];
        let se = p.stderr.expect("a is identifiable");
        let z = (p.value - 0.3) / se;
        z2 += z * z;
        if z.abs() <= 2.0 {
            covered += 1;
        }
    }
    assert!(covered >= 45, "{covered} of 50 within two standard errors");
    // And the errors are not simply inflated: the mean squared z-score is near 1.
    let mean = z2 / 50.0;
    assert!((0.5..2.0).contains(&mean), "mean z^2 = {mean}");
}

#[test]
fn aic_prefers_the_synergy_family_that_generated_the_data() {
    let e1 = map("specs/fit_e1_family.slip");
    let e2 = map("specs/fit_e2_family.slip");
    let opts = FitOptions::default();
    // E2 data (b = 0.2): the E2 family fits better by AIC.
    let d2 = synth(&e2, &[0.2], 8, true, 5);
    let (f1, f2) = (fit(&e1, &d2, &opts).unwrap(), fit(&e2, &d2, &opts).unwrap());
    assert_eq!(
        (f1.used, f2.used),
        (8, 8),
        "{:?} {:?} {:?}",
        f2.outside,
        f2.starts,
        f2.parameters
    );
    assert!(
        f2.aic + 10.0 < f1.aic,
        "E2 data: AIC E2 {} vs E1 {}",
        f2.aic,
        f1.aic
    );
    // And E1 data (a = 0.3): the E1 family.
    let d1 = synth(&e1, &[0.3], 8, true, 6);
    let (g1, g2) = (fit(&e1, &d1, &opts).unwrap(), fit(&e2, &d1, &opts).unwrap());
    assert_eq!((g1.used, g2.used), (8, 8));
    assert!(
        g1.aic + 10.0 < g2.aic,
        "E1 data: AIC E1 {} vs E2 {}",
        g1.aic,
        g2.aic
    );
    let c = slipc::fit::report::compare(vec![("e1".into(), g1), ("e2".into(), g2)]);
    assert_eq!(c.candidates[0].spec, "e1");
    assert!(c.same_data);
}

/// `b` multiplies `kd[1] - kc[1]`, which the other synergies make vanish at every solution:
/// it does not enter any prediction.
const UNSEEN: &str = r#"
model sprinter { mass = 72.7 kg; leg = 0.97 m; gravity = 9.81 m/s^2; spring = linear }
gait running = fit sprinter { contact_time = 0.110 s; flight_time = 0.141 s; contact_speed = 8.1 m/s }
problem unseen {
    gait = running
    horizon = 2
    correct = trajectory
    fit {
        a = bounded(0, -2, 2)
        b = bounded(0.5, 0, 2)
    }
    synergies {
        kc[0] - k* = a * (kd[0] - k*)
        kc[1] - k* = b * (kd[1] - kc[1])
        kd[1] = k*
    }
}
"#;

#[test]
fn a_parameter_the_predictions_do_not_see_is_unidentifiable_without_an_error_bar() {
    let m = map_of(UNSEEN);
    let obs = synth(&m, &[0.3, 0.5], 6, true, 3);
    let r = fit(&m, &obs, &FitOptions::default()).expect("fits");
    let (a, b) = (&r.parameters[0], &r.parameters[1]);
    assert!(a.identifiable && a.stderr.is_some(), "{a:?}");
    assert!(!b.identifiable, "{b:?}");
    assert_eq!(b.stderr, None, "no spurious error bar");
    assert_eq!(r.unidentifiable.len(), 1);
    let combo = &r.unidentifiable[0].combination;
    assert_eq!(combo.len(), 1, "{combo:?}");
    assert_eq!(combo[0].0, "b");
    assert!(
        r.singular_values[1] <= 1e-8 * r.singular_values[0],
        "{:?}",
        r.singular_values
    );
    // The identifiable part is still estimated.
    assert!(
        (a.value - 0.3).abs() < 5.0 * a.stderr.unwrap_or(0.0),
        "{a:?}"
    );
}

/// Three synergy parameters and one in a criterion (its target moves with it).
const SENSITIVE: &str = r#"
model sprinter { mass = 72.7 kg; leg = 0.97 m; gravity = 9.81 m/s^2; spring = linear }
gait running = fit sprinter { contact_time = 0.110 s; flight_time = 0.141 s; contact_speed = 8.1 m/s }
problem sensitive {
    gait = running
    horizon = 2
    fit {
        a = 0.3
        b = 0.1
        c = -0.2
        d = 0.05 s
    }
    correct { xd; y; yd + 2 * y; z - d * x / 1 s }
    synergies {
        kc[0] - k* = a * (kd[0] - k*)
        kc[1] - k* = b * (kd[0] - k*)
        kd[1] - k* = c * (kd[0] - k*) * (1 + a * a)
        theta[1] = theta*
    }
}
"#;

#[test]
fn implicit_sensitivities_agree_with_central_differences_of_re_solved_laws() {
    let m = map_of(SENSITIVE);
    let a0 = m.params().to_vec();
    let r = m.reference_apexes[0];
    let x0 = Apex {
        xd: r.xd + 0.01,
        y: r.y + 0.005,
        yd: r.yd - 0.01,
        z: r.z + 0.002,
        ..r
    };
    let mut quantities = all_controls(2);
    for step in 1..=2 {
        quantities.extend((0..5).map(|var| Quantity::Apex { var, step }));
    }
    let (p, _) = predict(&m, &x0, &quantities, None).expect("law at a0");
    // Richardson's extrapolation of central differences at h and h/2: error O(h^4), so
    // the comparison is limited by the laws' solve tolerance (1e-12 / h), not by h.
    let h = 5e-4;
    let mut worst_u = 0.0f64;
    let mut worst_y = 0.0f64;
    for k in 0..a0.len() {
        let solve = |step: f64| {
            let mut a = a0.clone();
            a[k] += step;
            let mk = m.with_params(&a).expect("family holds at the reference");
            predict(&mk, &x0, &quantities, None).expect("law").0
        };
        let (p1, m1, p2, m2) = (solve(h), solve(-h), solve(h / 2.0), solve(-h / 2.0));
        let central = |f: &dyn Fn(&slipc::fit::predict::Prediction) -> f64| {
            let d1 = (f(&p1) - f(&m1)) / (2.0 * h);
            let d2 = (f(&p2) - f(&m2)) / h;
            (4.0 * d2 - d1) / 3.0
        };
        for i in 0..p.unknowns.len() {
            let fd = central(&|q| q.unknowns[i]);
            worst_u = worst_u.max((fd - p.du_da[(i, k)]).abs());
        }
        for q in 0..quantities.len() {
            let fd = central(&|x| x.values[q]);
            // Relative to the quantity's own size (kc in N/m, angles in rad, apexes in m).
            let size = p.values[q].abs().max(1.0);
            worst_y = worst_y.max((fd - p.d_params[(q, k)]).abs() / size);
        }
    }
    assert!(worst_u <= 1e-7, "dU/da off by {worst_u:e}");
    assert!(worst_y <= 1e-7, "d prediction/da off by {worst_y:e}");
    // The criterion parameter does move the law (its column is not trivially zero).
    assert!(p.du_da.column(3).amax() > 1e-3, "{}", p.du_da);
}

#[test]
fn a_family_that_fails_at_the_reference_for_some_value_is_a_located_spec_error() {
    let text = r#"
model sprinter { mass = 72.7 kg; leg = 0.97 m; gravity = 9.81 m/s^2; spring = linear }
gait running = fit sprinter { contact_time = 0.110 s; flight_time = 0.141 s; contact_speed = 8.1 m/s }
problem scaled {
    gait = running
    horizon = 2
    correct = trajectory
    fit { s = 1 }
    synergies { kc[0] = s * k*; kc[1] = kd[1] = k* }
}
"#;
    let m = map_of(text);
    match m.with_params(&[1.2]) {
        Err(slipc::lower::LowerError::Spec(d)) => {
            assert!(d.message.contains("kc[0]"), "{}", d.message)
        }
        other => panic!("expected a located spec error, got {other:?}"),
    }
    // And a parameter's units are checked like everything else.
    let bad = text.replace("kc[0] = s * k*", "kc[0] = k* + s");
    let e = slipc::check::check_source(&bad).expect_err("dimensionless s added to N/m");
    assert!(
        e.0.iter().any(|d| d.code == slipc::diag::Code::Dimension),
        "{e:?}"
    );
    let good = text
        .replace("fit { s = 1 }", "fit { s = 0 N/m }")
        .replace("kc[0] = s * k*", "kc[0] = k* + s");
    assert!(slipc::check::check_source(&good).is_ok());
}

fn slipc(args: &[&str]) -> (i32, String, String) {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_slipc"))
        .args(args)
        .output()
        .expect("runs");
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into(),
        String::from_utf8_lossy(&o.stderr).into(),
    )
}

#[test]
fn bad_observation_files_are_located_by_line_and_column_with_exit_2() {
    let dir = tempfile::tempdir().expect("temp dir");
    let cases: [(&str, &str, (u64, usize)); 6] = [
        (
            "x,xd,y,yd,theta0\n0,8,0,0,0.5\n",
            "column `z` of the initial apex is missing",
            (1, 6),
        ),
        (
            "x,xd,y,yd,z,theta0\n0,8,0,0,0.9,0.5\n0,8,0,0,0.9,abc\n",
            "not a number",
            (3, 6),
        ),
        (
            "x,xd,y,yd,z,theta0\n0,8,0,0,0.9,NaN\n",
            "finite number",
            (2, 6),
        ),
        (
            "x,xd,y,yd,z,theta0\n0,8,0,0,-0.1,0.5\n",
            "outside the gait's domain",
            (2, 5),
        ),
        (
            "x,xd,y,yd,z,theta2\n0,8,0,0,0.9,0.5\n",
            "beyond the problem's horizon",
            (1, 6),
        ),
        (
            "x,xd,y,yd,z,kc0,sigma_kc0\n0,8,0,0,0.9,1e4,0\n",
            "must be positive",
            (2, 7),
        ),
    ];
    for (k, (text, needle, (line, column))) in cases.iter().enumerate() {
        let path = dir.path().join(format!("bad{k}.csv"));
        std::fs::write(&path, text).expect("written");
        let p = path.to_string_lossy().to_string();
        let (code, _, err) = slipc(&["fit", "specs/fit_e1_family.slip", &p]);
        assert_eq!(code, 2, "{text}: {err}");
        assert!(err.contains(needle), "{text}: {err}");
        assert!(
            err.contains(&format!("line {line}, column {column}")),
            "{text}: {err}"
        );
        let (code, out, _) = slipc(&["fit", "specs/fit_e1_family.slip", &p, "--json"]);
        assert_eq!(code, 2);
        let v: serde_json::Value = serde_json::from_str(&out).expect("json");
        assert_eq!(v["error"]["line"], *line, "{out}");
        assert_eq!(v["error"]["column"], *column, "{out}");
    }
}

#[test]
fn synthesized_files_are_read_back_by_fit_with_the_same_seed_giving_the_same_bytes() {
    let args = [
        "fit",
        "specs/fit_e1_family.slip",
        "--synthesize",
        "4",
        "--truth",
        "a=0.3",
        "--noise",
        "theta=0.002,phi=0.002,kc=200,kd=200",
        "--seed",
        "9",
    ];
    let (code, a, err) = slipc(&args);
    assert_eq!(code, 0, "{err}");
    let (_, b, _) = slipc(&args);
    assert_eq!(a, b, "seeded");
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("obs.csv");
    std::fs::write(&path, &a).expect("written");
    let p = path.to_string_lossy().to_string();
    let (code, out, err) = slipc(&["fit", "specs/fit_e1_family.slip", &p, "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("json");
    assert_eq!(v["schema"], 1);
    assert_eq!(v["used"], 4);
    assert_eq!(v["sigma_given"], true);
    let (code, out, err) = slipc(&[
        "fit",
        "specs/fit_e1_family.slip",
        &p,
        "--compare",
        "specs/fit_e2_family.slip",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("candidates ranked by AIC"), "{out}");
}

/// Above `2 × 1000` observations the best start is refined on 1000 evenly spaced ones before
/// all (`fit::report::ladder`): a shorter path, never another answer. The estimate is checked
/// independently of the minimiser: the Gauss–Newton step from it, built here from the laws
/// re-solved at the estimate (`predictions_at`), is below a thousandth of its standard error.
#[test]
fn a_large_data_set_is_refined_on_a_ladder_and_ends_at_the_full_sets_minimum() {
    let m = map("specs/fit_e1_family.slip");
    let obs = synth(&m, &[0.3], 2000, true, 5);
    let r = fit(&m, &obs, &FitOptions::default()).expect("fits");
    let stages: Vec<(bool, usize)> = r
        .starts
        .iter()
        .map(|s| (s.subsample, s.observations))
        .collect();
    assert!(
        stages
            .iter()
            .any(|&(sub, n)| sub && (900..=1000).contains(&n)),
        "a stage on 1000 observations: {stages:?}"
    );
    assert!(
        stages.last().is_some_and(|&(sub, _)| !sub),
        "the last stage is on all: {stages:?}"
    );
    assert!(r.used >= 1900, "{} of 2000 in the sums", r.used);
    let a = r.parameters[0].value;
    let se = r.parameters[0].stderr.expect("a is identifiable");
    assert!((a - 0.3).abs() <= 4.0 * se, "a = {a} ± {se}");
    let preds = slipc::fit::report::predictions_at(&m, &obs, &[a]).expect("lowers");
    let (mut jtr, mut jtj) = (0.0, 0.0);
    for (row, p) in obs.rows.iter().zip(&preds) {
        let Ok(p) = p else { continue };
        for q in 0..obs.quantities.len() {
            let s = row.sigmas[q];
            let res = (row.values[q] - p.values[q]) / s;
            let jac = -p.d_params[(q, 0)] / s;
            jtr += jac * res;
            jtj += jac * jac;
        }
    }
    let step = -jtr / jtj;
    assert!(
        step.abs() <= 1e-3 * se,
        "the Gauss–Newton step from the estimate is {step:e}, its standard error {se:e}"
    );
}

/// The minimiser on a problem with a closed form: `r(a) = A a - b` plus a deterministic
/// perturbation of 1e-9 (the precision of a fit's predictions), so that near the minimum a
/// trial's chi-square is noise. The estimate is the least-squares solution to the noise's
/// level, and once a trial is refused there, no damped trial whose predicted decrease is below
/// the tolerance is evaluated (before, up to 16 damped trials of one pass each were).
#[test]
fn the_minimiser_stops_without_evaluating_trials_below_the_noise_of_its_residuals() {
    use nalgebra::{DMatrix, DVector};
    use slipc::fit::lm::{Evaluated, LmConfig, minimise};
    let a = DMatrix::from_row_slice(4, 2, &[1.0, 0.0, 0.0, 2.0, 1.0, 1.0, 3.0, -1.0]);
    let b = DVector::from_column_slice(&[1.0, 2.0, -1.0, 4.0]);
    // Normal equations: the closed form of min |A x - b|^2.
    let exact = (a.transpose() * &a)
        .lu()
        .solve(&(a.transpose() * &b))
        .expect("A has full rank");
    let mut eval = |x: &[f64], _may_drop: bool| {
        let x = DVector::from_column_slice(x);
        let mut r = &a * &x - &b;
        for (i, v) in r.iter_mut().enumerate() {
            // A wiggle of 1e-9 that changes with the point at the scale of the last steps.
            *v += 1e-9 * ((x[0] * 1e12 + x[1] * 7e11 + i as f64).sin());
        }
        Some(Evaluated {
            r,
            j: a.clone(),
            reset: false,
        })
    };
    let res = minimise(
        &[5.0, -3.0],
        &[(None, None); 2],
        &LmConfig::default(),
        &mut eval,
    )
    .expect("evaluable at the start");
    // The excess of the exact chi-square over its minimum, against the noise the wiggle puts
    // on chi-square (2 |r| 1e-9 with |r| about 2): the estimate is as good as the residuals
    // allow.
    let e = DVector::from_column_slice(&res.x) - &exact;
    let excess = (&a * &e).norm_squared();
    let noise = 2.0 * (&a * &exact - &b).norm() * 1e-9;
    assert!(
        excess < noise,
        "{:?}: excess {excess:e} over noise {noise:e}",
        res.x
    );
    assert!(
        res.evaluations <= res.iterations + 2,
        "{} evaluations for {} iterations ({:?})",
        res.evaluations,
        res.iterations,
        res.stop
    );
}

/// An estimate creeping towards the edge of one observation's law: the minimum of two
/// residuals `a - 5` is at 5, but the second observation's law ends at `a = 4.9`, so each full
/// step is refused and a damped one accepted, closer to 4.9 each time. After three such
/// iterations the first trial may leave the observation out, and the estimate is the
/// remaining one's minimum (before, it crept to 4.9 at two evaluations an iteration).
#[test]
fn an_estimate_creeping_to_an_observations_edge_leaves_that_observation_out() {
    use nalgebra::{DMatrix, DVector};
    use slipc::fit::lm::{Evaluated, LmConfig, minimise};
    let mut second_in = true;
    let mut eval = |x: &[f64], may_drop: bool| {
        let reset = second_in && x[0] > 4.9;
        if reset && !may_drop {
            return None;
        }
        if reset {
            second_in = false;
        }
        let rows = if second_in { 2 } else { 1 };
        Some(Evaluated {
            r: DVector::from_element(rows, x[0] - 5.0),
            j: DMatrix::from_element(rows, 1, 1.0),
            reset,
        })
    };
    let res = minimise(&[0.0], &[(None, None)], &LmConfig::default(), &mut eval)
        .expect("evaluable at the start");
    assert!(!second_in, "the second observation was never left out");
    assert!(
        (res.x[0] - 5.0).abs() < 1e-9,
        "{:?} ({:?})",
        res.x,
        res.stop
    );
    assert!(res.iterations <= 8, "{} iterations", res.iterations);
}
