//! Synthetic observations for experiments and tests (`slipc fit --synthesize`): maneuvers
//! from seeded random initial apexes around the reference, the law of a spec at known
//! parameter values, and stated Gaussian observation noise, written in exactly the format
//! `fit::data` reads.
//!
//! Owns the sampling; one ChaCha stream per seed, rows drawn in order, so the output never
//! depends on the thread count. Maneuvers whose law does not exist are redrawn (bounded).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::Serialize;

use super::data::{Observation, Observations, Quantity};
use super::report::{FitError, predictions_at};
use crate::lower::TargetMap;

/// What to synthesize.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SynthSpec {
    /// Number of maneuvers.
    pub count: usize,
    /// The parameters' true values (SI).
    pub params: Vec<f64>,
    /// Standard deviation of the initial-apex perturbation, per component (m, m/s).
    pub spread: [f64; 5],
    /// The observed quantities.
    pub quantities: Vec<Quantity>,
    /// The observation noise's standard deviation, per quantity (SI); 0 for none.
    pub noise: Vec<f64>,
    pub seed: u64,
}

/// The default observed quantities of an `n`-step problem: every control of every step.
pub fn all_controls(n: usize) -> Vec<Quantity> {
    (0..n)
        .flat_map(|step| (0..4).map(move |var| Quantity::Control { var, step }))
        .collect()
}

/// Draw the observations. Rows whose law fails are redrawn, at most `4 count + 16` draws.
pub fn synthesize(map: &TargetMap, s: &SynthSpec) -> Result<Observations, FitError> {
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    let unit = Normal::new(0.0, 1.0).map_err(|e| FitError::Numerics(e.to_string()))?;
    let x_ref = map.reference_apexes[0].to_array();
    let mut rows = Vec::with_capacity(s.count);
    let max_draws = 4 * s.count + 16;
    let mut draws = 0;
    while rows.len() < s.count && draws < max_draws {
        let need = (s.count - rows.len()).min(max_draws - draws);
        let x0s: Vec<[f64; 5]> = (0..need)
            .map(|_| std::array::from_fn(|i| x_ref[i] + s.spread[i] * unit.sample(&mut rng)))
            .collect();
        draws += need;
        let obs = Observations {
            quantities: s.quantities.clone(),
            sigma_given: true,
            rows: x0s
                .iter()
                .map(|x0| Observation {
                    line: 0,
                    x0: *x0,
                    values: vec![0.0; s.quantities.len()],
                    sigmas: vec![1.0; s.quantities.len()],
                })
                .collect(),
            start_columns: [1, 2, 3, 4, 5],
        };
        let preds = predictions_at(map, &obs, &s.params)?;
        for (x0, p) in x0s.iter().zip(preds) {
            let Ok(p) = p else { continue };
            // Noise drawn for every row kept, in order, so a seed fixes the file.
            let values = p
                .values
                .iter()
                .zip(&s.noise)
                .map(|(v, sd)| v + sd * unit.sample(&mut rng))
                .collect();
            rows.push(Observation {
                line: rows.len() as u64 + 2,
                x0: *x0,
                values,
                sigmas: s
                    .noise
                    .iter()
                    .map(|sd| if *sd > 0.0 { *sd } else { 1.0 })
                    .collect(),
            });
            if rows.len() == s.count {
                break;
            }
        }
    }
    if rows.len() < s.count {
        return Err(FitError::Numerics(format!(
            "only {} of {} maneuvers have a law after {draws} draws: reduce the spread",
            rows.len(),
            s.count
        )));
    }
    Ok(Observations {
        quantities: s.quantities.clone(),
        sigma_given: s.noise.iter().all(|sd| *sd > 0.0),
        rows,
        start_columns: [1, 2, 3, 4, 5],
    })
}
