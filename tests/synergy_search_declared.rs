//! `slipc synergies` on a problem of a declared hybrid model (docs/synergies.md, "Declared
//! models"; issue: models written in the language, item 5): a `family { … }` over the
//! model's own controls, each candidate checked, decided and mapped as a written spec is.
//! The paper's SLIP written in the language (specs/models/slip3d.slip) must give the built-in
//! search's answers candidate by candidate: the same conditions, the same expressible and
//! greedy decisions, the same least horizon, the same domains on a slice.

use crate::common;

use common::slipc;
use serde_json::Value;

/// `text` with the problem's `synergies { … }` block replaced by `family { body }`.
fn with_family(text: &str, body: &str) -> String {
    let start = text.find("    synergies {").expect("a synergies block");
    let end = start + text[start..].find("    }\n").expect("its end") + "    }\n".len();
    format!(
        "{}    family {{\n{body}    }}\n{}",
        &text[..start],
        &text[end..]
    )
}

/// The declared SLIP's E1 problem and the built-in E1, each with the family `body`, written
/// to `dir`: (declared, built-in) paths.
fn pair(dir: &std::path::Path, body: &str) -> (String, String) {
    let d = dir.join("declared.slip");
    let b = dir.join("builtin.slip");
    let read = |p: &str| std::fs::read_to_string(p).expect(p);
    std::fs::write(&d, with_family(&read("specs/models/slip3d.slip"), body)).expect("write");
    std::fs::write(&b, with_family(&read("specs/e1.slip"), body)).expect("write");
    (
        d.to_string_lossy().into_owned(),
        b.to_string_lossy().into_owned(),
    )
}

fn json(args: &[&str]) -> Value {
    let (status, out, err) = slipc(args);
    assert_eq!(status, 0, "slipc {args:?}: {err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("not JSON ({e}): {out}"))
}

fn by_index(doc: &Value) -> Vec<&Value> {
    let mut v: Vec<&Value> = doc["candidates"]
        .as_array()
        .expect("candidates")
        .iter()
        .collect();
    v.sort_by_key(|c| c["index"].as_u64());
    v
}

#[test]
fn the_declared_slips_search_decides_every_candidate_as_the_builtins() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (declared, builtin) = pair(dir.path(), "        hold\n");
    let d = json(&["synergies", &declared, "--json"]);
    let b = json(&["synergies", &builtin, "--json"]);
    assert_eq!(
        d["count"], 56,
        "C(8, 3): hold 3 of theta, phi, kc, kd at two steps"
    );
    assert_eq!(d["pool"], b["pool"]);
    assert_eq!(d["conditions_hold"], 20);
    assert_eq!(d["conditions_hold"], b["conditions_hold"]);
    for (c, o) in by_index(&d).into_iter().zip(by_index(&b)) {
        assert_eq!(c["synergies"], o["synergies"]);
        let holds = |x: &Value| -> Vec<bool> {
            x["conditions"]
                .as_array()
                .expect("conditions")
                .iter()
                .map(|k| k["holds"].as_bool().expect("holds"))
                .collect()
        };
        assert_eq!(holds(c), holds(o), "{}", c["synergies"]);
        for key in [
            "conditions_hold",
            "one_step_expressible",
            "greedy",
            "least_horizon",
        ] {
            assert_eq!(c[key], o[key], "{key} of {}", c["synergies"]);
        }
        // Energy is the SLIP's statement about kc and kd: not made on a declared model.
        assert!(c["energy_first_step"].is_null(), "{c}");
        assert!(o["energy_first_step"].is_boolean());
    }
    // Appendix C on the declared SLIP: G (eq. 22) is the one greedy law, E1 is one-step
    // expressible and E2 is not.
    let find = |eqs: &[&str]| {
        by_index(&d)
            .into_iter()
            .find(|c| c["synergies"] == serde_json::json!(eqs))
            .expect("candidate")
            .clone()
    };
    let g = find(&["theta[1] = theta*", "kc[1] = kc*", "kd[1] = kd*"]);
    assert_eq!(
        (g["greedy"].as_bool(), g["conditions_hold"].as_bool()),
        (Some(true), Some(true))
    );
    let greedy = by_index(&d)
        .into_iter()
        .filter(|c| c["greedy"] == true && c["conditions_hold"] == true)
        .count();
    assert_eq!(greedy, 1);
    assert_eq!(
        find(&["kc[0] = kc*", "kc[1] = kc*", "kd[1] = kd*"])["one_step_expressible"],
        true
    );
    assert_eq!(
        find(&["kc[0] = kc*", "kd[0] = kd*", "kc[1] = kc*"])["one_step_expressible"],
        false
    );
    // The table says so in words.
    let (st, table, _) = slipc(&["synergies", &declared]);
    assert_eq!(st, 0);
    assert!(
        table.contains("n/a") && table.contains("a declared model has no such statement"),
        "{table}"
    );
}

