//! The commands layer: one library call per command, taking a validated request and returning
//! the document that the CLI prints with `--json` and the Python package wraps, the bytes of
//! any file it asks for (written by the one writer, [`files`]), and failures told as
//! `report::Failure`, so the front ends cannot disagree. It sits above every stage and
//! `report`; nothing below imports it.
//!
//! Shared by every command: reading and checking a spec with its `--set` overrides
//! ([`spec`]), the request limits ([`limits`]), values as front ends hand them, numbers or
//! text with units ([`values`]), and the files ([`files`], [`signals`]). This is where the
//! library does IO: specs and data files read, outputs written; the stages below do none.

// Commands fail with `report::Failure`, the one failure the front ends tell, as `src/cli/` does;
// it is built once per command call, never on a hot path.
#![allow(clippy::result_large_err)]

pub mod check;
pub mod compile;
pub mod declared;
pub mod domain;
pub mod files;
pub mod fit;
pub mod fmt;
pub mod gains;
pub mod gait;
pub mod limits;
pub mod model;
pub mod reach;
pub mod signals;
pub mod simulate;
pub mod solve;
pub mod solve_all;
pub mod spec;
pub mod synergies;
pub mod timelaw;
pub mod values;
