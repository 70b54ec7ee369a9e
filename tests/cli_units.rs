//! Units on the command line: `--perturb y=5cm`, `--controls 27deg,0,18.773kN/m,…`, slice
//! bounds, `map --mass 80kg`. A unit is read as the spec reads it; a bare number is SI; a
//! wrong dimension or spelling is refused with what was expected.

use crate::common;

use common::slipc;
use serde_json::Value;

fn json(args: &[&str]) -> Value {
    let mut a = args.to_vec();
    a.push("--json");
    let (status, out, err) = slipc(&a);
    assert_eq!(status, 0, "{args:?}: {err}");
    serde_json::from_str(&out).unwrap()
}

#[test]
fn a_unit_gives_the_same_answer_as_its_si_number() {
    let si = json(&["solve", "specs/e1.slip", "--perturb", "y=0.05,xd=-0.03"]);
    let with = json(&["solve", "specs/e1.slip", "--perturb", "y=5cm,xd=-3cm/s"]);
    let mm = json(&["solve", "specs/e1.slip", "--perturb", "y=50 mm,xd=-0.03m/s"]);
    for doc in [&with, &mm] {
        let (a, b) = (&doc["perturbation"], &si["perturbation"]);
        for k in ["y", "xd"] {
            let (u, v) = (a[k].as_f64().unwrap(), b[k].as_f64().unwrap());
            assert!(
                (u - v).abs() <= 2.0 * f64::EPSILON * v.abs(),
                "{k}: {u} {v}"
            );
        }
        let (u, v) = (&doc["controls"][0]["theta"], &si["controls"][0]["theta"]);
        assert!((u.as_f64().unwrap() - v.as_f64().unwrap()).abs() < 1e-12);
    }
}

#[test]
fn map_takes_degrees_kilonewtons_and_units_for_the_model() {
    let si = json(&[
        "map",
        "--apex",
        "0,8.2,0,0,0.886",
        "--controls",
        "0.471238898038469,0,18773,18773",
        "--mass",
        "72.7",
    ]);
    let with = json(&[
        "map",
        "--apex",
        "0,820cm/s,0,0,886mm",
        "--controls",
        "27deg,0,18.773kN/m,18773",
        "--mass",
        "72.7kg",
    ]);
    let (a, b) = (&si["apexes"][1], &with["apexes"][1]);
    for k in ["x", "xd", "y", "yd", "z"] {
        let (u, v) = (a[k].as_f64().unwrap(), b[k].as_f64().unwrap());
        // 27 deg is 0.4712388980384690 rad to 16 digits; the two agree to rounding.
        assert!((u - v).abs() < 1e-12, "{k}: {u} {v}");
    }
    assert_eq!(with["model"]["mass"], 72.7);
}

#[test]
fn slice_bounds_take_units() {
    let si = json(&[
        "domain",
        "specs/e1.slip",
        "--slice",
        "x=-0.01:0.01,y=-0.02:0.02",
        "--grid",
        "3x3",
    ]);
    let with = json(&[
        "domain",
        "specs/e1.slip",
        "--slice",
        "x=-1cm:1cm,y=-20mm:2cm",
        "--grid",
        "3x3",
    ]);
    assert_eq!(si["axes"], with["axes"]);
    assert_eq!(si["points"], with["points"]);
}

#[test]
fn wrong_units_are_refused_with_what_was_expected() {
    for (args, expected) in [
        (
            vec!["solve", "specs/e1.slip", "--perturb", "y=5s"],
            "`5s` is a time (s), but a length (m) is expected",
        ),
        (
            vec!["solve", "specs/e1.slip", "--perturb", "xd=5cm"],
            "is a length (m), but a speed (m/s) is expected",
        ),
        (
            vec!["solve", "specs/e1.slip", "--perturb", "y=5m/s2"],
            "did you mean `m/s^2`?",
        ),
        (
            vec!["solve", "specs/e1.slip", "--perturb", "xd=3km/h"],
            "1 km/h = 1/3.6 m/s",
        ),
        (
            vec!["solve", "specs/e1.slip", "--perturb", "y=0.05,y=0.01"],
            "`y` is given twice",
        ),
        (
            vec!["simulate", "specs/e1.slip", "--disturb", "1:z=1kg"],
            "is a mass (kg), but a length (m) is expected",
        ),
        (
            vec![
                "map",
                "--apex",
                "0,8,0,0,0.9",
                "--controls",
                "27deg,0,18kN,18773",
            ],
            "component kc: `18kN` is a force (N), but a stiffness (N/m) is expected",
        ),
        (
            vec![
                "map",
                "specs/e1.slip",
                "--mass",
                "10",
                "--apex",
                "0,8,0,0,0.9",
                "--controls",
                "0.4,0,1,1",
            ],
            "--mass describes the model without a spec",
        ),
        (
            vec![
                "domain",
                "specs/e1.slip",
                "--slice",
                "x=-1s:1,y=-1:1",
                "--grid",
                "3x3",
            ],
            "--slice: x: `-1s` is a time (s)",
        ),
    ] {
        let (status, _, err) = slipc(&args);
        assert_eq!(status, 2, "{args:?}: {err}");
        assert!(err.contains(expected), "{args:?}: {err}");
    }
}

#[test]
fn misspelt_units_in_a_spec_get_a_unit_hint() {
    let e1 = std::fs::read_to_string("specs/e1.slip").unwrap();
    for (from, to, hint) in [
        (
            "9.81 m/s^2",
            "9.81 m/s2",
            "powers are written with `^`: `s^2`",
        ),
        ("8.1 m/s ", "29 km/h ", "1 km/h = 1/3.6 m/s"),
    ] {
        let (status, _, err) = common::slipc_stdin(&["check", "-"], &e1.replace(from, to));
        assert_eq!(status, 2);
        assert!(err.contains(hint), "{to}: {err}");
        assert!(!err.contains("did you mean `sin`"), "{err}");
    }
}
