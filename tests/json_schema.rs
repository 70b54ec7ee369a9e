//! One contract for outputs (issue 12, item 8): every `--json` document of every command, on
//! every spec in `specs/`, validates against its JSON Schema in `docs/schema/`, successes and
//! failures alike; every failure's `error` is the one error object, also inside a
//! simulation's `stop` and `fmt`'s files. The schemas forbid keys they do not name, so a key
//! added to a document without documenting it fails here.

use crate::common;

use std::path::Path;

use serde_json::Value;

fn schema(kind: &str) -> jsonschema::Validator {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("docs/schema/{kind}.json"));
    let text = std::fs::read_to_string(&path).expect("the schema file exists");
    let v: Value = serde_json::from_str(&text).expect("the schema is JSON");
    jsonschema::validator_for(&v).expect("the schema is a valid JSON Schema")
}

/// Run `args`, parse stdout and validate it against `kind` (or `error` when the command
/// failed with an error document).
fn validate(kind: &str, args: &[&str]) -> (i32, Value) {
    let (status, out, err) = common::slipc(args);
    let doc: Value = serde_json::from_str(&out)
        .unwrap_or_else(|e| panic!("{args:?}: stdout is not JSON ({e}): {out}\n{err}"));
    let kind = if doc.get("error").is_some() {
        assert_ne!(status, 0, "{args:?}: an error document with status 0");
        "error"
    } else {
        kind
    };
    let v = schema(kind);
    let errors: Vec<String> = v
        .iter_errors(&doc)
        .map(|e| format!("{} at {}", e, e.instance_path()))
        .collect();
    assert!(
        errors.is_empty(),
        "{args:?} against docs/schema/{kind}.json:\n{}",
        errors.join("\n")
    );
    (status, doc)
}

fn specs() -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("specs"))
        .expect("specs/ exists")
        .filter_map(|e| e.ok())
        .map(|e| format!("specs/{}", e.file_name().to_string_lossy()))
        .filter(|p| p.ends_with(".slip"))
        .collect();
    v.sort();
    assert!(v.len() >= 15, "{v:?}");
    v
}

#[test]
fn every_spec_document_of_check_compile_gait_and_fmt_follows_its_schema() {
    for s in specs() {
        validate("check", &["check", &s, "--json"]);
        validate("check", &["check", &s, "--json", "--gains"]);
        validate("compile", &["compile", &s, "--emit", "json"]);
        validate("gait", &["gait", &s, "--json"]);
        let (status, _) = validate("fmt", &["fmt", "--check", "--json", &s]);
        assert_eq!(status, 0, "{s} is formatted");
    }
}

/// The schemas bite: an undocumented key, a missing one, or a number where a string belongs
/// is refused.
#[test]
fn a_document_with_an_undocumented_or_missing_key_fails_its_schema() {
    let (_, doc) = validate("check", &["check", "specs/e1.slip", "--json"]);
    let v = schema("check");
    let mut extra = doc.clone();
    extra["undocumented"] = Value::from(1);
    assert!(!v.is_valid(&extra));
    let mut missing = doc.clone();
    missing.as_object_mut().unwrap().remove("problem");
    assert!(!v.is_valid(&missing));
    let (_, err) = validate(
        "error",
        &["check", "specs/e1.slip", "--json", "--problem", "x"],
    );
    let mut wrong = err.clone();
    wrong["error"]["message"] = Value::from(3);
    assert!(!schema("error").is_valid(&wrong));
}