#[test]
fn the_declared_slips_search_maps_the_builtins_domains() {
    // Four candidates (choose 3 of the stiffnesses held), on a 3×3 slice of Fig. 7's middle.
    let dir = tempfile::tempdir().expect("tempdir");
    let body =
        "        kc[0] = kc*\n        kd[0] = kd*\n        kc[1] = kc*\n        kd[1] = kd*\n";
    let (declared, builtin) = pair(dir.path(), body);
    let args = ["--slice", "x=-1:1,y=-1:1", "--grid", "3x3", "--json"];
    let d = json(&[&["synergies", declared.as_str()][..], &args].concat());
    let b = json(&[&["synergies", builtin.as_str()][..], &args].concat());
    assert_eq!(d["count"], 4);
    for (c, o) in by_index(&d).into_iter().zip(by_index(&b)) {
        assert_eq!(c["synergies"], o["synergies"]);
        assert_eq!(c["domain_mapped"], true);
        // The reference's sheet: the same points, the same largest one-step distance.
        assert_eq!(
            c["domain_fraction"], o["domain_fraction"],
            "{}",
            c["synergies"]
        );
        let (x, y) = (
            c["max_one_step_distance"].as_f64().expect("distance"),
            o["max_one_step_distance"].as_f64().expect("distance"),
        );
        assert!((x - y).abs() <= 1e-8 * y.abs().max(1.0), "{x} vs {y}");
        assert!(c["domain_fraction"].as_f64() > Some(0.0));
    }
    // The same document on one thread, and from merged shards.
    let one = slipc(
        &[
            &["synergies", declared.as_str()][..],
            &args,
            &["--threads", "1"],
        ]
        .concat(),
    );
    assert_eq!(serde_json::from_str::<Value>(&one.1).expect("JSON"), d);
}

#[test]
fn a_declared_family_is_checked_and_enumerated_as_a_builtin_one() {
    let dir = tempfile::tempdir().expect("tempdir");
    // `pairs` equates the same control at two steps, and two controls of one unit that is
    // not a pure number (the stiffnesses); the two angles are not one kind.
    let (declared, _) = pair(dir.path(), "        pairs\n");
    let d = json(&["synergies", &declared, "--json"]);
    let pool: Vec<&str> = d["pool"]
        .as_array()
        .expect("pool")
        .iter()
        .filter_map(Value::as_str)
        .collect();
    assert_eq!(
        pool,
        [
            "theta[0] = theta[1]",
            "phi[0] = phi[1]",
            "kc[0] = kd[0]",
            "kc[0] = kc[1]",
            "kc[0] = kd[1]",
            "kd[0] = kc[1]",
            "kd[0] = kd[1]",
            "kc[1] = kd[1]",
        ]
    );
    // Errors are located as for the built-in: more to choose than the pool holds.
    let (declared, _) = pair(dir.path(), "        hold\n        choose: 9\n");
    let (st, out, _) = slipc(&["synergies", &declared, "--json"]);
    assert_eq!(st, 2);
    let e: Value = serde_json::from_str(&out).expect("JSON");
    assert_eq!(e["error"]["code"], "E0611", "{e}");
    // A name the model does not have, in a written equation.
    let (declared, _) = pair(dir.path(), "        k[0] = kc*\n");
    let (st, out, _) = slipc(&["synergies", &declared, "--json"]);
    assert_eq!(st, 2, "{out}");
    // A robustness study's noise is read in the model's section coordinates.
    let (declared, _) = pair(dir.path(), "        hold\n");
    let (st, _, err) = slipc(&["synergies", &declared, "--runs", "3", "--noise", "q=1cm"]);
    assert_eq!(st, 2);
    assert!(
        err.contains("`q` is not a section coordinate of model `slip3d`"),
        "{err}"
    );
    // A slice is read in the model's section coordinates.
    let (st, _, err) = slipc(&["synergies", &declared, "--slice", "theta=-1:1,y=-1:1"]);
    assert_eq!(st, 2);
    assert!(err.contains("names: x, xd, y, yd, z"), "{err}");
}

