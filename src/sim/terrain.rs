//! The ground a closed-loop run steps on (docs/terrain.md): one height per step, from a text
//! profile (`simulate --terrain FILE`) or drawn from a stated distribution with a seed
//! (`--terrain random:uniform:10cm:seed=7`).
//!
//! Owns the profile's text format and its located errors, and the seeded draws. Heights are
//! absolute, in m from the reference's flat ground at 0; step `k` of a run (1-based, from apex
//! `k - 1`) is on height `k - 1` of the profile, and past the profile's end the ground stays at
//! its last height (`model::map::ground_at`). It must not read files (that is
//! `commands::simulate`), read units (the caller hands in its reader of lengths, the
//! checker's: no stage after the checker imports it) nor run anything.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal, Uniform};
use serde::Serialize;
use thiserror::Error;

/// The caller's reader of one length (`-10cm`, `0.1`, `25 mm`) into m, or why not.
pub type Length<'a> = &'a dyn Fn(&str) -> Result<f64, String>;

/// The most heights a profile may hold (a run's longest, `commands::limits::MAX_STEPS`).
pub const MAX_HEIGHTS: usize = 10_000;
/// The largest height magnitude (m), as for every other delta (`commands::limits::MAX_DELTA`).
pub const MAX_HEIGHT: f64 = 100.0;

/// Why a terrain profile's text was refused: where (1-based line and column, in characters),
/// what was expected there and what was found.
#[derive(Debug, Clone, PartialEq, Error, Serialize)]
#[error("line {line}, column {column}: expected {expected}, found {found}")]
pub struct TerrainError {
    pub line: usize,
    pub column: usize,
    pub expected: String,
    pub found: String,
}

/// Read a profile: one height per line, the heights of steps 1, 2, … in order, each a number
/// in m or a length with its unit (`-0.1`, `-10cm`, `25 mm`); blank lines and everything from
/// a `#` on are ignored.
pub fn parse(text: &str, length: Length<'_>) -> Result<Vec<f64>, TerrainError> {
    let mut heights = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let content = raw.split('#').next().unwrap_or("");
        let value = content.trim();
        if value.is_empty() {
            continue;
        }
        let column = content.chars().take_while(|c| c.is_whitespace()).count() + 1;
        let refuse = |expected: String| TerrainError {
            line,
            column,
            expected,
            found: format!("`{value}`"),
        };
        if heights.len() == MAX_HEIGHTS {
            return Err(refuse(format!(
                "at most {MAX_HEIGHTS} heights (one per step of the longest run)"
            )));
        }
        let h = length(value).map_err(|e| {
            refuse(format!(
                "one height per line, a number in m or a length with its unit such as `-10cm` ({e})"
            ))
        })?;
        if !(h.abs() <= MAX_HEIGHT) {
            return Err(refuse(format!(
                "a height within ±{MAX_HEIGHT} m of the reference's ground"
            )));
        }
        heights.push(h);
    }
    if heights.is_empty() {
        return Err(TerrainError {
            line: text.lines().count().max(1),
            column: 1,
            expected: "at least one height (one per line, e.g. `-10cm`)".into(),
            found: "no height".into(),
        });
    }
    Ok(heights)
}

/// The distribution of each step's height in a random profile.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "distribution", rename_all = "snake_case")]
pub enum Draw {
    /// Uniform on `[-amplitude, amplitude]` (m).
    Uniform { amplitude: f64 },
    /// Normal with mean 0 and standard deviation `sigma` (m).
    Normal { sigma: f64 },
}

/// A seeded random profile: every step's height drawn independently from `draw`, from one
/// ChaCha8 stream of `seed`, so a profile is the same on every platform and thread count.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RandomTerrain {
    #[serde(flatten)]
    pub draw: Draw,
    pub seed: u64,
}

impl RandomTerrain {
    /// Read `random:uniform:AMPLITUDE[:seed=N]` or `random:normal:SIGMA[:seed=N]` (the
    /// length with its unit, bare numbers m; seed 0 when not given). `None` when `text` does
    /// not start with `random:` (then it names a file).
    pub fn parse(text: &str, length: Length<'_>) -> Option<Result<RandomTerrain, String>> {
        let rest = text.trim().strip_prefix("random:")?;
        Some(Self::parse_rest(rest, length))
    }

