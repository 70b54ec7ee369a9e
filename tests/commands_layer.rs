//! The commands layer is the one place front ends meet the library: files are read and written
//! only there (through one writer), Python keeps no limits of its own, and the same failure
//! gets the same code, exit status and words from every command.

use crate::common;

use std::path::Path;

use common::slipc;
use serde_json::Value;

/// The Rust sources under `dir`, with their text.
fn sources(dir: &Path) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                let text = std::fs::read_to_string(&p).unwrap();
                out.push((p.display().to_string(), text));
            }
        }
    }
    out
}

/// A file's text without its `#[cfg(test)]` module (tests may use scratch files).
fn without_tests(text: &str) -> &str {
    text.find("#[cfg(test)]").map_or(text, |k| &text[..k])
}

#[test]
fn only_the_commands_layer_reads_and_writes_files() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let io = [
        "std::fs::",
        "File::open",
        "File::create",
        "tempfile::",
        "write_atomically(",
    ];
    let mut found = Vec::new();
    for dir in ["src", "python/src"] {
        for (path, text) in sources(&root.join(dir)) {
            if path.contains("/src/commands/") {
                continue;
            }
            for needle in io {
                if without_tests(&text).contains(needle) {
                    found.push(format!("{path}: {needle}"));
                }
            }
        }
    }
    assert!(
        found.is_empty(),
        "file IO outside src/commands/ (route it through commands::files):\n{}",
        found.join("\n")
    );
}

#[test]
fn python_keeps_no_limits_or_defaults_of_its_own() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut found = Vec::new();
    for (path, text) in sources(&root.join("python/src")) {
        for needle in [
            "const MAX_",
            "beyond the limit",
            "72.7",
            "10_001",
            "4_000_000",
        ] {
            if text.contains(needle) {
                found.push(format!("{path}: {needle}"));
            }
        }
    }
    assert!(
        found.is_empty(),
        "the commands layer owns these:\n{}",
        found.join("\n")
    );
}

fn error_of(args: &[&str]) -> (i32, Value) {
    let mut all = args.to_vec();
    all.push("--json");
    let (status, out, err) = slipc(&all);
    let doc: Value =
        serde_json::from_str(&out).unwrap_or_else(|e| panic!("{args:?}: {e}: {out}{err}"));
    (status, doc["error"].clone())
}

#[test]
fn an_output_that_cannot_be_written_fails_alike_in_every_command() {
    let d = "/nonexistent/slipc";
    let cases: Vec<Vec<String>> = vec![
        vec![
            "simulate",
            "specs/e1.slip",
            "--steps",
            "1",
            "--figure",
            &format!("{d}/run.png"),
        ],
        vec![
            "simulate",
            "specs/e1.slip",
            "--steps",
            "1",
            "--csv",
            &format!("{d}/run.csv"),
        ],
        vec![
            "domain",
            "specs/e1.slip",
            "--grid",
            "3x3",
            "--slice",
            "x=-0.01:0.01,y=-0.01:0.01",
            "--figure",
            &format!("{d}/d.svg"),
        ],
        vec![
            "domain",
            "specs/e1.slip",
            "--grid",
            "3x3",
            "--slice",
            "x=-0.01:0.01,y=-0.01:0.01",
            "--csv",
            &format!("{d}/d.csv"),
        ],
        vec![
            "reach",
            "specs/e1.slip",
            "--samples",
            "20",
            "--figure",
            &format!("{d}/r.png"),
        ],
        vec![
            "reach",
            "specs/e1.slip",
            "--samples",
            "20",
            "--csv",
            &format!("{d}/r.csv"),
        ],
        vec![
            "solve",
            "specs/e1.slip",
            "--perturb",
            "y=0.01",
            "--gains-csv",
            &format!("{d}/g.csv"),
        ],
        vec![
            "gait",
            "specs/e1.slip",
            "--sweep",
            "running.contact_speed=5m/s:5.1m/s:0.1m/s",
            "--csv",
            &format!("{d}/s.csv"),
        ],
    ]
    .into_iter()
    .map(|v| v.into_iter().map(String::from).collect())
    .collect();
    for args in &cases {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let (status, e) = error_of(&a);
        assert_eq!(status, 1, "{a:?}: {e}");
        assert_eq!(e["code"], "io", "{a:?}: {e}");
        let m = e["message"].as_str().unwrap_or_default();
        assert!(m.starts_with(&format!("cannot write {d}/")), "{a:?}: {m}");
    }
}

#[test]
fn a_figure_takes_its_format_from_its_extension_and_may_be_asked_twice() {
    let dir = tempfile::tempdir().unwrap();
    let (png, svg) = (dir.path().join("d.png"), dir.path().join("d.svg"));
    let (status, _, err) = slipc(&[
        "domain",
        "specs/e1.slip",
        "--grid",
        "3x3",
        "--slice",
        "x=-0.01:0.01,y=-0.01:0.01",
        "--figure",
        png.to_str().unwrap(),
        "--figure",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(status, 0, "{err}");
    assert_eq!(&std::fs::read(&png).unwrap()[..8], b"\x89PNG\r\n\x1a\n");
    let svg = std::fs::read_to_string(&svg).unwrap();
    assert!(
        svg.contains("<svg") && svg.contains("width=\"860\""),
        "{}",
        &svg[..200.min(svg.len())]
    );
    let bad = dir.path().join("d.jpg");
    let (status, e) = error_of(&["reach", "specs/e1.slip", "--figure", bad.to_str().unwrap()]);
    assert_eq!(status, 2);
    assert!(
        e["message"]
            .as_str()
            .unwrap()
            .contains("must end in .png, .svg or .pdf"),
        "{e}"
    );
    assert!(!bad.exists());
}
