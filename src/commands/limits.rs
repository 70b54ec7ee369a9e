//! The stated limits of a command's sizes and magnitudes (docs/cli.md, "Limits"), and the
//! checks that turn a request beyond them into a usage failure (exit 2) naming the limit. The
//! CLI and the Python package both validate through these, so both refuse the same requests
//! with the same words.
//!
//! Owns these numbers only; the spec's own limits (horizon × unknowns, `let` expansion) are
//! the checker's, the domain explorer's thread count is `domain::check_threads`'s.

use crate::report::Failure;

/// Largest apex delta, disturbance, noise sigma or slice bound (m or m/s): far beyond any
/// perturbation a running gait survives, and small enough that the map's arithmetic on it
/// stays finite.
pub const MAX_DELTA: f64 = 100.0;
/// Steps of one simulated run.
pub const MAX_STEPS: usize = 10_000;
/// Runs of a robustness study.
pub const MAX_RUNS: usize = 1_000_000;
/// Runs × steps × policies of a robustness study (its memory and time).
pub const MAX_STUDY_STEPS: usize = 10_000_000;
/// Grid points of a domain map, and points per axis.
pub const MAX_GRID_POINTS: usize = 4_000_000;
pub const MAX_GRID_AXIS: usize = 10_001;

/// Every delta of the built-in SLIP's apex finite and within `±MAX_DELTA`; `flag` names the
/// argument (`--perturb`, or Python's `perturb`).
pub fn deltas(flag: &str, names: &[&str], values: &[f64]) -> Result<(), Failure> {
    deltas_in(flag, names, &|_| "m or m/s".to_string(), values)
}

/// [`deltas`] of any coordinates, the message naming each delta's unit (`unit(i)` of the
/// `i`-th, e.g. a declared coordinate's `rad/s`; blank for none).
pub fn deltas_in(
    flag: &str,
    names: &[&str],
    unit: &dyn Fn(usize) -> String,
    values: &[f64],
) -> Result<(), Failure> {
    let of = |i: usize| match unit(i) {
        u if u.is_empty() || u == "1" => "dimensionless".to_string(),
        u => u,
    };
    for (i, (n, v)) in names.iter().zip(values).enumerate() {
        if !v.is_finite() {
            return Err(Failure::argument(format!(
                "{flag}: {n} = {v} is not a finite number (a delta in {})",
                of(i)
            )));
        }
        if !(v.abs() <= MAX_DELTA) {
            return Err(Failure::argument(format!(
                "{flag}: {n} = {v:e} is beyond the limit of ±{MAX_DELTA} ({})",
                of(i)
            )));
        }
    }
    Ok(())
}

/// Steps of a run: from 1 to [`MAX_STEPS`].
pub fn steps(flag: &str, n: usize) -> Result<(), Failure> {
    if n == 0 || n > MAX_STEPS {
        return Err(Failure::argument(format!(
            "{flag} must be from 1 to {MAX_STEPS}, found {n}"
        )));
    }
    Ok(())
}

/// A grid of `nx × ny` points: at least one per axis, at most [`MAX_GRID_AXIS`] per axis and
/// [`MAX_GRID_POINTS`] in all.
pub fn grid(flag: &str, nx: usize, ny: usize) -> Result<(), Failure> {
    if nx < 1 || ny < 1 || nx > MAX_GRID_AXIS || ny > MAX_GRID_AXIS || nx * ny > MAX_GRID_POINTS {
        return Err(Failure::argument(format!(
            "{flag} {nx}x{ny}: at least 1 and at most {MAX_GRID_AXIS} points per axis, {MAX_GRID_POINTS} in all"
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_nan_delta_is_not_said_to_be_beyond_the_limit() {
        let f = deltas("perturb", &["y"], &[f64::NAN]).unwrap_err();
        assert!(f.message.contains("not a finite number"), "{}", f.message);
        let f = deltas("perturb", &["y"], &[101.0]).unwrap_err();
        assert!(
            f.message.contains("beyond the limit of ±100"),
            "{}",
            f.message
        );
        assert!(deltas("perturb", &["y"], &[-100.0]).is_ok());
    }

    #[test]
    fn grids_and_steps_have_their_limits() {
        assert!(grid("--grid", 0, 3).is_err());
        assert!(grid("--grid", MAX_GRID_AXIS + 1, 1).is_err());
        assert!(grid("--grid", 2000, 2001).is_err());
        assert!(grid("--grid", 201, 201).is_ok());
        assert!(steps("--steps", 0).is_err());
        assert!(steps("--steps", MAX_STEPS).is_ok());
    }
}
