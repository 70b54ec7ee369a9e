//! One step of a declared model, section to section: each phase integrated under error
//! control until one of its events fires — by the Runge–Kutta–Nyström 8(6) pair
//! (`model::tableau::rkn`) where the phase's dynamics are `r'' = f(r)` (`Phase::nystrom`:
//! the accelerations alone at eight stages a step), else by the Dormand–Prince 8(5,3) pair
//! (`model::tableau`, Hairer's combined error estimate) — the event located on real numbers
//! within the last step (its root on the step's Hermite interpolant, then Newton's method on
//! the one-step map from there, safeguarded by the step's bracket), then taken in the
//! caller's scalar to the located time and corrected by one Newton step of the guard, which
//! gives the event time and state their exact derivatives (docs/theory.md:
//! `dt/dp = -(∇g · ds/dp) / ġ`).
//!
//! Owns the step-size rule, the two schemes' steps, event detection and location, the
//! margins' checks and the bounds that keep every loop finite (steps per phase, rejections
//! per step, events per step, iterations per location, the model's `longest_phase`). It
//! evaluates only the tapes the model compiled (`tape.rs`), into buffers allocated once per
//! step. It must not compile expressions nor compose steps.

use super::{EventRecord, Model, Nystrom, Phase, StepRecord, Tape, Target};
use crate::model::Accuracy;
use crate::model::error::DeclaredExit;
use crate::model::tableau::{A, B, E3, E5, STAGES, rkn};
use num_dual::{Dual64, DualNum};

/// Most accepted integration steps in one phase.
const MAX_STEPS: usize = 100_000;
/// Most consecutive rejected steps before the phase is `inaccurate`.
const MAX_REJECTS: usize = 60;
/// Most events in one step.
pub const MAX_EVENTS: usize = 64;
/// Most iterations locating an event within a step.
const MAX_LOCATE: usize = 60;
/// The local error of a step is held to this fraction of the accuracy's tolerance, so that
/// the error summed over a phase of some tens of steps stays within the tolerance.
const LOCAL_FRACTION: f64 = 1e-2;
/// The tightest local tolerance (near rounding of unit-sized states).
const MIN_LOCAL: f64 = 1e-15;
/// A guard within this of zero (in its own SI unit) when a phase begins counts as zero.
const ENTRY_ZERO: f64 = 1e-12;
/// The first step of a phase (s); error control adapts it at once.
const FIRST_STEP: f64 = 1e-3;
/// The weight of the Nyström pair's 4th-order estimate in Hairer's combination, as the
/// built-in stance's (`model::nystrom`, where the combination with this weight still
/// overstates a step's error several times over).
const LOW_ORDER_WEIGHT: f64 = 1.0;
/// A Newton step on the one-step map this small, relative to the step, ends an event's
/// location: the root it gives is off by about the square of it times the relative change
/// of the guard's rate over the step (about 1e-12 of the step for a resolved step), which the
/// event's Newton step in the caller's scalar then corrects to first order; the event-time
/// derivatives are then off by about that relative error, far below the Jacobians' 1e-9.
const LOCATED: f64 = 1e-6;

fn re<D: DualNum<Primitive = f64> + Copy>(v: &[D]) -> Vec<f64> {
    v.iter().map(|x| x.re()).collect()
}

/// The step's local tolerance from the accuracy: a finer grid (`refine`) asks `refine^8`
/// less of each step, as an 8th-order grid `refine` times finer would give.
fn local_tolerance(acc: &Accuracy) -> f64 {
    (acc.tolerance * LOCAL_FRACTION / f64::from(acc.refine).powi(8)).max(MIN_LOCAL)
}

/// Buffers of one scalar, allocated once per step.
struct Work<D> {
    /// DOP853's stages `k_i` (STAGES × continuous states).
    k: Vec<D>,
    /// The Nyström pair's stages: accelerations (`rkn::STAGES` × positions).
    ka: Vec<D>,
    /// Whether `ka`'s first stage is the acceleration at the state the next step starts
    /// from (first same as last: an accepted step's last stage is the next one's first).
    ready: bool,
    /// A stage's state.
    yi: Vec<D>,
    /// Tape registers.
    regs: Vec<D>,
}

impl<D: DualNum<Primitive = f64> + Copy> Work<D> {
    fn new(m: &Model) -> Self {
        let ns = m.n_cont + m.n_disc;
        Work {
            k: vec![D::zero(); STAGES * m.n_cont],
            ka: vec![D::zero(); rkn::STAGES * m.n_cont.div_ceil(2)],
            ready: false,
            yi: vec![D::zero(); ns],
            regs: Vec::new(),
        }
    }

    /// The step from the state the stages started at was accepted and the next starts at
    /// its end: for the Nyström pair its last stage is the next step's first.
    fn accept(&mut self, ph: &Phase) {
        if let Some(ny) = &ph.nystrom {
            let np = ny.positions.len();
            let last = (rkn::STAGES - 1) * np;
            self.ka.copy_within(last..last + np, 0);
            self.ready = true;
        }
    }
}

/// The real-number buffers every pass needs beside the caller's scalar's.
struct Real {
    work: Work<f64>,
    along: Along,
    /// The last step of the phase before, where its steps followed its dynamics (not a
    /// phase of constant accelerations, whose steps are as long as allowed): the next
    /// phase's first step, which error control then adapts, as the ramp from
    /// [`FIRST_STEP`] would in a few steps more.
    carry: Option<f64>,
}

