//! The expression IR: spring laws, correction criteria and synergies after checking, with
//! `let` bindings inlined, constants folded and every variable resolved to a [`Slot`].
//!
//! Owns evaluation over any scalar `D: DualNum<Primitive = f64> + Copy` (values with `f64`,
//! exact derivatives with num-dual numbers), without allocating: the caller provides slot
//! values through a closure. Also owns the readable symbolic form (`Display`), used in reports
//! and snapshots. It must not know about source text or spans (that is `check`), nor about the
//! SLIP dynamics beyond [`ExprLaw`] and the run-time spring law [`Spring`] (built in, or
//! written in the spec) implementing the model's `SpringLaw`. [`Control`] is the model's.
//!
//! Trees are shallow by construction (the parser bounds their depth), so the recursive
//! evaluation cannot exhaust the stack.

pub use crate::model::Control;
use crate::model::{Air, BuiltinLaw, Linear, SpringLaw};
use num_dual::DualNum;
use serde::{Serialize, Serializer};
use std::fmt;

/// A component of the final apex state `(x, xd, y, yd, z)` (paper §2.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ApexVar {
    X,
    Xd,
    Y,
    Yd,
    Z,
}

impl ApexVar {
    pub const ALL: [ApexVar; 5] = [ApexVar::X, ApexVar::Xd, ApexVar::Y, ApexVar::Yd, ApexVar::Z];

    pub fn name(self) -> &'static str {
        match self {
            ApexVar::X => "x",
            ApexVar::Xd => "xd",
            ApexVar::Y => "y",
            ApexVar::Yd => "yd",
            ApexVar::Z => "z",
        }
    }

    /// Index in the apex vector `(x, xd, y, yd, z)`.
    pub fn index(self) -> usize {
        self as usize
    }
}

/// The spring law `f_k(r)` of a model: built in, or an expression checked against §2.1 on
/// samples (positive on `(0, l)`, decreasing in `r`, increasing in `k`, zero at `r = l`).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "law", rename_all = "snake_case")]
pub enum Spring {
    /// `k (l - r)`.
    Linear,
    /// `k l (l - r) / r`.
    Air,
    /// Written in the spec, over [`Slot::LegLength`] and [`Slot::Modulation`].
    Expr(ExprLaw),
}

impl Spring {
    /// The model's built-in law, if the spec named one.
    pub fn builtin(&self) -> Option<BuiltinLaw> {
        match self {
            Spring::Linear => Some(BuiltinLaw::Linear),
            Spring::Air => Some(BuiltinLaw::Air),
            Spring::Expr(_) => None,
        }
    }
}

impl SpringLaw for Spring {
    #[inline]
    fn force<D: DualNum<Primitive = f64> + Copy>(&self, r: D, lambda: D, leg: f64) -> D {
        match self {
            Spring::Linear => Linear.force(r, lambda, leg),
            Spring::Air => Air.force(r, lambda, leg),
            Spring::Expr(e) => e.force(r, lambda, leg),
        }
    }

    fn energy(&self, r: f64, lambda: f64, leg: f64) -> f64 {
        match self {
            Spring::Linear => Linear.energy(r, lambda, leg),
            Spring::Air => Air.energy(r, lambda, leg),
            Spring::Expr(e) => e.energy(r, lambda, leg),
        }
    }

    fn describe(&self) -> String {
        match self {
            Spring::Linear => Linear.describe(),
            Spring::Air => Air.describe(),
            Spring::Expr(e) => e.describe(),
        }
    }
}

/// A reference value of the gait: `theta*`, `phi*`, `fx*`, `fy*`, `kc*`, `kd*`, and `k*`
/// (the spring parameter of a neutral gait, where `kc* = kd* = k*`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Reference {
    Control(Control),
    K,
}

impl Reference {
    pub fn name(self) -> &'static str {
        match self {
            Reference::Control(c) => c.name(),
            Reference::K => "k",
        }
    }
}

/// A constant of the reference gait that only the gait stage knows (circle gaits).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GaitConst {
    /// x of the circle's centre (m).
    CentreX,
    /// y of the circle's centre (m).
    CentreY,
    /// Radius of the circle through the reference apexes (m).
    Radius,
}

