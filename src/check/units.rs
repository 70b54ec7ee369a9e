//! Units and dimensions: the unit atoms a spec may write, their SI scale, and dimensions as
//! exponents of (mass, length, time).
//!
//! Owns the unit table and dimension arithmetic. It must not know about expressions or
//! fields; `check::resolve` applies these rules to the tree.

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

/// Why a command-line value could not be read as a quantity.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QuantityError {
    /// Not a number with a unit; `column` is 1-based in the text.
    #[error("`{text}`: {message} (column {column}); {hint}")]
    Syntax {
        text: String,
        column: usize,
        message: String,
        hint: String,
    },
    #[error("`{text}` is {found}, but {expected} is expected")]
    Dimension {
        text: String,
        found: Dim,
        expected: Dim,
    },
    #[error("`{text}` is not finite in SI units")]
    NotFinite { text: String },
    #[error(
        "`{text}` is too small to represent: it would be read as {read:e} (the smallest normal number is about 2.2e-308)"
    )]
    Underflow { text: String, read: f64 },
}

/// Whether the number at the start of `text` (after a sign) has a nonzero digit before its
/// exponent: `1e-400` does, `0.0e5` does not.
fn nonzero_mantissa(text: &str) -> bool {
    text.trim()
        .trim_start_matches(['-', '+'])
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '.' || *c == '_')
        .any(|c| matches!(c, '1'..='9'))
}

/// The SI value of a quantity written on a command line (`5cm`, `-0.03m/s`, `27deg`): a bare
/// number is already SI (radians for angles); a unit must have the `expected` dimension. The
/// units are the spec's (the grammar's `quantity`), never reinterpreted.
pub fn si_value(text: &str, expected: Dim) -> Result<f64, QuantityError> {
    let (value, unit) = crate::syntax::parse::parse_quantity(text).map_err(|d| {
        let column = text[..d.span.start.min(text.len())].chars().count() + 1;
        let hint = if d.code == crate::diag::Code::BadUnit {
            unit_hint(text.trim().trim_start_matches(['-', '+']))
        } else {
            "write a number, optionally with a unit, e.g. `0.05`, `5cm`, `-0.03m/s`, `27deg`"
                .to_string()
        };
        QuantityError::Syntax {
            text: text.to_string(),
            column,
            message: d.message.clone(),
            hint,
        }
    })?;
    let (scale, dim) = match &unit {
        None => (1.0, expected),
        Some(u) => unit_value(&u.factors).ok_or_else(|| QuantityError::Syntax {
            text: text.to_string(),
            column: 1,
            message: format!("`{}` is not a unit", u.text),
            hint: unit_hint(&u.text),
        })?,
    };
    if dim != expected {
        return Err(QuantityError::Dimension {
            text: text.to_string(),
            found: dim,
            expected,
        });
    }
    let v = value * scale;
    if !v.is_finite() {
        return Err(QuantityError::NotFinite {
            text: text.to_string(),
        });
    }
    // A nonzero number that underflows to zero or to a subnormal is refused like one that
    // overflows, never silently read as 0.
    if (!v.is_normal() && v != 0.0) || (v == 0.0 && nonzero_mantissa(text)) {
        return Err(QuantityError::Underflow {
            text: text.to_string(),
            read: v,
        });
    }
    Ok(v)
}

/// Units people write that the language spells differently, with what to write instead.
const MISTAKES: &[(&str, &str)] = &[
    (
        "h",
        "hours are not a unit here: write speeds in m/s (1 km/h = 1/3.6 m/s)",
    ),
    (
        "hr",
        "hours are not a unit here: write speeds in m/s (1 km/h = 1/3.6 m/s)",
    ),
    ("min", "minutes are not a unit here: write times in s"),
    ("sec", "write seconds as `s`"),
    ("g", "grams are not a unit here: write masses in kg"),
    ("degree", "write degrees as `deg`"),
    ("degrees", "write degrees as `deg`"),
    ("radians", "write radians as `rad` (or a bare number)"),
    ("kph", "write speeds in m/s (1 km/h = 1/3.6 m/s)"),
    ("mph", "write speeds in m/s (1 mph = 0.44704 m/s)"),
];

/// A hint for a unit that does not read: `text` is the unit as written (possibly with the
/// number before it). Powers written without `^` (`m/s2`) get the spelling with it; common
/// foreign units (`km/h`, `g`, `min`) say what to write instead; otherwise the atoms are
/// listed.
pub fn unit_hint(text: &str) -> String {
    let unit: String = text
        .trim_start_matches(|c: char| c.is_ascii_digit() || ".+-eE ".contains(c))
        .to_string();
    // `s2` -> `s^2`: a letter directly followed by digits.
    let mut fixed = String::new();
    let mut prev_alpha = false;
    for c in unit.chars() {
        if c.is_ascii_digit() && prev_alpha {
            fixed.push('^');
        }
        prev_alpha = c.is_ascii_alphabetic();
        fixed.push(c);
    }
    if fixed != unit && unit_factors(&fixed).is_some() {
        return format!("powers are written with `^`: did you mean `{fixed}`?");
    }
    for atom in unit.split(['/', '*', '^']) {
        if let Some((_, h)) = MISTAKES.iter().find(|(m, _)| *m == atom) {
            return (*h).to_string();
        }
    }
    let atoms: Vec<&str> = UNITS.iter().map(|u| u.0).collect();
    format!(
        "units are products of {} with `/` and whole powers `^n`, e.g. `m/s^2`, `kN/m`",
        atoms.join(", ")
    )
}

/// A hint for a name that reads as a misspelt unit after a `/` in a spec (`9.81 m/s2` is
/// `9.81 m` divided by a name `s2`; `30 km/h` divides by `h`): `None` for other names.
pub fn unit_mistake(name: &str) -> Option<String> {
    let digits = name.find(|c: char| c.is_ascii_digit())?;
    let (atom, power) = name.split_at(digits);
    if !atom.is_empty()
        && power.chars().all(|c| c.is_ascii_digit())
        && unit_factors(&format!("{atom}^{power}")).is_some()
    {
        return Some(format!(
            "if this is a unit, powers are written with `^`: `{atom}^{power}` (e.g. `9.81 m/s^2`)"
        ));
    }
    None
}

/// The hint for a name that is a unit people write but the language does not know.
pub fn foreign_unit(name: &str) -> Option<String> {
    MISTAKES
        .iter()
        .find(|(m, _)| *m == name)
        .map(|(_, h)| format!("if this is a unit: {h}"))
}

/// `m/s^2` as `(atom, power)` factors, if every atom is known (the grammar's unit rule).
pub fn unit_factors(text: &str) -> Option<Vec<(String, i32)>> {
    let mut out = Vec::new();
    for (k, f) in text.split('/').enumerate() {
        let (atom, power) = match f.split_once('^') {
            Some((a, p)) => (a, p.parse::<i32>().ok().filter(|p| p.abs() <= 9)?),
            None => (f, 1),
        };
        UNITS.iter().find(|u| u.0 == atom)?;
        out.push((atom.to_string(), if k == 0 { power } else { -power }));
    }
    Some(out)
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