/// Buffers for a guard's rate along the flow: the states and controls as duals, registers.
#[derive(Default)]
struct Along {
    s: Vec<Dual64>,
    u: Vec<Dual64>,
    regs: Vec<Dual64>,
}

/// `r_1` of `m` from section coordinates `coords` under `inputs`, the step's controls then
/// its ground height (see `Model::step_recorded_on`, which checks the lengths).
pub(super) fn step<D: DualNum<Primitive = f64> + Copy>(
    m: &Model,
    coords: &[D],
    inputs: &[D],
    acc: &Accuracy,
    observe: &mut dyn FnMut(usize, f64, &[f64]),
) -> Result<(Vec<D>, StepRecord), DeclaredExit> {
    let controls = inputs;
    // The one caller builds `inputs`; never index past what it built.
    if coords.len() != m.coords.len() || inputs.len() != m.n_ctrl + 1 {
        return Err(DeclaredExit::Dimensions {
            coords: coords.len(),
            controls: inputs.len().saturating_sub(1),
            want_coords: m.coords.len(),
            want_controls: m.n_ctrl,
        });
    }
    let mut s: Vec<D> = m.reference.iter().map(|&v| D::from(v)).collect();
    for (k, &i) in m.coords.iter().enumerate() {
        s[i] = coords[k];
    }
    let mut work = Work::<D>::new(m);
    // A step starts at a section state: what the section sets (the SLIP's zd = 0, the
    // walker's x over its stance foot) follows from the coordinates as at a step's end.
    if let Some(section) = m.events.iter().find(|e| e.to == Target::Section) {
        let mut values = vec![D::zero(); section.resets.len()];
        section
            .resets_tape
            .eval(&s, controls, &mut work.regs, &mut values);
        for ((i, _), v) in section.resets.iter().zip(values) {
            s[*i] = v;
        }
    }
    let mut real = Real {
        work: Work::<f64>::new(m),
        along: Along::default(),
        carry: None,
    };
    let mut phase = m.start;
    let mut time = 0.0;
    let mut record = StepRecord {
        events: Vec::new(),
        duration: 0.0,
    };
    for _ in 0..MAX_EVENTS {
        let (event, at, dt) = pass(
            m, phase, &s, controls, acc, time, &mut work, &mut real, observe,
        )?;
        let e = &m.events[event];
        // Every reset reads the states before the event's assignments.
        let mut next = at.clone();
        let mut values = vec![D::zero(); e.resets.len()];
        e.resets_tape
            .eval(&at, controls, &mut work.regs, &mut values);
        for ((i, _), v) in e.resets.iter().zip(values) {
            next[*i] = v;
        }
        time += dt;
        let next_re = re(&next);
        if let Some(k) = next_re.iter().position(|v| !v.is_finite()) {
            return Err(DeclaredExit::NonFinite {
                phase: format!("{} (after the reset of `{}`)", m.phases[phase].name, e.name),
                time: dt,
                state: m.vars[k].name.clone(),
            });
        }
        record.events.push(EventRecord {
            event: e.name.clone(),
            time,
            state: next_re,
        });
        match e.to {
            Target::Section => {
                record.duration = time;
                return Ok((m.coords.iter().map(|&i| next[i]).collect(), record));
            }
            Target::Phase(p) => {
                phase = p;
                s = next;
            }
        }
    }
    Err(DeclaredExit::TooManyEvents { limit: MAX_EVENTS })
}

/// The rate of every continuous state of phase `ph` at states `s` into `out`.
#[inline]
fn rates<D: DualNum<Primitive = f64> + Copy>(
    ph: &Phase,
    s: &[D],
    u: &[D],
    regs: &mut Vec<D>,
    out: &mut [D],
) {
    ph.rates_tape.eval(s, u, regs, out);
}

/// One DOP853 step of length `h` from `s` into `out`: the scaled error estimate (real parts;
/// at most 1 is within the local tolerance `tol`).
#[allow(clippy::too_many_arguments)]
fn rk_step<D: DualNum<Primitive = f64> + Copy>(
    m: &Model,
    ph: &Phase,
    s: &[D],
    u: &[D],
    h: f64,
    tol: f64,
    w: &mut Work<D>,
    out: &mut [D],
) -> f64 {
    let nc = m.n_cont;
    for (i, row) in A.iter().enumerate() {
        w.yi.copy_from_slice(s);
        for &(j, a) in *row {
            let ha = h * a;
            for c in 0..nc {
                w.yi[c] += w.k[j * nc + c] * ha;
            }
        }
        let (_, rest) = w.k.split_at_mut(i * nc);
        rates(ph, &w.yi, u, &mut w.regs, &mut rest[..nc]);
    }
    out.copy_from_slice(s);
    for &(j, b) in B {
        let hb = h * b;
        for (o, k) in out[..nc].iter_mut().zip(&w.k[j * nc..(j + 1) * nc]) {
            *o += *k * hb;
        }
    }
    // Hairer's combination of the embedded 5th- and 3rd-order estimates, each component
    // scaled by the local tolerance, absolute and relative to its size.
    let (mut e5, mut e3) = (0.0, 0.0);
    for c in 0..nc {
        let sc = tol * (1.0 + s[c].re().abs().max(out[c].re().abs()));
        let a: f64 = E5
            .iter()
            .map(|&(j, q)| q * w.k[j * nc + c].re())
            .sum::<f64>()
            / sc;
        let b: f64 = E3
            .iter()
            .map(|&(j, q)| q * w.k[j * nc + c].re())
            .sum::<f64>()
            / sc;
        e5 += a * a;
        e3 += b * b;
    }
    let den = e5 + 0.01 * e3;
    if den > 0.0 {
        h.abs() * e5 / den.sqrt()
    } else {
        0.0
    }
}

