//! Every integration test of this crate in one binary, each file of this directory a module.
//!
//! One binary links the library once and compiles the generic code the tests instantiate once;
//! nine binaries did each anew (up to 25 seconds of release build apiece), and cargo runs
//! binaries one after another, so a binary of one long test left the second core idle. Run one
//! file's tests with `cargo test --release --test all <file>::` (e.g. `hostile::`).
//! Snapshots are named `all__<file>__<name>.snap` (insta prefixes the module path).

mod common;
mod declared;
mod editors;
mod exchange;
mod frames;
mod fuzz;
#[path = "../../tests/common/modules.rs"]
mod modules;
mod names;
mod snapshots;
mod stdio;
mod textmate;

/// With `autotests = false` a file not named above would compile into nothing and its tests
/// would never run: every `.rs` file of this directory must be a module here.
#[test]
fn every_test_file_is_a_module_of_this_binary() {
    let here = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests");
    let missing = modules::not_modules(&here, include_str!("all.rs"));
    assert!(
        missing.is_empty(),
        "tests/*.rs files that are not modules of tests/all.rs: {missing:?}"
    );
}
