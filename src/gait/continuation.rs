//! Gaits away from the paper's sprinter: continuation in a gait's defining values.
//!
//! The damped Newton of `conditions` converges from the default starting guess of a kind only
//! near the gaits that guess was made for (the sprinter of §3.4). Elsewhere a gait is reached
//! from one that solves, along the straight path in the defining values (contact time, flight
//! time and contact speed of a `fit` gait; the given reference values of a `neutral` one):
//! each step one damped Newton from the previous gait, the step halved when it fails and
//! doubled when it succeeds, every loop bounded. Where the path cannot be followed to its end
//! the family ends, and the failure says where, which model margin ran out there and which
//! defining condition could not be met ([`FamilyEnd`]).
//!
//! Owns the path, its step control, the natural starting gait of each kind and the report of a
//! family's end. It must not change an answer: `Gait::solve` is the direct solve wherever that
//! converges, and a continued gait is the root of the same conditions, to the same tolerance.
//! It knows nothing of specs, sweeps or rendering (the lowering stage and the CLI own those).

use serde::Serialize;

use super::{Gait, GaitError, GaitParams, Stop, Unsolved};
use crate::model::{Slip, SpringLaw};

/// The largest step along the path from the sprinter's gait (a fraction of the path): small
/// enough that each damped Newton starts near the gait it continues, so it stays on the family.
pub const START_STEP: f64 = 0.125;
/// The smallest step (a fraction of the path) before the family is declared ended: 1/1024 of
/// the way, e.g. 3 mm/s of a path from 8.1 to 5 m/s of contact speed.
pub const MIN_STEP: f64 = 1.0 / 1024.0;
/// Steps along one path at most, accepted and refused together (each one damped Newton, or
/// two when the secant's guess leaves the model's domain).
pub const MAX_SOLVES: usize = 200;

/// The paper's sprinter (§3.4): contact time, flight time, contact speed.
const SPRINTER: [f64; 3] = [0.110, 0.141, 8.1];

/// One defining value along the path: where it started, where it was to go, where the family
/// ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PathValue {
    pub name: &'static str,
    pub unit: &'static str,
    pub from: f64,
    pub to: f64,
    /// The value at the last gait solved.
    pub reached: f64,
}

/// A margin of the model at a gait, which vanishes where the model cannot run it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Margin {
    pub name: &'static str,
    pub unit: &'static str,
    /// At the gait the path started from.
    pub start: f64,
    /// At the last gait solved.
    pub end: f64,
    /// What the model does when it reaches 0.
    pub at_zero: &'static str,
}

/// The gait a continuation starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Origin {
    /// The paper's sprinter, where the default starting guess did not converge.
    Sprinter,
    /// The previous gait of a sweep.
    Previous,
}

/// Where a family of gaits continued towards the requested defining values ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FamilyEnd {
    /// The gait the path started from.
    pub origin: Origin,
    /// The defining values: at the origin, requested, and at the family's end.
    pub values: Vec<PathValue>,
    /// How far along the path the last solved gait is (0 to 1).
    pub fraction: f64,
    /// The last gait solved.
    pub last: Gait,
    /// The model's margins at the origin and at the last gait, the one nearest to running
    /// out first.
    pub margins: Vec<Margin>,
    /// The damped Newton's failure at the smallest step past the last gait: each defining
    /// condition's residual.
    pub failure: Unsolved,
}

impl std::error::Error for FamilyEnd {}