/// One step of phase `ph`'s scheme (the Nyström pair where it applies, else DOP853) of
/// length `h` from `s` into `out`: the scaled error estimate (at most 1 is within `tol`).
#[allow(clippy::too_many_arguments)]
fn advance<D: DualNum<Primitive = f64> + Copy>(
    m: &Model,
    ph: &Phase,
    s: &[D],
    u: &[D],
    h: f64,
    tol: f64,
    w: &mut Work<D>,
    out: &mut [D],
) -> f64 {
    match &ph.nystrom {
        Some(ny) => nystrom_step(ny, s, u, h, tol, w, out),
        None => rk_step(m, ph, s, u, h, tol, w, out),
    }
}

/// One step of the Runge–Kutta–Nyström 8(6) pair of length `h` from `s` into `out` (every
/// other state copied): stage `i` at `r + c_i h v + h² Σ a_ij k_j`, the new position the
/// last stage's (`c = 1`, its row `b`), the new velocity `v + h Σ b'_j k_j`. The scaled error
/// is Hairer's combination `e6² / sqrt(e6² + w e4²)` of the embedded 6th- and 4th-order
/// solutions' differences, each component scaled as DOP853's.
fn nystrom_step<D: DualNum<Primitive = f64> + Copy>(
    ny: &Nystrom,
    s: &[D],
    u: &[D],
    h: f64,
    tol: f64,
    w: &mut Work<D>,
    out: &mut [D],
) -> f64 {
    use rkn::{A, BP, C, E, E4, EP, EP4, STAGES};
    let np = ny.positions.len();
    if !w.ready {
        ny.accel_tape.eval(s, u, &mut w.regs, &mut w.ka[..np]);
        w.ready = true;
    }
    let h2 = h * h;
    w.yi.copy_from_slice(s);
    for i in 1..STAGES {
        let ch = C[i] * h;
        for (q, (&p, &v)) in ny.positions.iter().zip(&ny.velocities).enumerate() {
            let mut r = s[p] + s[v] * ch;
            for &(j, a) in A[i] {
                r += w.ka[j * np + q] * (h2 * a);
            }
            w.yi[p] = r;
        }
        let (_, rest) = w.ka.split_at_mut(i * np);
        ny.accel_tape.eval(&w.yi, u, &mut w.regs, &mut rest[..np]);
    }
    out.copy_from_slice(&w.yi);
    for (q, &v) in ny.velocities.iter().enumerate() {
        let mut x = s[v];
        for &(j, b) in BP {
            x += w.ka[j * np + q] * (h * b);
        }
        out[v] = x;
    }
    let (mut e6, mut e4) = (0.0, 0.0);
    let sum = |weights: &[(usize, f64)], q: usize| -> f64 {
        weights
            .iter()
            .map(|&(j, b)| b * w.ka[j * np + q].re())
            .sum()
    };
    for (q, (&p, &v)) in ny.positions.iter().zip(&ny.velocities).enumerate() {
        let sp = tol * (1.0 + s[p].re().abs().max(out[p].re().abs()));
        let sv = tol * (1.0 + s[v].re().abs().max(out[v].re().abs()));
        let (a, b) = (sum(E, q) * h2 / sp, sum(EP, q) * h / sv);
        let (c, d) = (sum(E4, q) * h2 / sp, sum(EP4, q) * h / sv);
        e6 += a * a + b * b;
        e4 += c * c + d * d;
    }
    let den = e6 + LOW_ORDER_WEIGHT * e4;
    if den > 0.0 { e6 / den.sqrt() } else { 0.0 }
}

/// The Hermite interpolant of one accepted step of length `h` (real parts), for locating
/// an event within it without integrating: quintic in the positions of a Nyström phase
/// (value, velocity and acceleration at both ends; the velocity its derivative), cubic in
/// every continuous state of another (value and rate at both ends). Discrete states are
/// constant.
struct Interpolant<'a> {
    s0: &'a [f64],
    s1: &'a [f64],
    /// The rates at both ends (every continuous state; a Nyström phase's accelerations sit at
    /// its velocities' indices).
    f0: Vec<f64>,
    f1: Vec<f64>,
    h: f64,
    ny: Option<&'a Nystrom>,
}

