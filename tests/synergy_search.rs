//! `slipc synergies` (issue 13): the paper's claims about synergies E1, E2 and G (§3.3, §3.4,
//! Appendix C, Discussion) checked through the search over "hold any 3 of the 8 control slots",
//! the search's domains against `slipc domain`, determinism over threads and shards, and the
//! family's diagnostics.

use crate::common;

use common::slipc;
use serde_json::Value;

const SPEC: &str = "specs/synergy_search.slip";
/// A coarse Fig. 7 slice: the tests stay fast, the full study is in docs/synergies.md.
const SLICE: &str = "x=-4:4,y=-4:4";
const GRID: &str = "11x11";

fn json(args: &[&str]) -> Value {
    let (status, out, err) = slipc(args);
    assert!(status == 0, "slipc {args:?} exited {status}: {err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("not JSON ({e}): {out}"))
}

/// The candidate holding exactly these slots at their reference values.
fn held<'a>(doc: &'a Value, slots: &[&str]) -> &'a Value {
    let want: Vec<String> = slots
        .iter()
        .map(|s| {
            let var = s.split('[').next().unwrap_or_default();
            format!("{s} = {var}*")
        })
        .collect();
    doc["candidates"]
        .as_array()
        .expect("candidates")
        .iter()
        .find(|c| {
            let got: Vec<String> = c["synergies"]
                .as_array()
                .expect("synergies")
                .iter()
                .map(|s| s.as_str().unwrap_or_default().to_string())
                .collect();
            got == want
        })
        .unwrap_or_else(|| panic!("no candidate holds {slots:?}"))
}

const E1: [&str; 3] = ["kc[0]", "kc[1]", "kd[1]"];
const E2: [&str; 3] = ["kc[0]", "kd[0]", "kc[1]"];
const G: [&str; 3] = ["theta[1]", "kc[1]", "kd[1]"];

fn verified(c: &Value, check: &str) -> bool {
    let v = &c["properties"][check];
    assert!(!v.is_null(), "{check} was not verified: {c}");
    v["agrees"].as_bool() == Some(true)
}

#[test]
fn e1_and_g_are_one_step_expressible_and_e2_is_not() {
    let doc = json(&["synergies", SPEC, "--json"]);
    assert_eq!(doc["schema"], 1);
    assert_eq!(doc["count"], 56, "C(8, 3) candidates");
    for (name, slots, want) in [("E1", E1, true), ("G", G, true), ("E2", E2, false)] {
        let c = held(&doc, &slots);
        assert_eq!(c["conditions_hold"], true, "{name}: {c}");
        assert_eq!(c["one_step_expressible"], want, "{name}");
        // Confirmed by iterating the first-step policy against the full schedule: it reaches
        // x*_2 to the law's accuracy exactly when the law is expressible.
        assert!(verified(c, "expressible_check"), "{name}: {c}");
        let m = c["properties"]["expressible_check"]["measure"]
            .as_f64()
            .unwrap_or(f64::NAN);
        if want {
            assert!(m < 1e-6, "{name}: first-step policy misses x*_2 by {m}");
        } else {
            assert!(m > 1e-2, "{name}: first-step policy reaches x*_2 ({m})");
        }
    }
}

#[test]
fn g_is_the_only_greedy_candidate_that_passes_the_three_conditions() {
    let doc = json(&["synergies", SPEC, "--json"]);
    let greedy: Vec<&Value> = doc["candidates"]
        .as_array()
        .expect("candidates")
        .iter()
        .filter(|c| c["greedy"] == true && c["conditions_hold"] == true)
        .collect();
    assert_eq!(greedy.len(), 1, "{greedy:?}");
    assert_eq!(greedy[0], held(&doc, &G));
    // Verified on sagittal perturbations: G's first step reaches x*_1; E1's does not (§3.4:
    // "synergies E1 typically select a maneuver that requires two steps").
    let g = held(&doc, &G);
    assert!(verified(g, "greedy_check"));
    assert!(
        g["properties"]["greedy_check"]["measure"]
            .as_f64()
            .unwrap_or(1.0)
            < 1e-6
    );
    let e1 = held(&doc, &E1);
    assert_eq!(e1["greedy"], false);
    assert!(verified(e1, "greedy_check"));
    assert!(
        e1["properties"]["greedy_check"]["measure"]
            .as_f64()
            .unwrap_or(0.0)
            > 1e-2
    );
    // Every candidate that holds a heading phi[j] fails condition 3 in the mediolateral
    // block (Appendix B: two rows y, yd need both phi columns), and the blame says so.
    for c in doc["candidates"].as_array().expect("candidates") {
        let holds_phi = c["synergies"]
            .as_array()
            .expect("synergies")
            .iter()
            .any(|s| s.as_str().unwrap_or_default().starts_with("phi["));
        if holds_phi {
            assert_eq!(c["conditions_hold"], false, "{c}");
            let block = c["failing_block"].as_str().unwrap_or_default();
            assert!(block.contains("y, yd"), "{block}");
        }
    }
}

