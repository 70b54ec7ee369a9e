//! Spring laws `f_lambda(r)`: the leg force at leg length `r` under modulation parameter
//! `lambda` (paper §2.1, eq. 6).
//!
//! Owns the `SpringLaw` trait and the built-in laws. A law is evaluated over any scalar so the
//! same code yields values and exact derivatives. It must not integrate anything: the stance
//! integrator calls it, never the other way round.
//!
//! §2.1 requires, for every fixed `lambda`, `f` decreasing in `r` and positive on `(0, l)`,
//! and for every fixed `r`, `f` increasing in `lambda`. The built-in laws satisfy this; laws
//! written in a spec are checked on samples by the front end.

use num_dual::DualNum;

/// A parametrised leg force law `f_lambda(r)`, with `f_lambda(l) = 0` at the rest length.
pub trait SpringLaw {
    /// Leg force (N) at leg length `r` (m) with modulation parameter `lambda`; `leg` is the
    /// rest length `l`.
    fn force<D: DualNum<Primitive = f64> + Copy>(&self, r: D, lambda: D, leg: f64) -> D;

    /// Potential energy stored between `r` and the rest length, `V(r) = ∫_r^l f(s) ds`,
    /// used for the energy bookkeeping at the bottom event. The default integrates `force`
    /// by composite Simpson (256 panels); laws with a closed form override it.
    fn energy(&self, r: f64, lambda: f64, leg: f64) -> f64 {
        const PANELS: usize = 256;
        let h = (leg - r) / PANELS as f64;
        let f = |s: f64| self.force(s, lambda, leg);
        let mut sum = f(r) + f(leg);
        for i in 1..PANELS {
            let w = if i % 2 == 1 { 4.0 } else { 2.0 };
            sum += w * f(r + h * i as f64);
        }
        sum * h / 3.0
    }

    /// Short human-readable name, shown in reports.
    fn describe(&self) -> String;
}

/// The linear spring `f = k (l - r)` with `lambda = k` (N/m), the law of the paper's simulations.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Linear;

impl SpringLaw for Linear {
    #[inline]
    fn force<D: DualNum<Primitive = f64> + Copy>(&self, r: D, lambda: D, leg: f64) -> D {
        lambda * (-r + leg)
    }

    fn energy(&self, r: f64, lambda: f64, leg: f64) -> f64 {
        0.5 * lambda * (leg - r) * (leg - r)
    }

    fn describe(&self) -> String {
        "linear: k (l - r)".into()
    }
}

/// An air spring `f = k l (l - r) / r`: stiffness `k` at the rest length like the linear law,
/// diverging as `r -> 0` (the law that eases analytical stance approximations, ref. 17).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Air;

impl SpringLaw for Air {
    #[inline]
    fn force<D: DualNum<Primitive = f64> + Copy>(&self, r: D, lambda: D, leg: f64) -> D {
        lambda * leg * (-r + leg) * r.recip()
    }

    fn energy(&self, r: f64, lambda: f64, leg: f64) -> f64 {
        // ∫_r^l k l (l/s - 1) ds = k l (l ln(l/r) - (l - r))
        lambda * leg * (leg * (leg / r).ln() - (leg - r))
    }

    fn describe(&self) -> String {
        "air: k l (l - r) / r".into()
    }
}

/// The laws a model can name without writing an expression.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum BuiltinLaw {
    #[default]
    Linear,
    Air,
}

impl SpringLaw for BuiltinLaw {
    #[inline]
    fn force<D: DualNum<Primitive = f64> + Copy>(&self, r: D, lambda: D, leg: f64) -> D {
        match self {
            BuiltinLaw::Linear => Linear.force(r, lambda, leg),
            BuiltinLaw::Air => Air.force(r, lambda, leg),
        }
    }

    fn energy(&self, r: f64, lambda: f64, leg: f64) -> f64 {
        match self {
            BuiltinLaw::Linear => Linear.energy(r, lambda, leg),
            BuiltinLaw::Air => Air.energy(r, lambda, leg),
        }
    }

    fn describe(&self) -> String {
        match self {
            BuiltinLaw::Linear => Linear.describe(),
            BuiltinLaw::Air => Air.describe(),
        }
    }
}
