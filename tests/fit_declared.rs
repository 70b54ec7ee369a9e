//! `slipc fit` on problems over declared hybrid models (docs/fitting.md, "Fitting a declared
//! model"): the fit is the built-in's code over the `FitMap` trait, its columns in the model's
//! own names. The independent truth is the built-in SLIP: the declared SLIP
//! (specs/models/slip3d.slip) fitted to data the built-in's law made must find the built-in's
//! estimate. Beside it: a known truth recovered on the damped SLIP, the parameter
//! sensitivities of the declared path against central differences of re-solved laws, and the
//! command's columns, errors and documents.

use crate::common;

use slipc::check::spec::Spec;
use slipc::fit::data::{self, Quantity};
use slipc::fit::predict::predict;
use slipc::fit::report::{FitOptions, fit};
use slipc::fit::synth::{SynthSpec, all_controls, all_controls_of, synthesize};
use slipc::fit::{FitMap, Observations};
use slipc::lower::TargetMap;
use slipc::lower::declared::DeclaredMap;

fn spec(path: &str) -> Spec {
    let text = std::fs::read_to_string(path).expect("spec readable");
    slipc::check::check_source(&text).expect("spec checks")
}

fn declared(path: &str, problem: &str) -> DeclaredMap {
    let s = spec(path);
    let p = s.declared_problem(problem).expect("a declared problem");
    DeclaredMap::lower(&s, p).expect("lowers")
}

/// One start, so each fit is one Levenberg–Marquardt run (the multi-start is the built-in's
/// code, tested in tests/fit.rs).
fn one_start() -> FitOptions {
    FitOptions {
        starts: 1,
        ..FitOptions::default()
    }
}

/// The noise of docs/fitting.md: 0.002 rad in the angles, 200 N/m in the spring constants.
fn noise_of(columns: &slipc::fit::Columns, quantities: &[Quantity]) -> Vec<f64> {
    quantities
        .iter()
        .map(|q| match columns.stem(*q) {
            "theta" | "phi" => 0.002,
            _ => 200.0,
        })
        .collect()
}

/// The declared SLIP's `e1_three` fitted to maneuvers synthesized by the built-in's
/// specs/fit_e1_three.slip finds the built-in's estimate, standard errors and chi-square.
///
/// Tolerance: the two models' laws agree to 1e-8 of each control (their gaits to the ten
/// digits slip3d.slip declares, their integrators to their tolerance:
/// tests/declared_problems.rs), while the noise is 1e-2 of a spring constant, so the
/// estimates may differ by about 1e-6 of a standard error; 1e-6 of the estimate (about
/// 1e-4 of a standard error here) bounds that with room and still catches any error of the
/// declared path's own (a wrong derivative or column moves the estimate by a sizeable part
/// of a standard error). Measured: 1e-9.
#[test]
fn the_declared_slip_fitted_to_the_builtins_data_finds_the_builtins_estimate() {
    let s = spec("specs/fit_e1_three.slip");
    let built = TargetMap::lower(&s, &s.problems[0]).expect("lowers");
    let quantities = all_controls(2);
    let synth = SynthSpec {
        count: 30,
        params: vec![0.3, 0.1, 0.1],
        spread: [0.0, 0.03, 0.02, 0.03, 0.005],
        noise: noise_of(&slipc::fit::Columns::builtin(), &quantities),
        quantities,
        seed: 7,
    };
    let obs = synthesize(&built, &synth).expect("synthesized");
    let text = data::write(&obs);
    let decl = declared("specs/models/slip3d.slip", "e1_three");
    // The built-in's CSV is the declared SLIP's: its coordinates and controls have the
    // built-in's names.
    let columns = decl.columns();
    assert_eq!(columns.coordinates, ["x", "xd", "y", "yd", "z"]);
    assert_eq!(columns.controls, ["theta", "phi", "kc", "kd"]);
    let dobs: Observations<Vec<f64>> =
        data::parse_with(&columns, "built-in.csv", &text, decl.horizon, None)
            .expect("the built-in's data read in the declared model's names");
    let bobs = data::parse("built-in.csv", &text, 2, None).expect("parses");
    let rb = fit(&built, &bobs, &one_start()).expect("the built-in fits");
    let rd = fit(&decl, &dobs, &one_start()).expect("the declared SLIP fits");
    assert_eq!(rd.problem, "e1_three");
    assert_eq!(rd.quantities, rb.quantities);
    assert_eq!((rd.used, rd.points), (30, 240));
    for ((b, d), truth) in rb
        .parameters
        .iter()
        .zip(&rd.parameters)
        .zip([0.3, 0.1, 0.1])
    {
        assert_eq!(b.name, d.name);
        let (sb, sd) = (
            b.stderr.expect("identifiable"),
            d.stderr.expect("identifiable"),
        );
        assert!(
            (b.value - d.value).abs() <= 1e-6 * b.value.abs(),
            "{}: built-in {} vs declared {}",
            b.name,
            b.value,
            d.value
        );
        assert!((sb - sd).abs() <= 1e-6 * sb, "{}: {sb} vs {sd}", b.name);
        // And near the truth the data were made with.
        assert!(
            (d.value - truth).abs() <= 3.0 * sd,
            "{}: {} ± {sd}",
            d.name,
            d.value
        );
    }
    assert!((rb.chi_square - rd.chi_square).abs() <= 1e-6 * rb.chi_square);
}

