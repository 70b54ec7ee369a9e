//! Every integration test of this crate in one binary, each file of this directory a module.
//!
//! One binary links the library once and compiles the generic code the tests instantiate once;
//! 57 binaries did each anew (about five seconds of release build apiece), and cargo runs
//! binaries one after another, so a binary of one long test left the second core idle. Run one
//! file's tests with `cargo test --release --test all <file>::` (e.g. `hostile::`).
//! Snapshots are named `all__<file>__<name>.snap` (insta prefixes the module path).

mod accuracy;
mod actuation;
mod baseline_scipy;
mod check_symbols;
mod cli_commands;
mod cli_lsp;
mod cli_map;
mod cli_set;
mod cli_units;
mod commands_layer;
mod common;
mod compile_targets;
mod conditioning;
mod criteria_distance;
mod declared_domain;
mod declared_problems;
mod docs_claims;
mod domain_boundaries;
mod domain_e1;
mod domain_sheets;
mod domain_synthetic;
mod figure_options;
mod fit;
mod fit_declared;
mod fitting_doc;
mod gains;
mod gait;
mod gait_sweep;
mod hostile;
mod hybrid_damped;
mod hybrid_models;
mod hybrid_slip3d;
mod hybrid_walker;
mod hybrid_wheel;
mod json_schema;
mod lang_expr;
mod lang_fmt;
mod lang_fuzz;
mod lang_loops;
mod lang_malformed;
mod lang_specs;
mod layering;
mod model_return_map;
mod paper_claims;
mod pipeline_fuzz;
mod reach;
mod rough_edges;
mod sim_cli;
mod sim_policies;
mod sim_robust;
mod sim_trajectory;
mod solve_all;
mod solve_generic;
mod synergies_doc;
mod synergy_search;
mod synergy_search_declared;
mod terrain;
mod terrain_declared;
mod time_based;
mod tutorial;

/// With `autotests = false` a file not named above would compile into nothing and its tests
/// would never run: every `.rs` file of this directory must be a module here.
#[test]
fn every_test_file_is_a_module_of_this_binary() {
    let here = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests");
    let missing = common::modules::not_modules(&here, include_str!("all.rs"));
    assert!(
        missing.is_empty(),
        "tests/*.rs files that are not modules of tests/all.rs: {missing:?}"
    );
}
