//! No input makes the front end panic or overflow the stack: random bytes, random mutations
//! of the specs, deep nesting and very long lines all end in `Ok` or in diagnostics. Where a
//! mutant still parses, `fmt` must be idempotent on it.
//!
//! Owns robustness only. Bounded for CI (256 cases per property by default); set
//! `SLIPC_FUZZ_CASES` for a longer run, e.g. `SLIPC_FUZZ_CASES=100000 cargo test --release
//! --test all lang_fuzz::`.

use proptest::prelude::*;
use slipc::check::check_source;
use slipc::syntax::{format_source, source_from_bytes};
use std::path::PathBuf;

fn cases() -> u32 {
    std::env::var("SLIPC_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(256)
}

fn specs() -> Vec<String> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("specs");
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| rd.filter_map(Result::ok).map(|e| e.path()).collect())
        .unwrap_or_default();
    paths.sort();
    paths
        .iter()
        .filter_map(|p| std::fs::read_to_string(p).ok())
        .collect()
}

/// Everything a user-facing entry point does with a text.
fn exercise(src: &str) {
    let checked = check_source(src);
    if let Err(d) = &checked {
        let _ = d.render(src, "fuzz.slip", false);
        let _ = d.to_json(src);
    }
    if let Ok(once) = format_source(src) {
        let twice = format_source(&once);
        assert_eq!(
            twice.as_deref().ok(),
            Some(once.as_str()),
            "fmt not idempotent on:\n{src}"
        );
        // Formatting must not change the meaning either.
        assert_eq!(
            check_source(&once)
                .map(|s| serde_json::to_value(s).ok())
                .ok(),
            checked.map(|s| serde_json::to_value(s).ok()).ok(),
            "fmt changed the meaning of:\n{src}"
        );
    }
}

/// Characters that matter to the grammar, to make mutants interesting.
const ALPHABET: &[u8] = b"{}()[]=*^-+/#;:,.\n \t0123456789eExyzkrmsNdgtheta_phikckd";

#[derive(Debug, Clone)]
enum Mutation {
    Delete(usize, usize),
    Insert(usize, Vec<u8>),
    Duplicate(usize, usize),
    Swap(usize, usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), 1..12usize).prop_map(|(a, n)| Mutation::Delete(a, n)),
        (
            any::<usize>(),
            proptest::collection::vec(proptest::sample::select(ALPHABET), 1..6)
        )
            .prop_map(|(a, s)| Mutation::Insert(a, s)),
        (any::<usize>(), 1..40usize).prop_map(|(a, n)| Mutation::Duplicate(a, n)),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::Swap(a, b)),
    ]
}

fn apply(mut bytes: Vec<u8>, m: &Mutation) -> Vec<u8> {
    let len = bytes.len().max(1);
    match m {
        Mutation::Delete(a, n) => {
            let a = a % len;
            let b = (a + n).min(bytes.len());
            if a < b {
                bytes.drain(a..b);
            }
        }
        Mutation::Insert(a, s) => {
            let a = a % (bytes.len() + 1);
            bytes.splice(a..a, s.iter().copied());
        }
        Mutation::Duplicate(a, n) => {
            let a = a % len;
            let b = (a + n).min(bytes.len());
            if a < b {
                let piece: Vec<u8> = bytes[a..b].to_vec();
                bytes.splice(b..b, piece);
            }
        }
        Mutation::Swap(a, b) => {
            if !bytes.is_empty() {
                let (a, b) = (a % bytes.len(), b % bytes.len());
                bytes.swap(a, b);
            }
        }
    }
    bytes
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        if let Ok(src) = source_from_bytes(&bytes) {
            exercise(src);
        }
    }

    #[test]
    fn random_text_never_panics(src in proptest::collection::vec(proptest::sample::select(ALPHABET), 0..300)) {
        if let Ok(src) = std::str::from_utf8(&src) {
            exercise(src);
        }
    }

    #[test]
    fn mutated_specs_never_panic(which in any::<usize>(), ms in proptest::collection::vec(mutation(), 1..5)) {
        let all = specs();
        prop_assume!(!all.is_empty());
        let mut bytes = all[which % all.len()].clone().into_bytes();
        for m in &ms {
            bytes = apply(bytes, m);
        }
        if let Ok(src) = source_from_bytes(&bytes) {
            exercise(src);
        }
    }
}

/// Run on a thread with a small stack, as test threads and embedders may have.
fn on_small_stack(src: String) {
    let t = std::thread::Builder::new()
        .stack_size(512 * 1024)
        .spawn(move || exercise(&src));
    assert!(
        t.map(|h| h.join().is_ok()).unwrap_or(false),
        "panicked or overflowed"
    );
}

#[test]
fn deep_nesting_is_a_diagnostic() {
    for (open, close) in [("(", ")"), ("sqrt(", ")"), ("theta[", "]")] {
        let src = format!("let a = {}1{}\n", open.repeat(10_000), close.repeat(10_000));
        on_small_stack(src.clone());
        let d = check_source(&src).err().map(|d| d.0).unwrap_or_default();
        assert_eq!(d.first().map(|d| d.code.as_str()), Some("E0102"));
    }
    for op in ["-", "- ", "2^", "1+", "1*"] {
        let src = format!("let a = {}1\n", op.repeat(10_000));
        on_small_stack(src.clone());
        assert!(check_source(&src).is_err(), "{op}");
    }
    on_small_stack(format!("model m {{{}", "{".repeat(10_000)));
    on_small_stack("}".repeat(10_000));
}

#[test]
fn very_long_lines_are_handled() {
    let spec = specs().into_iter().next().unwrap_or_default();
    let long_comment = format!("# {}\n{spec}", "x".repeat(1_000_000));
    on_small_stack(long_comment.clone());
    assert!(check_source(&long_comment).is_ok());
    assert!(format_source(&long_comment).is_ok_and(|f| f.contains(&"x".repeat(1_000_000))));
    on_small_stack(format!("let {} = 1\n", "a".repeat(100_000)));
    on_small_stack(spec.replace('\n', " "));
    on_small_stack(format!("let a = 1{}\n", " + 1".repeat(100_000)));
}

#[test]
fn crlf_line_endings_mean_the_same() {
    for src in specs() {
        let crlf = src.replace('\n', "\r\n");
        let a = check_source(&src)
            .map(|s| serde_json::to_value(s).ok())
            .ok();
        let b = check_source(&crlf)
            .map(|s| serde_json::to_value(s).ok())
            .ok();
        assert_eq!(a, b);
        assert_eq!(format_source(&crlf).ok().as_deref(), Some(src.as_str()));
    }
}