impl GaitConst {
    pub fn name(self) -> &'static str {
        match self {
            GaitConst::CentreX => "centre_x",
            GaitConst::CentreY => "centre_y",
            GaitConst::Radius => "radius",
        }
    }
}

/// What a variable of an expression stands for; the evaluator asks the caller for its value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Slot {
    /// A component of the final apex (criteria).
    Apex(ApexVar),
    /// A control at a step, `0 <= step < horizon` (synergies).
    Control { var: Control, step: usize },
    /// A reference value (synergies, criteria).
    Reference(Reference),
    /// A gait constant (criteria of circle gaits).
    Gait(GaitConst),
    /// `ground`: the ground height of the last step of the horizon, the ground the final
    /// apex left (m, from the reference's flat ground at 0; criteria, docs/terrain.md).
    Ground,
    /// Leg length `r` (m) in a spring law.
    LegLength,
    /// The modulation parameter `k` in a spring law.
    Modulation,
    /// An unknown parameter of a problem's `fit { … }` block (synergies, criteria): its
    /// position in the block and its name.
    Param { index: usize, name: ParamName },
    /// A variable of a declared hybrid model (`src/hybrid/`): a state, a velocity, a discrete
    /// state or a control, by its place in the model's variable table, and its name.
    Declared { index: usize, name: ParamName },
    /// A control of a declared hybrid model at a step of a problem on it (synergies): its
    /// position among the model's controls, the step, and its name.
    DeclaredControl {
        index: usize,
        step: usize,
        name: ParamName,
    },
    /// A declared control's reference value `name*` (synergies, criteria of a problem on a
    /// declared model): its position among the model's controls.
    DeclaredReference { index: usize, name: ParamName },
}

/// The name of a fitted parameter, stored inline so that [`Slot`] stays `Copy`; the checker
/// refuses longer names ([`ParamName::MAX`]).
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ParamName {
    bytes: [u8; ParamName::MAX],
    len: u8,
}

impl ParamName {
    /// The longest name a parameter may have, in bytes.
    pub const MAX: usize = 32;

    /// The name, if it fits.
    pub fn new(name: &str) -> Option<ParamName> {
        let b = name.as_bytes();
        if b.len() > Self::MAX {
            return None;
        }
        let mut bytes = [0; Self::MAX];
        bytes[..b.len()].copy_from_slice(b);
        // At most MAX = 32 bytes (checked above): the length fits a u8.
        Some(ParamName {
            bytes,
            len: b.len() as u8,
        })
    }

    pub fn as_str(&self) -> &str {
        // Built from a `&str` cut at its own end, so always valid UTF-8.
        std::str::from_utf8(&self.bytes[..usize::from(self.len)]).unwrap_or("?")
    }
}

impl fmt::Debug for ParamName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}", self.as_str())
    }
}

impl Serialize for ParamName {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

impl fmt::Display for Slot {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Slot::Apex(a) => f.write_str(a.name()),
            Slot::Control { var, step } => write!(f, "{}[{step}]", var.name()),
            Slot::Reference(r) => write!(f, "{}*", r.name()),
            Slot::Gait(g) => f.write_str(g.name()),
            Slot::Ground => f.write_str("ground"),
            Slot::LegLength => f.write_str("r"),
            Slot::Modulation => f.write_str("k"),
            Slot::Param { name, .. } | Slot::Declared { name, .. } => f.write_str(name.as_str()),
            Slot::DeclaredControl { name, step, .. } => write!(f, "{}[{step}]", name.as_str()),
            Slot::DeclaredReference { name, .. } => write!(f, "{}*", name.as_str()),
        }
    }
}

/// Functions of one argument.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Func1 {
    Neg,
    Sqrt,
    Sin,
    Cos,
    Tan,
    Exp,
    Log,
    Abs,
}

/// Functions of two arguments, the arithmetic operators included.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Func2 {
    Add,
    Sub,
    Mul,
    Div,
    /// `a ^ b` with a non-constant exponent.
    Pow,
    Atan2,
    Hypot,
    Min,
    Max,
}

