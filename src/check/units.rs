//! Units and dimensions: the unit atoms a spec may write, their SI scale, and dimensions as
//! exponents of (mass, length, time).
//!
//! Owns the unit table and dimension arithmetic. It must not know about expressions or
//! fields; `check::lower` applies these rules to the tree.

use serde::Serialize;
use std::fmt;

/// Exponents of mass, length and time: `[1, 1, -2]` is a force.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub struct Dim(pub [i8; 3]);

impl Dim {
    pub const NONE: Dim = Dim([0, 0, 0]);
    pub const MASS: Dim = Dim([1, 0, 0]);
    pub const LENGTH: Dim = Dim([0, 1, 0]);
    pub const TIME: Dim = Dim([0, 0, 1]);
    pub const SPEED: Dim = Dim([0, 1, -1]);
    pub const ACCELERATION: Dim = Dim([0, 1, -2]);
    pub const FORCE: Dim = Dim([1, 1, -2]);
    /// Stiffness N/m, the dimension of the modulation parameter `k` (and `kc`, `kd`).
    pub const STIFFNESS: Dim = Dim([1, 0, -2]);

    pub fn times(self, o: Dim) -> Option<Dim> {
        self.zip(o, |a, b| a.checked_add(b))
    }

    pub fn per(self, o: Dim) -> Option<Dim> {
        self.zip(o, |a, b| a.checked_sub(b))
    }

    fn zip(self, o: Dim, f: impl Fn(i8, i8) -> Option<i8>) -> Option<Dim> {
        Some(Dim([
            f(self.0[0], o.0[0])?,
            f(self.0[1], o.0[1])?,
            f(self.0[2], o.0[2])?,
        ]))
    }

    /// `self ^ p`, if every exponent stays whole (and small).
    pub fn pow(self, p: f64) -> Option<Dim> {
        let mut out = [0i8; 3];
        for (o, e) in out.iter_mut().zip(self.0) {
            let v = f64::from(e) * p;
            if v.fract() != 0.0 || v.abs() > 100.0 {
                return None;
            }
            // Whole and within ±100: the cast is exact.
            *o = v as i8;
        }
        Some(Dim(out))
    }

    pub fn is_none(self) -> bool {
        self == Dim::NONE
    }
}

impl fmt::Display for Dim {
    /// Readable: "a length (m)", "a stiffness (N/m)", or the exponents in SI base units.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let named = match *self {
            Dim::NONE => Some("dimensionless (a plain number or rad)"),
            Dim::MASS => Some("a mass (kg)"),
            Dim::LENGTH => Some("a length (m)"),
            Dim::TIME => Some("a time (s)"),
            Dim::SPEED => Some("a speed (m/s)"),
            Dim::ACCELERATION => Some("an acceleration (m/s^2)"),
            Dim::FORCE => Some("a force (N)"),
            Dim::STIFFNESS => Some("a stiffness (N/m)"),
            _ => None,
        };
        if let Some(n) = named {
            return f.write_str(n);
        }
        let mut parts = Vec::new();
        for (e, u) in self.0.iter().zip(["kg", "m", "s"]) {
            match e {
                0 => {}
                1 => parts.push(u.to_string()),
                e => parts.push(format!("{u}^{e}")),
            }
        }
        write!(f, "a quantity in {}", parts.join(" "))
    }
}

/// The unit atoms: spelling, SI scale, dimension. The grammar lists the same spellings.
pub const UNITS: &[(&str, f64, Dim)] = &[
    ("kg", 1.0, Dim::MASS),
    ("m", 1.0, Dim::LENGTH),
    ("cm", 0.01, Dim::LENGTH),
    ("mm", 0.001, Dim::LENGTH),
    ("km", 1000.0, Dim::LENGTH),
    ("s", 1.0, Dim::TIME),
    ("ms", 0.001, Dim::TIME),
    ("N", 1.0, Dim::FORCE),
    ("kN", 1000.0, Dim::FORCE),
    ("rad", 1.0, Dim::NONE),
    ("deg", std::f64::consts::PI / 180.0, Dim::NONE),
];

/// Scale to SI and dimension of a unit written as `(atom, power)` factors.
pub fn unit_value(factors: &[(String, i32)]) -> Option<(f64, Dim)> {
    let mut scale = 1.0;
    let mut dim = Dim::NONE;
    for (atom, p) in factors {
        let (_, s, d) = UNITS.iter().find(|(a, _, _)| a == atom)?;
        scale *= s.powi(*p);
        dim = dim.times(d.pow(f64::from(*p))?)?;
    }
    Some((scale, dim))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compound_units() {
        let f = |v: &[(&str, i32)]| {
            unit_value(
                &v.iter()
                    .map(|(a, p)| (a.to_string(), *p))
                    .collect::<Vec<_>>(),
            )
        };
        assert_eq!(f(&[("m", 1), ("s", -2)]), Some((1.0, Dim::ACCELERATION)));
        assert_eq!(f(&[("kN", 1), ("m", -1)]), Some((1000.0, Dim::STIFFNESS)));
        assert_eq!(Dim::STIFFNESS.to_string(), "a stiffness (N/m)");
        assert_eq!(Dim([0, 2, 0]).to_string(), "a quantity in m^2");
    }
}
