//! The spatial SLIP of paper §2.1: parameters, spring laws, flight, stance, events and the
//! apex return map `r_1` with its composition `r_N` (eqs. 7, 10, 11).
//!
//! Everything here is generic over the scalar (`f64` for values, num-dual numbers for exact
//! derivatives) and pure: no IO, no knowledge of specs, problems or solvers. Data flows
//! `state` → `step` (descent, `stance`, ascent) → `map` (composition and Jacobians).

pub mod actuation;
pub mod error;
pub mod map;
mod nystrom;
pub mod params;
mod pass;
pub mod spring;
pub mod stance;
pub mod state;
pub mod step;
pub mod tableau;

pub use actuation::{Actuation, ActuationError, Switch};
pub use error::{DeclaredExit, DomainError, Event, Leave};
pub use map::{ReturnJacobian, Slip, StepJacobian};
pub use params::{InvalidParameter, Params};
pub use spring::{Air, BuiltinLaw, Linear, SpringLaw};
pub use stance::Accuracy;
pub use state::{Apex, Chart, Control, Controls, Leg};
pub use step::{BodyState, Step, StepRecord};
