//! Issue 27, item 4, "gaits wherever they exist": `slipc gait` reaches gaits away from the
//! paper's sprinter by continuation, `--sweep` tabulates a family of them (text, JSON, CSV)
//! and says where it ends, a gait that does not exist says which conditions cannot hold
//! together, and bad sweep arguments are argument errors.

use crate::common;

use common::slipc;
use serde_json::Value;

fn json(args: &[&str]) -> (i32, Value, String) {
    let (status, out, err) = slipc(args);
    let doc = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{args:?}: {e}: {out}{err}"));
    (status, doc, err)
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn the_sprinter_at_six_metres_per_second_is_solved() {
    let (status, out, err) = slipc(&[
        "gait",
        "specs/e1.slip",
        "--set",
        "running.contact_speed=6.0m/s",
    ]);
    assert_eq!(status, 0, "{err}");
    assert!(out.contains("contact speed     6.0000000000 m/s"), "{out}");
}

/// The sprinter family from 6.0 to 9.0 m/s: every row solved and meeting its defining
/// values; at 6.0 m/s the independent facts (theta* 19.89°, k* 29.5 kN/m, verified by the
/// neutral gait given those values in tests/gait.rs).
#[test]
fn the_sprinter_family_from_six_to_nine_metres_per_second() {
    let (status, doc, err) = json(&[
        "gait",
        "specs/e1.slip",
        "--sweep",
        "running.contact_speed=6.0m/s:9.0m/s:0.25m/s",
        "--json",
    ]);
    assert_eq!(status, 0, "{err}");
    assert_eq!(doc["schema"], 1);
    assert_eq!(doc["end"], Value::Null);
    let rows = doc["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 13);
    for (i, r) in rows.iter().enumerate() {
        let v = 6.0 + 0.25 * i as f64;
        assert_eq!(num(&r["value"]), v);
        assert_eq!(r["solved"], true, "{r}");
        let g = &r["gait"];
        assert!((num(&g["contact_time"]) - 0.110).abs() < 1e-9, "{g}");
        assert!((num(&g["flight_time"]) - 0.141).abs() < 1e-9, "{g}");
        assert!((num(&g["contact_speed"]) - v).abs() < 1e-9, "{g}");
    }
    let u = &rows[0]["gait"]["controls"][0];
    let theta = num(&u["theta"]).to_degrees();
    assert!((theta - 19.89).abs() <= 0.01, "{theta}");
    assert!((num(&u["kc"]) - 29_500.0).abs() <= 100.0, "{u}");
}

/// Continued from 6.1 m/s up to 8.1 m/s, the family's last gait is the direct solve of
/// specs/e1.slip.
#[test]
fn the_family_reaches_the_direct_solve_of_e1() {
    let (status, doc, err) = json(&[
        "gait",
        "specs/e1.slip",
        "--sweep",
        "running.contact_speed=6.1m/s:8.1m/s:0.5m/s",
        "--json",
    ]);
    assert_eq!(status, 0, "{err}");
    let rows = doc["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 5);
    let last = &rows[4];
    assert_eq!(num(&last["value"]), 8.1);
    let (status, direct, _) = json(&["gait", "specs/e1.slip", "--json"]);
    assert_eq!(status, 0);
    let d = &direct["gaits"][0];
    let g = &last["gait"];
    for (a, b) in [
        (&g["controls"][0]["theta"], &d["controls"][0]["theta"]),
        (&g["controls"][0]["kc"], &d["controls"][0]["kc"]),
        (&g["apex"]["z"], &d["apex"]["z"]),
        (&g["apex"]["xd"], &d["apex"]["xd"]),
    ] {
        assert!(
            (num(a) - num(b)).abs() <= 1e-9 * num(b).abs(),
            "{a} against {b}"
        );
    }
}

/// A family that ends: the sweep says the last value solved, the next value's failure with
/// the model's reason, and how many values it did not try.
#[test]
fn a_sweep_says_where_the_family_ends_and_why() {
    let args = [
        "gait",
        "specs/e1.slip",
        "--sweep",
        "running.contact_speed=17m/s:18.5m/s:0.5m/s",
    ];
    let (status, out, err) = slipc(&args);
    assert_eq!(status, 0, "{err}");
    assert!(
        out.contains("the family ends after contact_speed = 17.5 m/s: at 18 m/s"),
        "{out}"
    );
    assert!(out.contains("compressed to collapse"), "{out}");
    assert!(out.contains("cannot hold together"), "{out}");
    assert!(out.contains("(1 values past it not tried)"), "{out}");
    let mut with_json = args.to_vec();
    with_json.push("--json");
    let (status, doc, _) = json(&with_json);
    assert_eq!(status, 0);
    assert_eq!(num(&doc["end"]["last_solved"]), 17.5);
    assert_eq!(num(&doc["end"]["value"]), 18.0);
    assert_eq!(doc["end"]["not_tried"], 1);
    let rows = doc["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 3);
    assert_eq!(rows[2]["solved"], false);
    assert!(
        rows[2]["failure"]
            .as_str()
            .unwrap()
            .contains("no gait with")
    );
}

/// A jogger whose values admit no gait: 7 m/s over 0.3 s of contact is 2.1 m of stance, more
/// than the 1.94 m a 0.97 m leg can sweep. The failure names the defining conditions, how far
/// the family from the sprinter got, the margin that ran out and what to change.
#[test]
fn a_jogger_with_no_gait_is_told_which_conditions_cannot_hold_together() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("jogger.slip");
    std::fs::write(
        &spec,
        "model jogger {\n    mass = 72.7 kg\n    leg = 0.97 m\n    gravity = 9.81 m/s^2\n    spring = linear\n}\n\ngait jog = fit jogger {\n    contact_time = 0.300 s\n    flight_time = 0.100 s\n    contact_speed = 7 m/s\n}\n",
    )
    .unwrap();
    let (status, _, err) = slipc(&["gait", spec.to_str().unwrap()]);
    assert_eq!(status, 2, "{err}");
    for words in [
        "no gait with contact time 0.3 s, flight time 0.1 s and contact speed 7 m/s",
        "the family continued from the sprinter's gait",
        "of the way",
        "leg length at bottom",
        "compressed to collapse",
        "condition could not be met",
        "cannot hold together on this model",
        "keep contact time at most",
    ] {
        assert!(err.contains(words), "`{words}` in {err}");
    }
    assert!(!err.contains("starting guess leaves"), "{err}");
    assert!(!err.contains("no step along the Newton direction"), "{err}");
    let (status, doc, _) = json(&["gait", spec.to_str().unwrap(), "--json"]);
    assert_eq!(status, 2);
    assert_eq!(doc["error"]["code"], "gait");
}

#[test]
fn the_csv_has_a_header_with_units_and_a_row_per_value() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("family.csv");
    let (status, _, err) = slipc(&[
        "gait",
        "specs/e1.slip",
        "--sweep",
        "running.contact_speed=7m/s:8m/s:0.5m/s",
        "--csv",
        path.to_str().unwrap(),
    ]);
    assert_eq!(status, 0, "{err}");
    assert!(err.contains("wrote"), "{err}");
    let csv = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "running.contact_speed [m/s],solved,theta [rad],k [N/m],apex_height [m],apex_speed [m/s],contact_time [s],flight_time [s],contact_speed [m/s],step_length [m],leg_compression [m],peak_force [body weights],flight_height [m]"
    );
    assert_eq!(lines.len(), 4);
    assert!(lines[1].starts_with("7,true,"), "{}", lines[1]);
    assert_eq!(lines[1].split(',').count(), 13);
}

/// The sweep's value takes any unit of its dimension, as `--set` does.
#[test]
fn the_sweep_takes_the_units_of_set() {
    let (status, doc, err) = json(&[
        "gait",
        "specs/e1.slip",
        "--sweep",
        "running.contact_time=110ms:120ms:5ms",
        "--json",
    ]);
    assert_eq!(status, 0, "{err}");
    let rows = doc["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 3);
    assert_eq!(doc["sweep"]["unit"], "s");
    assert!((num(&rows[2]["gait"]["contact_time"]) - 0.120).abs() < 1e-9);
}

#[test]
fn bad_sweep_arguments_are_argument_errors() {
    for (sweep, words) in [
        (
            "running.nope=1:2:1",
            "not a defining value of gait `running`",
        ),
        ("sprinter.mass=70kg:80kg:1kg", "`sprinter` is a model"),
        ("nothing.x=1:2:1", "no gait named `nothing`"),
        ("running.contact_speed=5m/s:9m/s:0m/s", "is zero"),
        (
            "running.contact_speed=5m/s:9m/s:-0.1m/s",
            "must be positive",
        ),
        ("running.contact_speed=9m/s:5m/s:0.1m/s", "must be negative"),
        (
            "running.contact_speed=5m/s:9m/s:0.0001m/s",
            "more than 10001 points",
        ),
        ("running.contact_speed=5m/s:9m/s", "is not `FROM:TO:STEP`"),
        ("running.contact_speed", "is not `NAME=FROM:TO:STEP`"),
        ("running.contact_speed=5s:9s:1s", "is expected"),
    ] {
        let (status, _, err) = slipc(&["gait", "specs/e1.slip", "--sweep", sweep]);
        assert_eq!(status, 2, "{sweep}: {err}");
        assert!(err.contains(words), "{sweep}: `{words}` in {err}");
        assert!(err.contains("--sweep"), "{sweep}: {err}");
    }
    let (status, _, err) = slipc(&[
        "gait",
        "specs/e1.slip",
        "--set",
        "running.contact_speed=7m/s",
        "--sweep",
        "running.contact_speed=5m/s:9m/s:1m/s",
    ]);
    assert_eq!(status, 2);
    assert!(err.contains("also given by --set"), "{err}");
}
