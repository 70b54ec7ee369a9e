//! Reference gaits (paper §2.2, §3.4, §3.6): the unperturbed sequences `(x*_j, u*_j)` of eq. (8)
//! that deadbeat control stabilises, solved by the damped Newton of `solve::damped` with dual
//! Jacobians (`conditions`).
//!
//! Owns what makes a gait a gait: its defining conditions (periodicity, possibly up to a
//! rotation about the vertical; the sprinter's measured contact and flight times and contact
//! speed) and the solution of those conditions. It must not know about specs (the lowering
//! stage builds a `GaitParams`) nor about problems (criteria, synergies).

mod conditions;
pub mod continuation;
pub mod declared;

use nalgebra::{Rotation2, Vector2};
use num_dual::DualSVec64;
use serde::Serialize;
use thiserror::Error;

use crate::model::{Apex, Controls, DomainError, Slip, SpringLaw, StepRecord};

pub use conditions::{Condition, Stop, Unsolved};
pub use continuation::{FamilyEnd, Margin, PathValue};

/// What defines a reference gait, by kind: the numbers a spec's `gait` item gives (the checker
/// builds this type directly), SI units, angles in radians. The gait stage solves for the rest
/// of the reference point.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum GaitParams {
    /// Neutral gait fitted to trajectory data (§3.4): contact time (s), flight time (s), mean
    /// forward speed during contact (m/s); solves theta*, k*, apex speed and height, with
    /// phi* = 0 and kc* = kd* = k*.
    Fit {
        contact_time: f64,
        flight_time: f64,
        contact_speed: f64,
    },
    /// Neutral gait given by its reference values: theta (rad), k (N/m), apex_height (m),
    /// speed (apex forward speed) (m/s). A spec gives exactly three (the checker's rule) and
    /// the gait stage solves periodicity, one equation, for the fourth; given all four, it
    /// takes them as they are.
    Neutral {
        theta: Option<f64>,
        k: Option<f64>,
        apex_height: Option<f64>,
        speed: Option<f64>,
    },
    /// Hopping on a vertical line (Figs. 2, 4): theta* = phi* = 0, kc* = kd* = k. Only the
    /// spring controls matter (phi is singular at theta = 0); problems default to
    /// `free = kc, kd`.
    Vertical { apex_height: f64, k: f64 },
    /// The spatial hopper with zero forward speed (Fig. 5): the apex state has all five
    /// components, the reference foot is under the body. Problems default to the foot chart.
    InPlace { apex_height: f64, k: f64 },
    /// Circle hopping (§3.6): constant apex speed and height, the direction turning by `turn`
    /// (rad) (0 < |turn| < pi, positive to the left) each step, at spring constant k.
    Circle {
        speed: f64,
        apex_height: f64,
        turn: f64,
        k: f64,
    },
    /// Back-and-forth hopping: circle hopping with a turn of pi, alternating between two apex
    /// states with opposite velocities; its centre is midway between them.
    BackAndForth {
        speed: f64,
        apex_height: f64,
        k: f64,
    },
    /// Alternating gait (§3.6): two-step period, the feet alternating at lateral offsets
    /// `+sway` and `-sway` (m) from the line of progression of the apexes; the body sways
    /// between them, its lateral speed at apex reversing every step.
    Alternating {
        speed: f64,
        apex_height: f64,
        sway: f64,
        k: f64,
    },
}

/// A solved reference gait.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Gait {
    pub spec: GaitParams,
    /// `x*_0`.
    pub apex: Apex<f64>,
    /// `u*_0, u*_1, …` repeating with this period (1 or 2), each repetition rotated by
    /// `turn` about the vertical.
    pub controls: Vec<Controls<f64>>,
    /// Rotation of the gait per period (rad) (0 for straight gaits).
    pub turn: f64,
    /// Centre of the apex circle for turning gaits.
    pub centre: Option<[f64; 2]>,
}

/// `x*_0, …, x*_n` and `u*_0, …, u*_{n-1}`.
pub type Reference = (Vec<Apex<f64>>, Vec<Controls<f64>>);

