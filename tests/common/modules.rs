//! The check both crates' `tests/all.rs` run: with `autotests = false` a test file that is not
//! a module of the one binary would compile into nothing and its tests would never run. Shared
//! by path (`lsp/tests/all.rs` includes this file), since the two test binaries share no crate.

/// The `.rs` files of `dir` (other than `all.rs`) that `list`, the text of `all.rs`, does not
/// declare as modules (`mod NAME;` on a line of its own).
pub fn not_modules(dir: &std::path::Path, list: &str) -> Vec<String> {
    let mut missing = Vec::new();
    for entry in std::fs::read_dir(dir).expect("the tests directory is readable") {
        let path = entry.expect("a directory entry").path();
        let Some(stem) = path.file_stem().and_then(|s| s.to_str()) else {
            continue;
        };
        if path.extension().is_some_and(|e| e == "rs")
            && stem != "all"
            && !list.contains(&format!("\nmod {stem};\n"))
        {
            missing.push(stem.to_string());
        }
    }
    missing.sort();
    missing
}
