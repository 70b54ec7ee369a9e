//! The paper's questions asked of a lowered target map: does a deadbeat control law exist
//! (the implicit function theorem's three conditions, §2.3; the least horizon from linear
//! controllability, §2.4) and what is it for a given perturbation (§2.5).
//!
//! Owns the interpretation: margins of the reference point, rank decisions and the blame for
//! a rank failure, and the continuation from the reference to a perturbed apex with its
//! independent re-check. It must not render (the CLI does) nor evaluate the SLIP except
//! through the target map and the model's records.

pub mod blocks;
pub mod conditions;
pub mod declared;
pub mod gains;
pub mod law;
pub mod time_based;

pub use conditions::{CheckReport, ConditionReport, Margin, check};
pub use law::{Perturbation, Solution, SolveFailure, solve};