/// A gait that could not be solved, or whose reference left the model's domain.
#[derive(Debug, Clone, PartialEq, Error, Serialize)]
pub enum GaitError {
    #[error(transparent)]
    Unsolved(#[from] Unsolved),
    #[error("the reference gait leaves the domain: {0}")]
    Domain(#[from] DomainError),
    #[error("invalid gait: {0}")]
    Invalid(String),
    /// No gait with the defining values given: the family continued from a gait that solves
    /// ends before reaching them (`continuation`).
    #[error(transparent)]
    NoGait(Box<FamilyEnd>),
}

/// The measured summary of one reference step (`slipc gait`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GaitSummary {
    pub contact_time: f64,
    pub flight_time: f64,
    pub step_length: f64,
    /// Mean forward speed in stance (horizontal distance over contact time).
    pub contact_speed: f64,
    /// `l - r_bottom`.
    pub leg_compression: f64,
    /// The largest leg force, at bottom, in body weights.
    pub peak_force: f64,
    pub touchdown_height: f64,
    /// Flight height of the apex above touchdown, `z - l cos(theta)`.
    pub flight_height: f64,
}

type D4 = DualSVec64<4>;
type D3 = DualSVec64<3>;
type D2 = DualSVec64<2>;
type D1 = DualSVec64<1>;

fn cst<const N: usize>(v: f64) -> DualSVec64<N> {
    DualSVec64::from_re(v)
}

/// Rotate an apex about the vertical through `centre` by `angle`.
pub fn rotate_apex(a: &Apex<f64>, centre: [f64; 2], angle: f64) -> Apex<f64> {
    let r = Rotation2::new(angle);
    let p = r * Vector2::new(a.x - centre[0], a.y - centre[1]);
    let v = r * Vector2::new(a.xd, a.yd);
    Apex {
        x: centre[0] + p.x,
        xd: v.x,
        y: centre[1] + p.y,
        yd: v.y,
        z: a.z,
    }
}

impl Gait {
    /// Solve the gait `spec` on the model `slip` (its parameters and spring law): by damped
    /// Newton from the default starting guess, and where that fails (a `fit` or `neutral` gait
    /// far from the paper's sprinter), by continuation in the defining values from the
    /// sprinter's gait (`continuation::solve`). Wherever the direct solve converges its answer
    /// is the answer.
    pub fn solve<L: SpringLaw>(slip: &Slip<L>, spec: &GaitParams) -> Result<Gait, GaitError> {
        continuation::solve(slip, spec)
    }

