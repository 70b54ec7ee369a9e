//! The stages' imports point one way (ARCHITECTURE.md): the checker produces the model's,
//! the gait stage's and the expression IR's types directly, so the stages after it never reach
//! back into `src/check/`, and `src/solve/` imports nothing of the crate above it.
//!
//! Owns these rules as a test over the source text (every `.rs` file under each stage, up to
//! its `#[cfg(test)]` module, where a unit test may still build a spec with the checker). It
//! must not read anything but `src/`.

use std::path::{Path, PathBuf};

/// Every `.rs` file under `dir`, sorted.
fn sources(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap_or_else(|e| panic!("{}: {e}", d.display())) {
            let p = e.expect("a directory entry").path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// The library part of a file: everything before its first `#[cfg(test)]`.
fn library_part(text: &str) -> &str {
    text.find("#[cfg(test)]").map_or(text, |i| &text[..i])
}

/// The lines of the stage `dir` (under `src/`) naming any of `forbidden`, as `path:line: text`.
fn offending(dir: &str, forbidden: &[&str]) -> Vec<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src").join(dir);
    let files = sources(&root);
    assert!(!files.is_empty(), "no sources under src/{dir}");
    let mut out = Vec::new();
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        for (i, line) in library_part(&text).lines().enumerate() {
            if forbidden.iter().any(|w| line.contains(w)) {
                out.push(format!("{}:{}: {}", f.display(), i + 1, line.trim()));
            }
        }
    }
    out
}

#[test]
fn the_stages_after_the_checker_import_nothing_from_it() {
    let mut all = Vec::new();
    for dir in ["sim", "domain", "model", "gait", "solve", "expr"] {
        all.extend(offending(dir, &["crate::check", "super::check"]));
    }
    assert!(
        all.is_empty(),
        "these lines reach back into src/check/ (the checker produces the model's types; move \
         the type or limit to the stage that owns the concept):\n{}",
        all.join("\n")
    );
}

#[test]
fn the_solver_imports_nothing_above_it() {
    let above = [
        "crate::check",
        "crate::model",
        "crate::gait",
        "crate::lower",
        "crate::deadbeat",
        "crate::sim",
        "crate::domain",
        "crate::expr",
        "crate::search",
        "crate::fit",
        "crate::reach",
        "crate::commands",
        "crate::cli",
        "crate::report",
    ];
    let found = offending("solve", &above);
    assert!(
        found.is_empty(),
        "src/solve/ knows nothing of the SLIP:\n{}",
        found.join("\n")
    );
}

#[test]
fn the_model_imports_no_later_stage() {
    let later = [
        "crate::check",
        "crate::expr",
        "crate::gait",
        "crate::lower",
        "crate::deadbeat",
        "crate::sim",
        "crate::domain",
        "crate::solve",
        "crate::cli",
        "crate::commands",
    ];
    let found = offending("model", &later);
    assert!(
        found.is_empty(),
        "src/model/ knows nothing of specs, gaits or solvers:\n{}",
        found.join("\n")
    );
}

/// The rule's own check: a file that does import the checker is found.
#[test]
fn an_import_of_the_checker_is_seen() {
    let text = "use crate::check::spec::Spring;\n#[cfg(test)]\nmod tests { use crate::check; }";
    let part = library_part(text);
    assert!(part.contains("crate::check"));
    assert!(!part.contains("mod tests"));
}
