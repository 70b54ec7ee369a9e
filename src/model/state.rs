//! Apex states and per-step controls (paper §2.1): `x = (x, xd, y, yd, z)` with `zd = 0`,
//! `u = (theta, phi, kc, kd)`.
//!
//! Owns the component order, which every Jacobian and every JSON document follows. Generic
//! over the scalar; it must not know how a step is integrated.

use num_dual::DualNum;
use serde::{Deserialize, Serialize};

/// An apex state: position and horizontal velocity of the body at `zd = 0`, and its height.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Apex<D> {
    pub x: D,
    pub xd: D,
    pub y: D,
    pub yd: D,
    pub z: D,
}

/// The controls of one step: touchdown elevation `theta` (from the downward vertical) and
/// azimuth `phi` (from +x) [rad], compression and decompression modulation `kc`, `kd`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Controls<D> {
    pub theta: D,
    pub phi: D,
    pub kc: D,
    pub kd: D,
}

impl<D: Copy> Apex<D> {
    /// Component names in Jacobian order.
    pub const NAMES: [&'static str; 5] = ["x", "xd", "y", "yd", "z"];

    pub fn from_array(a: [D; 5]) -> Self {
        Apex {
            x: a[0],
            xd: a[1],
            y: a[2],
            yd: a[3],
            z: a[4],
        }
    }

    pub fn to_array(&self) -> [D; 5] {
        [self.x, self.xd, self.y, self.yd, self.z]
    }

    pub fn map<E>(&self, f: impl Fn(D) -> E) -> Apex<E> {
        Apex {
            x: f(self.x),
            xd: f(self.xd),
            y: f(self.y),
            yd: f(self.yd),
            z: f(self.z),
        }
    }
}

impl<D: Copy> Controls<D> {
    /// Component names in Jacobian order.
    pub const NAMES: [&'static str; 4] = ["theta", "phi", "kc", "kd"];

    pub fn from_array(a: [D; 4]) -> Self {
        Controls {
            theta: a[0],
            phi: a[1],
            kc: a[2],
            kd: a[3],
        }
    }

    pub fn to_array(&self) -> [D; 4] {
        [self.theta, self.phi, self.kc, self.kd]
    }

    pub fn map<E>(&self, f: impl Fn(D) -> E) -> Controls<E> {
        Controls {
            theta: f(self.theta),
            phi: f(self.phi),
            kc: f(self.kc),
            kd: f(self.kd),
        }
    }
}

impl<D: DualNum<Primitive = f64> + Copy> Apex<D> {
    /// The real part (values without derivatives).
    pub fn re(&self) -> Apex<f64> {
        self.map(|v| v.re())
    }
}

impl<D: DualNum<Primitive = f64> + Copy> Controls<D> {
    /// The real part (values without derivatives).
    pub fn re(&self) -> Controls<f64> {
        self.map(|v| v.re())
    }
}

impl Apex<f64> {
    /// Mechanical energy per unit mass at apex, `g z + (xd² + yd²) / 2`.
    pub fn specific_energy(&self, gravity: f64) -> f64 {
        gravity * self.z + 0.5 * (self.xd * self.xd + self.yd * self.yd)
    }

    /// Euclidean distance in the five apex components (m and m/s mixed, as in Fig. 7).
    pub fn distance(&self, other: &Apex<f64>) -> f64 {
        self.to_array()
            .iter()
            .zip(other.to_array())
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt()
    }
}