/// A known truth on a declared model that is not the built-in: the damped SLIP's `e1_family`
/// fitted to noisy maneuvers synthesized by its own law at `a = 0.3` finds `a` within three
/// of its reported standard errors, with a reduced chi-square that the stated noise explains.
#[test]
fn a_damped_slip_family_recovers_its_truth_within_its_standard_error() {
    let m = declared("specs/models/damped_slip.slip", "e1_family");
    let columns = m.columns();
    let quantities = all_controls_of(&columns, 2);
    let synth = SynthSpec {
        count: 12,
        params: vec![0.3],
        spread: vec![0.0, 0.03, 0.02, 0.03, 0.005],
        noise: noise_of(&columns, &quantities),
        quantities,
        seed: 5,
    };
    let obs = synthesize(&m, &synth).expect("synthesized");
    let text = data::write(&obs);
    let obs: Observations<Vec<f64>> =
        data::parse_with(&columns, "damped.csv", &text, 2, None).expect("own CSV parses");
    assert!(obs.sigma_given);
    let r = fit(&m, &obs, &one_start()).expect("fits");
    let a = &r.parameters[0];
    let se = a.stderr.expect("identifiable");
    assert!(se > 0.0 && se < 0.05, "standard error {se}");
    assert!((a.value - 0.3).abs() <= 3.0 * se, "a = {} ± {se}", a.value);
    assert!(
        (a.value - 0.3).abs() > 1e-12,
        "noisy data are not fitted exactly"
    );
    let rc = r.reduced_chi_square.expect("degrees of freedom");
    assert!((0.6..1.5).contains(&rc), "reduced chi-square {rc}");
    assert_eq!(r.units[2], "N/m", "{:?}", r.units);
}

/// The declared path's `dU/da` and the predicted sections after each step (the chain rule
/// through the model's step Jacobians) are central differences of laws re-solved at
/// `a ± h`.
#[test]
fn declared_parameter_sensitivities_are_central_differences() {
    let m = declared("specs/models/slip3d.slip", "e1_three");
    let a0 = [0.2, -0.1, 0.15];
    let at = m.at_params(&a0).expect("the family holds at the reference");
    let mut x0 = m.reference_sections[0].clone();
    x0[1] += 0.03;
    x0[2] += 0.01;
    x0[4] -= 0.004;
    let mut quantities = all_controls_of(&m.columns(), 2);
    for step in 1..=2 {
        quantities.extend((0..5).map(|var| Quantity::Apex { var, step }));
    }
    let (p, _) = predict(&at, &x0, &quantities, None).expect("a law at a0");
    for k in 0..3 {
        let h = 1e-5;
        let at_k = |d: f64| {
            let mut a = a0;
            a[k] += d;
            let mk = m.at_params(&a).expect("holds");
            predict(&mk, &x0, &quantities, None).expect("law").0.values
        };
        let (up, down) = (at_k(h), at_k(-h));
        for (r, q) in quantities.iter().enumerate() {
            let fd = (up[r] - down[r]) / (2.0 * h);
            let exact = p.d_params[(r, k)];
            // The laws are solved to a scaled residual of 1e-12, so a central difference
            // over 2h = 2e-5 carries about 1e-7 of the value as noise.
            let noise = 1e-7 * p.values[r].abs().max(1.0);
            assert!(
                (fd - exact).abs() <= 1e-5 * exact.abs().max(fd.abs()) + noise,
                "d {q:?} / d a{k}: exact {exact} vs central {fd}"
            );
        }
    }
}