#[test]
fn solve_map_simulate_and_domain_documents_follow_their_schemas() {
    let apex = "0,8.2215297685,0,0,0.8860227091";
    let u = "0.4771826269,0,18773,18773";
    for (kind, args) in [
        (
            "solve",
            vec!["solve", "specs/e1.slip", "--perturb", "y=0.05", "--json"],
        ),
        (
            "solve",
            vec![
                "solve",
                "specs/e1.slip",
                "--perturb",
                "ground[0]=-10cm",
                "--json",
            ],
        ),
        (
            "reach",
            vec![
                "reach",
                "specs/lane_change_in_place_actuated.slip",
                "--perturb",
                "y=0.1",
                "--samples",
                "40",
                "--json",
            ],
        ),
        (
            "solve",
            vec![
                "solve",
                "specs/two_step_actuated.slip",
                "--perturb",
                "y=0.05",
                "--json",
            ],
        ),
        (
            "solve",
            vec![
                "solve",
                "specs/e1.slip",
                "--perturb",
                "y=5cm",
                "--json",
                "--gains",
            ],
        ),
        (
            "solve",
            vec![
                "solve",
                "specs/circle.slip",
                "--perturb",
                "y=0.02",
                "--json",
            ],
        ),
        (
            "map",
            vec![
                "map",
                "specs/e1.slip",
                "--apex",
                apex,
                "--controls",
                u,
                "--json",
            ],
        ),
        (
            "simulate",
            vec!["simulate", "specs/e1.slip", "--perturb", "y=0.05", "--json"],
        ),
        (
            "simulate",
            vec![
                "simulate",
                "specs/e1.slip",
                "--terrain",
                "random:uniform:5mm:seed=7",
                "--steps",
                "3",
                "--json",
            ],
        ),
        (
            "simulate",
            vec![
                "simulate",
                "specs/e1.slip",
                "--perturb",
                "y=0.05",
                "--json",
                "--trajectory",
                "--steps",
                "2",
            ],
        ),
        (
            "simulate",
            vec![
                "simulate",
                "specs/e2.slip",
                "--perturb",
                "y=0.05",
                "--policy",
                "schedule",
                "--json",
                "--disturb",
                "1:y=0.01",
            ],
        ),
        (
            "robustness",
            vec![
                "simulate",
                "specs/e1.slip",
                "--noise",
                "0",
                "--terrain",
                "random:normal:5mm:seed=2",
                "--runs",
                "3",
                "--steps",
                "3",
                "--json",
            ],
        ),
        (
            "robustness",
            vec![
                "simulate",
                "specs/e1.slip",
                "--noise",
                "y=0.01",
                "--runs",
                "4",
                "--steps",
                "3",
                "--seed",
                "1",
                "--json",
            ],
        ),
        (
            "robustness",
            vec![
                "simulate",
                "specs/path.slip",
                "--noise",
                "0.05",
                "--runs",
                "4",
                "--steps",
                "3",
                "--seed",
                "1",
                "--json",
                "--policy",
                "both",
            ],
        ),
        (
            "domain",
            vec![
                "domain",
                "specs/e1.slip",
                "--slice",
                "x=-4:4,y=-4:4",
                "--grid",
                "5x5",
                "--json",
            ],
        ),
        (
            "domain",
            vec![
                "domain",
                "specs/path.slip",
                "--slice",
                "xd=-1:1,yd=-1:1",
                "--grid",
                "5x5",
                "--json",
            ],
        ),
        (
            "check",
            vec![
                "check",
                "specs/e1.slip",
                "--json",
                "--set",
                "running.contact_speed=7.5m/s",
            ],
        ),
        (
            "synergies",
            vec!["synergies", "specs/synergy_search.slip", "--json"],
        ),
        (
            "synergies",
            vec![
                "synergies",
                "specs/synergy_search.slip",
                "--json",
                "--slice",
                "x=-4:4,y=-4:4",
                "--grid",
                "3x3",
                "--top",
                "5",
            ],
        ),
        (
            "synergies",
            vec![
                "synergies",
                "specs/synergy_search.slip",
                "--json",
                "--runs",
                "2",
                "--steps",
                "2",
                "--noise",
                "y=0.01",
                "--top",
                "3",
            ],
        ),
    ] {
        let (status, _) = validate(kind, &args);
        assert_eq!(status, 0, "{args:?}");
    }
    // The time-based law: a run that falls (8 cm is beyond the law's 6 cm up) and a range
    // where the law does not exist are both documents, exit 1.
    let (status, doc) = validate(
        "timelaw",
        &[
            "timelaw",
            "specs/time_based.slip",
            "--ground=-5cm:6cm:1cm",
            "--terrain",
            "random:uniform:8cm:seed=3",
            "--steps",
            "6",
            "--survival",
            "3cm,8cm",
            "--seeds",
            "2",
            "--json",
        ],
    );
    assert!(doc["run"]["leg_placement"]["steps"].is_array(), "{doc}");
    assert!(doc["survival"]["rows"].is_array(), "{doc}");
    assert!(status == 0 || status == 1, "{status}");
    let (status, doc) = validate(
        "timelaw",
        &[
            "timelaw",
            "specs/time_based.slip",
            "--ground=0:10cm:2cm",
            "--json",
        ],
    );
    assert_eq!(status, 1);
    assert_eq!(doc["exists"], false);
}