impl std::fmt::Display for FamilyEnd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let list = |values: &[&PathValue], pick: fn(&PathValue) -> f64| {
            let v: Vec<String> = values
                .iter()
                .map(|v| format!("{} {} {}", v.name, short(pick(v)), v.unit))
                .collect();
            match v.as_slice() {
                [] => String::new(),
                [one] => one.clone(),
                [init @ .., last] => format!("{} and {last}", init.join(", ")),
            }
        };
        let all: Vec<&PathValue> = self.values.iter().collect();
        let changed: Vec<&PathValue> = self.values.iter().filter(|v| v.from != v.to).collect();
        let origin = match self.origin {
            Origin::Sprinter => {
                "the gait could not be solved from the default starting guess, and the family continued from the sprinter's gait"
            }
            Origin::Previous => "the family continued from the previous gait",
        };
        write!(
            f,
            "no gait with {}: {origin} ({}) ends {:.1}% of the way, at {}",
            list(&all, |v| v.to),
            list(&changed, |v| v.from),
            100.0 * self.fraction,
            list(&changed, |v| v.reached),
        )?;
        let u = self.last.controls[0];
        write!(
            f,
            " (theta* {:.4}°, k* {} kN/m, apex height {} m, speed {} m/s)",
            u.theta.to_degrees(),
            short(u.kc / 1e3),
            short(self.last.apex.z),
            short(self.last.apex.xd)
        )?;
        match self.margins.first() {
            Some(m) if m.end < 0.25 * m.start => write!(
                f,
                "; there the model's {} has fallen from {} to {} {} (at 0: {})",
                m.name,
                short(m.start),
                short(m.end),
                m.unit,
                m.at_zero
            )?,
            _ if self.failure.stop == Stop::Singular => f.write_str(
                "; no margin of the model runs out there: the family turns back (a fold)",
            )?,
            _ => {}
        }
        match &self.failure.stop {
            Stop::Start { leave } => write!(
                f,
                "; the next gait along the path leaves the model's domain: {leave}"
            )?,
            Stop::Singular => f.write_str("; past it the conditions' Jacobian is singular")?,
            Stop::NoDescent => {
                f.write_str("; past it no damped Newton step brings the conditions closer")?
            }
            Stop::NoConvergence | Stop::Budget => write!(
                f,
                "; past it the gait could not be solved ({})",
                self.failure.reason
            )?,
        }
        if let Some((c, r)) = self.failure.worst() {
            write!(
                f,
                ": the {} condition could not be met, it stays {:.4e} {} from its target {}",
                c.name,
                r.abs(),
                c.unit,
                short(c.target)
            )?;
        }
        let bound: Vec<String> = changed
            .iter()
            .map(|v| {
                let side = if v.to > v.reached {
                    "at most"
                } else {
                    "at least"
                };
                format!("{} {side} {} {}", v.name, short(v.reached), v.unit)
            })
            .collect();
        write!(
            f,
            ". So {} cannot hold together on this model: keep {} (where the family ends), or change the other defining values",
            list(&all, |v| v.to),
            bound.join(", "),
        )
    }
}

