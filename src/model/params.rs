//! Physical parameters of the SLIP (paper §2.1): body mass, leg rest length, gravity.
//!
//! Owns validation: a `Params` value exists only if every number is finite and positive, so
//! the integrator never has to re-check them. It must not know about controls or gaits.

use serde::Serialize;
use thiserror::Error;

/// A number that cannot describe a physical SLIP (non-finite or out of range).
#[derive(Debug, Clone, PartialEq, Error, Serialize)]
#[error("invalid {name} = {value}: expected {expected}")]
pub struct InvalidParameter {
    /// Which quantity, as the user would name it (`mass`, `kc`, `apex z`, ...).
    pub name: &'static str,
    /// The offending value.
    pub value: f64,
    /// What would have been accepted.
    pub expected: &'static str,
}

/// Check that `value` is finite and strictly positive.
pub fn positive(name: &'static str, value: f64) -> Result<f64, InvalidParameter> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(InvalidParameter {
            name,
            value,
            expected: "a finite number > 0",
        })
    }
}

/// Check that `value` is finite.
pub fn finite(name: &'static str, value: f64) -> Result<f64, InvalidParameter> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(InvalidParameter {
            name,
            value,
            expected: "a finite number",
        })
    }
}

/// Mass `m` (kg), leg rest length `l` (m) and gravity `g` (m/s²), all finite and positive.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Params {
    mass: f64,
    leg: f64,
    gravity: f64,
}

impl Params {
    /// The sprinter of §3.4: 72.7 kg, 0.97 m, 9.81 m/s².
    pub const SPRINTER: Params = Params {
        mass: 72.7,
        leg: 0.97,
        gravity: 9.81,
    };

    /// Validated parameters.
    pub fn new(mass: f64, leg: f64, gravity: f64) -> Result<Self, InvalidParameter> {
        Ok(Params {
            mass: positive("mass", mass)?,
            leg: positive("leg", leg)?,
            gravity: positive("gravity", gravity)?,
        })
    }

    pub fn mass(&self) -> f64 {
        self.mass
    }
    pub fn leg(&self) -> f64 {
        self.leg
    }
    pub fn gravity(&self) -> f64 {
        self.gravity
    }
}

impl Default for Params {
    fn default() -> Self {
        Params::SPRINTER
    }
}
