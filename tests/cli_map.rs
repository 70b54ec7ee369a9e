//! `slipc map` as a user runs it: exit codes, the JSON contract, and the rendered report.

use crate::common;
use common::{rounded_to, slipc};

use serde_json::Value;

const SPRINTER: [&str; 5] = [
    "map",
    "--apex",
    "0,8.22,0,0,0.886",
    "--controls",
    "27.34deg,0,18770,18770",
];

#[test]
fn map_json_follows_the_contract() {
    let mut args = SPRINTER.to_vec();
    args.extend(["--controls", "0.48,0.02,18500,19000", "--json"]);
    let (status, out, _) = slipc(&args);
    assert_eq!(status, 0);
    let doc: Value = serde_json::from_str(&out).expect("valid JSON");
    assert_eq!(doc["schema"], 1);
    assert_eq!(doc["apexes"].as_array().map(Vec::len), Some(3));
    assert_eq!(doc["jacobian"]["apex"].as_array().map(Vec::len), Some(5));
    assert_eq!(
        doc["jacobian"]["controls"][0].as_array().map(Vec::len),
        Some(8)
    );
    for key in ["touchdown", "bottom", "liftoff", "apex", "foot"] {
        assert!(doc["steps"][1].get(key).is_some(), "steps[1].{key}");
    }
    insta::assert_json_snapshot!("map_two_steps", rounded_to(doc, 10, 0.0));
}

#[test]
fn map_prints_a_readable_report() {
    let (status, out, _) = slipc(&SPRINTER);
    assert_eq!(status, 0);
    insta::assert_snapshot!("map_sprinter_text", out);
}

#[test]
fn leaving_the_domain_exits_1_with_the_reason_in_words() {
    let (status, out, err) = slipc(&[
        "map",
        "--apex",
        "0,8.22,0,0,0.5",
        "--controls",
        "27.34deg,0,18770,18770",
    ]);
    assert_eq!(status, 1);
    assert!(out.is_empty());
    assert!(err.contains("touchdown unreachable"), "{err}");

    let (status, out, _) = slipc(&[
        "map",
        "--apex",
        "0,8.22,0,0,0.5",
        "--controls",
        "27.34deg,0,18770,18770",
        "--json",
    ]);
    assert_eq!(status, 1);
    let doc: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(doc["schema"], 1);
    assert_eq!(doc["error"]["code"], "domain.touchdown_unreachable");
    assert_eq!(doc["error"]["detail"]["step"], 0);
}

#[test]
fn malformed_arguments_exit_2() {
    for args in [
        vec![
            "map",
            "--apex",
            "0,8.22,0,0",
            "--controls",
            "0.4,0,18770,18770",
        ],
        vec![
            "map",
            "--apex",
            "0,8.22,0,0,zero",
            "--controls",
            "0.4,0,18770,18770",
        ],
        vec!["map", "--apex", "0,8.22,0,0,0.886"],
        vec![
            "map",
            "--apex",
            "0,8.22,0,0,0.886",
            "--controls",
            "0.4,0,18770,18770",
            "--mass",
            "-1",
        ],
        vec![
            "map",
            "--apex",
            "0,8.22,0,0,0.886",
            "--controls",
            "0.4,0,18770,inf",
        ],
        vec!["frobnicate"],
    ] {
        let (status, _, err) = slipc(&args);
        assert_eq!(status, 2, "{args:?}: {err}");
        assert!(!err.is_empty());
        let mut json = args.clone();
        json.push("--json");
        let (status, out, _) = slipc(&json);
        assert_eq!(status, 2, "{json:?}");
        let doc: Value = serde_json::from_str(&out).unwrap();
        assert_eq!(doc["error"]["code"], "usage");
    }
}

#[test]
fn a_negative_stiffness_is_a_domain_error_in_words() {
    let (status, _, err) = slipc(&[
        "map",
        "--apex",
        "0,8.22,0,0,0.886",
        "--controls",
        "0.4,0,-5,18770",
    ]);
    assert_eq!(status, 1);
    assert!(err.contains("invalid kc = -5"), "{err}");
}

#[test]
fn map_takes_its_model_from_a_spec() {
    let spec = concat!(env!("CARGO_MANIFEST_DIR"), "/specs/vertical_s1.slip");
    let (status, out, _) = slipc(&[
        "map",
        spec,
        "--apex",
        "0,0,0,0,1.3",
        "--controls",
        "0,0,15,15",
        "--json",
    ]);
    assert_eq!(status, 0);
    let doc: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(doc["model"]["mass"], 1.0);
    // Vertical hopping with kc = kd is periodic: the unit hopper returns to 1.3.
    assert!((doc["apexes"][1]["z"].as_f64().unwrap() - 1.3).abs() < 1e-11);
    let (status, _, err) = slipc(&[
        "map",
        spec,
        "--model",
        "nope",
        "--apex",
        "0,0,0,0,1.3",
        "--controls",
        "0,0,15,15",
    ]);
    assert_eq!(status, 2);
    assert!(err.contains("no model named `nope`"), "{err}");
}