/// A number in the fewest digits that tell it (at most 6 significant).
fn short(v: f64) -> String {
    let s = format!("{v:.6}");
    let s = if v.abs() >= 1.0 {
        format!(
            "{:.*}",
            6usize.saturating_sub(v.abs().log10() as usize + 1),
            v
        )
    } else {
        s
    };
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// The defining values of a gait: name, unit, value (the given ones only for `neutral`).
fn values(spec: &GaitParams) -> Vec<(&'static str, &'static str, f64)> {
    match *spec {
        GaitParams::Fit {
            contact_time,
            flight_time,
            contact_speed,
        } => vec![
            ("contact time", "s", contact_time),
            ("flight time", "s", flight_time),
            ("contact speed", "m/s", contact_speed),
        ],
        GaitParams::Neutral {
            theta,
            k,
            apex_height: height,
            speed,
        } => [
            ("theta", "rad", theta),
            ("k", "N/m", k),
            ("apex height", "m", height),
            ("speed", "m/s", speed),
        ]
        .into_iter()
        .filter_map(|(n, u, v)| v.map(|v| (n, u, v)))
        .collect(),
        GaitParams::Vertical {
            apex_height: height,
            k,
        }
        | GaitParams::InPlace {
            apex_height: height,
            k,
        } => {
            vec![("apex height", "m", height), ("k", "N/m", k)]
        }
        GaitParams::Circle {
            speed,
            apex_height: height,
            turn,
            k,
        } => vec![
            ("speed", "m/s", speed),
            ("apex height", "m", height),
            ("turn", "rad", turn),
            ("k", "N/m", k),
        ],
        GaitParams::BackAndForth {
            speed,
            apex_height: height,
            k,
        } => vec![
            ("speed", "m/s", speed),
            ("apex height", "m", height),
            ("k", "N/m", k),
        ],
        GaitParams::Alternating {
            speed,
            apex_height: height,
            sway,
            k,
        } => vec![
            ("speed", "m/s", speed),
            ("apex height", "m", height),
            ("sway", "m", sway),
            ("k", "N/m", k),
        ],
    }
}

/// The gait `a + s (b - a)` on the straight path between two gaits of one kind (for `neutral`,
/// with the same value left to solve); `b` itself at `s = 1`, bit for bit.
fn between(a: &GaitParams, b: &GaitParams, s: f64) -> Result<GaitParams, GaitError> {
    if s >= 1.0 {
        return Ok(b.clone());
    }
    let l = |x: f64, y: f64| x + s * (y - x);
    let lo = |x: Option<f64>, y: Option<f64>| match (x, y) {
        (Some(x), Some(y)) => Ok(Some(l(x, y))),
        (None, None) => Ok(None),
        _ => Err(GaitError::Invalid(
            "a neutral gait is continued only from one that solves the same value".into(),
        )),
    };
    Ok(match (a, b) {
        (
            GaitParams::Fit {
                contact_time: t0,
                flight_time: f0,
                contact_speed: v0,
            },
            GaitParams::Fit {
                contact_time: t1,
                flight_time: f1,
                contact_speed: v1,
            },
        ) => GaitParams::Fit {
            contact_time: l(*t0, *t1),
            flight_time: l(*f0, *f1),
            contact_speed: l(*v0, *v1),
        },
        (
            GaitParams::Neutral {
                theta: a0,
                k: b0,
                apex_height: c0,
                speed: d0,
            },
            GaitParams::Neutral {
                theta: a1,
                k: b1,
                apex_height: c1,
                speed: d1,
            },
        ) => GaitParams::Neutral {
            theta: lo(*a0, *a1)?,
            k: lo(*b0, *b1)?,
            apex_height: lo(*c0, *c1)?,
            speed: lo(*d0, *d1)?,
        },
        (
            GaitParams::Vertical {
                apex_height: h0,
                k: k0,
            },
            GaitParams::Vertical {
                apex_height: h1,
                k: k1,
            },
        ) => GaitParams::Vertical {
            apex_height: l(*h0, *h1),
            k: l(*k0, *k1),
        },
        (
            GaitParams::InPlace {
                apex_height: h0,
                k: k0,
            },
            GaitParams::InPlace {
                apex_height: h1,
                k: k1,
            },
        ) => GaitParams::InPlace {
            apex_height: l(*h0, *h1),
            k: l(*k0, *k1),
        },
        (
            GaitParams::Circle {
                speed: v0,
                apex_height: h0,
                turn: t0,
                k: k0,
            },
            GaitParams::Circle {
                speed: v1,
                apex_height: h1,
                turn: t1,
                k: k1,
            },
        ) => GaitParams::Circle {
            speed: l(*v0, *v1),
            apex_height: l(*h0, *h1),
            turn: l(*t0, *t1),
            k: l(*k0, *k1),
        },
        (
            GaitParams::BackAndForth {
                speed: v0,
                apex_height: h0,
                k: k0,
            },
            GaitParams::BackAndForth {
                speed: v1,
                apex_height: h1,
                k: k1,
            },
        ) => GaitParams::BackAndForth {
            speed: l(*v0, *v1),
            apex_height: l(*h0, *h1),
            k: l(*k0, *k1),
        },
        (
            GaitParams::Alternating {
                speed: v0,
                apex_height: h0,
                sway: w0,
                k: k0,
            },
            GaitParams::Alternating {
                speed: v1,
                apex_height: h1,
                sway: w1,
                k: k1,
            },
        ) => GaitParams::Alternating {
            speed: l(*v0, *v1),
            apex_height: l(*h0, *h1),
            sway: l(*w0, *w1),
            k: l(*k0, *k1),
        },
        _ => {
            return Err(GaitError::Invalid(
                "a gait is continued only from a gait of the same kind".into(),
            ));
        }
    })
}

/// Solve `spec`: directly, and where that fails for a kind with a natural start (the
/// sprinter's `fit` gait, and the same gait as a `neutral` one), by continuation from it.
pub fn solve<L: SpringLaw>(slip: &Slip<L>, spec: &GaitParams) -> Result<Gait, GaitError> {
    let direct = match Gait::solve_from(slip, spec, None) {
        Err(GaitError::Unsolved(u)) => u,
        other => return other,
    };
    match natural_start(slip, spec) {
        Some(start) if start.spec != *spec => {
            continue_to(slip, &start, spec, START_STEP, Origin::Sprinter)
        }
        _ => Err(GaitError::Unsolved(direct)),
    }
}

/// The gait a kind's continuation starts from: the paper's sprinter (0.110 s, 0.141 s,
/// 8.1 m/s) solved on this model, as a `fit` gait, or as a `neutral` one with the same value
/// left to solve (the sprinter is neutral: its four values are a neutral gait's). `None` for
/// the other kinds, or where the sprinter itself does not solve on this model.
fn natural_start<L: SpringLaw>(slip: &Slip<L>, spec: &GaitParams) -> Option<Gait> {
    let sprinter = || {
        Gait::solve_from(
            slip,
            &GaitParams::Fit {
                contact_time: SPRINTER[0],
                flight_time: SPRINTER[1],
                contact_speed: SPRINTER[2],
            },
            None,
        )
        .ok()
    };
    match *spec {
        GaitParams::Fit { .. } => sprinter(),
        GaitParams::Neutral {
            theta,
            k,
            apex_height: height,
            speed,
        } => {
            let g = sprinter()?;
            let u = g.controls[0];
            let keep = |given: Option<f64>, v: f64| given.map(|_| v);
            Some(Gait {
                spec: GaitParams::Neutral {
                    theta: keep(theta, u.theta),
                    k: keep(k, u.kc),
                    apex_height: keep(height, g.apex.z),
                    speed: keep(speed, g.apex.xd),
                },
                ..g
            })
        }
        _ => None,
    }
}

/// Continue the solved gait `start` to the defining values of `target` along the straight path
/// between them, in steps of at most `max_step` of the path (halved on failure, doubled on
/// success, never below [`MIN_STEP`], at most [`MAX_SOLVES`] steps). `origin` names `start`
/// in the failure.
pub fn continue_to<L: SpringLaw>(
    slip: &Slip<L>,
    start: &Gait,
    target: &GaitParams,
    max_step: f64,
    origin: Origin,
) -> Result<Gait, GaitError> {
    let max_step = max_step.clamp(MIN_STEP, 1.0);
    let mut s = 0.0;
    let mut h = max_step;
    let mut gait = start.clone();
    // The gait solved before `gait` and where on the path it was: the secant through the two
    // predicts the next gait to second order in the step, so that the damped Newton starts
    // inside its quadratic basin (from the previous gait alone its max-norm backtracking
    // crawls: a periodicity residual of a millimetre weighs as much as the whole step in
    // speed).
    let mut previous: Option<(f64, Gait)> = None;
    let mut failure = None;
    for _ in 0..MAX_SOLVES {
        let next = (s + h).min(1.0);
        let guess = match &previous {
            Some((sp, gp)) if s > *sp => secant(gp, &gait, (next - s) / (s - sp)),
            _ => gait.clone(),
        };
        let spec = between(&start.spec, target, next)?;
        let mut solved = Gait::solve_from(slip, &spec, Some(&guess));
        // A secant guess the model cannot run at the smallest step (at a domain edge the
        // family approaches): start from the previous gait itself, which it can (slower, as
        // its backtracking crawls, so only here), and which tells the conditions' residuals.
        if let Err(GaitError::Unsolved(Unsolved {
            stop: Stop::Start { .. },
            ..
        })) = &solved
            && previous.is_some()
            && h <= MIN_STEP
        {
            solved = Gait::solve_from(slip, &spec, Some(&gait));
        }
        match solved {
            Ok(g) => {
                previous = Some((s, std::mem::replace(&mut gait, g)));
                s = next;
                if s >= 1.0 {
                    return Ok(gait);
                }
                h = (2.0 * h).min(max_step);
            }
            Err(GaitError::Unsolved(u)) => {
                failure = Some(u);
                if h <= MIN_STEP {
                    break;
                }
                h = (h / 2.0).max(MIN_STEP);
            }
            Err(e) => return Err(e),
        }
    }
    let failure = failure.unwrap_or_else(|| Unsolved {
        residuals: Vec::new(),
        iterations: 0,
        reason: format!("the continuation used its {MAX_SOLVES} solves"),
        stop: Stop::Budget,
    });
    Err(GaitError::NoGait(Box::new(family_end(
        slip, start, target, &gait, s, failure, origin,
    ))))
}

/// The gait `b + r (b - a)`: the unknowns a damped Newton reads from a starting gait (its
/// first step's controls, its apex) extrapolated along the secant from `a` to `b`.
fn secant(a: &Gait, b: &Gait, r: f64) -> Gait {
    let e = |x: f64, y: f64| y + r * (y - x);
    let (ua, ub) = (a.controls[0], b.controls[0]);
    let (xa, xb) = (a.apex, b.apex);
    let mut g = b.clone();
    g.controls[0] = crate::model::Controls {
        theta: e(ua.theta, ub.theta),
        phi: e(ua.phi, ub.phi),
        kc: e(ua.kc, ub.kc),
        kd: e(ua.kd, ub.kd),
    };
    g.apex = crate::model::Apex {
        x: e(xa.x, xb.x),
        xd: e(xa.xd, xb.xd),
        y: e(xa.y, xb.y),
        yd: e(xa.yd, xb.yd),
        z: e(xa.z, xb.z),
    };
    g
}

fn family_end<L: SpringLaw>(
    slip: &Slip<L>,
    start: &Gait,
    target: &GaitParams,
    last: &Gait,
    fraction: f64,
    failure: Unsolved,
    origin: Origin,
) -> FamilyEnd {
    let (from, to, reached) = (values(&start.spec), values(target), values(&last.spec));
    let values = from
        .iter()
        .zip(&to)
        .zip(&reached)
        .map(|((a, b), r)| PathValue {
            name: a.0,
            unit: a.1,
            from: a.2,
            to: b.2,
            reached: r.2,
        })
        .collect();
    FamilyEnd {
        origin,
        values,
        fraction,
        last: last.clone(),
        margins: margins(slip, start, last),
        failure,
    }
}

/// The model's margins at `start` and `last`, the one that fell most (relative to its value
/// at the start) first.
fn margins<L: SpringLaw>(slip: &Slip<L>, start: &Gait, last: &Gait) -> Vec<Margin> {
    let l = slip.params.leg();
    let at = |g: &Gait| {
        g.summary(slip).ok().map(|m| {
            [
                m.flight_height,
                l - m.leg_compression,
                g.controls[0].theta.abs(),
                m.flight_time,
            ]
        })
    };
    let (Some(a), Some(b)) = (at(start), at(last)) else {
        return Vec::new();
    };
    let names: [(&'static str, &'static str, &'static str); 4] = [
        (
            "flight height above touchdown (apex height - l cos theta)",
            "m",
            "the leg can no longer touch down from the apex",
        ),
        (
            "leg length at bottom",
            "m",
            "the leg is compressed to collapse",
        ),
        ("touchdown angle", "rad", "the leg touches down vertically"),
        ("flight time", "s", "no flight: the body does not lift off"),
    ];
    let mut out: Vec<Margin> = (0..4)
        .filter(|&i| a[i] > 0.0 && a[i].is_finite() && b[i].is_finite())
        .map(|i| Margin {
            name: names[i].0,
            unit: names[i].1,
            start: a[i],
            end: b[i],
            at_zero: names[i].2,
        })
        .collect();
    out.sort_by(|x, y| (x.end / x.start).total_cmp(&(y.end / y.start)));
    out
}