/// `slipc fit` on synthetic maneuvers, alone and compared with another family.
#[test]
fn fit_documents_follow_their_schemas() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("e1.csv");
    let data = data.to_str().unwrap();
    let (status, _, err) = common::slipc(&[
        "fit",
        "specs/fit_e1_family.slip",
        "--synthesize",
        "20",
        "--truth",
        "a=0.3",
        "--noise",
        "kc=200,theta=0.002",
        "--seed",
        "1",
        "--out",
        data,
    ]);
    assert_eq!(status, 0, "{err}");
    let (status, _) = validate("fit", &["fit", "specs/fit_e1_family.slip", data, "--json"]);
    assert_eq!(status, 0);
    let (status, _) = validate(
        "fit_compare",
        &[
            "fit",
            "specs/fit_e1_family.slip",
            data,
            "--json",
            "--compare",
            "specs/fit_e2_family.slip",
        ],
    );
    assert_eq!(status, 0);
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "x,xd,y,yd,z,theta0\n0,1,abc,0,0.9,0.4\n").unwrap();
    let (_, doc) = validate(
        "error",
        &[
            "fit",
            "specs/fit_e1_family.slip",
            bad.to_str().unwrap(),
            "--json",
        ],
    );
    assert_eq!(doc["error"]["code"], "data");
    assert_eq!(
        (
            doc["error"]["line"].as_u64(),
            doc["error"]["column"].as_u64()
        ),
        (Some(2), Some(3))
    );
}

/// `slipc fit` on a problem of a declared model: the same document, in the model's names.
#[test]
fn a_declared_fit_document_follows_the_fit_schema() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("damped.csv");
    let data = data.to_str().unwrap();
    let (status, _, err) = common::slipc(&[
        "fit",
        "specs/models/damped_slip.slip",
        "--problem",
        "e1_family",
        "--synthesize",
        "4",
        "--truth",
        "a=0.3",
        "--noise",
        "kc=200,theta=0.002",
        "--observe",
        "theta0,kc0,xd1,z2",
        "--seed",
        "1",
        "--out",
        data,
    ]);
    assert_eq!(status, 0, "{err}");
    let (status, doc) = validate(
        "fit",
        &[
            "fit",
            "specs/models/damped_slip.slip",
            data,
            "--problem",
            "e1_family",
            "--starts",
            "1",
            "--json",
        ],
    );
    assert_eq!(status, 0);
    assert_eq!(doc["problem"], "e1_family");
    assert_eq!(doc["quantities"][2], "xd1");
    assert_eq!(doc["units"][2], "m/s");
}

