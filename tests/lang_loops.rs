//! `for j in a..b { … }` in synergies: a loop is exactly its synergies written out (compared
//! on a 40-step problem through `compile --json`), is laid out by `fmt`, and every misuse is
//! a located diagnostic.

use crate::common;

use common::{slipc, slipc_stdin};
use serde_json::Value;

/// `specs/long_horizon.slip` at 40 steps with its loops written out by hand, one synergy per
/// line.
fn written_out() -> String {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/specs/long_horizon.slip"
    ))
    .unwrap();
    let start = text.find("    synergies {").unwrap();
    let end = text[start..].find("\n    }\n").unwrap() + start;
    let mut lines = vec!["    synergies {".to_string()];
    for j in 0..40 {
        lines.push(format!("        kc[{j}] = k*"));
    }
    for j in 1..40 {
        lines.push(format!("        kd[{j}] = k*"));
    }
    for j in 2..40 {
        lines.push(format!("        theta[{j}] = theta*"));
        lines.push(format!("        phi[{j}] = phi*"));
    }
    assert_eq!(lines.len() - 1, 155);
    format!("{}{}{}", &text[..start], lines.join("\n"), &text[end..])
        .replace("horizon = 8", "horizon = 40")
}

#[test]
fn a_loop_is_its_synergies_written_out() {
    let (s1, looped, e1) = slipc(&[
        "compile",
        "specs/long_horizon.slip",
        "--set",
        "long_horizon.horizon=40",
        "--json",
    ]);
    let (s2, by_hand, e2) = slipc_stdin(&["compile", "-", "--json"], &written_out());
    assert_eq!((s1, s2), (0, 0), "{e1} {e2}");
    let (mut a, b): (Value, Value) = (
        serde_json::from_str(&looped).unwrap(),
        serde_json::from_str(&by_hand).unwrap(),
    );
    // The override is echoed; the hand-written spec has none.
    a.as_object_mut().unwrap().remove("overrides");
    assert_eq!(a["equations"].as_array().unwrap().len(), 160);
    // Compared key by key: a failing document is too long to print whole.
    for (k, v) in a.as_object().unwrap() {
        assert!(
            v == &b[k],
            "`{k}` differs between the loop and the written-out synergies"
        );
    }
    assert_eq!(a.as_object().unwrap().len(), b.as_object().unwrap().len());
    let (status, out, _) = slipc(&[
        "check",
        "specs/long_horizon.slip",
        "--set",
        "long_horizon.horizon=40",
        "--json",
    ]);
    assert_eq!(status, 0);
    let doc: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(
        (doc["unknowns"].as_u64(), doc["synergies"].as_u64()),
        (Some(160), Some(155))
    );
}

fn spec_with(synergies: &str) -> String {
    format!(
        "model m {{\n    mass = 72.7 kg\n    leg = 0.97 m\n    gravity = 9.81 m/s^2\n}}\n\n\
         gait g = fit m {{\n    contact_time = 0.110 s\n    flight_time = 0.141 s\n    contact_speed = 8.1 m/s\n}}\n\n\
         problem p {{\n    gait = g\n    horizon = 3\n    correct = trajectory\n    synergies {{\n{synergies}\n    }}\n}}\n"
    )
}

#[test]
fn shifted_indices_and_bounds() {
    // kc[j] = kc[j-1] for j = 1, 2 chains every kc to kc[0]; with kc[0] = k* all are k*.
    let looped = spec_with(
        "        kc[0] = k*\n        for j in 1..horizon {\n            kc[j] = kc[j - 1]\n        }\n        for j in 0..horizon - 1 {\n            kd[j + 1] = k*\n        }\n        kd[0] = k*",
    );
    let hand = spec_with(
        "        kc[0] = k*\n        kc[1] = kc[0]\n        kc[2] = kc[1]\n        kd[1] = k*\n        kd[2] = k*\n        kd[0] = k*",
    );
    let (_, a, e) = slipc_stdin(&["compile", "-", "--json"], &looped);
    let (_, b, _) = slipc_stdin(&["compile", "-", "--json"], &hand);
    let (a, b): (Value, Value) = (
        serde_json::from_str(&a).expect(&e),
        serde_json::from_str(&b).unwrap(),
    );
    assert_eq!(a, b);
}

#[test]
fn misused_loops_are_located_errors() {
    for (synergies, code, expected) in [
        (
            "        for j in 2..1 {\n            kc[j] = k*\n        }",
            "E0405",
            "the loop runs no step",
        ),
        (
            "        for j in 0..horizon {\n            kc[j - 1] = k*\n        }",
            "E0405",
            "at j = 0 this is step -1",
        ),
        (
            "        for j in 0..steps {\n            kc[j] = k*\n        }",
            "E0201",
            "`steps` cannot bound a loop",
        ),
        (
            "        for j in 0..horizon {\n            kc[i] = k*\n        }",
            "E0201",
            "`i` is not the variable of an enclosing `for`",
        ),
        (
            "        kc[j] = k*",
            "E0201",
            "`j` is not the variable of an enclosing `for`",
        ),
        (
            "        for j in 0..horizon + 1 {\n            kc[j] = k*\n        }",
            "E0405",
            "",
        ),
        (
            "        for j in 0..horizon {\n        }",
            "E0101",
            "a `for` loop without entries",
        ),
    ] {
        let (status, out, _) = slipc_stdin(&["check", "-", "--json"], &spec_with(synergies));
        assert_eq!(status, 2, "{synergies}: {out}");
        let doc: Value = serde_json::from_str(&out).unwrap();
        let diags = doc["error"]["detail"]["diagnostics"].as_array().unwrap();
        assert_eq!(diags[0]["code"], code, "{synergies}: {out}");
        assert!(
            diags[0]["message"].as_str().unwrap().contains(expected),
            "{synergies}: {out}"
        );
        // Located on the loop's own lines (the synergies block starts on line 18).
        assert!(diags[0]["line"].as_u64().unwrap() >= 18, "{out}");
        assert_eq!(
            diags.len(),
            1,
            "one report per mistake, not one per step: {out}"
        );
    }
    let criteria = spec_with("        kc[0] = k*").replace(
        "    correct = trajectory\n",
        "    criteria {\n        for j in 0..horizon {\n            y\n        }\n    }\n",
    );
    let (status, _, err) = slipc_stdin(&["check", "-"], &criteria);
    assert_eq!(status, 2);
    assert!(
        err.contains("a `for` loop cannot be used in `criteria`"),
        "{err}"
    );
}

#[test]
fn fmt_lays_loops_out_and_is_idempotent() {
    let ugly = spec_with(
        "        for   j in 1 .. horizon-1 { kc[j]=kd[j] = k*   # both\n theta[j -1]=theta* }",
    );
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("u.slip");
    std::fs::write(&f, &ugly).unwrap();
    let name = f.to_str().unwrap();
    assert_eq!(slipc(&["fmt", name]).0, 0);
    let once = std::fs::read_to_string(&f).unwrap();
    assert!(once.contains("        for j in 1..horizon - 1 {\n            kc[j] = kd[j] = k*  # both\n            theta[j - 1] = theta*\n        }\n"), "{once}");
    assert_eq!(slipc(&["fmt", "--check", name]).0, 0);
    // Formatting keeps the meaning.
    let (_, a, _) = slipc_stdin(&["compile", "-", "--json"], &ugly);
    let (_, b, _) = slipc_stdin(&["compile", "-", "--json"], &once);
    assert_eq!(a, b);
}