impl Func1 {
    pub fn name(self) -> &'static str {
        match self {
            Func1::Neg => "-",
            Func1::Sqrt => "sqrt",
            Func1::Sin => "sin",
            Func1::Cos => "cos",
            Func1::Tan => "tan",
            Func1::Exp => "exp",
            Func1::Log => "log",
            Func1::Abs => "abs",
        }
    }

    /// The function as written in a spec, if it is one (`Neg` is an operator).
    pub fn by_name(name: &str) -> Option<Func1> {
        Some(match name {
            "sqrt" => Func1::Sqrt,
            "sin" => Func1::Sin,
            "cos" => Func1::Cos,
            "tan" => Func1::Tan,
            "exp" => Func1::Exp,
            "log" => Func1::Log,
            "abs" => Func1::Abs,
            _ => return None,
        })
    }

    pub fn apply<D: DualNum<Primitive = f64> + Copy>(self, a: D) -> D {
        match self {
            Func1::Neg => -a,
            Func1::Sqrt => a.sqrt(),
            Func1::Sin => a.sin(),
            Func1::Cos => a.cos(),
            Func1::Tan => a.tan(),
            Func1::Exp => a.exp(),
            Func1::Log => a.ln(),
            Func1::Abs => {
                if a < 0.0 {
                    -a
                } else {
                    a
                }
            }
        }
    }
}

impl Func2 {
    pub fn name(self) -> &'static str {
        match self {
            Func2::Add => "+",
            Func2::Sub => "-",
            Func2::Mul => "*",
            Func2::Div => "/",
            Func2::Pow => "^",
            Func2::Atan2 => "atan2",
            Func2::Hypot => "hypot",
            Func2::Min => "min",
            Func2::Max => "max",
        }
    }

    /// The function as written in a spec (operators are not functions).
    pub fn by_name(name: &str) -> Option<Func2> {
        Some(match name {
            "atan2" => Func2::Atan2,
            "hypot" => Func2::Hypot,
            "min" => Func2::Min,
            "max" => Func2::Max,
            _ => return None,
        })
    }

    fn operator_precedence(self) -> Option<u8> {
        match self {
            Func2::Add | Func2::Sub => Some(1),
            Func2::Mul | Func2::Div => Some(2),
            Func2::Pow => Some(4),
            _ => None,
        }
    }

    pub fn apply<D: DualNum<Primitive = f64> + Copy>(self, a: D, b: D) -> D {
        match self {
            Func2::Add => a + b,
            Func2::Sub => a - b,
            Func2::Mul => a * b,
            Func2::Div => a / b,
            Func2::Pow => a.powd(b),
            Func2::Atan2 => a.atan2(b),
            Func2::Hypot => (a * a + b * b).sqrt(),
            Func2::Min => {
                if b < a {
                    b
                } else {
                    a
                }
            }
            Func2::Max => {
                if b > a {
                    b
                } else {
                    a
                }
            }
        }
    }
}

/// Names of every function a spec may call, for "did you mean".
pub const FUNCTION_NAMES: [&str; 11] = [
    "sqrt", "sin", "cos", "tan", "atan2", "exp", "log", "abs", "hypot", "min", "max",
];

/// A checked expression. Build with the folding constructors ([`Expr::unary`],
/// [`Expr::binary`], [`Expr::powi`]) so constants never reach evaluation.
#[derive(Debug, Clone, PartialEq)]
pub enum Expr {
    Const(f64),
    Slot(Slot),
    Unary(Func1, Box<Expr>),
    Binary(Func2, Box<Expr>, Box<Expr>),
    /// `a ^ n` for a constant whole `n` (the common case, exact for duals).
    Powi(Box<Expr>, i32),
    /// `a ^ p` for a constant non-whole `p`.
    Powf(Box<Expr>, f64),
}

