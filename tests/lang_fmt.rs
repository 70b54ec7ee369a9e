//! `slipc fmt` as the CLI calls it: exit codes, `--check`, in-place atomic rewrite, reports.
//!
//! Owns the file-level behaviour of `run_fmt`; layout rules are tested in the formatter and
//! on the spec library.

use slipc::commands::fmt::run_fmt;
use std::path::PathBuf;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("slipc-lang-fmt-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::create_dir_all(&dir);
    dir
}

const UGLY: &str = "# keep me\nmodel m{mass=1 kg;leg=1 m # and me\ngravity=1 m/s^2}\n";
const PRETTY: &str =
    "# keep me\nmodel m {\n    mass = 1 kg\n    leg = 1 m  # and me\n    gravity = 1 m/s^2\n}\n";

fn run(paths: &[PathBuf], check: bool) -> (i32, String, String) {
    let (mut out, mut err) = (Vec::new(), Vec::new());
    let code = run_fmt(paths, check, &mut out, &mut err);
    (
        code,
        String::from_utf8_lossy(&out).into_owned(),
        String::from_utf8_lossy(&err).into_owned(),
    )
}

#[test]
fn check_reports_and_formats_in_place() {
    let dir = scratch("inplace");
    let a = dir.join("a.slip");
    let b = dir.join("b.slip");
    let _ = std::fs::write(&a, UGLY);
    let _ = std::fs::write(&b, PRETTY);
    let (code, out, _) = run(&[a.clone(), b.clone()], true);
    assert_eq!(code, 1);
    assert!(out.contains("a.slip") && !out.contains("b.slip"), "{out}");
    assert_eq!(
        std::fs::read_to_string(&a).ok().as_deref(),
        Some(UGLY),
        "--check must not write"
    );
    let (code, _, _) = run(&[a.clone(), b.clone()], false);
    assert_eq!(code, 0);
    assert_eq!(std::fs::read_to_string(&a).ok().as_deref(), Some(PRETTY));
    let (code, out, _) = run(&[a, b], true);
    assert_eq!((code, out.as_str()), (0, ""));
    // No temporary file is left behind.
    let left: Vec<_> = std::fs::read_dir(&dir)
        .map(|d| d.count())
        .into_iter()
        .collect();
    assert_eq!(left, [2]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn broken_or_missing_files_exit_2() {
    let dir = scratch("broken");
    let bad = dir.join("bad.slip");
    let _ = std::fs::write(&bad, "model m {\n    mass = = 1\n}\n");
    let (code, _, err) = run(std::slice::from_ref(&bad), false);
    assert_eq!(code, 2);
    assert!(err.contains("E0101") && !err.contains('\u{1b}'), "{err}");
    assert_eq!(
        std::fs::read_to_string(&bad).ok().as_deref(),
        Some("model m {\n    mass = = 1\n}\n")
    );
    let (code, _, err) = run(&[dir.join("missing.slip")], true);
    assert_eq!(code, 2);
    assert!(err.contains("cannot read"), "{err}");
    let bin = dir.join("bin.slip");
    let _ = std::fs::write(&bin, [0xff, 0xfe, 0x00]);
    assert_eq!(run(&[bin], false).0, 2);
    let _ = std::fs::remove_dir_all(&dir);
}