#[test]
fn shards_of_a_declared_search_merge_into_the_single_run() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (declared, _) = pair(dir.path(), "        hold\n");
    let whole = json(&["synergies", &declared, "--json"]);
    let mut files = Vec::new();
    for i in 1..=2 {
        let f = dir
            .path()
            .join(format!("s{i}.json"))
            .to_string_lossy()
            .into_owned();
        let (st, _, err) = slipc(&[
            "synergies",
            &declared,
            "--shard",
            &format!("{i}/2"),
            "--out",
            &f,
        ]);
        assert_eq!(st, 0, "{err}");
        files.push(f);
    }
    let merged = json(&["synergies", "merge", &files[1], &files[0], "--json"]);
    assert_eq!(merged, whole);
}

/// Ranking by robustness on a declared model: each law's robustness is the declared study's
/// fraction of first-step runs that took every step. On the declared SLIP it is the built-in
/// E1 search's, candidate for candidate (the same draws); on the walker, the candidate that is
/// the spec's own problem has the robustness `simulate --noise --policy first-step` gives it.
#[test]
fn a_declared_search_ranks_by_the_declared_robustness_study() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (declared, builtin) = pair(dir.path(), "        hold\n");
    let study = [
        "--runs",
        "6",
        "--steps",
        "3",
        "--seed",
        "2",
        "--noise",
        "y=1cm,yd=1cm/s",
        "--json",
    ];
    let args = |spec: &str| -> Vec<String> {
        ["synergies", spec]
            .iter()
            .chain(study.iter())
            .map(|s| s.to_string())
            .collect()
    };
    let run = |a: Vec<String>| json(&a.iter().map(String::as_str).collect::<Vec<_>>());
    let (d, b) = (run(args(&declared)), run(args(&builtin)));
    let mut compared = 0;
    for (cd, cb) in by_index(&d).into_iter().zip(by_index(&b)) {
        assert_eq!(cd["robustness"], cb["robustness"], "{cd} {cb}");
        compared += usize::from(cd["robustness"].is_number());
    }
    assert!(compared > 0, "no candidate has a robustness");

    let walker = dir.path().join("walker.slip");
    let text = std::fs::read_to_string("specs/models/walker.slip").expect("walker");
    std::fs::write(&walker, with_family(&text, "        hold\n        pairs\n")).expect("write");
    let noise = [
        "--noise",
        "xd=3cm/s,zd=0.01",
        "--runs",
        "3",
        "--steps",
        "2",
        "--seed",
        "5",
    ];
    let mut a = vec![
        "synergies",
        walker.to_str().unwrap(),
        "--problem",
        "speed",
        "--json",
    ];
    a.extend(noise);
    let doc = json(&a);
    let own = doc["candidates"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["synergies"] == serde_json::json!(["k[0] = k*", "theta[1] = theta*"]))
        .expect("the spec's own synergies are a candidate");
    let mut a = vec![
        "simulate",
        "specs/models/walker.slip",
        "--problem",
        "speed",
        "--policy",
        "first-step",
        "--json",
    ];
    a.extend(noise);
    let sim = json(&a);
    assert_eq!(
        own["robustness"], sim["policies"][0]["fraction_completed"],
        "{own}"
    );
}
