//! The stated limits of the command line's sizes and magnitudes (docs/cli.md, "Limits"), and
//! the checks that turn an argument beyond them into a usage error (exit 2) naming the limit.
//!
//! Owns these numbers only; the spec's own limits (horizon × unknowns, `let` expansion) are
//! the checker's.

use super::output::Failure;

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

/// Every delta within `±MAX_DELTA`.
pub fn deltas(flag: &str, names: &[&str], values: &[f64]) -> Result<(), Failure> {
    for (n, v) in names.iter().zip(values) {
        if !(v.abs() <= MAX_DELTA) {
            return Err(Failure::argument(format!(
                "{flag}: {n} = {v:e} is beyond the limit of ±{MAX_DELTA} (m or m/s)"
            )));
        }
    }
    Ok(())
}