impl Serialize for Expr {
    /// The readable form: the IR is for evaluation, its JSON for people and snapshots.
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl Expr {
    pub fn constant(&self) -> Option<f64> {
        match self {
            Expr::Const(c) => Some(*c),
            _ => None,
        }
    }

    pub fn unary(f: Func1, a: Expr) -> Expr {
        match a {
            Expr::Const(c) => Expr::Const(f.apply(c)),
            a => Expr::Unary(f, Box::new(a)),
        }
    }

    pub fn binary(f: Func2, a: Expr, b: Expr) -> Expr {
        match (a, b) {
            (Expr::Const(x), Expr::Const(y)) => Expr::Const(f.apply(x, y)),
            (a, Expr::Const(p)) if f == Func2::Pow => Expr::pow_const(a, p),
            (a, b) => Expr::Binary(f, Box::new(a), Box::new(b)),
        }
    }

    fn pow_const(a: Expr, p: f64) -> Expr {
        if p.fract() == 0.0 && p.abs() <= f64::from(i32::MAX) {
            // Exact: a whole number within i32 range.
            Expr::powi(a, p as i32)
        } else {
            Expr::Powf(Box::new(a), p)
        }
    }

    pub fn powi(a: Expr, n: i32) -> Expr {
        match a {
            Expr::Const(c) => Expr::Const(c.powi(n)),
            a if n == 1 => a,
            a => Expr::Powi(Box::new(a), n),
        }
    }

    /// Evaluate with slot values from `slot`. No allocation; one closure call per slot use.
    pub fn eval<D, F>(&self, slot: &F) -> D
    where
        D: DualNum<Primitive = f64> + Copy,
        F: Fn(Slot) -> D,
    {
        match self {
            Expr::Const(c) => D::from(*c),
            Expr::Slot(s) => slot(*s),
            Expr::Unary(f, a) => f.apply(a.eval(slot)),
            Expr::Binary(f, a, b) => f.apply(a.eval(slot), b.eval(slot)),
            Expr::Powi(a, n) => a.eval(slot).powi(*n),
            Expr::Powf(a, p) => a.eval(slot).powf(*p),
        }
    }

    /// Visit every slot the expression reads (with repetitions).
    pub fn for_each_slot(&self, f: &mut impl FnMut(Slot)) {
        match self {
            Expr::Const(_) => {}
            Expr::Slot(s) => f(*s),
            Expr::Unary(_, a) | Expr::Powi(a, _) | Expr::Powf(a, _) => a.for_each_slot(f),
            Expr::Binary(_, a, b) => {
                a.for_each_slot(f);
                b.for_each_slot(f);
            }
        }
    }

    /// The distinct slots the expression reads, sorted.
    pub fn slots(&self) -> Vec<Slot> {
        let mut out = Vec::new();
        self.for_each_slot(&mut |s| out.push(s));
        out.sort();
        out.dedup();
        out
    }

    fn precedence(&self) -> u8 {
        match self {
            Expr::Const(c) if *c < 0.0 => 3,
            Expr::Const(_) | Expr::Slot(_) => 9,
            Expr::Unary(Func1::Neg, _) => 3,
            Expr::Unary(..) => 9,
            Expr::Binary(f, ..) => f.operator_precedence().unwrap_or(9),
            Expr::Powi(..) | Expr::Powf(..) => 4,
        }
    }

    fn fmt_operand(&self, f: &mut fmt::Formatter<'_>, parent: u8, tight: bool) -> fmt::Result {
        let p = self.precedence();
        if p < parent || (tight && p == parent) {
            write!(f, "({self})")
        } else {
            write!(f, "{self}")
        }
    }
}

fn fmt_number(f: &mut fmt::Formatter<'_>, c: f64) -> fmt::Result {
    // Shortest round-trip forms, which re-parse to the same f64; exponent form when tiny or
    // huge so that `1e-10` does not print as ten zeros.
    if c != 0.0 && c.is_finite() && !(1e-4..1e15).contains(&c.abs()) {
        write!(f, "{c:e}")
    } else if c.is_finite() && c.fract() == 0.0 {
        write!(f, "{c:.0}")
    } else {
        write!(f, "{c}")
    }
}

impl fmt::Display for Expr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Expr::Const(c) => fmt_number(f, *c),
            Expr::Slot(s) => write!(f, "{s}"),
            Expr::Unary(Func1::Neg, a) => {
                f.write_str("-")?;
                a.fmt_operand(f, 4, false)
            }
            Expr::Unary(func, a) => write!(f, "{}({a})", func.name()),
            Expr::Binary(func, a, b) => match func.operator_precedence() {
                Some(p) if *func == Func2::Pow => {
                    a.fmt_operand(f, p, true)?;
                    f.write_str("^")?;
                    b.fmt_operand(f, p, false)
                }
                Some(p) => {
                    a.fmt_operand(f, p, false)?;
                    write!(f, " {} ", func.name())?;
                    // Left-associative: a right operand of equal precedence needs brackets.
                    b.fmt_operand(f, p, true)
                }
                None => write!(f, "{}({a}, {b})", func.name()),
            },
            Expr::Powi(a, n) => {
                a.fmt_operand(f, 4, true)?;
                if *n < 0 {
                    write!(f, "^({n})")
                } else {
                    write!(f, "^{n}")
                }
            }
            Expr::Powf(a, p) => {
                a.fmt_operand(f, 4, true)?;
                if *p < 0.0 {
                    write!(f, "^({p})")
                } else {
                    write!(f, "^{p}")
                }
            }
        }
    }
}

