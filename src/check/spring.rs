//! §2.1's requirements on a spring law written in a spec, checked on samples: for every fixed
//! `k`, `f_k(r)` and its derivatives are finite on `(0, l]`, positive on `(0, l)`, decreasing in `r` and zero at
//! `r = l`; for every fixed `r`, it is increasing in `k`.
//!
//! Owns the sample grid and the verdicts. It must not integrate or know about gaits; the grid
//! is scaled by the model (`m g / l` is the natural stiffness unit) so it covers both the
//! sprinter (k ≈ 20 kN/m) and the unit hopper of Fig. 4 (k = 15).

use crate::diag::Code;
use crate::expr::ExprLaw;
use crate::model::{Params, SpringLaw};
use num_dual::Dual64;

/// Leg lengths sampled strictly inside `(0, l)`, as fractions of `l`.
const R_SAMPLES: usize = 40;
/// Stiffnesses sampled: `m g / l * 2^j` for `j` in this range.
const K_POWERS: std::ops::RangeInclusive<i32> = -3..=12;

/// `Err((code, message))` names the first failed requirement with the sample that shows it.
pub fn check_law(law: &ExprLaw, params: &Params) -> Result<(), (Code, String)> {
    let l = params.leg();
    let k0 = params.mass() * params.gravity() / l;
    let ks: Vec<f64> = K_POWERS.map(|j| k0 * 2f64.powi(j)).collect();
    let rs: Vec<f64> = (1..R_SAMPLES)
        .map(|i| l * i as f64 / R_SAMPLES as f64)
        .collect();
    let f = |r: f64, k: f64| -> f64 { law.force(r, k, l) };
    let at = |r: f64, k: f64| format!("r = {} m, k = {} N/m", round(r), round(k));
    let mut scale: f64 = 0.0;
    for &k in &ks {
        for &r in rs.iter().chain(std::iter::once(&l)) {
            let v = f(r, k);
            if !v.is_finite() {
                return Err((
                    Code::SpringNotFinite,
                    format!(
                        "the spring law is not finite at {}: f is {}",
                        at(r, k),
                        non_finite(v)
                    ),
                ));
            }
            // The solver differentiates the law exactly: its derivatives must be finite too
            // (`sqrt(x^2)` is finite at x = 0, its derivative is 0/0).
            let dr = law.force(Dual64::new(r, 1.0), Dual64::from(k), l).eps;
            let dk = law.force(Dual64::from(r), Dual64::new(k, 1.0), l).eps;
            if !(dr.is_finite() && dk.is_finite()) {
                let (by, d) = if dr.is_finite() { ("k", dk) } else { ("r", dr) };
                return Err((
                    Code::SpringNotFinite,
                    format!(
                        "the spring law's derivative by {by} is not finite at {}: it is {}",
                        at(r, k),
                        non_finite(d)
                    ),
                ));
            }
            scale = scale.max(v.abs());
        }
    }
    for &k in &ks {
        for (i, &r) in rs.iter().enumerate() {
            let v = f(r, k);
            if v <= 0.0 {
                return Err((
                    Code::SpringNotPositive,
                    format!(
                        "the spring law must be positive for 0 < r < leg, but f = {} N at {}",
                        round(v),
                        at(r, k)
                    ),
                ));
            }
            if let Some(&r2) = rs.get(i + 1)
                && f(r2, k) >= v
            {
                return Err((
                    Code::SpringNotDecreasing,
                    format!(
                        "the spring law must decrease in r, but f({} m) = {} N is not below f({} m) = {} N at k = {} N/m",
                        round(r2),
                        round(f(r2, k)),
                        round(r),
                        round(v),
                        round(k)
                    ),
                ));
            }
        }
        let rest = f(l, k);
        if rest.abs() > 1e-9 * scale.max(1.0) {
            return Err((
                Code::SpringNotRest,
                format!(
                    "the spring law must vanish at the rest length, but f(leg) = {} N at k = {} N/m",
                    round(rest),
                    round(k)
                ),
            ));
        }
    }
    for w in ks.windows(2) {
        for &r in &rs {
            if f(r, w[1]) <= f(r, w[0]) {
                return Err((
                    Code::SpringNotIncreasing,
                    format!(
                        "the spring law must increase with k, but f = {} N at {} is not above f = {} N at k = {} N/m",
                        round(f(r, w[1])),
                        at(r, w[1]),
                        round(f(r, w[0])),
                        round(w[0])
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// A non-finite number in words (messages never print NaN or inf as numbers).
pub fn non_finite(v: f64) -> &'static str {
    if v.is_nan() {
        "undefined (0/0 or alike: not a number)"
    } else if v > 0.0 {
        "infinite"
    } else {
        "minus infinite"
    }
}

/// Four significant digits, for messages.
fn round(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let digits = 4 - 1 - v.abs().log10().floor() as i32;
    if digits > 0 {
        let p = 10f64.powi(digits);
        format!("{}", (v * p).round() / p)
    } else {
        format!("{}", v.round())
    }
}
