//! The slice a domain map is made on, whichever model the problem is on: the built-in SLIP's
//! ([`SlipSlice`]) or a declared hybrid model's ([`DeclaredSlice`]). One type, so the commands
//! layer plans either and the front ends run [`explore`](super::explore()) on what it planned
//! without a branch of their own.
//!
//! Owns nothing but the delegation: every question is the inner slice's, answered bit for bit.

use nalgebra::DVector;

use super::declared::DeclaredSlice;
use super::{Boundary, Quantity, Record, Sheeted, Slice, SlipSlice};
use crate::model::DomainError as ModelError;
use crate::solve::{Linearised, ParametrisedMap};

/// A domain map's slice: the SLIP's or a declared model's.
pub enum AnySlice {
    Slip(Box<SlipSlice>),
    Declared(Box<DeclaredSlice>),
}

/// Calls `$body` with `$s` bound to the inner slice.
macro_rules! inner {
    ($self:expr, $s:ident => $body:expr) => {
        match $self {
            AnySlice::Slip($s) => $body,
            AnySlice::Declared($s) => $body,
        }
    };
}

/// The map of the inner slice (the explorer reaches it through [`Slice::map`]).
impl ParametrisedMap for AnySlice {
    type Error = ModelError;
    fn unknowns(&self) -> usize {
        inner!(self, s => s.map().unknowns())
    }
    fn residual(&self, p: &DVector<f64>, u: &DVector<f64>) -> Result<DVector<f64>, ModelError> {
        inner!(self, s => s.map().residual(p, u))
    }
    fn linearise(&self, p: &DVector<f64>, u: &DVector<f64>) -> Result<Linearised, ModelError> {
        inner!(self, s => s.map().linearise(p, u))
    }
}

impl Slice for AnySlice {
    type Map = AnySlice;
    fn map(&self) -> &AnySlice {
        self
    }
    fn parameters(&self, value: [f64; 2]) -> DVector<f64> {
        inner!(self, s => s.parameters(value))
    }
    fn reference(&self) -> (DVector<f64>, DVector<f64>) {
        inner!(self, s => s.reference())
    }
    fn record(&self, value: [f64; 2], u: &DVector<f64>) -> Result<Record, (Boundary, String)> {
        inner!(self, s => s.record(value, u))
    }
    fn linearise_keeping(
        &self,
        p: &DVector<f64>,
        u: &DVector<f64>,
    ) -> Result<(Linearised, Vec<f64>), ModelError> {
        inner!(self, s => s.linearise_keeping(p, u))
    }
    fn residual_keeping(
        &self,
        p: &DVector<f64>,
        u: &DVector<f64>,
    ) -> Result<(DVector<f64>, Vec<f64>), ModelError> {
        inner!(self, s => s.residual_keeping(p, u))
    }
    fn record_kept(
        &self,
        value: [f64; 2],
        u: &DVector<f64>,
        kept: &[f64],
    ) -> Result<Record, (Boundary, String)> {
        inner!(self, s => s.record_kept(value, u, kept))
    }
    fn classify(&self, e: &ModelError) -> (Boundary, String) {
        inner!(self, s => s.classify(e))
    }
    fn periods(&self) -> Vec<Option<f64>> {
        inner!(self, s => s.periods())
    }
    fn quantities(&self, p: &DVector<f64>, u: &DVector<f64>) -> Vec<Quantity> {
        inner!(self, s => s.quantities(p, u))
    }
    fn search(
        &self,
        value: [f64; 2],
        known: &[DVector<f64>],
        starts: usize,
    ) -> (Vec<Sheeted>, u64) {
        inner!(self, s => s.search(value, known, starts))
    }
    fn sheet(&self, value: [f64; 2], u: &DVector<f64>) -> Option<usize> {
        inner!(self, s => s.sheet(value, u))
    }
}