/// A spring law written in a spec: `f(r, k)` over the slots [`Slot::LegLength`] and
/// [`Slot::Modulation`], model constants already folded in. The checker has verified §2.1's
/// requirements on samples before building one.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExprLaw {
    pub expr: Expr,
}

impl SpringLaw for ExprLaw {
    #[inline]
    fn force<D: DualNum<Primitive = f64> + Copy>(&self, r: D, lambda: D, _leg: f64) -> D {
        // Any other slot cannot occur (the checker rejects it); NaN makes it loud if it did.
        self.expr.eval(&|s| match s {
            Slot::LegLength => r,
            Slot::Modulation => lambda,
            _ => D::from(f64::NAN),
        })
    }

    fn describe(&self) -> String {
        format!("f(r, k) = {}", self.expr)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::{Dual64, DualStruct};

    fn k_times_l_minus_r() -> Expr {
        Expr::binary(
            Func2::Mul,
            Expr::Slot(Slot::Modulation),
            Expr::binary(Func2::Sub, Expr::Const(1.0), Expr::Slot(Slot::LegLength)),
        )
    }

    #[test]
    fn folds_and_prints() {
        let e = Expr::binary(Func2::Add, Expr::Const(2.0), Expr::Const(3.0));
        assert_eq!(e, Expr::Const(5.0));
        let e = Expr::binary(
            Func2::Pow,
            Expr::binary(
                Func2::Sub,
                Expr::Slot(Slot::Apex(ApexVar::X)),
                Expr::Const(1.0),
            ),
            Expr::Const(2.0),
        );
        assert_eq!(e.to_string(), "(x - 1)^2");
        let e = Expr::binary(
            Func2::Sub,
            Expr::Slot(Slot::Apex(ApexVar::X)),
            Expr::binary(
                Func2::Sub,
                Expr::Slot(Slot::Apex(ApexVar::Y)),
                Expr::Const(1.5),
            ),
        );
        assert_eq!(e.to_string(), "x - (y - 1.5)");
        assert_eq!(k_times_l_minus_r().to_string(), "k * (1 - r)");
        assert_eq!(Expr::Const(1e-10).to_string(), "1e-10");
        assert_eq!(Expr::Const(0.11).to_string(), "0.11");
    }

    #[test]
    fn evaluates_values_and_derivatives() {
        let law = ExprLaw {
            expr: k_times_l_minus_r(),
        };
        let f: f64 = law.force(0.5, 10.0, 1.0);
        assert_eq!(f, 5.0);
        let r = Dual64::from(0.5).derivative();
        let df = law.force(r, Dual64::from(10.0), 1.0);
        assert_eq!(df.re(), 5.0);
        assert_eq!(df.eps, -10.0);
    }
}