impl Interpolant<'_> {
    /// The state at `θ h` into the step and its derivative in `θ`.
    fn at(&self, theta: f64, y: &mut [f64], dy: &mut [f64]) {
        let t = theta;
        let (t2, t3) = (t * t, t * t * t);
        let (t4, t5) = (t3 * t, t3 * t2);
        y.copy_from_slice(self.s0);
        dy.iter_mut().for_each(|d| *d = 0.0);
        let h = self.h;
        match self.ny {
            Some(ny) => {
                // Quintic Hermite basis on [0, 1] (value, first, second derivative at 0, then
                // second, first, value at 1), with its first and second derivatives.
                let b = [
                    1.0 - 10.0 * t3 + 15.0 * t4 - 6.0 * t5,
                    t - 6.0 * t3 + 8.0 * t4 - 3.0 * t5,
                    0.5 * t2 - 1.5 * t3 + 1.5 * t4 - 0.5 * t5,
                    0.5 * t3 - t4 + 0.5 * t5,
                    -4.0 * t3 + 7.0 * t4 - 3.0 * t5,
                    10.0 * t3 - 15.0 * t4 + 6.0 * t5,
                ];
                let d1 = [
                    -30.0 * t2 + 60.0 * t3 - 30.0 * t4,
                    1.0 - 18.0 * t2 + 32.0 * t3 - 15.0 * t4,
                    t - 4.5 * t2 + 6.0 * t3 - 2.5 * t4,
                    1.5 * t2 - 4.0 * t3 + 2.5 * t4,
                    -12.0 * t2 + 28.0 * t3 - 15.0 * t4,
                    30.0 * t2 - 60.0 * t3 + 30.0 * t4,
                ];
                let d2 = [
                    -60.0 * t + 180.0 * t2 - 120.0 * t3,
                    -36.0 * t + 96.0 * t2 - 60.0 * t3,
                    1.0 - 9.0 * t + 18.0 * t2 - 10.0 * t3,
                    3.0 * t - 12.0 * t2 + 10.0 * t3,
                    -24.0 * t + 84.0 * t2 - 60.0 * t3,
                    60.0 * t - 180.0 * t2 + 120.0 * t3,
                ];
                for (&p, &v) in ny.positions.iter().zip(&ny.velocities) {
                    let data = [
                        self.s0[p],
                        h * self.s0[v],
                        h * h * self.f0[v],
                        h * h * self.f1[v],
                        h * self.s1[v],
                        self.s1[p],
                    ];
                    let dot = |w: &[f64; 6]| w.iter().zip(&data).map(|(a, b)| a * b).sum::<f64>();
                    let (p0, p1, p2) = (dot(&b), dot(&d1), dot(&d2));
                    y[p] = p0;
                    dy[p] = p1;
                    y[v] = p1 / h;
                    dy[v] = p2 / h;
                }
            }
            None => {
                let b = [
                    2.0 * t3 - 3.0 * t2 + 1.0,
                    t3 - 2.0 * t2 + t,
                    -2.0 * t3 + 3.0 * t2,
                    t3 - t2,
                ];
                let d = [
                    6.0 * t2 - 6.0 * t,
                    3.0 * t2 - 4.0 * t + 1.0,
                    -6.0 * t2 + 6.0 * t,
                    3.0 * t2 - 2.0 * t,
                ];
                for c in 0..self.f0.len() {
                    let data = [self.s0[c], h * self.f0[c], self.s1[c], h * self.f1[c]];
                    y[c] = b.iter().zip(&data).map(|(a, b)| a * b).sum();
                    dy[c] = d.iter().zip(&data).map(|(a, b)| a * b).sum();
                }
            }
        }
    }

    /// The guard `tape`'s root `θ` in `(0, 1)` on the interpolant, where `before` and `after`
    /// are its values at the step's ends (of opposite signs, `after` possibly zero):
    /// safeguarded Newton in `θ`, bounded; `None` where the interpolant does not bracket it.
    fn root(
        &self,
        tape: &Tape,
        u: &[f64],
        before: f64,
        after: f64,
        along: &mut Along,
    ) -> Option<f64> {
        let n = self.s0.len();
        let (mut y, mut dy) = (vec![0.0; n], vec![0.0; n]);
        let (mut a, mut b) = (0.0, 1.0);
        let past = |g: f64| (g > 0.0) == (after > 0.0) || g == 0.0;
        let mut theta = before / (before - after);
        if !(theta > a && theta < b) {
            theta = 0.5;
        }
        for _ in 0..MAX_LOCATE {
            self.at(theta, &mut y, &mut dy);
            let (g, rate) = guard_rate(tape, &y, &dy, u, along);
            if !g.is_finite() {
                return None;
            }
            if g == 0.0 {
                return Some(theta);
            }
            if past(g) {
                b = theta;
            } else {
                a = theta;
            }
            let newton = theta - g / rate;
            let next = if newton > a && newton < b {
                newton
            } else {
                0.5 * (a + b)
            };
            if (next - theta).abs() <= 1e-14 || b - a <= 1e-14 {
                return Some(next);
            }
            theta = next;
        }
        Some(0.5 * (a + b))
    }
}

/// Whether every value is finite.
fn finite(s: &[f64]) -> bool {
    s.iter().all(|v| v.is_finite())
}

/// A guard's value and its rate along the flow at `s` (real parts): `ġ = ∇g · f`, by one
/// forward direction along the rates `f`.
fn guard_rate(tape: &Tape, s: &[f64], f: &[f64], u: &[f64], along: &mut Along) -> (f64, f64) {
    along.s.clear();
    along.s.extend(
        s.iter()
            .enumerate()
            .map(|(i, &v)| Dual64::new(v, f.get(i).copied().unwrap_or(0.0))),
    );
    along.u.clear();
    along.u.extend(u.iter().map(|&v| Dual64::from(v)));
    let g = tape.eval1(&along.s, &along.u, &mut along.regs);
    (g.re, g.eps)
}