#[test]
fn e1_corrects_energy_on_the_first_step_and_e2_on_the_second() {
    let doc = json(&["synergies", SPEC, "--json"]);
    let e1 = held(&doc, &E1);
    let e2 = held(&doc, &E2);
    assert_eq!(e1["energy_first_step"], true);
    assert_eq!(e2["energy_first_step"], false);
    assert!(verified(e1, "energy_check") && verified(e2, "energy_check"));
    // E2's first step conserves energy: the energy left after it is all of the perturbation's.
    let left = e2["properties"]["energy_check"]["measure"]
        .as_f64()
        .unwrap_or(0.0);
    assert!((left - 1.0).abs() < 1e-6, "{left}");
}

#[test]
fn each_domain_fraction_equals_slipc_domain_for_the_same_synergies() {
    let doc = json(&[
        "synergies",
        SPEC,
        "--slice",
        SLICE,
        "--grid",
        GRID,
        "--json",
    ]);
    // §3.4: E1's and E2's corrections coincide when the correction conserves energy, as for
    // perturbations of x and y alone; G's domain is smaller than E1's.
    let (e1, e2, g) = (held(&doc, &E1), held(&doc, &E2), held(&doc, &G));
    assert_eq!(e1["domain_fraction"], e2["domain_fraction"]);
    assert_eq!(e1["multiple"], e2["multiple"]);
    assert!(g["domain_fraction"].as_f64() < e1["domain_fraction"].as_f64());
    let dir = tempfile::tempdir().expect("tempdir");
    let text = std::fs::read_to_string(SPEC).expect("spec");
    let cands = doc["candidates"].as_array().expect("candidates");
    // The paper's three and the two best on this slice.
    let mut picked: Vec<&Value> = vec![held(&doc, &E1), held(&doc, &E2), held(&doc, &G)];
    picked.extend(cands.iter().take(2));
    for c in picked {
        let eqs: Vec<&str> = c["synergies"]
            .as_array()
            .expect("synergies")
            .iter()
            .filter_map(Value::as_str)
            .collect();
        let written = text.replace(
            "    family {\n        hold  # every slot theta[j], phi[j], kc[j], kd[j] = its reference value; choose 3\n    }\n",
            &format!("    synergies {{\n        {}\n    }}\n", eqs.join("\n        ")),
        );
        assert_ne!(written, text, "the family block is replaced");
        let path = dir.path().join(format!("c{}.slip", c["index"]));
        std::fs::write(&path, &written).expect("write");
        let p = path.to_string_lossy().to_string();
        let d = json(&["domain", &p, "--slice", SLICE, "--grid", GRID, "--json"]);
        // The ranking's domain is the reference's sheet (1); the other sheets are reported
        // apart.
        let s = &d["summary"];
        let points = d["points"].as_array().expect("points");
        let on = |p: &Value, one: bool| {
            p["solutions"]
                .as_array()
                .is_some_and(|v| v.iter().any(|x| (x["sheet"] == 1) == one))
        };
        let n = s["points"].as_f64().unwrap_or(1.0);
        let fraction = points.iter().filter(|p| on(p, true)).count() as f64 / n;
        let others = points.iter().filter(|p| on(p, false)).count() as f64 / n;
        assert_eq!(c["domain_fraction"].as_f64(), Some(fraction), "{eqs:?}");
        assert_eq!(c["other_sheets_fraction"].as_f64(), Some(others), "{eqs:?}");
        let multiple = points
            .iter()
            .filter(|p| on(p, true) && p["solutions"].as_array().is_some_and(|v| v.len() > 1))
            .count();
        assert_eq!(c["multiple"].as_u64(), Some(multiple as u64), "{eqs:?}");
        let far = points
            .iter()
            .flat_map(|p| p["solutions"].as_array().into_iter().flatten())
            .filter(|x| x["sheet"] == 1)
            .filter_map(|x| x["one_step_distance"].as_f64())
            .reduce(f64::max);
        assert_eq!(c["max_one_step_distance"].as_f64(), far, "{eqs:?}");
        assert!(
            fraction > 0.0,
            "{eqs:?}: the reference is inside its own domain"
        );
    }
}

