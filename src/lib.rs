//! slipc turns a short declarative `.slip` file into a deadbeat control problem for the
//! spatial spring-loaded inverted pendulum (SLIP) and solves it.
//!
//! ```text
//!  .slip text ──parse──▶ AST ──check──▶ resolved spec ──lower──▶ target map f ──solve──▶ control law
//! ```
//!
//! Modules, in the order data flows through them:
//! - [`syntax`]: the pest grammar (`grammar/slip.pest`) → AST with spans; the formatter.
//! - [`diag`]: diagnostics with stable codes, rendered with ariadne or as JSON.
//! - [`check`]: name resolution, units, physics sanity → the resolved [`check::Spec`];
//!   condition 1 is counted here.
//! - [`expr`]: the expression IR of spring laws, criteria and synergies, evaluated over any
//!   scalar.
//! - [`model`]: the SLIP of paper §2.1 and its apex return map `r_N` with exact Jacobians,
//!   generic over the scalar.
//! - [`gait`]: reference gaits solved by Newton with dual Jacobians.
//! - [`lower`]: a checked problem → its target map `F(x_0, U)` with Jacobians and scaling.
//! - [`solve`]: the generic Newton and continuation solver (knows nothing of the SLIP).
//! - [`deadbeat`]: the implicit function theorem's conditions, the least horizon and the
//!   control law at a perturbed apex.
//! - [`sim`]: closed-loop runs under the first-step or schedule policy, robustness studies
//!   under repeated random perturbations, trajectory figures (Figs. 5, 8, 9).
//! - [`domain`]: domain maps of control laws on a 2-D slice (§3.4, Figs. 7, 9): exploration
//!   by continuation, boundary classes, checkpoints and shards.
//! - [`search`]: the synergy search over a problem's `family` of candidates (Appendix C
//!   properties, domains, ranking, shards).
//! - [`fit`]: parameters of synergies and criteria fitted to observed maneuvers
//!   (Levenberg–Marquardt, identifiability, model comparison, synthetic data).
//! - [`reach`]: the one-step reachable set of an apex sampled over every control
//!   (Appendix A).
//! - [`plot`]: figure styling, the embedded font, the one renderer of PNG and SVG bytes.
//! - [`report`]: the failure contract (one error object for every command) and the JSON
//!   envelope.
//! - [`commands`]: one call per command (a validated request in, the document and file bytes
//!   out), shared by the CLI and the Python package; the only module that reads and writes
//!   files.
//! - [`cli`]: the command line (thin: clap, text rendering and progress over [`commands`]).

// Negated comparisons (`!(x > 0.0)`) are how this crate rejects NaN along with the values
// out of range; rewriting them as `x <= 0.0` would let NaN through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod check;
pub mod cli;
pub mod commands;
pub mod deadbeat;
pub mod diag;
pub mod domain;
pub mod expr;
pub mod fit;
pub mod gait;
pub mod hybrid;
pub mod lower;
pub mod model;
pub mod plot;
pub mod reach;
pub mod report;
pub mod search;
pub mod sim;
pub mod solve;
pub mod syntax;