/// Integrate phase `phase` from `s0` until one of its events fires: the event, the states at
/// it (before its resets) and the phase's duration. `t0` is the step's time at the phase's
/// start (for `observe`).
#[allow(clippy::too_many_arguments)]
fn pass<D: DualNum<Primitive = f64> + Copy>(
    m: &Model,
    phase: usize,
    s0: &[D],
    u: &[D],
    acc: &Accuracy,
    t0: f64,
    work: &mut Work<D>,
    real: &mut Real,
    observe: &mut dyn FnMut(usize, f64, &[f64]),
) -> Result<(usize, Vec<D>, f64), DeclaredExit> {
    let ph = &m.phases[phase];
    let nc = m.n_cont;
    let ur = re(u);
    let tol = local_tolerance(acc);
    let events: Vec<usize> = (0..m.events.len())
        .filter(|&e| m.events[e].from == phase)
        .collect();
    let mut margin_values = vec![0.0; ph.margins.len()];
    let margin_exit = |s: &[f64], t: f64, regs: &mut Vec<f64>, values: &mut [f64]| {
        ph.margins_tape.eval(s, &ur, regs, values);
        ph.margins.iter().zip(values.iter()).find_map(|(&i, &v)| {
            (!(v > 0.0)).then(|| DeclaredExit::Margin {
                margin: m.margins[i].name.clone(),
                phase: ph.name.clone(),
                value: if v.is_finite() { v } else { 0.0 },
                time: t,
            })
        })
    };
    let non_finite = |s: &[f64], t: f64, regs: &mut Vec<f64>| -> DeclaredExit {
        let mut r = vec![0.0; nc];
        rates(ph, s, &ur, regs, &mut r);
        let k = s[..nc].iter().chain(&r).position(|v| !v.is_finite());
        let state = match k {
            Some(k) if k < nc => m.vars[k].name.clone(),
            Some(k) => format!("the rate of {}", m.vars[k - nc].name),
            None => String::new(),
        };
        DeclaredExit::NonFinite {
            phase: ph.name.clone(),
            time: t,
            state,
        }
    };
    let mut s: Vec<D> = s0.to_vec();
    let mut next: Vec<D> = s0.to_vec();
    let sr0 = re(&s);
    let mut r0 = vec![0.0; nc];
    rates(ph, &sr0, &ur, &mut real.work.regs, &mut r0);
    if !finite(&sr0) || !finite(&r0) {
        return Err(non_finite(&sr0, 0.0, &mut real.work.regs));
    }
    if let Some(exit) = margin_exit(&sr0, 0.0, &mut real.work.regs, &mut margin_values) {
        return Err(exit);
    }
    let guard =
        |e: usize, s: &[f64], regs: &mut Vec<f64>| m.events[e].guard_tape.eval1(s, &ur, regs);
    let mut g_prev: Vec<f64> = events
        .iter()
        .map(|&e| guard(e, &sr0, &mut real.work.regs))
        .collect();
    // A guard at zero to rounding when the phase begins (the event that entered it ended on
    // the same surface, as a hopper's liftoff on its touchdown's) is not yet on either side:
    // its event is armed only once the guard has left zero.
    for g in &mut g_prev {
        if g.abs() <= ENTRY_ZERO {
            *g = 0.0;
        }
    }
    let mut g_new = g_prev.clone();
    // The stages' first acceleration is not yet the one at this phase's start.
    work.ready = false;
    let longest = m.longest_phase;
    let max_step = longest / 16.0;
    let mut t = 0.0;
    // Even where every step is exact (constant accelerations) the steps grow from a short
    // one: a guard at zero when the phase begins is armed only once a step has left it, and
    // a first step as long as allowed could cross it twice (a hopper's touchdown guard rising
    // from liftoff and falling again), which no check at its ends sees.
    let exact = ph.nystrom.as_ref().is_some_and(|n| n.constant);
    let mut h = real.carry.unwrap_or(FIRST_STEP).min(max_step);
    real.carry = None;
    observe(phase, t0, &sr0);
    for _ in 0..MAX_STEPS {
        if t >= longest {
            break;
        }
        let mut rejects = 0;
        let (err, h_taken) = loop {
            let h_try = h.min(longest - t).max(f64::MIN_POSITIVE);
            let err = advance(m, ph, &s, u, h_try, tol, work, &mut next);
            let ok = next.iter().all(|v| v.re().is_finite());
            if ok && err <= 1.0 {
                break (err, h_try);
            }
            rejects += 1;
            let fac = if err.is_finite() {
                (0.9 * err.powf(-0.125)).clamp(0.2, 0.9)
            } else {
                0.25
            };
            h = h_try * fac;
            if rejects > MAX_REJECTS || !(h > 1e-14 * (1.0 + t)) {
                let sr = re(&s);
                if !ok {
                    return Err(non_finite(&sr, t, &mut real.work.regs));
                }
                return Err(DeclaredExit::Inaccurate {
                    phase: ph.name.clone(),
                    step: h_try,
                    time: t,
                    tolerance: acc.tolerance,
                });
            }
        };
        let nr = re(&next);
        for (k, &e) in events.iter().enumerate() {
            g_new[k] = guard(e, &nr, &mut real.work.regs);
        }
        // Every event whose guard crossed in its direction over the step, located.
        let mut fired: Vec<(usize, usize, f64)> = Vec::new();
        let crossed: Vec<usize> = (0..events.len())
            .filter(|&k| m.events[events[k]].direction.crossed(g_prev[k], g_new[k]))
            .collect();
        if !crossed.is_empty() {
            let sr = re(&s);
            let (f0, f1) = end_rates(ph, &sr, &nr, &ur, work, real);
            let interpolant = Interpolant {
                s0: &sr,
                s1: &nr,
                f0,
                f1,
                h: h_taken,
                ny: ph.nystrom.as_ref(),
            };
            for k in crossed {
                let e = events[k];
                let guess = interpolant
                    .root(
                        &m.events[e].guard_tape,
                        &ur,
                        g_prev[k],
                        g_new[k],
                        &mut real.along,
                    )
                    .map(|theta| theta * h_taken);
                let tau = locate(
                    m, ph, &sr, &ur, h_taken, tol, e, g_prev[k], g_new[k], guess, real,
                );
                fired.push((k, e, tau));
            }
        }
        if !fired.is_empty() {
            fired.sort_by(|a, b| a.2.total_cmp(&b.2));
            if let [(_, a, ta), (_, b, tb), ..] = fired[..]
                && tb - ta <= 1e-12 * h_taken.max(ta)
            {
                return Err(DeclaredExit::EventsCoincide {
                    phase: ph.name.clone(),
                    first: m.events[a].name.clone(),
                    second: m.events[b].name.clone(),
                    time: t + ta,
                });
            }
            let (k, e, tau) = fired[0];
            let typical = (g_new[k] - g_prev[k]).abs() / h_taken;
            let (at, dt) = finish(m, ph, &s, u, tol, e, tau, t, typical, work, real)?;
            let ar = re(&at);
            if let Some(exit) = margin_exit(&ar, dt, &mut real.work.regs, &mut margin_values) {
                return Err(exit);
            }
            observe(phase, t0 + dt, &ar);
            if !exact {
                real.carry = Some(h_taken);
            }
            return Ok((e, at, dt));
        }
        if let Some(exit) = margin_exit(&nr, t + h_taken, &mut real.work.regs, &mut margin_values) {
            return Err(exit);
        }
        t += h_taken;
        work.accept(ph);
        std::mem::swap(&mut s, &mut next);
        std::mem::swap(&mut g_prev, &mut g_new);
        observe(phase, t0 + t, &nr);
        // After a rejection the step does not grow (Hairer, Nørsett & Wanner, II.4): the
        // estimate just overshot at a longer one.
        let most = if rejects > 0 { 1.0 } else { 5.0 };
        let fac = if err > 0.0 {
            (0.9 * err.powf(-0.125)).clamp(0.2, most)
        } else {
            most
        };
        h = (h_taken * fac).min(max_step);
    }
    Err(DeclaredExit::NoEvent {
        phase: ph.name.clone(),
        after: t,
        reason: if events.is_empty() {
            "the phase has no event"
        } else {
            "no guard crossed zero in its direction"
        },
    })
}

