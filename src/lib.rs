//! slipc
pub mod check;
pub mod diag;
pub mod expr;
pub mod model;
pub mod syntax;