#[test]
fn one_and_two_threads_and_merged_shards_give_the_same_document() {
    // Ten candidates (choose 3 of five held slots, E1, E2 and G among them), every one passing
    // the conditions, so every one maps a domain: determinism is about the merge and the
    // threads, not the family's size.
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = dir.path().join("five.slip");
    let five = "        theta[1] = theta*\n        kc[0] = kc*\n        kd[0] = kd*\n        kc[1] = kc*\n        kd[1] = kd*\n";
    std::fs::write(&spec, spec_with(five, 2)).expect("write");
    let spec = spec.to_string_lossy().to_string();
    let args = [
        "synergies",
        &spec,
        "--slice",
        SLICE,
        "--grid",
        "3x3",
        "--json",
    ];
    let one = slipc(&[&args[..], &["--threads", "1"]].concat());
    let two = slipc(&[&args[..], &["--threads", "2"]].concat());
    assert_eq!(one.0, 0, "{}", one.2);
    assert_eq!(one.1, two.1, "1 and 2 threads");
    let doc: Value = serde_json::from_str(&one.1).expect("JSON");
    assert_eq!(doc["count"], 10);
    let mut files = Vec::new();
    for i in 1..=3 {
        let f = dir.path().join(format!("s{i}.json"));
        let fs = f.to_string_lossy().to_string();
        let shard = format!("{i}/3");
        let (st, _, err) = slipc(&[&args[..6], &["--shard", &shard, "--out", &fs]].concat());
        assert_eq!(st, 0, "{err}");
        files.push(fs);
    }
    // Any order of the shard files.
    let (st, merged, err) = slipc(&[
        "synergies",
        "merge",
        &files[2],
        &files[0],
        &files[1],
        "--json",
    ]);
    assert_eq!(st, 0, "{err}");
    assert_eq!(merged, one.1, "merged shards equal one run");
    // A missing shard is refused, naming it.
    let (st, _, err) = slipc(&["synergies", "merge", &files[0], &files[2]]);
    assert_eq!(st, 2);
    assert!(err.contains("shard 2/3 is missing"), "{err}");
}

fn spec_with(family: &str, horizon: usize) -> String {
    std::fs::read_to_string(SPEC)
        .expect("spec")
        .replace(
            "        hold  # every slot theta[j], phi[j], kc[j], kd[j] = its reference value; choose 3\n",
            family,
        )
        .replace("horizon = 2", &format!("horizon = {horizon}"))
}

/// `slipc synergies` on a spec text: status, and the JSON error's code, line and column.
fn refused(text: &str) -> (i32, String, i64, i64) {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("f.slip");
    std::fs::write(&path, text).expect("write");
    let (st, out, _) = slipc(&["synergies", &path.to_string_lossy(), "--json"]);
    let v: Value = serde_json::from_str(&out).unwrap_or_default();
    let e = &v["error"];
    (
        st,
        e["code"].as_str().unwrap_or_default().to_string(),
        e["line"].as_i64().unwrap_or(0),
        e["column"].as_i64().unwrap_or(0),
    )
}

#[test]
fn a_wrong_empty_or_too_large_family_is_a_located_diagnostic() {
    // Family line 26 ("    family {"), its first entry line 27.
    for (family, horizon, code, line, column) in [
        ("        hold: 3\n", 2, "E0210", 27, 9),
        ("        everything\n", 2, "E0210", 27, 9),
        ("        hold\n        choose: two\n", 2, "E0403", 28, 17),
        ("        hold\n        choose: 9\n", 2, "E0611", 28, 17),
        ("        pairs\n        choose: 0\n", 2, "E0611", 28, 17),
        (
            "        kc[0] = kc[1]\n        kc[0] = kc[1]\n",
            2,
            "E0202",
            28,
            9,
        ),
        ("        hold\n        limit: 2000000\n", 2, "E0403", 28, 16),
        (
            "        hold\n        pairs\n        choose: 8\n        limit: 10\n",
            2,
            "E0612",
            26,
            5,
        ),
        // 200 unknowns choose 195 would be C(200, 5) = 2.5e9 candidates: counted, not listed.
        ("        hold\n", 50, "E0612", 26, 5),
    ] {
        let (st, c, l, col) = refused(&spec_with(family, horizon));
        assert_eq!(
            (st, c.as_str(), l, col),
            (2, code, line, column),
            "{family:?}"
        );
    }
    // Nothing to choose: with a horizon of 1, 4 unknowns cannot take 5 criteria.
    let (st, c, _, _) = refused(&spec_with("        hold\n", 1));
    assert_eq!((st, c.as_str()), (2, "E0611"));
}