/// Failures: one error object with the same keys whatever failed, and the message one plain
/// sentence (the rendered source excerpt is for terminals only).
#[test]
fn every_failure_is_the_one_error_object() {
    let bad = std::env::temp_dir().join(format!("slipc_schema_{}.slip", std::process::id()));
    std::fs::write(&bad, "gait g {\n  leg = 1 q\n}\n").unwrap();
    let bad = bad.to_string_lossy().into_owned();
    let apex_low = "0,8.2215297685,0,0,0.3";
    let u = "0.4771826269,0,18773,18773";
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["check", &bad, "--json"], "E0101"),
        (
            vec!["check", "specs/e1.slip", "--json", "--problem", "nope"],
            "usage.problem",
        ),
        (
            vec!["solve", "specs/e1.slip", "--json", "--perturb", "y=5s"],
            "usage",
        ),
        (
            vec!["solve", "specs/path.slip", "--perturb", "xd=-0.3", "--json"],
            "solve.fold",
        ),
        (
            vec!["solve", "specs/g.slip", "--perturb", "x=-5", "--json"],
            "solve.domain",
        ),
        (
            vec![
                "map",
                "specs/e1.slip",
                "--apex",
                apex_low,
                "--controls",
                u,
                "--json",
            ],
            "domain.touchdown_unreachable",
        ),
        (
            vec![
                "domain",
                "specs/e1.slip",
                "--slice",
                "x=-4:4",
                "--grid",
                "5x5",
                "--json",
            ],
            "usage",
        ),
        (
            vec!["gait", "specs/e1.slip", "--gait", "nope", "--json"],
            "usage",
        ),
        (vec!["compile", "/nonexistent.slip", "--emit", "json"], "io"),
    ];
    for (args, code) in cases {
        let (_, doc) = validate("error", &args);
        let e = &doc["error"];
        assert_eq!(e["code"], code, "{args:?}: {e}");
        let m = e["message"].as_str().unwrap();
        assert!(
            !m.contains('\n') && !m.is_empty(),
            "{args:?}: message is one sentence: {m:?}"
        );
    }
    // A spec error carries its hint at the top, as `docs/language.md` promises.
    let (_, doc) = validate("error", &["check", &bad, "--json"]);
    assert_eq!(
        (
            doc["error"]["line"].as_u64(),
            doc["error"]["column"].as_u64()
        ),
        (Some(2), Some(11))
    );
    assert!(doc["error"]["hint"].as_str().unwrap().contains("units are"));

    // fmt reports the same object per file.
    let (status, doc) = validate("fmt", &["fmt", "--check", "--json", &bad]);
    assert_eq!(status, 2);
    assert_eq!(doc["files"][0]["error"]["code"], "E0101");

    // A simulation that stops carries the error object `solve` prints, at `stop.error`.
    let (status, sim) = validate(
        "simulate",
        &[
            "simulate",
            "specs/path.slip",
            "--perturb",
            "xd=-0.3",
            "--json",
        ],
    );
    assert_eq!(status, 1);
    let (_, solve) = validate(
        "error",
        &["solve", "specs/path.slip", "--perturb", "xd=-0.3", "--json"],
    );
    let (stop, err) = (&sim["stop"]["error"], &solve["error"]);
    assert_eq!(stop["code"], err["code"]);
    for k in ["reached", "u", "stop"] {
        assert_eq!(stop["detail"][k], err["detail"][k], "{k}");
    }
    assert_eq!(stop["detail"]["apex"], 0);
    let _ = std::fs::remove_file(&bad);
}

/// `slipc gait --sweep --json`: a family solved throughout, one that ends, and with `--set`
/// echoed; bad sweep arguments are error documents.
#[test]
fn gait_sweep_documents_follow_their_schema() {
    for args in [
        vec![
            "gait",
            "specs/e1.slip",
            "--sweep",
            "running.contact_speed=6m/s:7m/s:0.5m/s",
            "--json",
        ],
        vec![
            "gait",
            "specs/e1.slip",
            "--sweep",
            "running.contact_speed=17.5m/s:18m/s:0.5m/s",
            "--json",
        ],
        vec![
            "gait",
            "specs/e1.slip",
            "--set",
            "running.flight_time=0.12s",
            "--sweep",
            "running.contact_time=0.1s:0.11s:0.01s",
            "--json",
        ],
    ] {
        let (status, doc) = validate("gait_sweep", &args);
        assert_eq!(status, 0, "{args:?}");
        assert!(doc.get("error").is_none(), "{doc}");
    }
    let (status, doc) = validate(
        "error",
        &[
            "gait",
            "specs/e1.slip",
            "--sweep",
            "sprinter.mass=1kg:2kg:1kg",
            "--json",
        ],
    );
    assert_eq!(status, 2);
    assert_eq!(doc["error"]["code"], "usage");
}