/// The rates of every continuous state at the two ends `s0`, `s1` of the step just taken
/// (real parts), for its interpolant: a Nyström phase's from its stages (velocities, and the
/// first and last stages' accelerations), another's first stage and one evaluation at `s1`.
fn end_rates<D: DualNum<Primitive = f64> + Copy>(
    ph: &Phase,
    s0: &[f64],
    s1: &[f64],
    u: &[f64],
    work: &Work<D>,
    real: &mut Real,
) -> (Vec<f64>, Vec<f64>) {
    let nc = ph.rates.len();
    match &ph.nystrom {
        Some(ny) => {
            let np = ny.positions.len();
            let last = (rkn::STAGES - 1) * np;
            let (mut f0, mut f1) = (vec![0.0; nc], vec![0.0; nc]);
            for (q, (&p, &v)) in ny.positions.iter().zip(&ny.velocities).enumerate() {
                f0[p] = s0[v];
                f1[p] = s1[v];
                f0[v] = work.ka[q].re();
                f1[v] = work.ka[last + q].re();
            }
            (f0, f1)
        }
        None => {
            let f0 = work.k[..nc].iter().map(|k| k.re()).collect();
            let mut f1 = vec![0.0; nc];
            rates(ph, s1, u, &mut real.work.regs, &mut f1);
            (f0, f1)
        }
    }
}

