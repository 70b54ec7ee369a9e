//! slipc turns a short declarative `.slip` file into a deadbeat control problem for the
//! spatial spring-loaded inverted pendulum (SLIP) and solves it.
//!
//! ```text
//!  .slip text ──parse──▶ AST ──check──▶ resolved spec ──lower──▶ target map f ──solve──▶ control law
//! ```
//!
//! Modules, in the order data flows through them:
//! - [`model`]: the SLIP of paper §2.1 and its apex return map `r_N` with exact Jacobians,
//!   generic over the scalar.
//! - [`cli`]: the command line (thin: it renders what the library computes).

// Negated comparisons (`!(x > 0.0)`) are how this crate rejects NaN along with the values
// out of range; rewriting them as `x <= 0.0` would let NaN through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod cli;
pub mod gait;
pub mod model;
pub mod solve;