    /// Solve the gait `spec` by one damped Newton: from the unknowns of `start` (a solved gait
    /// of the same kind, e.g. the previous one of a family) or, without one, from the default
    /// starting guess of the kind.
    pub fn solve_from<L: SpringLaw>(
        slip: &Slip<L>,
        spec: &GaitParams,
        start: Option<&Gait>,
    ) -> Result<Gait, GaitError> {
        // The unknowns of the starting gait: its first step's controls and its apex.
        let from = start.map(|g| (g.controls[0], g.apex));
        let l = slip.params.leg();
        let g = slip.params.gravity();
        let straight = |apex: Apex<f64>, u: Controls<f64>| Gait {
            spec: spec.clone(),
            apex,
            controls: vec![u],
            turn: 0.0,
            centre: None,
        };
        // A neutral gait from (theta*, k*, z*, xd*): phi* = 0, kc* = kd* = k*, no lateral motion.
        let neutral = |q: [f64; 4]| {
            straight(
                Apex {
                    x: 0.0,
                    xd: q[3],
                    y: 0.0,
                    yd: 0.0,
                    z: q[2],
                },
                Controls {
                    theta: q[0],
                    phi: 0.0,
                    kc: q[1],
                    kd: q[1],
                },
            )
        };
        match *spec {
            GaitParams::Fit {
                contact_time,
                flight_time,
                contact_speed,
            } => {
                for (name, v) in [
                    ("contact time", contact_time),
                    ("flight time", flight_time),
                    ("contact speed", contact_speed),
                ] {
                    if !(v.is_finite() && v > 0.0) {
                        return Err(GaitError::Invalid(format!(
                            "{name} must be positive, got {v}"
                        )));
                    }
                }
                // Initial guess: a spring-mass bounce with the measured times (§3.4).
                let speed0 = contact_speed;
                let height0 = l * 0.9 + g * (flight_time / 2.0).powi(2) / 2.0;
                let theta0 = ((speed0 * contact_time / 2.0) / l).clamp(0.05, 0.95).asin();
                let omega = std::f64::consts::PI / contact_time;
                let k0 = slip.params.mass() * omega * omega;
                let q0 = match from {
                    Some((u, x)) => [u.theta, u.kc, x.z, x.xd],
                    None => [theta0, k0, height0, speed0],
                };
                let conditions = [
                    Condition::new("contact time", "s", contact_time),
                    Condition::new("flight time", "s", flight_time),
                    Condition::new("contact speed", "m/s", contact_speed),
                    Condition::new("periodicity (next apex height)", "m", 0.0),
                ];
                let q =
                    conditions::solve(&conditions, q0, [1.0, k0, 1.0, speed0], |q: &[D4; 4]| {
                        let x = Apex {
                            x: cst(0.0),
                            xd: q[3],
                            y: cst(0.0),
                            yd: cst(0.0),
                            z: q[2],
                        };
                        let u = Controls {
                            theta: q[0],
                            phi: cst(0.0),
                            kc: q[1],
                            kd: q[1],
                        };
                        let s = slip.step(&x, &u)?;
                        let contact = s.liftoff.t - s.touchdown.t;
                        Ok([
                            contact,
                            s.apex_time - contact,
                            (s.liftoff.pos[0] - s.touchdown.pos[0]) / contact,
                            s.apex.z - q[2],
                        ])
                    })?;
                Ok(neutral(q))
            }
            GaitParams::Neutral {
                theta,
                k,
                apex_height: height,
                speed,
            } => {
                let given = [theta, k, height, speed];
                let missing: Vec<usize> = (0..4).filter(|&i| given[i].is_none()).collect();
                let mut q = [
                    theta.unwrap_or(0.45),
                    k.unwrap_or(2e4),
                    height.unwrap_or(l * 0.95),
                    speed.unwrap_or(5.0),
                ];
                match missing.as_slice() {
                    [] => {}
                    [i] => {
                        let i = *i;
                        let conditions =
                            [Condition::new("periodicity (next apex height)", "m", 0.0)];
                        let scale = [[1.0, q[1], 1.0, q[3].abs().max(1.0)][i]];
                        if let Some((u, x)) = from {
                            q[i] = [u.theta, u.kc, x.z, x.xd][i];
                        } else if i == 0 {
                            q[0] = steepest_symmetric_theta(slip, q[1], q[2], q[3]).unwrap_or(q[0]);
                        }
                        let base = q;
                        let sol = conditions::solve(&conditions, [q[i]], scale, |v: &[D1; 1]| {
                            let mut p: [D1; 4] = base.map(cst);
                            p[i] = v[0];
                            let x = Apex {
                                x: cst(0.0),
                                xd: p[3],
                                y: cst(0.0),
                                yd: cst(0.0),
                                z: p[2],
                            };
                            let u = Controls {
                                theta: p[0],
                                phi: cst(0.0),
                                kc: p[1],
                                kd: p[1],
                            };
                            let s = slip.step(&x, &u)?;
                            Ok([s.bottom.pos[0] - s.foot[0]])
                        })?;
                        q[i] = sol[0];
                    }
                    _ => {
                        return Err(GaitError::Invalid(
                            "a neutral gait needs at least three of theta, k, height and speed"
                                .into(),
                        ));
                    }
                }
                Ok(neutral(q))
            }
            GaitParams::Vertical {
                apex_height: height,
                k,
            }
            | GaitParams::InPlace {
                apex_height: height,
                k,
            } => Ok(straight(
                Apex {
                    x: 0.0,
                    xd: 0.0,
                    y: 0.0,
                    yd: 0.0,
                    z: height,
                },
                Controls {
                    theta: 0.0,
                    phi: 0.0,
                    kc: k,
                    kd: k,
                },
            )),
            GaitParams::Circle {
                speed,
                apex_height: height,
                turn,
                k,
            } => turning(slip, spec, speed, height, turn, k, from),
            GaitParams::BackAndForth {
                speed,
                apex_height: height,
                k,
            } => turning(slip, spec, speed, height, std::f64::consts::PI, k, from),
            GaitParams::Alternating {
                speed,
                apex_height: height,
                sway,
                k,
            } => {
                let conditions = [
                    Condition::new("periodicity (next apex height)", "m", 0.0),
                    Condition::new("mirror (next apex lateral speed reversed)", "m/s", 0.0),
                    Condition::new("foot offset (half the step width)", "m", sway),
                ];
                let q0 = match from {
                    Some((u, x)) => [u.theta, u.phi, x.yd],
                    None => {
                        let theta0 = neutral_theta(slip, speed, height, k)?;
                        let phi0 = (sway / (l * theta0.sin())).atan();
                        [theta0, phi0, 0.1 * sway.signum()]
                    }
                };
                let q = conditions::solve(&conditions, q0, [1.0, 1.0, 1.0], |q: &[D3; 3]| {
                    let x = Apex {
                        x: cst(0.0),
                        xd: cst(speed),
                        y: cst(0.0),
                        yd: q[2],
                        z: cst(height),
                    };
                    let u = Controls {
                        theta: q[0],
                        phi: q[1],
                        kc: cst(k),
                        kd: cst(k),
                    };
                    let s = slip.step(&x, &u)?;
                    Ok([s.apex.z - height, s.apex.yd + q[2], s.foot[1]])
                })?;
                let u0 = Controls {
                    theta: q[0],
                    phi: q[1],
                    kc: k,
                    kd: k,
                };
                Ok(Gait {
                    spec: spec.clone(),
                    apex: Apex {
                        x: 0.0,
                        xd: speed,
                        y: 0.0,
                        yd: q[2],
                        z: height,
                    },
                    controls: vec![u0, Controls { phi: -q[1], ..u0 }],
                    turn: 0.0,
                    centre: None,
                })
            }
        }
    }

