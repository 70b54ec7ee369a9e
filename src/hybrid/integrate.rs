//! One step of a declared model, section to section: each phase integrated by the
//! Dormand–Prince 8(5,3) pair (`model::tableau`, Hairer's combined error estimate) under error
//! control until one of its events fires, the event located on real numbers within the last
//! step (Newton's method on the one-step map, safeguarded by the step's bracket), then taken
//! in the caller's scalar to the located time and corrected by one Newton step of the guard,
//! which gives the event time and state their exact derivatives (docs/theory.md:
//! `dt/dp = -(∇g · ds/dp) / ġ`).
//!
//! Owns the step-size rule, event detection and location, the margins' checks and the
//! bounds that keep every loop finite (steps per phase, rejections per step, events per step,
//! iterations per location, the model's `longest_phase`). It evaluates only the tapes the
//! model compiled (`tape.rs`), into buffers allocated once per step. It must not compile
//! expressions nor compose steps.

use super::{EventRecord, Model, Phase, StepRecord, Tape, Target};
use crate::model::Accuracy;
use crate::model::error::DeclaredExit;
use crate::model::tableau::{A, B, E3, E5, STAGES};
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
    /// The stages `k_i` (STAGES × continuous states).
    k: Vec<D>,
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
            yi: vec![D::zero(); ns],
            regs: Vec::new(),
        }
    }
}

/// The real-number buffers every pass needs beside the caller's scalar's.
struct Real {
    work: Work<f64>,
    /// Registers for the guard's rate along the flow.
    along: Vec<Dual64>,
}

/// `r_1` of `m` from section coordinates `coords` under `controls` (see `Model::step`).
pub(super) fn step<D: DualNum<Primitive = f64> + Copy>(
    m: &Model,
    coords: &[D],
    controls: &[D],
    acc: &Accuracy,
    observe: &mut dyn FnMut(usize, f64, &[f64]),
) -> Result<(Vec<D>, StepRecord), DeclaredExit> {
    // A library caller may hand any slices: refuse the wrong lengths in words, never index
    // past them.
    if coords.len() != m.coords.len() || controls.len() != m.n_ctrl {
        return Err(DeclaredExit::Dimensions {
            coords: coords.len(),
            controls: controls.len(),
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
        along: Vec::new(),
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

/// Whether every value is finite.
fn finite(s: &[f64]) -> bool {
    s.iter().all(|v| v.is_finite())
}

/// A guard's value and its rate along the flow at `s` (real parts): `ġ = ∇g · f`, by one
/// forward direction along the rates `f`.
fn guard_rate(tape: &Tape, s: &[f64], f: &[f64], u: &[f64], along: &mut Vec<Dual64>) -> (f64, f64) {
    let sd: Vec<Dual64> = s
        .iter()
        .enumerate()
        .map(|(i, &v)| Dual64::new(v, f.get(i).copied().unwrap_or(0.0)))
        .collect();
    let ud: Vec<Dual64> = u.iter().map(|&v| Dual64::from(v)).collect();
    let g = tape.eval1(&sd, &ud, along);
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
    let longest = m.longest_phase;
    let max_step = longest / 16.0;
    let mut t = 0.0;
    let mut h = FIRST_STEP.min(max_step);
    observe(phase, t0, &sr0);
    for _ in 0..MAX_STEPS {
        if t >= longest {
            break;
        }
        let mut rejects = 0;
        let (err, h_taken) = loop {
            let h_try = h.min(longest - t).max(f64::MIN_POSITIVE);
            let err = rk_step(m, ph, &s, u, h_try, tol, work, &mut next);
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
        let mut sr: Option<Vec<f64>> = None;
        for (k, &e) in events.iter().enumerate() {
            if m.events[e].direction.crossed(g_prev[k], g_new[k]) {
                let sr = sr.get_or_insert_with(|| re(&s));
                let tau = locate(m, ph, sr, &ur, h_taken, tol, e, g_prev[k], g_new[k], real);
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
            return Ok((e, at, dt));
        }
        if let Some(exit) = margin_exit(&nr, t + h_taken, &mut real.work.regs, &mut margin_values) {
            return Err(exit);
        }
        t += h_taken;
        std::mem::swap(&mut s, &mut next);
        std::mem::swap(&mut g_prev, &mut g_new);
        observe(phase, t0 + t, &nr);
        let fac = if err > 0.0 {
            (0.9 * err.powf(-0.125)).clamp(0.2, 5.0)
        } else {
            5.0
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
    real: &mut Real,
) -> f64 {
    let tape = &m.events[e].guard_tape;
    let nc = m.n_cont;
    let (mut a, mut b) = (0.0, h);
    if after == 0.0 {
        return b;
    }
    let fired = |g: f64| (g > 0.0) == (after > 0.0) || g == 0.0;
    // The first guess: where the chord through the step's ends crosses.
    let mut tau = h * before / (before - after);
    if !(tau > a && tau < b) {
        tau = 0.5 * (a + b);
    }
    let mut y = s.to_vec();
    let mut f = vec![0.0; nc];
    for _ in 0..MAX_LOCATE {
        rk_step(m, ph, s, u, tau, tol, &mut real.work, &mut y);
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
        let next = if newton > a && newton < b {
            newton
        } else {
            0.5 * (a + b)
        };
        if (next - tau).abs() <= 4.0 * f64::EPSILON * h {
            // Converged: the guard is zero to rounding there.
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
    rk_step(m, ph, s, u, tau, tol, work, &mut y);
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
