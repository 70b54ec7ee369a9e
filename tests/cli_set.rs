//! Sweeps without text templating: `--set NAME=VALUE` and specs on standard input. An
//! override must give exactly what the edited spec gives (the independent truth here is the
//! templated text itself), be checked like the spec, and be echoed in the report.

use crate::common;

use common::{slipc, slipc_stdin};
use serde_json::Value;

const E1: &str = "specs/e1.slip";

fn templated(from: &str, to: &str) -> String {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/specs/e1.slip")).unwrap();
    assert!(text.contains(from));
    text.replace(from, to)
}

fn doc(out: &str) -> Value {
    let mut v: Value = serde_json::from_str(out).unwrap();
    if let Some(o) = v.as_object_mut() {
        o.remove("overrides");
    }
    v
}

#[test]
fn an_override_equals_the_edited_spec() {
    for (set, from, to, command) in [
        (
            "running.contact_speed=7.5m/s",
            "contact_speed = 8.1 m/s",
            "contact_speed = 7.5 m/s",
            "gait",
        ),
        (
            "sprinter.mass=80kg",
            "mass = 72.7 kg",
            "mass = 80 kg",
            "check",
        ),
        ("e1.horizon=3", "horizon = 2", "horizon = 3", "check"),
    ] {
        let (status, out, err) = slipc(&[command, E1, "--set", set, "--json"]);
        assert!(status == 0 || status == 1, "{set}: {err}");
        let edited = templated(from, to);
        let (status2, out2, _) = slipc_stdin(&[command, "-", "--json"], &edited);
        assert_eq!(status, status2, "{set}");
        assert_eq!(doc(&out), doc(&out2), "{set}");
        let echoed: Value = serde_json::from_str(&out).unwrap();
        let (name, value) = set.split_once('=').unwrap();
        assert_eq!(echoed["overrides"][0]["name"], name);
        assert_eq!(echoed["overrides"][0]["value"], value);
        let keys: Vec<&String> = echoed.as_object().unwrap().keys().take(2).collect();
        assert_eq!(keys, ["schema", "overrides"]);
    }
}

#[test]
fn an_absent_field_is_added_and_an_existing_block_entry_replaced() {
    // No integrator block in e1: the override adds one, as writing it would.
    let (_, out, err) = slipc(&[
        "solve",
        E1,
        "--perturb",
        "y=0.05",
        "--set",
        "e1.integrator.tolerance=1e-12m",
        "--json",
    ]);
    let edited = templated(
        "horizon = 2",
        "horizon = 2\n    integrator { tolerance = 1e-12 m }",
    );
    let (_, out2, _) = slipc_stdin(&["solve", "-", "--perturb", "y=0.05", "--json"], &edited);
    assert_eq!(doc(&out), doc(&out2), "{err}");
    // A tolerance of 1e-12 really reaches the model: the answer differs from the default's
    // in the digits below 1e-10.
    let (_, default, _) = slipc(&["solve", E1, "--perturb", "y=0.05", "--json"]);
    assert_ne!(doc(&out), doc(&default));
    // lane_change has a solver block: its entry is replaced.
    let (status, out, err) = slipc(&[
        "check",
        "specs/lane_change.slip",
        "--set",
        "lane_change.solver.max_iterations=40",
        "--json",
    ]);
    assert_eq!(status, 0, "{err}");
    assert_eq!(
        serde_json::from_str::<Value>(&out).unwrap()["overrides"][0]["value"],
        "40"
    );
}

#[test]
fn text_reports_echo_the_overrides() {
    let (status, out, _) = slipc(&[
        "check",
        E1,
        "--set",
        "sprinter.mass=80kg",
        "--set",
        "running.flight_time=0.13s",
    ]);
    assert_eq!(status, 0);
    assert!(
        out.starts_with("with --set sprinter.mass = 80kg, running.flight_time = 0.13s\n"),
        "{out}"
    );
}

#[test]
fn overrides_are_checked_like_the_spec() {
    for (set, expected) in [
        (
            "running.contact_speed=7.5kg",
            "`contact_speed` must be a speed (m/s), found a mass (kg)",
        ),
        (
            "running.contact_speed=7.5kg",
            "this value was set by --set running.contact_speed=7.5kg",
        ),
        ("sprinter.mass=-80kg", "E0401"),
        (
            "running.contact_sped=7.5m/s",
            "did you mean `contact_speed`?",
        ),
        (
            "nope.mass=80kg",
            "the spec has no model, gait, maneuver or problem named `nope`; it has: sprinter, running, e1",
        ),
        ("sprinter.mass=80kg }", "is not an expression at column 6"),
        ("sprinter.mass=80kg # x", "without `;` or comments"),
        ("sprinter.mass", "is not `NAME=VALUE`"),
        ("e1.synergies=1", "names the block `synergies`, not a field"),
        ("a.b.c.d=1", "is not `item.field`, `item.block.field`"),
    ] {
        let (status, _, err) = slipc(&["check", E1, "--set", set]);
        assert_eq!(status, 2, "{set}: {err}");
        assert!(err.contains(expected), "{set}: {err}");
    }
    let (status, _, err) = slipc(&[
        "check",
        E1,
        "--set",
        "sprinter.mass=80kg",
        "--set",
        "sprinter.mass=81kg",
    ]);
    assert_eq!(status, 2);
    assert!(err.contains("is set twice"), "{err}");
    // Line numbers stay the spec's: the mass is on line 8.
    let (_, out, _) = slipc(&["check", E1, "--set", "sprinter.mass=80m", "--json"]);
    let d: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(
        (d["error"]["code"].as_str(), d["error"]["line"].as_u64()),
        (Some("E0301"), Some(8))
    );
}

#[test]
fn a_spec_on_standard_input_is_the_spec_in_the_file() {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/specs/e1.slip")).unwrap();
    for args in [
        vec!["check"],
        vec!["compile"],
        vec!["gait"],
        vec!["solve", "--perturb", "y=0.05"],
    ] {
        let mut file = args.clone();
        file.insert(1, E1);
        file.push("--json");
        let mut piped = args.clone();
        piped.insert(1, "-");
        piped.push("--json");
        let (s1, o1, _) = slipc(&file);
        let (s2, o2, e2) = slipc_stdin(&piped, &text);
        assert_eq!((s1, &o1), (s2, &o2), "{args:?}: {e2}");
    }
    let (status, _, err) = slipc_stdin(
        &["check", "-"],
        "model m { mass = 1 }\nproblem p { gait = g }\n",
    );
    assert_eq!(status, 2);
    assert!(
        err.contains("<stdin>:"),
        "diagnostics name standard input: {err}"
    );
}