    /// Steps in one period of the gait.
    pub fn period(&self) -> usize {
        self.controls.len()
    }

    /// `u*_j`: the controls of the period, rotated by the turn of every completed period.
    pub fn control(&self, j: usize) -> Controls<f64> {
        let p = self.period();
        let u = self.controls[j % p];
        Controls {
            phi: u.phi + self.turn * (j / p) as f64,
            ..u
        }
    }

    /// `x*_0, …, x*_n` and `u*_0, …, u*_{n-1}` (eq. 8), by iterating the return map.
    pub fn reference<L: SpringLaw>(
        &self,
        slip: &Slip<L>,
        n: usize,
    ) -> Result<Reference, DomainError> {
        let us: Vec<_> = (0..n).map(|j| self.control(j)).collect();
        let xs = slip.rn(&self.apex, &us)?;
        Ok((xs, us))
    }

    /// Contact and flight times, step length, compression and peak force of the first step.
    pub fn summary<L: SpringLaw>(&self, slip: &Slip<L>) -> Result<GaitSummary, DomainError> {
        let u = self.control(0);
        let r: StepRecord = slip.records(&self.apex, &[u])?.remove(0);
        let b = r.bottom.pos;
        let rb = ((b[0] - r.foot[0]).powi(2) + (b[1] - r.foot[1]).powi(2) + b[2].powi(2)).sqrt();
        let l = slip.params.leg();
        let force = |k: f64| slip.law.force(rb, k, l);
        let weight = slip.params.mass() * slip.params.gravity();
        let td = l * u.theta.cos();
        Ok(GaitSummary {
            contact_time: r.contact_time(),
            flight_time: r.flight_time(),
            step_length: ((r.apex.x - r.initial.x).powi(2) + (r.apex.y - r.initial.y).powi(2))
                .sqrt(),
            contact_speed: ((r.liftoff.pos[0] - r.touchdown.pos[0]).powi(2)
                + (r.liftoff.pos[1] - r.touchdown.pos[1]).powi(2))
            .sqrt()
                / r.contact_time(),
            leg_compression: l - rb,
            peak_force: force(u.kc).max(force(u.kd)) / weight,
            touchdown_height: td,
            flight_height: self.apex.z - td,
        })
    }
}

/// Symmetric neutral gaits come in pairs for a given stiffness, height and speed (a steep
/// and a shallow leg). Scan the touchdown angle for sign changes of the symmetry condition
/// and return the largest bracketing angle: Newton from there finds the gait with the
/// flattest leg, the one the paper's sprinter runs (27.34° against 25.4°).
fn steepest_symmetric_theta<L: SpringLaw>(
    slip: &Slip<L>,
    k: f64,
    height: f64,
    speed: f64,
) -> Option<f64> {
    let l = slip.params.leg();
    let x = Apex {
        x: 0.0,
        xd: speed,
        y: 0.0,
        yd: 0.0,
        z: height,
    };
    let asym = |theta: f64| {
        let u = Controls {
            theta,
            phi: 0.0,
            kc: k,
            kd: k,
        };
        slip.step(&x, &u).ok().map(|s| s.bottom.pos[0] - s.foot[0])
    };
    // Touchdown needs l cos(theta) < height.
    let low = if height < l { (height / l).acos() } else { 0.0 };
    let high = 1.4;
    let n = 128;
    let grid: Vec<(f64, Option<f64>)> = (1..n)
        .map(|i| {
            let t = low + (high - low) * i as f64 / n as f64;
            (t, asym(t))
        })
        .collect();
    grid.windows(2).rev().find_map(|w| match (w[0].1, w[1].1) {
        (Some(a), Some(b)) if a.signum() != b.signum() => {
            Some(w[0].0 + (w[1].0 - w[0].0) * a / (a - b))
        }
        _ => None,
    })
}

/// The touchdown angle of the neutral gait with the given speed, height and stiffness: a
/// starting point for gaits that bend it.
fn neutral_theta<L: SpringLaw>(
    slip: &Slip<L>,
    speed: f64,
    height: f64,
    k: f64,
) -> Result<f64, GaitError> {
    let g = Gait::solve(
        slip,
        &GaitParams::Neutral {
            theta: None,
            k: Some(k),
            apex_height: Some(height),
            speed: Some(speed),
        },
    )?;
    Ok(g.controls[0].theta)
}

/// Circle hopping: the next apex has the same height and its velocity turned by `turn`.
/// With `kc = kd` energy is conserved, so height and direction are the two conditions.
fn turning<L: SpringLaw>(
    slip: &Slip<L>,
    spec: &GaitParams,
    speed: f64,
    height: f64,
    turn: f64,
    k: f64,
    from: Option<(Controls<f64>, Apex<f64>)>,
) -> Result<Gait, GaitError> {
    let (st, ct) = turn.sin_cos();
    let conditions = [
        Condition::new("periodicity (next apex height)", "m", 0.0),
        Condition::new("turn (next apex direction)", "m/s", 0.0),
    ];
    // Start from the neutral gait for gentle turns, from a vertical bounce along the leg for
    // reversals (back-and-forth hopping).
    let theta0 = if let Some((u, _)) = from {
        u.theta
    } else if ct > 0.0 {
        neutral_theta(slip, speed, height, k)?
    } else {
        let l = slip.params.leg();
        let g = slip.params.gravity();
        // tan(theta) = speed / vertical speed at touchdown: the velocity along the leg.
        let mut th: f64 = 0.5;
        for _ in 0..50 {
            th = (speed / (2.0 * g * (height - l * th.cos()).max(1e-6)).sqrt()).atan();
        }
        th
    };
    let phi0 = match from {
        Some((u, _)) => u.phi,
        None => turn / 2.0 * ct.max(0.0),
    };
    let q = conditions::solve(&conditions, [theta0, phi0], [1.0, 1.0], |q: &[D2; 2]| {
        let x = Apex {
            x: cst(0.0),
            xd: cst(speed),
            y: cst(0.0),
            yd: cst(0.0),
            z: cst(height),
        };
        let u = Controls {
            theta: q[0],
            phi: q[1],
            kc: cst(k),
            kd: cst(k),
        };
        let s = slip.step(&x, &u)?;
        // The velocity is parallel to the direction `turn`: its normal component vanishes.
        Ok([s.apex.z - height, s.apex.xd * st - s.apex.yd * ct])
    })?;
    let apex = Apex {
        x: 0.0,
        xd: speed,
        y: 0.0,
        yd: 0.0,
        z: height,
    };
    let u = Controls {
        theta: q[0],
        phi: q[1],
        kc: k,
        kd: k,
    };
    let next = slip.r1(&apex, &u)?;
    if next.xd * ct + next.yd * st <= 0.0 {
        return Err(GaitError::Invalid(format!(
            "the solved step turns the other way (next apex velocity {:.4}, {:.4}): no circle gait with this turn near the starting guess",
            next.xd, next.yd
        )));
    }
    // The centre C of the rotation taking x*_0 to x*_1: (I - R) C = p1 - R p0.
    let r = Rotation2::new(turn);
    let a = nalgebra::Matrix2::identity() - r.matrix();
    let rhs = Vector2::new(next.x, next.y) - r * Vector2::new(apex.x, apex.y);
    let centre = a.lu().solve(&rhs).map(|c| [c.x, c.y]).ok_or_else(|| {
        GaitError::Invalid("a turn of 0 has no centre: use a neutral gait".into())
    })?;
    Ok(Gait {
        spec: spec.clone(),
        apex,
        controls: vec![u],
        turn,
        centre: Some(centre),
    })
}
