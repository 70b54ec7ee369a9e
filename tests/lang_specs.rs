//! The library of specs under `specs/`: every one parses, checks, is in canonical layout,
//! formats idempotently with every comment kept, and resolves to the snapshotted spec.
//!
//! Owns these end-to-end guarantees of the front end only; lowering and solving are tested
//! elsewhere.

use slipc::check::{Spec, check_source};
use slipc::syntax::format_source;
use std::path::PathBuf;

fn specs() -> Vec<(String, String)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("specs");
    let mut out: Vec<(String, String)> = std::fs::read_dir(&dir)
        .map(|rd| {
            rd.filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "slip"))
                .map(|p| {
                    let name = p
                        .file_stem()
                        .map(|s| s.to_string_lossy().into_owned())
                        .unwrap_or_default();
                    let text = std::fs::read_to_string(&p).unwrap_or_default();
                    (name, text)
                })
                .collect()
        })
        .unwrap_or_default();
    out.sort();
    out
}

fn checked(name: &str, src: &str) -> Spec {
    match check_source(src) {
        Ok(s) => s,
        Err(d) => panic!("{name} does not check:\n{}", d.render(src, name, false)),
    }
}

#[test]
fn the_library_is_complete() {
    let names: Vec<String> = specs().into_iter().map(|(n, _)| n).collect();
    for want in [
        "e1",
        "e2",
        "g",
        "path",
        "compass",
        "one_step_trajectory",
        "one_step_path",
        "vertical_s1",
        "vertical_s2",
        "vertical_s3",
        "lane_change_in_place",
        "circle",
        "alternating",
        "lane_change",
    ] {
        assert!(
            names.iter().any(|n| n == want),
            "specs/{want}.slip is missing"
        );
    }
}

#[test]
fn every_spec_checks_and_snapshots() {
    for (name, src) in specs() {
        assert!(
            src.starts_with('#'),
            "{name}: a spec opens with a header comment"
        );
        let spec = checked(&name, &src);
        assert_eq!(spec.problems.len(), 1, "{name}: one problem per spec");
        insta::assert_json_snapshot!(format!("spec_{name}"), spec);
    }
}

#[test]
fn condition_1_is_counted_not_rejected() {
    for (name, src) in specs() {
        let spec = checked(&name, &src);
        let c1 = &spec.problems[0].condition_1;
        // A synergy family's problem writes no synergies of its own: each candidate of the
        // family makes it square (`slipc synergies`, docs/synergies.md).
        assert_eq!(
            c1.holds,
            name != "one_step_trajectory" && name != "synergy_search",
            "{name}: {}",
            c1.message
        );
    }
    let spec = checked(
        "one_step_trajectory",
        &specs()
            .into_iter()
            .find(|(n, _)| n == "one_step_trajectory")
            .map(|(_, s)| s)
            .unwrap_or_default(),
    );
    let c1 = &spec.problems[0].condition_1;
    assert_eq!((c1.unknowns, c1.criteria, c1.synergies), (4, 5, 0));
}

#[test]
fn paper_synergies_resolve_to_residuals() {
    let all = specs();
    let get = |n: &str| {
        all.iter()
            .find(|(x, _)| x == n)
            .map(|(_, s)| s.clone())
            .unwrap_or_default()
    };
    let e1 = checked("e1", &get("e1"));
    let texts: Vec<&str> = e1.problems[0]
        .synergies
        .iter()
        .map(|s| s.text.as_str())
        .collect();
    assert_eq!(texts, ["kc[0] = k*", "kc[1] = k*", "kd[1] = k*"]);
    let s3 = checked("vertical_s3", &get("vertical_s3"));
    let p = &s3.problems[0];
    assert_eq!(p.free.len(), 2);
    // At the reference kc = kd = 15 the nonlinear synergy holds exactly.
    let r: f64 = p.synergies[0].residual.eval(&|_| 15.0);
    assert_eq!(r, 0.0);
}

#[test]
fn specs_are_canonical_and_fmt_is_idempotent() {
    for (name, src) in specs() {
        let once = match format_source(&src) {
            Ok(f) => f,
            Err(d) => panic!("{name}: {}", d.render(&src, &name, false)),
        };
        assert_eq!(
            once, src,
            "{name} is not in canonical layout (run slipc fmt)"
        );
        let twice = format_source(&once).unwrap_or_default();
        assert_eq!(twice, once, "{name}: fmt is not idempotent");
    }
}

/// Squash all whitespace so the test compares comment text, not its layout.
fn comments(src: &str) -> Vec<String> {
    src.lines()
        .filter_map(|l| {
            l.find('#')
                .map(|i| l[i..].split_whitespace().collect::<Vec<_>>().join(" "))
        })
        .collect()
}

#[test]
fn fmt_keeps_every_comment_of_a_scrambled_spec() {
    for (name, src) in specs() {
        // Flatten the layout: statements joined by `;` on one line, comments kept on theirs
        // (a comment runs to the end of its line).
        let scrambled: String = src
            .lines()
            .map(|l| {
                let t = l.trim();
                if t.contains('#') {
                    format!("{t}\n")
                } else if t.ends_with('{') || t.ends_with('}') || t.is_empty() {
                    format!("{t} ")
                } else {
                    format!("{t}; ")
                }
            })
            .collect();
        let out = match format_source(&scrambled) {
            Ok(f) => f,
            Err(d) => panic!("{name} scrambled:\n{}", d.render(&scrambled, &name, false)),
        };
        assert_eq!(
            comments(&out),
            comments(&src),
            "{name}: comments lost or reordered"
        );
        assert_eq!(
            format_source(&out).unwrap_or_default(),
            out,
            "{name}: not idempotent"
        );
        // Same meaning.
        assert_eq!(
            serde_json::to_value(checked(&name, &out)).ok(),
            serde_json::to_value(checked(&name, &src)).ok(),
            "{name}: formatting changed the meaning"
        );
    }
}