    fn parse_rest(rest: &str, length: Length<'_>) -> Result<RandomTerrain, String> {
        const FORM: &str = "`random:uniform:AMPLITUDE[:seed=N]` or `random:normal:SIGMA[:seed=N]`, e.g. `random:uniform:10cm:seed=7`";
        let parts: Vec<&str> = rest.split(':').map(str::trim).collect();
        let (kind, size, seed) = match parts.as_slice() {
            [kind, size] => (*kind, *size, None),
            [kind, size, seed] => (*kind, *size, Some(*seed)),
            _ => return Err(format!("`random:{rest}` is not {FORM}")),
        };
        let v = length(size).map_err(|e| format!("`{size}`: {e} ({FORM})"))?;
        if !(0.0..=MAX_HEIGHT).contains(&v) {
            return Err(format!(
                "`{size}`: the size of a random profile must be from 0 to {MAX_HEIGHT} m"
            ));
        }
        let draw = match kind {
            "uniform" => Draw::Uniform { amplitude: v },
            "normal" => Draw::Normal { sigma: v },
            other => {
                return Err(format!(
                    "`{other}` is not a distribution of a random profile (uniform, normal): {FORM}"
                ));
            }
        };
        let seed = match seed {
            None => 0,
            Some(s) => s
                .strip_prefix("seed=")
                .and_then(|n| n.trim().parse::<u64>().ok())
                .ok_or_else(|| format!("`{s}` is not `seed=N` with N a whole number: {FORM}"))?,
        };
        Ok(RandomTerrain { draw, seed })
    }

    /// The heights of steps `1..=steps`.
    pub fn heights(&self, steps: usize) -> Vec<f64> {
        self.heights_of_run(steps, 0)
    }

    /// The heights of steps `1..=steps` of run `run` of a study: stream `run` of the seed, so
    /// every run has its own profile whatever the scheduling, and run 0's is [`Self::heights`]
    /// (stream 0 is the generator's own).
    pub fn heights_of_run(&self, steps: usize, run: usize) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(run as u64);
        let steps = steps.min(MAX_HEIGHTS);
        match self.draw {
            Draw::Uniform { amplitude } => match Uniform::new_inclusive(-amplitude, amplitude) {
                Ok(u) => (0..steps).map(|_| u.sample(&mut rng)).collect(),
                // Refused only for a non-finite amplitude, which `parse` does not give.
                Err(_) => vec![0.0; steps],
            },
            Draw::Normal { sigma } => match Normal::new(0.0, sigma) {
                Ok(n) => (0..steps).map(|_| n.sample(&mut rng)).collect(),
                Err(_) => vec![0.0; steps],
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn si(s: &str) -> Result<f64, String> {
        crate::check::units::si_value(s, crate::check::units::Dim::LENGTH)
            .map_err(|e| e.to_string())
    }

    #[test]
    fn a_profile_reads_heights_with_units_comments_and_blank_lines() {
        let h = parse("# a step down\n-10cm\n\n  -0.1  # kept\n25 mm\n", &si).unwrap();
        assert_eq!(h, vec![-0.1, -0.1, 0.025]);
    }

    #[test]
    fn a_bad_profile_is_located() {
        let e = parse("0\n  -10 kg\n", &si).unwrap_err();
        assert_eq!((e.line, e.column), (2, 3));
        assert!(e.expected.contains("one height per line"), "{e}");
        assert_eq!(e.found, "`-10 kg`");
        let e = parse("# nothing\n\n", &si).unwrap_err();
        assert_eq!(e.found, "no height");
    }

    #[test]
    fn random_profiles_are_seeded_and_bounded() {
        let r = RandomTerrain::parse("random:uniform:10cm:seed=7", &si)
            .unwrap()
            .unwrap();
        assert_eq!(
            r,
            RandomTerrain {
                draw: Draw::Uniform { amplitude: 0.1 },
                seed: 7
            }
        );
        let (a, b) = (r.heights(50), r.heights(50));
        assert_eq!(a, b);
        assert!(a.iter().all(|h| h.abs() <= 0.1));
        assert!(RandomTerrain::parse("terrain.txt", &si).is_none());
        assert!(
            RandomTerrain::parse("random:cauchy:1", &si)
                .unwrap()
                .unwrap_err()
                .contains("not a distribution")
        );
        assert!(
            RandomTerrain::parse("random:normal:1cm:7", &si)
                .unwrap()
                .unwrap_err()
                .contains("seed=N")
        );
    }
}