/// `slipc check` on a spec of declared models (docs/models.md) prints their reports, which
/// follow `docs/schema/check_models.json`.
#[test]
fn every_declared_model_document_of_check_follows_its_schema() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("specs/models");
    let mut n = 0;
    for e in std::fs::read_dir(dir)
        .expect("specs/models exists")
        .flatten()
    {
        let p = format!("specs/models/{}", e.file_name().to_string_lossy());
        if p.ends_with(".slip") {
            let (status, doc) = validate("check_models", &["check", &p, "--json"]);
            assert_eq!(status, 0, "{p}");
            assert!(!doc["models"].as_array().expect("models").is_empty());
            validate("gait", &["gait", &p, "--json"]);
            // Each problem on the model is `check --problem NAME`'s document, and its law at
            // a small perturbation `solve`'s.
            for name in doc["problems"]
                .as_array()
                .into_iter()
                .flatten()
                .filter_map(|d| d["problem"].as_str())
            {
                let (status, _) = validate(
                    "solve_declared",
                    &["solve", &p, "--problem", name, "--json", "--gains"],
                );
                assert_eq!(status, 0, "{p} {name}");
                let (status, _) = validate(
                    "check",
                    &["check", &p, "--problem", name, "--json", "--gains"],
                );
                assert_eq!(status, 0, "{p} {name}");
            }
            // Each problem on the model is `check --problem NAME`'s document.
            let check = schema("check");
            for d in doc["problems"].as_array().into_iter().flatten() {
                let mut d = d.clone();
                d["schema"] = serde_json::json!(1);
                let errors: Vec<String> = check.iter_errors(&d).map(|e| e.to_string()).collect();
                assert!(errors.is_empty(), "{p}: {errors:?}");
                let name = d["problem"].as_str().expect("a name");
                let (status, one) = validate("check", &["check", &p, "--problem", name, "--json"]);
                assert_eq!(status, 0, "{p} {name}");
                assert_eq!(one, d, "{p} {name}");
            }
            n += 1;
        }
    }
    assert!(n >= 3, "{n} declared models");
}

/// `solve --all` and `domain` on a declared model's problem follow
/// `docs/schema/solve_all_declared.json` and `docs/schema/domain.json`.
#[test]
fn declared_solve_all_and_domain_documents_follow_their_schemas() {
    let p = "specs/models/slip3d.slip";
    let (status, doc) = validate(
        "solve_all_declared",
        &[
            "solve",
            p,
            "--perturb",
            "x=0.1",
            "--all",
            "--starts",
            "4",
            "--json",
        ],
    );
    assert_eq!(status, 0);
    assert!(doc["solutions"][0]["straight"].as_bool().unwrap());
    let (status, _) = validate(
        "domain",
        &[
            "domain",
            p,
            "--slice",
            "x=-0.1:0.1,y=-0.1:0.1",
            "--grid",
            "3x1",
            "--json",
        ],
    );
    assert_eq!(status, 0);
}

/// `simulate` on a declared model's problem follows `docs/schema/simulate_declared.json`,
/// with its dense samples and when it stops early.
#[test]
fn declared_simulate_documents_follow_their_schema() {
    let p = "specs/models/walker.slip";
    let (status, doc) = validate(
        "simulate_declared",
        &[
            "simulate",
            p,
            "--problem",
            "speed",
            "--perturb",
            "xd=0.02",
            "--steps",
            "2",
            "--disturb",
            "1:zd=0.01",
            "--trajectory",
            "--json",
        ],
    );
    assert_eq!(status, 0);
    assert!(
        doc["trajectory"]["samples"]
            .as_array()
            .is_some_and(|s| s.len() > 20)
    );
    assert!(doc["steps"][0]["disturbance"].is_array());
    let (status, doc) = validate(
        "simulate_declared",
        &[
            "simulate",
            p,
            "--problem",
            "speed",
            "--perturb",
            "xd=0.6",
            "--steps",
            "3",
            "--json",
        ],
    );
    assert_eq!(status, 1);
    assert!(doc["stop"]["error"]["message"].is_string());
}

