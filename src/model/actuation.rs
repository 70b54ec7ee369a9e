//! More leg actuation (paper Appendices A and B): a decompression stiffness schedule with more
//! than one phase, and a change of the leg's rest length at bottom.
//!
//! Owns what a step's extra controls mean and their order after the chart's four: first one
//! stiffness per further decompression phase (`k2`, `k3`, …), then the rest-length change
//! `dl`. It must not integrate anything: `step` reads the schedule and asks `stance` for one
//! phase per entry.
//!
//! The decompression of a step starts at bottom with `kd`; each [`Switch`] starts the next
//! phase, with its own stiffness, at an event of the stance: when the leg has re-extended a
//! fraction of its bottom compression, or a time after bottom. With `dl` the leg is a spring of
//! rest length `l` in series with an actuator whose length jumps by `dl` at bottom: the
//! spring's force is `f_lambda(r - dl)` from bottom on and liftoff is at `|r| = l + dl`. At
//! touchdown the leg has its rest length `l` again (the swing leg is massless, §2.1).

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The most schedule switches a step may have (phases `k2` to `k5`).
pub const MAX_SWITCHES: usize = 4;
/// The most extra controls of a step: every switch's stiffness and `dl`.
pub const MAX_EXTRA: usize = MAX_SWITCHES + 1;
/// The names of the switch stiffnesses, in order.
pub const SWITCH_NAMES: [&str; MAX_SWITCHES] = ["k2", "k3", "k4", "k5"];
/// The name of the rest-length change.
pub const REST_LENGTH_NAME: &str = "dl";

/// The event that starts a further decompression phase.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Switch {
    /// When the leg has re-extended this fraction (0 < fraction < 1) of its bottom
    /// compression: at `|r| = r_b + fraction (l + dl - r_b)`, with `r_b` the bottom length.
    Extension { fraction: f64 },
    /// This long (s) after bottom.
    After { time: f64 },
}

impl std::fmt::Display for Switch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Switch::Extension { fraction } => write!(
                f,
                "when the leg has re-extended {}% of its compression",
                fraction * 100.0
            ),
            Switch::After { time } => write!(f, "{} ms after bottom", time * 1e3),
        }
    }
}

/// A schedule that cannot be integrated.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ActuationError {
    #[error("at most {MAX_SWITCHES} schedule switches, found {0}")]
    TooMany(usize),
    #[error("switch fraction {0} must lie strictly between 0 and 1")]
    Fraction(f64),
    #[error("switch time {0} s must be a finite time > 0")]
    Time(f64),
}

/// A step's actuation beyond the paper's four controls. The default is the paper's: one
/// decompression stiffness `kd`, a constant rest length.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Actuation {
    switches: Vec<Switch>,
    rest_length: bool,
}

impl Actuation {
    /// A schedule with `switches` in order, and a rest-length change if `rest_length`.
    pub fn new(switches: Vec<Switch>, rest_length: bool) -> Result<Self, ActuationError> {
        if switches.len() > MAX_SWITCHES {
            return Err(ActuationError::TooMany(switches.len()));
        }
        for s in &switches {
            match *s {
                Switch::Extension { fraction } if !(fraction > 0.0 && fraction < 1.0) => {
                    return Err(ActuationError::Fraction(fraction));
                }
                Switch::After { time } if !(time.is_finite() && time > 0.0) => {
                    return Err(ActuationError::Time(time));
                }
                _ => {}
            }
        }
        Ok(Actuation {
            switches,
            rest_length,
        })
    }

    /// The switches, in order: switch `i` starts the phase of stiffness `SWITCH_NAMES[i]`.
    pub fn switches(&self) -> &[Switch] {
        &self.switches
    }

    /// Whether the rest length changes at bottom.
    pub fn rest_length(&self) -> bool {
        self.rest_length
    }

    /// The paper's actuation: no extra control.
    pub fn is_none(&self) -> bool {
        self.switches.is_empty() && !self.rest_length
    }

    /// Number of extra controls per step.
    pub fn extra(&self) -> usize {
        self.switches.len() + usize::from(self.rest_length)
    }

    /// The names of the extra controls, in order.
    pub fn names(&self) -> Vec<&'static str> {
        let mut out: Vec<&'static str> = SWITCH_NAMES[..self.switches.len()].to_vec();
        if self.rest_length {
            out.push(REST_LENGTH_NAME);
        }
        out
    }

    /// The extra controls that leave a step as the paper's: every later stiffness equal to
    /// `kd`, no rest-length change.
    pub fn neutral(&self, kd: f64) -> Vec<f64> {
        let mut out = vec![kd; self.switches.len()];
        if self.rest_length {
            out.push(0.0);
        }
        out
    }

    /// Index of the rest-length change among the extra controls.
    pub fn rest_length_index(&self) -> Option<usize> {
        self.rest_length.then_some(self.switches.len())
    }
}
