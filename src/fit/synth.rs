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

use super::data::{Columns, Observation, Observations, Quantity, Section};
use super::map::FitMap;
use super::report::{FitError, predictions_at};

/// What to synthesize. `X` holds the spread: five apex components on the built-in SLIP, a
/// declared model's section coordinates in order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SynthSpec<X = [f64; 5]> {
    /// Number of maneuvers.
    pub count: usize,
    /// The parameters' true values (SI).
    pub params: Vec<f64>,
    /// Standard deviation of the initial-section perturbation, per coordinate (SI; m, m/s
    /// on the built-in SLIP); a coordinate beyond it is not perturbed.
    pub spread: X,
    /// The observed quantities.
    pub quantities: Vec<Quantity>,
    /// The observation noise's standard deviation, per quantity (SI); 0 for none.
    pub noise: Vec<f64>,
    pub seed: u64,
}

/// The default observed quantities of an `n`-step problem on the built-in SLIP: every
/// control of every step.
pub fn all_controls(n: usize) -> Vec<Quantity> {
    all_controls_of(&Columns::builtin(), n)
}

/// Every control of every step of an `n`-step problem with these columns.
pub fn all_controls_of(columns: &Columns, n: usize) -> Vec<Quantity> {
    let per_step = columns.controls.len();
    (0..n)
        .flat_map(|step| (0..per_step).map(move |var| Quantity::Control { var, step }))
        .collect()
}

/// Draw the observations. Rows whose law fails are redrawn, at most `4 count + 16` draws.
pub fn synthesize<M: FitMap, X: AsRef<[f64]>>(
    map: &M,
    s: &SynthSpec<X>,
) -> Result<Observations<M::Row>, FitError> {
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    let unit = Normal::new(0.0, 1.0).map_err(|e| FitError::Numerics(e.to_string()))?;
    let x_ref = map.reference_section();
    let spread = s.spread.as_ref();
    let columns = map.columns();
    let starts: Vec<usize> = (1..=x_ref.len()).collect();
    let mut rows = Vec::with_capacity(s.count);
    let max_draws = 4 * s.count + 16;
    let mut draws = 0;
    while rows.len() < s.count && draws < max_draws {
        let need = (s.count - rows.len()).min(max_draws - draws);
        let x0s: Vec<M::Row> = (0..need)
            .map(|_| {
                let x: Vec<f64> = (0..x_ref.len())
                    .map(|i| {
                        x_ref[i] + spread.get(i).copied().unwrap_or(0.0) * unit.sample(&mut rng)
                    })
                    .collect();
                M::Row::from_values(&x)
            })
            .collect();
        draws += need;
        let obs = Observations {
            columns: columns.clone(),
            quantities: s.quantities.clone(),
            sigma_given: true,
            rows: x0s
                .iter()
                .map(|x0| Observation {
                    line: 0,
                    x0: x0.clone(),
                    values: vec![0.0; s.quantities.len()],
                    sigmas: vec![1.0; s.quantities.len()],
                })
                .collect(),
            start_columns: starts.clone(),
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
                x0: x0.clone(),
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
        columns,
        quantities: s.quantities.clone(),
        sigma_given: s.noise.iter().all(|sd| *sd > 0.0),
        rows,
        start_columns: starts,
    })
}
