//! The commands layer: one library call per command, taking a validated request and returning
//! the document that the CLI prints with `--json` and the Python package wraps, with failures
//! told as `report::Failure`, so the front ends cannot disagree. It sits above every stage and
//! `report`; nothing below imports it. Other commands still assemble their documents in
//! `sim::command`, `lower::gait_report` and the front ends; they move here one by one.

// Commands fail with `report::Failure`, the one failure the front ends tell, as `src/cli/` does;
// it is built once per command call, never on a hot path.
#![allow(clippy::result_large_err)]

pub mod solve_all;