/// `slipc fit SPEC DATA` on a declared problem: exit 0, the estimate printed; `--synthesize`
/// writes the model's own columns (the walker's `zd`, `ax`, its control `k`).
#[test]
fn the_command_fits_a_declared_problem_and_writes_its_columns() {
    let dir = tempfile::tempdir().expect("temp dir");
    let data = dir.path().join("damped.csv");
    let d = data.to_str().expect("utf-8 path");
    let (status, out, err) = common::slipc(&[
        "fit",
        "specs/models/damped_slip.slip",
        "--problem",
        "e1_family",
        "--synthesize",
        "8",
        "--truth",
        "a=0.3",
        "--noise",
        "theta=0.002,phi=0.002,kc=200,kd=200",
        "--seed",
        "2",
        "--out",
        d,
    ]);
    assert_eq!(status, 0, "{out}{err}");
    let csv = std::fs::read_to_string(&data).expect("written");
    assert!(
        csv.starts_with("x,xd,y,yd,z,theta0,phi0,kc0,kd0,theta1,phi1,kc1,kd1,sigma_theta0,"),
        "{csv}"
    );
    let (status, out, err) = common::slipc(&[
        "fit",
        "specs/models/damped_slip.slip",
        d,
        "--problem",
        "e1_family",
        "--starts",
        "1",
    ]);
    assert_eq!(status, 0, "{out}{err}");
    assert!(out.contains("problem            e1_family"), "{out}");
    assert!(out.contains("# observations     8 (8 used"), "{out}");
    let line = out
        .lines()
        .find(|l| l.trim_start().starts_with("a: "))
        .expect("the estimate");
    let a: f64 = line.trim_start()[3..]
        .split_whitespace()
        .next()
        .and_then(|v| v.parse().ok())
        .expect("a number");
    assert!((a - 0.3).abs() < 0.02, "{line}");
    assert!(line.contains("+/-"), "{line}");
    // The JSON document is the built-in's, in the model's names and units.
    let (status, out, err) = common::slipc(&[
        "fit",
        "specs/models/damped_slip.slip",
        d,
        "--problem",
        "e1_family",
        "--starts",
        "1",
        "--json",
    ]);
    assert_eq!(status, 0, "{err}");
    let doc: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    assert_eq!(doc["quantities"][0], "theta0");
    assert_eq!(doc["units"][2], "N/m");
    assert_eq!(doc["parameters"][0]["name"], "a");
    // The walker's columns are its own.
    let (status, out, err) = common::slipc(&[
        "fit",
        "specs/models/walker.slip",
        "--problem",
        "speed_family",
        "--synthesize",
        "1",
        "--spread",
        "xd=0.01",
    ]);
    assert_eq!(status, 0, "{err}");
    assert!(
        out.starts_with("xd,y,yd,z,zd,ax,ay,theta0,phi0,k0,theta1,phi1,k1\n"),
        "{out}"
    );
}