/// A robustness study on a declared model's problem follows
/// `docs/schema/robustness_declared.json`, with a disturbance, under both policies.
#[test]
fn declared_robustness_documents_follow_their_schema() {
    let (status, doc) = validate(
        "robustness_declared",
        &[
            "simulate",
            "specs/models/walker.slip",
            "--problem",
            "speed",
            "--noise",
            "xd=0.005",
            "--runs",
            "3",
            "--steps",
            "2",
            "--disturb",
            "1:zd=0.01",
            "--json",
        ],
    );
    assert_eq!(status, 0);
    assert_eq!(doc["policies"].as_array().map(Vec::len), Some(2));
}

/// `reach` on a declared model's problem follows `docs/schema/reach_declared.json`, with
/// samples in the domain and with none.
#[test]
fn declared_reach_documents_follow_their_schema() {
    let (status, doc) = validate(
        "reach_declared",
        &[
            "reach",
            "specs/models/walker.slip",
            "--samples",
            "40",
            "--json",
        ],
    );
    assert_eq!(status, 0);
    assert!(doc["nearest"].is_object() && doc["spans"].is_array());
    let (status, doc) = validate(
        "reach_declared",
        &[
            "reach",
            "specs/models/walker.slip",
            "--samples",
            "5",
            "--control-range",
            "k=1N/m:2N/m",
            "--json",
        ],
    );
    assert_eq!(status, 0);
    assert!(doc["nearest"].is_null() && doc["spans"].is_null(), "{doc}");
    let (status, _) = validate(
        "reach_declared",
        &[
            "reach",
            "specs/models/slip3d.slip",
            "--samples",
            "40",
            "--json",
        ],
    );
    assert_eq!(status, 0);
}

/// `compile` on a declared model's problem follows `docs/schema/compile_declared.json`, and
/// its Jacobian is the one `check` decides condition 3 on (the same singular values).
#[test]
fn declared_compile_documents_follow_their_schema() {
    for (spec, problem) in [
        ("specs/models/walker.slip", "speed"),
        ("specs/models/walker.slip", "lateral"),
        ("specs/models/slip3d.slip", "e1"),
        ("specs/models/damped_slip.slip", "e1"),
        ("specs/models/rimless_wheel.slip", "speed"),
    ] {
        let (status, doc) = validate(
            "compile_declared",
            &["compile", spec, "--problem", problem, "--json"],
        );
        assert_eq!(status, 0, "{spec} {problem}");
        let (_, check) = validate("check", &["check", spec, "--problem", problem, "--json"]);
        let a: Vec<f64> = doc["singular_values"]
            .as_array()
            .expect("singular values")
            .iter()
            .filter_map(|v| v.as_f64())
            .collect();
        let b: Vec<f64> = check["singular_values"]
            .as_array()
            .expect("check's singular values")
            .iter()
            .filter_map(|v| v.as_f64())
            .collect();
        assert_eq!(a, b, "{spec} {problem}");
        assert_eq!(
            doc["unknowns"].as_array().map(Vec::len),
            doc["jacobian"][0].as_array().map(Vec::len)
        );
    }
}

/// `synergies` on a declared model's problem (docs/synergies.md, "Declared models") follows
/// `docs/schema/synergies.json`, its energy property null.
#[test]
fn declared_synergies_documents_follow_their_schema() {
    let text = std::fs::read_to_string("specs/models/walker.slip").expect("spec");
    let old = "    synergies {\n        k[0] = k*\n        theta[1] = theta*\n    }\n";
    assert!(text.contains(old));
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("walker_search.slip");
    std::fs::write(
        &p,
        text.replacen(old, "    family {\n        hold\n        pairs\n    }\n", 1),
    )
    .expect("write");
    let p = p.to_string_lossy().into_owned();
    let (status, doc) = validate(
        "synergies",
        &["synergies", &p, "--problem", "speed", "--json"],
    );
    assert_eq!(status, 0);
    assert_eq!(doc["count"], 15, "choose 2 of 4 held slots and 2 pairs");
    assert!(doc["candidates"][0]["energy_first_step"].is_null());
}