/// The time within a step of length `h` from `s` (real parts) at which event `e`'s guard
/// crosses zero, `before` and `after` its values at the step's ends: Newton's method on the
/// one-step map with the guard's rate along the flow, kept inside the bracket that holds the
/// crossing (a bisection where a Newton step would leave it), bounded. Where the bracket
/// closes first, its side past the crossing is returned.
#[allow(clippy::too_many_arguments)]
fn locate(
    m: &Model,
    ph: &Phase,
    s: &[f64],
    u: &[f64],
    h: f64,
    tol: f64,
    e: usize,
    before: f64,
    after: f64,
    guess: Option<f64>,
    real: &mut Real,
) -> f64 {
    let tape = &m.events[e].guard_tape;
    let nc = m.n_cont;
    let (mut a, mut b) = (0.0, h);
    if after == 0.0 {
        return b;
    }
    let fired = |g: f64| (g > 0.0) == (after > 0.0) || g == 0.0;
    // The first guess: the interpolant's root, else where the chord through the step's ends
    // crosses.
    let mut tau = guess.unwrap_or(h * before / (before - after));
    if !(tau > a && tau < b) {
        tau = 0.5 * (a + b);
    }
    let mut y = s.to_vec();
    let mut f = vec![0.0; nc];
    real.work.ready = false;
    for _ in 0..MAX_LOCATE {
        advance(m, ph, s, u, tau, tol, &mut real.work, &mut y);
        rates(ph, &y, u, &mut real.work.regs, &mut f);
        let (g, rate) = guard_rate(tape, &y, &f, u, &mut real.along);
        if g == 0.0 || !g.is_finite() {
            return tau;
        }
        if fired(g) {
            b = tau;
        } else {
            a = tau;
        }
        if b - a <= 4.0 * f64::EPSILON * h {
            break;
        }
        let newton = tau - g / rate;
        if (newton - tau).abs() <= LOCATED * h {
            // Converged: a Newton step this small leaves an error that the event's Newton step
            // in the caller's scalar removes (at the bracket's side where rounding puts it
            // past one).
            return newton.clamp(a, b);
        }
        let next = if newton > a && newton < b {
            newton
        } else {
            0.5 * (a + b)
        };
        if (next - tau).abs() <= 4.0 * f64::EPSILON * h {
            // The bracket has closed to rounding.
            return next;
        }
        tau = next;
    }
    b
}