#[test]
fn a_written_list_is_chosen_from_linear_or_not() {
    let family = "        choose: 3\n        kc[0] = k*\n        kc[1] = k*\n        kd[1] = k*\n        kc[0] * kd[0] = k*^2\n";
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("w.slip");
    std::fs::write(&path, spec_with(family, 2)).expect("write");
    let doc = json(&[
        "synergies",
        &path.to_string_lossy(),
        "--json",
        "--rank-by",
        "index",
    ]);
    assert_eq!(doc["count"], 4, "C(4, 3)");
    let first = &doc["candidates"][0];
    assert_eq!(
        first["synergies"],
        serde_json::json!(["kc[0] = k*", "kc[1] = k*", "kd[1] = k*"])
    );
    // E1 as the paper writes it (eq. 20), decided as the held form is.
    assert_eq!(first["one_step_expressible"], true);
    assert_eq!(first["energy_first_step"], true);
    // kc[0] kd[0] = k*^2 with kc[0] = k* forces kd[0] = k*: E2 written nonlinearly, decided
    // as E2 is (the samples are projected onto the curved surface).
    let c = doc["candidates"]
        .as_array()
        .expect("candidates")
        .iter()
        .find(|c| {
            c["synergies"]
                == serde_json::json!(["kc[0] = k*", "kc[1] = k*", "kc[0] * kd[0] = k*^2"])
        })
        .expect("the nonlinear candidate");
    assert_eq!(c["conditions_hold"], true, "{c}");
    assert_eq!(c["energy_first_step"], false);
    assert_eq!(c["one_step_expressible"], false);
    assert!(
        verified(c, "expressible_check") && verified(c, "energy_check"),
        "{c}"
    );
}

#[test]
fn outputs_and_wrong_arguments() {
    let dir = tempfile::tempdir().expect("tempdir");
    let csv = dir.path().join("s.csv");
    let svg = dir.path().join("s.svg");
    let png = dir.path().join("s.png");
    let (c, s, p) = (
        csv.to_string_lossy().to_string(),
        svg.to_string_lossy().to_string(),
        png.to_string_lossy().to_string(),
    );
    let (st, out, err) = slipc(&[
        "synergies",
        SPEC,
        "--slice",
        SLICE,
        "--grid",
        "5x5",
        "--top",
        "4",
        "--csv",
        &c,
        "--figure",
        &s,
        "--figure",
        &p,
        "--rank-by",
        "greedy",
    ]);
    assert_eq!(st, 0, "{err}");
    // Ranked by greedy: G first, then the other laws by domain.
    let first = out.lines().nth(2).unwrap_or_default();
    assert!(
        first.contains("theta[1] = theta*, kc[1] = kc*, kd[1] = kd*"),
        "{out}"
    );
    let rows = std::fs::read_to_string(&csv).expect("csv");
    assert_eq!(rows.lines().count(), 5, "a header and --top 4 rows: {rows}");
    assert!(rows.starts_with("rank,index,synergies,conditions_hold"));
    let text = std::fs::read_to_string(&svg).expect("svg");
    assert_eq!(
        text.matches("#1 theta[1] = theta*").count(),
        1,
        "titled panels"
    );
    assert_eq!(&std::fs::read(&png).expect("png")[..4], b"\x89PNG");
    for (args, says) in [
        (
            vec!["synergies", SPEC, "--rank-by", "beauty"],
            "--rank-by beauty",
        ),
        (
            vec!["synergies", SPEC, "--shard", "1/2"],
            "--shard needs --out",
        ),
        (vec!["synergies", "specs/e1.slip"], "declares no `family"),
        (
            vec!["synergies", SPEC, "--figure", &c],
            "must end in .png, .svg or .pdf",
        ),
        (
            vec!["synergies", SPEC, "--runs", "3"],
            "--runs needs --noise",
        ),
    ] {
        let (st, _, err) = slipc(&args);
        assert_eq!(st, 2, "{args:?}");
        assert!(err.contains(says), "{args:?}: {err}");
    }
}
