//! One step of a declared model, section to section: each phase integrated by the
//! Dormand–Prince 8(5,3) pair (`model::tableau`, Hairer's combined error estimate) under error
//! control until one of its events fires, the event located on real numbers within the last
//! step (by the Illinois method on the one-step map), then taken in the caller's scalar to the
//! located time and corrected by one Newton step of the guard, which gives the event time and
//! state their exact derivatives (docs/theory.md: `dt/dp = -(∇g · ds/dp) / ġ`).
//!
//! Owns the step-size rule, event detection and location, the margins' checks and the
//! bounds that keep every loop finite (steps per phase, rejections per step, events per step,
//! the model's `longest_phase`). It must not compile expressions (the checker does) nor
//! compose steps.

use super::{EventRecord, Model, Phase, StepRecord, Target};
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
const MAX_LOCATE: usize = 100;
/// The local error of a step is held to this fraction of the accuracy's tolerance, so that
/// the error summed over a phase of some tens of steps stays within the tolerance.
const LOCAL_FRACTION: f64 = 1e-2;
/// The tightest local tolerance (near rounding of unit-sized states).
const MIN_LOCAL: f64 = 1e-15;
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

/// `r_1` of `m` from section coordinates `coords` under `controls` (see `Model::step`).
pub(super) fn step<D: DualNum<Primitive = f64> + Copy>(
    m: &Model,
    coords: &[D],
    controls: &[D],
    acc: &Accuracy,
    observe: &mut dyn FnMut(f64, &[f64]),
) -> Result<(Vec<D>, StepRecord), DeclaredExit> {
    let mut s: Vec<D> = m.reference.iter().map(|&v| D::from(v)).collect();
    for (k, &i) in m.coords.iter().enumerate() {
        s[i] = coords[k];
    }
    let mut phase = m.start;
    let mut time = 0.0;
    let mut record = StepRecord {
        events: Vec::new(),
        duration: 0.0,
    };
    for _ in 0..MAX_EVENTS {
        let (event, at, dt) = pass(m, phase, &s, controls, acc, time, observe)?;
        let e = &m.events[event];
        // Every reset reads the states before the event's assignments.
        let mut next = at.clone();
        for (i, expr) in &e.resets {
            next[*i] = m.eval(expr, &at, controls);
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

/// The rate of every continuous state of phase `ph` at states `s` (continuous, then discrete).
fn rates<D: DualNum<Primitive = f64> + Copy>(
    m: &Model,
    ph: &Phase,
    s: &[D],
    u: &[D],
    out: &mut [D],
) {
    for (o, e) in out.iter_mut().zip(&ph.rates) {
        *o = m.eval(e, s, u);
    }
}

/// One DOP853 step of length `h` from `s`: the new states and the scaled error estimate
/// (real parts; at most 1 is within the local tolerance `tol`).
fn rk_step<D: DualNum<Primitive = f64> + Copy>(
    m: &Model,
    ph: &Phase,
    s: &[D],
    u: &[D],
    h: f64,
    tol: f64,
) -> (Vec<D>, f64) {
    let nc = m.n_cont;
    let mut k = vec![D::zero(); STAGES * nc];
    let mut yi = s.to_vec();
    for (i, row) in A.iter().enumerate() {
        yi.copy_from_slice(s);
        for &(j, a) in *row {
            let ha = h * a;
            for c in 0..nc {
                yi[c] += k[j * nc + c] * ha;
            }
        }
        let (_, rest) = k.split_at_mut(i * nc);
        rates(m, ph, &yi, u, &mut rest[..nc]);
    }
    let mut out = s.to_vec();
    for &(j, b) in B {
        let hb = h * b;
        for c in 0..nc {
            out[c] += k[j * nc + c] * hb;
        }
    }
    // Hairer's combination of the embedded 5th- and 3rd-order estimates, each component
    // scaled by the local tolerance, absolute and relative to its size.
    let (mut e5, mut e3) = (0.0, 0.0);
    for c in 0..nc {
        let sc = tol * (1.0 + s[c].re().abs().max(out[c].re().abs()));
        let a: f64 = E5.iter().map(|&(j, w)| w * k[j * nc + c].re()).sum::<f64>() / sc;
        let b: f64 = E3.iter().map(|&(j, w)| w * k[j * nc + c].re()).sum::<f64>() / sc;
        e5 += a * a;
        e3 += b * b;
    }
    let den = e5 + 0.01 * e3;
    let err = if den > 0.0 {
        h.abs() * e5 / den.sqrt()
    } else {
        0.0
    };
    (out, err)
}

/// Whether every continuous state is finite.
fn finite(s: &[f64]) -> bool {
    s.iter().all(|v| v.is_finite())
}

/// Integrate phase `phase` from `s0` until one of its events fires: the event, the states at
/// it (before its resets) and the phase's duration. `t0` is the step's time at the phase's
/// start (for `observe`).
fn pass<D: DualNum<Primitive = f64> + Copy>(
    m: &Model,
    phase: usize,
    s0: &[D],
    u: &[D],
    acc: &Accuracy,
    t0: f64,
    observe: &mut dyn FnMut(f64, &[f64]),
) -> Result<(usize, Vec<D>, f64), DeclaredExit> {
    let ph = &m.phases[phase];
    let ur = re(u);
    let tol = local_tolerance(acc);
    let events: Vec<usize> = (0..m.events.len())
        .filter(|&e| m.events[e].from == phase)
        .collect();
    let guard = |e: usize, s: &[f64]| m.eval(&m.events[e].guard, s, &ur);
    let margin_exit = |s: &[f64], t: f64| -> Option<DeclaredExit> {
        ph.margins.iter().find_map(|&i| {
            let v = m.eval(&m.margins[i].expr, s, &ur);
            (!(v > 0.0)).then(|| DeclaredExit::Margin {
                margin: m.margins[i].name.clone(),
                phase: ph.name.clone(),
                value: if v.is_finite() { v } else { 0.0 },
                time: t,
            })
        })
    };
    let non_finite = |s: &[f64], t: f64| -> DeclaredExit {
        let mut r = vec![0.0; m.n_cont];
        rates(m, ph, s, &ur, &mut r);
        let k = s[..m.n_cont].iter().chain(&r).position(|v| !v.is_finite());
        let state = match k {
            Some(k) if k < m.n_cont => m.vars[k].name.clone(),
            Some(k) => format!("the rate of {}", m.vars[k - m.n_cont].name),
            None => String::new(),
        };
        DeclaredExit::NonFinite {
            phase: ph.name.clone(),
            time: t,
            state,
        }
    };
    let mut s: Vec<D> = s0.to_vec();
    let sr0 = re(&s);
    let mut r0 = vec![0.0; m.n_cont];
    rates(m, ph, &sr0, &ur, &mut r0);
    if !finite(&sr0) || !finite(&r0) {
        return Err(non_finite(&sr0, 0.0));
    }
    if let Some(exit) = margin_exit(&sr0, 0.0) {
        return Err(exit);
    }
    let mut g_prev: Vec<f64> = events.iter().map(|&e| guard(e, &sr0)).collect();
    let longest = m.longest_phase;
    let max_step = longest / 16.0;
    let mut t = 0.0;
    let mut h = FIRST_STEP.min(max_step);
    observe(t0, &sr0);
    for _ in 0..MAX_STEPS {
        if t >= longest {
            break;
        }
        let mut rejects = 0;
        let (next, err, h_taken) = loop {
            let h_try = h.min(longest - t).max(f64::MIN_POSITIVE);
            let (next, err) = rk_step(m, ph, &s, u, h_try, tol);
            let nr = re(&next);
            if finite(&nr) && err <= 1.0 {
                break (next, err, h_try);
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
                if !finite(&nr) {
                    return Err(non_finite(&sr, t));
                }
                return Err(DeclaredExit::Inaccurate {
                    phase: ph.name.clone(),
                    step: h_try,
                    time: t,
                    tolerance: acc.tolerance,
                });
            }
        };
        let sr = re(&s);
        let nr = re(&next);
        let g_new: Vec<f64> = events.iter().map(|&e| guard(e, &nr)).collect();
        // Every event whose guard crossed in its direction over the step, located.
        let mut fired: Vec<(usize, f64)> = Vec::new();
        for (k, &e) in events.iter().enumerate() {
            if m.events[e].direction.crossed(g_prev[k], g_new[k]) {
                let tau = locate(m, ph, &sr, &ur, h_taken, tol, e, g_prev[k], g_new[k]);
                fired.push((e, tau));
            }
        }
        if !fired.is_empty() {
            fired.sort_by(|a, b| a.1.total_cmp(&b.1));
            if let [(a, ta), (b, tb), ..] = fired[..]
                && tb - ta <= 1e-12 * h_taken.max(ta)
            {
                return Err(DeclaredExit::EventsCoincide {
                    phase: ph.name.clone(),
                    first: m.events[a].name.clone(),
                    second: m.events[b].name.clone(),
                    time: t + ta,
                });
            }
            let (e, tau) = fired[0];
            return finish(
                m, ph, &s, u, tol, e, tau, t, t0, h_taken, &g_prev, &g_new, &events, observe,
            )
            .and_then(|(at, dt)| {
                let ar = re(&at);
                match margin_exit(&ar, dt) {
                    Some(exit) => Err(exit),
                    None => Ok((e, at, dt)),
                }
            });
        }
        if let Some(exit) = margin_exit(&nr, t + h_taken) {
            return Err(exit);
        }
        t += h_taken;
        s = next;
        g_prev = g_new;
        observe(t0 + t, &nr);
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
/// crosses zero, `before` and `after` its values at the step's ends: the Illinois method on
/// the one-step map, bounded.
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
) -> f64 {
    let g = |tau: f64| {
        let (y, _) = rk_step(m, ph, s, u, tau, tol);
        m.eval(&m.events[e].guard, &y, u)
    };
    let (mut a, mut fa, mut b, mut fb) = (0.0, before, h, after);
    if fb == 0.0 {
        return b;
    }
    let mut side = 0;
    for _ in 0..MAX_LOCATE {
        let c = (a * fb - b * fa) / (fb - fa);
        let c = if c > a && c < b { c } else { 0.5 * (a + b) };
        let fc = g(c);
        if fc == 0.0 || !fc.is_finite() {
            return c;
        }
        if (fc > 0.0) == (fb > 0.0) {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
        if b - a <= 4.0 * f64::EPSILON * h {
            break;
        }
    }
    // The side past the crossing, so the Newton step starts where the guard has fired.
    b
}

/// The event `e` located `tau` into the step from `s` at phase time `t`: the step to `tau`
/// in the caller's scalar, then one Newton step of the guard in time (its rate on real parts:
/// the guard's real part is zero to rounding there, so the step's derivative is exact to
/// first order). The states at the event and the phase's duration.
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
    t0: f64,
    h: f64,
    g_prev: &[f64],
    g_new: &[f64],
    events: &[usize],
    observe: &mut dyn FnMut(f64, &[f64]),
) -> Result<(Vec<D>, f64), DeclaredExit> {
    let ev = &m.events[e];
    let (y, _) = rk_step(m, ph, s, u, tau, tol);
    let mut f = vec![D::zero(); m.n_cont];
    rates(m, ph, &y, u, &mut f);
    let g = m.eval(&ev.guard, &y, u);
    // ġ = ∇g · f on real parts, by one forward direction along f.
    let ur = re(u);
    let yr = re(&y);
    let fr = re(&f);
    let along: Vec<Dual64> = yr
        .iter()
        .enumerate()
        .map(|(i, &v)| Dual64::new(v, fr.get(i).copied().unwrap_or(0.0)))
        .collect();
    let uu: Vec<Dual64> = ur.iter().map(|&v| Dual64::from(v)).collect();
    let rate = m.eval(&ev.guard, &along, &uu).eps;
    let k = events.iter().position(|&x| x == e).unwrap_or(0);
    // The guard's change over the step at the rate it crossed: a rate this much below it is
    // a tangency, whose crossing time has no derivative.
    let typical =
        (g_new.get(k).copied().unwrap_or(0.0) - g_prev.get(k).copied().unwrap_or(0.0)).abs() / h;
    if !(rate.abs() > 1e-9 * typical) || !rate.is_finite() {
        return Err(DeclaredExit::Grazing {
            event: ev.name.clone(),
            rate,
        });
    }
    let delta = -g * rate.recip();
    let mut at = y.clone();
    for c in 0..m.n_cont {
        at[c] = y[c] + f[c] * delta;
    }
    let dt = t + tau + delta.re();
    observe(t0 + dt, &re(&at));
    Ok((at, dt))
}
