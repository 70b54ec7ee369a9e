//! Rough edges a new user hit (issue 12, items 9, 10 and 12): clap errors without a doubled
//! prefix, figure files named for their format, a lone grid column in the middle of its
//! range, every problem of a spec checked, and `fmt --json`.

use crate::common;

use common::{slipc, slipc_stdin};
use serde_json::Value;

#[test]
fn argument_errors_say_error_once() {
    let (status, _, err) = slipc(&["check", "specs/e1.slip", "--bogus"]);
    assert_eq!(status, 2);
    assert!(
        err.starts_with("error: unexpected argument '--bogus'"),
        "{err}"
    );
    assert!(!err.contains("error: error:"), "{err}");
}

#[test]
fn a_figure_file_must_carry_its_format() {
    for (flag, file) in [("--figure", "out.txt"), ("--figure", "out")] {
        let (status, _, err) = slipc(&[
            "domain",
            "specs/e1.slip",
            "--slice",
            "x=-1:1,y=-1:1",
            "--grid",
            "3x3",
            flag,
            file,
        ]);
        assert_eq!(status, 2, "{flag} {file}");
        assert!(err.contains("must end in .png, .svg or .pdf"), "{err}");
    }
}

#[test]
fn a_lone_grid_column_sits_in_the_middle_of_its_range() {
    let (status, out, _) = slipc(&[
        "domain",
        "specs/e1.slip",
        "--slice",
        "x=-1:0.5,y=-1:1",
        "--grid",
        "1x3",
        "--json",
    ]);
    assert_eq!(status, 0);
    let doc: Value = serde_json::from_str(&out).unwrap();
    for p in doc["points"].as_array().unwrap() {
        assert_eq!(p["value"][0], -0.25);
    }
}

