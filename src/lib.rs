//! slipc
pub mod model;