/// A column that is not one of the model's names is a located data error (exit 2) that
/// lists the model's names; so are a spread and an observed quantity the model has not.
#[test]
fn a_column_not_of_the_declared_model_is_located_with_its_names() {
    let dir = tempfile::tempdir().expect("temp dir");
    let data = dir.path().join("bad.csv");
    // `x` is the built-in's apex coordinate, not one of the walker's section coordinates.
    std::fs::write(
        &data,
        "xd,y,yd,z,zd,ax,ay,x,theta0\n1.1,0,0,0.98,0,0,0,0,0.37\n",
    )
    .expect("written");
    let d = data.to_str().expect("utf-8 path");
    let (status, out, err) = common::slipc(&[
        "fit",
        "specs/models/walker.slip",
        d,
        "--problem",
        "speed_family",
    ]);
    assert_eq!(status, 2, "{out}{err}");
    assert!(
        err.contains("line 1, column 8: `x` is not a column of observations of model `walker` (xd,y,yd,z,zd,ax,ay; theta0,phi0,k0,…; xd1,y1,yd1,z1,zd1,ax1,ay1,…; sigma_ before any of the observed)"),
        "{err}"
    );
    // A step beyond the horizon is told in sections.
    std::fs::write(&data, "xd,y,yd,z,zd,ax,ay,zd3\n1.1,0,0,0.98,0,0,0,0\n").expect("written");
    let (status, _, err) = common::slipc(&[
        "fit",
        "specs/models/walker.slip",
        d,
        "--problem",
        "speed_family",
    ]);
    assert_eq!(status, 2);
    assert!(
        err.contains(
            "`zd3` is beyond the problem's horizon of 2 steps (controls 0..1, sections 1..2)"
        ),
        "{err}"
    );
    // A missing coordinate of the initial section names them all.
    std::fs::write(&data, "xd,y,yd,z,theta0\n1.1,0,0,0.98,0.37\n").expect("written");
    let (status, _, err) = common::slipc(&[
        "fit",
        "specs/models/walker.slip",
        d,
        "--problem",
        "speed_family",
    ]);
    assert_eq!(status, 2);
    assert!(
        err.contains("column `zd` of the initial section is missing (the header needs xd,y,yd,z,zd,ax,ay, the section coordinates of model `walker`)"),
        "{err}"
    );
    let (status, _, err) = common::slipc(&[
        "fit",
        "specs/models/walker.slip",
        "--problem",
        "speed_family",
        "--synthesize",
        "1",
        "--spread",
        "x=0.01",
    ]);
    assert_eq!(status, 2);
    assert!(
        err.contains(
            "--spread: `x` is not a section coordinate of model `walker` (xd, y, yd, z, zd, ax, ay)"
        ),
        "{err}"
    );
    let (status, _, err) = common::slipc(&[
        "fit",
        "specs/models/walker.slip",
        "--problem",
        "speed_family",
        "--synthesize",
        "1",
        "--observe",
        "kc0",
    ]);
    assert_eq!(status, 2);
    assert!(
        err.contains("--observe: `kc0` is not an observable of this 2-step problem on model `walker` (controls theta, phi, k from step 0, coordinates xd, y, yd, z, zd, ax, ay from step 1)"),
        "{err}"
    );
}

/// Model names that end in digits are read at every split of their trailing digits, and a
/// name that two readings fit is not a column.
#[test]
fn declared_column_names_with_digits_are_read_once() {
    let own = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let c = slipc::fit::Columns {
        model: "m".into(),
        coordinates: own(&["q1", "q", "r1"]),
        coordinate_units: own(&["m", "m", "m"]),
        controls: own(&["u2"]),
        control_units: own(&["1"]),
    };
    assert_eq!(c.parse("u20"), Some(Quantity::Control { var: 0, step: 0 }));
    assert_eq!(c.parse("r15"), Some(Quantity::Apex { var: 2, step: 5 }));
    // `q12`: `q1` after step 2 or `q` after step 12.
    assert_eq!(c.parse("q12"), None);
    assert_eq!(c.parse("q3"), Some(Quantity::Apex { var: 1, step: 3 }));
    assert_eq!(c.parse("u2"), None, "a control needs its step");
    assert_eq!(c.name(Quantity::Apex { var: 2, step: 5 }), "r15");
}