#[test]
fn check_checks_every_problem_of_a_spec() {
    let e1 = std::fs::read_to_string("specs/e1.slip").unwrap();
    let path = std::fs::read_to_string("specs/one_step_path.slip").unwrap();
    let problem = &path[path.find("problem ").unwrap()..];
    let both = format!("{e1}\n{problem}");
    let (status, out, _) = slipc_stdin(&["check", "-"], &both);
    assert_eq!(status, 1, "one of the two fails condition 3");
    assert!(
        out.starts_with("<stdin>: 2 problems, each checked"),
        "{out}"
    );
    assert!(out.contains("problem e1: a deadbeat control law exists"));
    assert!(out.contains("problem one_step_path: a deadbeat control law is not guaranteed"));
    let (_, out, _) = slipc_stdin(&["check", "-", "--json"], &both);
    let doc: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(doc["holds"], false);
    let names: Vec<&str> = doc["problems"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["problem"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["e1", "one_step_path"]);
    // Each entry is what `check --problem` prints.
    let (_, single, _) = slipc_stdin(&["check", "-", "--problem", "e1", "--json"], &both);
    let mut single: Value = serde_json::from_str(&single).unwrap();
    single.as_object_mut().unwrap().remove("schema");
    assert_eq!(doc["problems"][0], single);
}

#[test]
fn fmt_takes_json() {
    let dir = tempfile::tempdir().unwrap();
    let ugly = dir.path().join("u.slip");
    std::fs::write(
        &ugly,
        "model m { mass = 72.7 kg\n leg = 0.97 m\n gravity = 9.81 m/s^2 }\n",
    )
    .unwrap();
    let u = ugly.to_str().unwrap();
    let (status, out, _) = slipc(&["fmt", "--check", "--json", u, "specs/e1.slip"]);
    assert_eq!(status, 1);
    let doc: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(doc["schema"], 1);
    assert_eq!(doc["files"][0]["status"], "would_change");
    assert_eq!(doc["files"][1]["status"], "unchanged");
    let (status, out, _) = slipc(&["fmt", "--json", u]);
    assert_eq!(status, 0);
    assert_eq!(
        serde_json::from_str::<Value>(&out).unwrap()["files"][0]["status"],
        "formatted"
    );
    std::fs::write(&ugly, "model m {\n    mass = \n}\n").unwrap();
    let (status, out, _) = slipc(&["fmt", "--json", u]);
    assert_eq!(status, 2);
    let doc: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(
        (
            doc["files"][0]["error"]["code"].as_str(),
            doc["files"][0]["error"]["line"].as_u64()
        ),
        (Some("E0101"), Some(3))
    );
}

/// Issue 12, item 12: names as a spec writes them, counts in words, no float noise, angles in
/// their normal form, and numbers printed long enough to differ.
#[test]
fn reports_speak_the_spec_s_words_and_numbers() {
    let (_, out, _) = slipc(&["gait", "specs/e1.slip"]);
    assert!(
        out.starts_with("gait running (kind fit, model sprinter):"),
        "{out}"
    );
    let (_, out, _) = slipc(&["compile", "specs/lane_change_in_place.slip"]);
    assert!(out.contains("chart foot"), "{out}");
    let (_, out, _) = slipc(&[
        "domain",
        "specs/e1.slip",
        "--slice",
        "x=-4:4,y=-4:4",
        "--grid",
        "3x3",
    ]);
    assert!(out.contains("x in [-4, 4] m (3 points)"), "{out}");
    assert!(out.contains("more than one solution:  9 points ("), "{out}");

    // The grid of Fig. 7's slice at 41 points: 2.1, never 2.0999999999999996.
    let (_, out, _) = slipc(&[
        "domain",
        "specs/e1.slip",
        "--slice",
        "x=-4:4,y=-0.2:0.2",
        "--grid",
        "41x3",
        "--json",
    ]);
    let doc: Value = serde_json::from_str(&out).unwrap();
    for p in doc["points"].as_array().unwrap() {
        for v in p["value"].as_array().unwrap() {
            let v = v.as_f64().unwrap();
            let text = format!("{v}");
            assert!(text.len() <= 5, "grid coordinate {text}");
        }
    }

    // A touchdown missed by less than a micrometre still shows two different heights.
    let (_, out, _) = slipc(&[
        "map",
        "specs/e1.slip",
        "--apex",
        "0,8.2215297685,0,0,0.8616435",
        "--controls",
        "0.4771826269,0,18773,18773",
        "--json",
    ]);
    let doc: Value = serde_json::from_str(&out).unwrap();
    let m = doc["error"]["message"].as_str().unwrap();
    assert!(
        m.contains("0.861643500 m high") && m.contains("too low"),
        "{m}"
    );
}

/// `(theta, phi)` and `(-theta, phi + pi)` are the same leg: reports give `theta >= 0` and
/// `phi` in `(-pi, pi]`, whichever the continuation wound its unknowns to.
#[test]
fn controls_are_reported_in_their_normal_form() {
    use slipc::model::Chart;
    let [t, p, kc, kd] = Chart::Angles.to_angles(&[-0.144, -2.37, 1.0, 2.0], 1.0);
    assert!((t - 0.144).abs() < 1e-15 && (p - (-2.37 + std::f64::consts::PI)).abs() < 1e-15);
    assert_eq!((kc, kd), (1.0, 2.0));
    let [t, p, ..] = Chart::Angles.to_angles(&[0.3 + std::f64::consts::TAU, 7.0, 0.0, 0.0], 1.0);
    assert!((t - 0.3).abs() < 1e-14 && (p - (7.0 - std::f64::consts::TAU)).abs() < 1e-14);
    // The same leg: the foot's direction at touchdown is unchanged.
    for (t0, p0) in [(-0.144, -2.37), (-1.2, 3.0), (0.5, -3.1)] {
        let [t, p, ..] = Chart::Angles.to_angles(&[t0, p0, 0.0, 0.0], 1.0);
        let foot = |t: f64, p: f64| (t.sin() * p.cos(), t.sin() * p.sin(), t.cos());
        let (a, b) = (foot(t0, p0), foot(t, p));
        assert!((a.0 - b.0).abs() + (a.1 - b.1).abs() + (a.2 - b.2).abs() < 1e-14);
        assert!((0.0..=std::f64::consts::PI).contains(&t) && p > -std::f64::consts::PI);
    }
}
