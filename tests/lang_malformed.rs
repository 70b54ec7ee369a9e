//! Malformed specs under `tests/malformed/`: each yields diagnostics (or, for well-formed
//! problems with the wrong number of synergies, a failed condition 1), rendered without
//! colour exactly as a user sees them, plus the JSON form, and snapshotted.
//!
//! Owns the contract that every error says where, what and how to fix it. It must not test
//! the model or the solver.

use slipc::check::check_source;
use slipc::syntax::source_from_bytes;
use std::path::PathBuf;

/// What `slipc check` would print for this file, before any model work.
fn report(name: &str, bytes: &[u8]) -> String {
    let file = format!("{name}.slip");
    let src = match source_from_bytes(bytes) {
        Ok(s) => s,
        Err(d) => return d.render("", &file, false),
    };
    match check_source(src) {
        Err(d) => {
            let json = serde_json::to_string_pretty(&d.to_json(src)).unwrap_or_default();
            format!("{}\n--- json\n{json}\n", d.render(src, &file, false))
        }
        Ok(spec) => spec
            .problems
            .iter()
            .filter(|p| !p.condition_1.holds)
            .map(|p| format!("problem {}: {}\n", p.name, p.condition_1.message))
            .collect(),
    }
}

#[test]
fn every_malformed_spec_is_reported() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/malformed");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|rd| rd.filter_map(Result::ok).map(|e| e.path()).collect())
        .unwrap_or_default();
    files.retain(|p| p.extension().is_some_and(|x| x == "slip"));
    files.sort();
    assert!(files.len() >= 30, "only {} malformed specs", files.len());
    for path in files {
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let bytes = std::fs::read(&path).unwrap_or_default();
        let out = report(&name, &bytes);
        assert!(
            !out.is_empty(),
            "{name}: no diagnostic and no failed condition"
        );
        assert!(!out.contains('\u{1b}'), "{name}: colour in a snapshot");
        insta::assert_snapshot!(format!("malformed_{name}"), out);
    }
}

#[test]
fn errors_carry_code_line_and_column() {
    let src = "model m {\n    mass = 0.97 m\n    leg = 1 m\n    gravity = 1 m/s^2\n}\n";
    let d = check_source(src)
        .err()
        .map(|d| d.to_json(src))
        .unwrap_or_default();
    assert_eq!(d.len(), 1);
    assert_eq!((d[0].code, d[0].line, d[0].column), ("E0301", 2, 12));
}

#[test]
fn several_broken_items_are_all_reported() {
    let src = "model a {\n    mass = = 1 kg\n}\n\ngait b = fit a {\n    contact_time = (0.1 s\n}\n\nproblem c {\n    horizon = 2 +\n}\n";
    let n = check_source(src)
        .err()
        .map(|d| d.0.len())
        .unwrap_or_default();
    assert_eq!(n, 3);
}

#[test]
fn every_code_is_documented() {
    let doc =
        std::fs::read_to_string(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("docs/language.md"))
            .unwrap_or_default();
    for code in slipc::diag::Code::ALL {
        assert!(
            doc.contains(code.as_str()),
            "{} is not in docs/language.md",
            code.as_str()
        );
        assert!(!code.explain().trim().is_empty());
    }
}