/// The event `e` located `tau` into the step from `s` at phase time `t`: the step to `tau`
/// in the caller's scalar, then one Newton step of the guard in time (its rate on real parts:
/// the guard's real part is zero to rounding there, so the step's derivative is exact to
/// first order). The states at the event and the phase's duration. `typical` is the guard's
/// rate of change over the step it crossed in.
#[allow(clippy::too_many_arguments)]
fn finish<D: DualNum<Primitive = f64> + Copy>(
    m: &Model,
    ph: &Phase,
    s: &[D],
    u: &[D],
    tol: f64,
    e: usize,
    tau: f64,
    t: f64,
    typical: f64,
    work: &mut Work<D>,
    real: &mut Real,
) -> Result<(Vec<D>, f64), DeclaredExit> {
    let ev = &m.events[e];
    let nc = m.n_cont;
    let mut y = s.to_vec();
    // `work`'s first stage is the acceleration at `s`, the start of the step that crossed.
    advance(m, ph, s, u, tau, tol, work, &mut y);
    let mut f = vec![D::zero(); nc];
    rates(ph, &y, u, &mut work.regs, &mut f);
    let g = ev.guard_tape.eval1(&y, u, &mut work.regs);
    let (_, rate) = guard_rate(&ev.guard_tape, &re(&y), &re(&f), &re(u), &mut real.along);
    // A rate this far below the guard's change over the step is a tangency, whose crossing
    // time has no derivative.
    if !(rate.abs() > 1e-9 * typical) || !rate.is_finite() {
        return Err(DeclaredExit::Grazing {
            event: ev.name.clone(),
            rate,
        });
    }
    let delta = -g * rate.recip();
    for c in 0..nc {
        y[c] += f[c] * delta;
    }
    Ok((y, t + tau + delta.re()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Accuracy;

    /// The quintic interpolant of a Nyström step is exact for a quintic motion (it matches
    /// value, velocity and acceleration at both ends), its velocity the motion's derivative;
    /// the cubic one of another phase is exact for a cubic.
    #[test]
    fn the_step_interpolants_are_exact_for_polynomials_of_their_degree() {
        let h = 0.3;
        // p(t) = 1 + 2t - t² + 0.5t³ - 4t⁴ + 3t⁵ on t in [0, h].
        let c = [1.0, 2.0, -1.0, 0.5, -4.0, 3.0];
        let p = |t: f64| c.iter().rev().fold(0.0, |acc, k| acc * t + k);
        let dp = |t: f64| (1..6).rev().fold(0.0, |acc, k| acc * t + k as f64 * c[k]);
        let ddp = |t: f64| {
            (2..6)
                .rev()
                .fold(0.0, |acc, k| acc * t + (k * (k - 1)) as f64 * c[k])
        };
        let ny = Nystrom {
            positions: vec![0],
            velocities: vec![1],
            accel_tape: Tape::default(),
            constant: false,
        };
        let (s0, s1) = ([p(0.0), dp(0.0)], [p(h), dp(h)]);
        let quintic = Interpolant {
            s0: &s0,
            s1: &s1,
            f0: vec![dp(0.0), ddp(0.0)],
            f1: vec![dp(h), ddp(h)],
            h,
            ny: Some(&ny),
        };
        let (mut y, mut dy) = ([0.0; 2], [0.0; 2]);
        for theta in [0.0, 0.1, 0.37, 0.5, 0.81, 1.0] {
            let t = theta * h;
            quintic.at(theta, &mut y, &mut dy);
            assert!(
                (y[0] - p(t)).abs() < 1e-14,
                "position at {theta}: {} against {}",
                y[0],
                p(t)
            );
            assert!((y[1] - dp(t)).abs() < 1e-13, "velocity at {theta}");
            assert!(
                (dy[0] - h * dp(t)).abs() < 1e-14,
                "d position / d theta at {theta}"
            );
            assert!(
                (dy[1] - h * ddp(t)).abs() < 1e-13,
                "d velocity / d theta at {theta}"
            );
        }
        // q(t) = 2 - t + 3t³ for a cubic interpolant of one first-order state.
        let q = |t: f64| 2.0 - t + 3.0 * t * t * t;
        let dq = |t: f64| -1.0 + 9.0 * t * t;
        let (a0, a1) = ([q(0.0)], [q(h)]);
        let cubic = Interpolant {
            s0: &a0,
            s1: &a1,
            f0: vec![dq(0.0)],
            f1: vec![dq(h)],
            h,
            ny: None,
        };
        let (mut y, mut dy) = ([0.0], [0.0]);
        for theta in [0.2, 0.5, 0.9] {
            cubic.at(theta, &mut y, &mut dy);
            assert!((y[0] - q(theta * h)).abs() < 1e-14);
            assert!((dy[0] - h * dq(theta * h)).abs() < 1e-14);
        }
    }

    fn model(text: &str, name: &str) -> Model {
        let spec = crate::check::check_source(text).expect("the spec checks");
        spec.hybrid(name).expect("a declared model").clone()
    }

    /// A phase of `r'' = f(r)` takes the Nyström pair, a flight's constant accelerations
    /// are marked exact, and a damper (an acceleration reading a velocity) keeps DOP853.
    #[test]
    fn the_scheme_follows_the_form_of_the_dynamics() {
        let slip = model(
            &std::fs::read_to_string("specs/models/slip3d.slip").expect("spec"),
            "slip3d",
        );
        for ph in &slip.phases {
            let ny = ph.nystrom.as_ref().expect("every SLIP phase is r'' = f(r)");
            assert_eq!(ny.constant, ph.name == "flight", "{}", ph.name);
            assert_eq!(ny.positions, vec![0, 2, 4]);
        }
        let damped = model(
            &std::fs::read_to_string("specs/models/damped_slip.slip").expect("spec"),
            "damped_slip",
        );
        let stance: Vec<bool> = damped.phases.iter().map(|p| p.nystrom.is_some()).collect();
        assert!(
            stance.contains(&false),
            "the damped stance reads velocities: {stance:?}"
        );
    }

    /// A vertical hopper whose stance is a linear spring: the apex after one step in closed
    /// form (ballistic flight, harmonic stance), from both schemes (the same model with the
    /// stance written to read the velocity times zero keeps DOP853).
    #[test]
    fn a_hopper_step_meets_its_closed_form_in_both_schemes() {
        let hopper = |stance: &str| {
            format!(
                "model hop {{
    parameter mass = 80 kg
    parameter leg = 1 m
    parameter stiffness = 20000 N/m
    parameter gravity = 9.81 m/s^2
    position z = 1.2 m, 0 m/s
    control lean = 0 m
    phase flight {{
        accel z = -gravity
    }}
    phase stance {{
        accel z = {stance}
    }}
    event touchdown {{
        from = flight
        guard = z - leg - lean
        direction = down
        to = stance
    }}
    event liftoff {{
        from = stance
        guard = z - leg - lean
        direction = up
        to = flight
    }}
    section apex {{
        from = flight
        guard = zd
        direction = down
        set zd = 0 m/s
    }}
    coordinates = z
}}"
            )
        };
        let plain = model(
            &hopper("stiffness / mass * (leg + lean - z) - gravity"),
            "hop",
        );
        let damped = model(
            &hopper("stiffness / mass * (leg + lean - z) - gravity + 0 / 1 s * zd"),
            "hop",
        );
        assert!(plain.phases.iter().all(|p| p.nystrom.is_some()));
        assert!(damped.phases[1].nystrom.is_none());
        // Closed form: touchdown speed v = sqrt(2 g (z0 - l)); in stance about the static
        // compression d = m g / k, z - (l - d) = A cos(w t + p), and the motion is symmetric, so
        // liftoff is at the touchdown speed upward and the apex returns to z0.
        let (z0, lean): (f64, f64) = (1.2, 0.03);
        let acc = Accuracy::default();
        for m in [&plain, &damped] {
            let (next, record) = m
                .step_recorded(&[z0], &[lean], &acc, &mut |_, _, _| {})
                .expect("a step");
            assert!(
                (next[0] - z0).abs() < 1e-11,
                "apex {} against {z0}",
                next[0]
            );
            let (g, l, k, mass) = (9.81_f64, 1.0 + lean, 20000.0_f64, 80.0_f64);
            let v = (2.0 * g * (z0 - l)).sqrt();
            let w = (k / mass).sqrt();
            let d = mass * g / k;
            // At touchdown z - (l - d) = A cos(p) = d with speed -A w sin(p) = -v; liftoff at
            // the same displacement rising, w T + p = 2 pi - p.
            let amp = (d * d + (v / w).powi(2)).sqrt();
            let p = (d / amp).acos();
            let stance = 2.0 * (std::f64::consts::PI - p) / w;
            let fall = v / g;
            let want = [fall, fall + stance, 2.0 * fall + stance];
            for (e, t) in record.events.iter().zip(want) {
                assert!(
                    (e.time - t).abs() < 1e-11,
                    "{} at {} s, closed form {t} s",
                    e.event,
                    e.time
                );
            }
        }
    }
}
