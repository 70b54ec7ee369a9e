//! libFuzzer target: any bytes through parse, check, render and fmt must neither panic nor
//! overflow the stack, and fmt must be idempotent and keep the meaning.
#![no_main]

use libfuzzer_sys::fuzz_target;
use slipc::check::check_source;
use slipc::syntax::{format_source, source_from_bytes};

fuzz_target!(|bytes: &[u8]| {
    let Ok(src) = source_from_bytes(bytes) else { return };
    let checked = check_source(src);
    if let Err(d) = &checked {
        let _ = d.render(src, "fuzz.slip", false);
        let _ = d.json_error(src);
    }
    if let Ok(once) = format_source(src) {
        assert_eq!(format_source(&once).ok().as_deref(), Some(once.as_str()));
        assert_eq!(
            check_source(&once).map(|s| meaning(&s)).ok(),
            checked.map(|s| meaning(&s)).ok()
        );
    }
});

/// The resolved spec as text, to compare meanings.
fn meaning(s: &slipc::check::Spec) -> String {
    format!("{s:?}")
}
