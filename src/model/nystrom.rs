//! Stance in physical time by the Runge–Kutta–Nyström 8(6) pair of Dormand, El-Mikkawy and
//! Prince: eq. (6) is `r'' = f(r)` with no velocity on its right-hand side, so a Nyström
//! scheme needs the acceleration alone (three components, not six) at eight stages a step,
//! against DOP853's twelve stages of seven components in Sundman time.
//!
//! Owns the Nyström pass of a stance phase: equal steps in time up to the event, a last step
//! shortened to it, the embedded 6th-order estimate of each step's error, and the event's
//! Newton step in the caller's scalar (exact event-time derivatives, as in `stance`). It must
//! not choose resolutions or integrators: `stance::Dynamics::phase` does, and falls back to
//! Sundman time where equal time steps cannot follow a nearly collapsed leg.
//!
//! The estimate is the embedded 6th-order solution's local error, an upper bound of the
//! 8th-order solution's (which is the one propagated) by a wide margin: the phase's summed
//! estimate meeting its budget is a conservative certificate. All decisions are taken on real
//! parts, so a dual evaluation follows the same discrete map as the `f64` one.

use num_dual::DualNum;

use super::error::Leave;
use super::spring::SpringLaw;
use super::stance::{
    Dynamics, GRAZING, Goal, Pass, PhaseSpring, Root, State, event_rate, grid_exit, one_step_root,
};
use super::tableau::rkn::{A, B, BP, C, E, E4, EP, EP4, STAGES};

// `nystrom_step_with` takes the last stage's position as the step's: the last stage must sit
// at `c = 1` with the row `b`.
const _: () = assert!(C[STAGES - 1] == 1.0 && A[STAGES - 1].len() == B.len());

type Vec3<D> = [D; 3];

/// The weight `w` of the 4th-order estimate in Hairer's combination. DOP853 takes 0.01, ten
/// times the error sequence's own ratio `e6 · (e6 / e4)` as a margin; here the estimate with
/// `w = 1` still overstates a step's apex error at least five times over random touchdowns
/// (`tests/accuracy.rs` asserts twice; docs/theory.md), and the tenfold margin cost a
/// quarter more steps.
const LOW_ORDER_WEIGHT: f64 = 1.0;

/// The end of one Nyström step: position, velocity, the acceleration there (the next step's
/// first stage), and the step's error estimate (m).
struct End<D> {
    r: Vec3<D>,
    v: Vec3<D>,
    a: Vec3<D>,
    error: f64,
}

impl<D: Copy> End<D> {
    fn state(&self) -> State<D> {
        [
            self.r[0], self.r[1], self.r[2], self.v[0], self.v[1], self.v[2],
        ]
    }
}

fn re3<D: DualNum<Primitive = f64> + Copy>(x: &Vec3<D>) -> Vec3<f64> {
    [x[0].re(), x[1].re(), x[2].re()]
}

impl<L: SpringLaw> Dynamics<'_, L> {
    /// The acceleration of eq. (6) at foot-frame position `r`. Inlined into the stage loop:
    /// a call per stage costs a sixth of a domain map's time (callgrind).
    #[inline(always)]
    fn accel<D: DualNum<Primitive = f64> + Copy>(
        &self,
        r: &Vec3<D>,
        spring: PhaseSpring<D>,
    ) -> Vec3<D> {
        let leg = self.params.leg();
        match spring.shift {
            None => self.accel_with(r, &|len| self.law.force(len, spring.lambda, leg)),
            Some(s) => self.accel_with(r, &|len| self.law.force(len - s, spring.lambda, leg)),
        }
    }

    /// [`Self::accel`] with the leg force as a function of the leg length: the stage loop is
    /// compiled once per spring form, with no branch on the form inside it (a branch there
    /// costs a tenth of a dual step).
    #[inline(always)]
    fn accel_with<D: DualNum<Primitive = f64> + Copy, F: Fn(D) -> D>(
        &self,
        r: &Vec3<D>,
        force: &F,
    ) -> Vec3<D> {
        let len = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
        // A product with the reciprocal, as in `rhs`: the real part of a dual evaluation is
        // bit for bit the f64 evaluation.
        let c = force(len) * (len * self.params.mass()).recip();
        [r[0] * c, r[1] * c, r[2] * c - self.params.gravity()]
    }

    /// One step of length `h` from `(r, v)` with the acceleration `a0` there.
    #[inline]
    fn nystrom_step<D: DualNum<Primitive = f64> + Copy>(
        &self,
        r: &Vec3<D>,
        v: &Vec3<D>,
        a0: &Vec3<D>,
        h: f64,
        spring: PhaseSpring<D>,
    ) -> End<D> {
        let leg = self.params.leg();
        let k = spring.lambda;
        match spring.shift {
            None => self.nystrom_step_with(r, v, a0, h, &|len| self.law.force(len, k, leg)),
            Some(s) => self.nystrom_step_with(r, v, a0, h, &|len| self.law.force(len - s, k, leg)),
        }
    }

    /// [`Self::nystrom_step`] with the leg force as a function of the leg length.
    #[inline(always)]
    fn nystrom_step_with<D: DualNum<Primitive = f64> + Copy, F: Fn(D) -> D>(
        &self,
        r: &Vec3<D>,
        v: &Vec3<D>,
        a0: &Vec3<D>,
        h: f64,
        force: &F,
    ) -> End<D> {
        let mut k = [[D::zero(); 3]; STAGES];
        k[0] = *a0;
        let h2 = h * h;
        // Stage `i` at `r + c_i h v + h² Σ_j a_ij k_j`; the last stage sits at the new position
        // (`c_9 = 1`, its row is `b`): r1 = r + h v + h² Σ b_j k_j, the 8th-order solution.
        let stage = |i: usize, k: &[Vec3<D>; STAGES]| -> Vec3<D> {
            let ch = C[i] * h;
            let mut ri = [r[0] + v[0] * ch, r[1] + v[1] * ch, r[2] + v[2] * ch];
            for &(j, a) in A[i] {
                let w = h2 * a;
                for c in 0..3 {
                    ri[c] += k[j][c] * w;
                }
            }
            ri
        };
        let mut r1 = *r;
        for i in 1..STAGES {
            r1 = stage(i, &k);
            k[i] = self.accel_with(&r1, force);
        }
        let mut v1 = *v;
        for &(j, b) in BP {
            let w = h * b;
            for c in 0..3 {
                v1[c] += k[j][c] * w;
            }
        }
        let sum = |w: &[(usize, f64)], scale: f64| -> f64 {
            (0..3)
                .map(|c| {
                    let e: f64 = w.iter().map(|&(j, b)| b * k[j][c].re()).sum::<f64>() * scale;
                    e * e
                })
                .sum()
        };
        // Speeds count times the time over which a speed error becomes an apex position
        // error, as in `stance::step_error`.
        let g = self.params.gravity();
        let speed = re3(v).iter().map(|x| x * x).sum::<f64>().sqrt();
        let lever = (self.params.leg() / g).sqrt() + speed / g;
        // Hairer's combination `e6² / sqrt(e6² + w e4²)`: of order 9 in h like the
        // 8th-order solution's local error, where the 6th-order estimate alone is of order 7.
        let e6 = sum(E, h2) + sum(EP, h * lever);
        let e4 = sum(E4, h2) + sum(EP4, h * lever);
        let den = e6 + LOW_ORDER_WEIGHT * e4;
        let error = if den > 0.0 { e6 / den.sqrt() } else { 0.0 };
        End {
            r: r1,
            v: v1,
            a: k[STAGES - 1],
            error,
        }
    }

    /// One Nyström pass of a phase at time step `h` with at most `limit` steps.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn nystrom_pass<D: DualNum<Primitive = f64> + Copy>(
        &self,
        y0: &State<D>,
        spring: PhaseSpring<D>,
        goal: Goal<D>,
        h: f64,
        limit: usize,
        budget: f64,
        observe: &mut dyn FnMut(f64, &State<D>),
    ) -> Result<Pass<D>, Leave> {
        let leg = self.params.leg();
        let (spring_re, gr) = (spring.re(), goal.re());
        let event = goal.event();
        let mut r: Vec3<D> = [y0[0], y0[1], y0[2]];
        let mut v: Vec3<D> = [y0[3], y0[4], y0[5]];
        let mut a = self.accel(&r, spring);
        let mut err = 0.0;
        let mut g_prev: Option<f64> = None;
        observe(0.0, y0);
        let ends = |s: &State<f64>, t: f64| {
            let crossed = gr.value(s, t) >= 0.0;
            let turned = gr.length().is_some() && Goal::Bottom.value(s, t) < 0.0;
            (crossed, turned)
        };
        for step in 0..limit {
            let t0 = step as f64 * h;
            let (rr, vr, ar) = (re3(&r), re3(&v), re3(&a));
            let sr = [rr[0], rr[1], rr[2], vr[0], vr[1], vr[2]];
            let g = gr.value(&sr, t0);
            // Near the event an evaluation with derivatives steps on reals first (as in
            // `stance::pass`): a step the event replaces costs no dual stages.
            let near = D::NDERIV > 0 && g_prev.is_some_and(|gp| g + (g - gp) >= 0.0);
            g_prev = Some(g);
            let probe = near
                .then(|| self.nystrom_step(&rr, &vr, &ar, h, spring_re))
                .filter(|e| {
                    let (c, t) = ends(&e.state(), t0 + h);
                    c || t
                });
            let (next, end) = match probe {
                Some(end) => (None, end),
                None => {
                    let next = self.nystrom_step(&r, &v, &a, h, spring);
                    let end = End {
                        r: re3(&next.r),
                        v: re3(&next.v),
                        a: re3(&next.a),
                        error: next.error,
                    };
                    (Some(next), end)
                }
            };
            let s1 = end.state();
            if !s1.iter().all(|x| x.is_finite()) || !end.error.is_finite() {
                let len = (rr[0] * rr[0] + rr[1] * rr[1] + rr[2] * rr[2]).sqrt();
                return Ok(Pass::NonFinite(Leave::NonFinite {
                    event,
                    length: len,
                    time: t0,
                }));
            }
            let (crossed, turned) = ends(&s1, t0 + h);
            if crossed || turned {
                let hit = if let (true, Goal::Time { time, .. }) = (crossed, gr) {
                    // A time is reached at a known step length.
                    Some((time - t0).clamp(0.0, h))
                } else if crossed {
                    Some(self.nystrom_root(&sr, &ar, h, spring_re, Root::Goal(gr), &end))
                } else {
                    let top = self.nystrom_root(&sr, &ar, h, spring_re, Root::Top, &end);
                    let at_top = self.nystrom_step(&rr, &vr, &ar, top, spring_re);
                    (gr.value(&at_top.state(), t0 + top) >= 0.0).then(|| {
                        self.nystrom_root(&sr, &ar, top, spring_re, Root::Goal(gr), &at_top)
                    })
                };
                if let Some(sigma) = hit {
                    let last = self.nystrom_step(&r, &v, &a, sigma, spring);
                    let total = err + last.error;
                    if !(total <= budget) {
                        return Ok(Pass::Refine(total));
                    }
                    return self.nystrom_finish(&last, spring, goal, t0 + sigma, total, observe);
                }
            }
            err += end.error;
            // An exit is trusted only while the integration so far met its budget.
            if !(err <= budget) {
                return Ok(Pass::Refine(err));
            }
            let t1 = t0 + h;
            if let Some(exit) = grid_exit(&s1, t1, leg).or_else(|| gr.guard(&s1, t1)) {
                return Err(exit);
            }
            let Some(next) = next.filter(|_| !turned) else {
                return Err(gr.turned(t1));
            };
            (r, v, a) = (next.r, next.v, next.a);
            observe(t1, &next.state());
        }
        Err(gr.ran_out(limit as f64 * h))
    }

    /// The event state from the last step's end: transversality, then one Newton step of the
    /// event equation in the caller's scalar (`stance`'s module doc), in time.
    fn nystrom_finish<D: DualNum<Primitive = f64> + Copy>(
        &self,
        last: &End<D>,
        spring: PhaseSpring<D>,
        goal: Goal<D>,
        time: f64,
        err: f64,
        observe: &mut dyn FnMut(f64, &State<D>),
    ) -> Result<Pass<D>, Leave> {
        let leg = self.params.leg();
        let y1 = last.state();
        let s1 = y1.map(|x| x.re());
        let f1 = self.rhs(&s1, spring.re());
        let speed = (self.params.gravity() * leg).sqrt();
        let (rate, scale) = event_rate(&goal.re(), &s1, &f1, speed);
        if !(rate > GRAZING * scale) {
            return Err(Leave::Grazing {
                event: goal.event(),
                rate,
            });
        }
        let dt = -goal.value(&y1, D::from(time)) * rate.recip();
        let mut y = y1;
        for c in 0..6 {
            y[c] += dt * f1[c];
        }
        let duration = dt + time;
        observe(duration.re(), &y);
        Ok(Pass::Event(y, duration, err))
    }

    /// Root `sigma` in `[0, h]` of `g(step(y, sigma))`, where `g(y) < 0 <= g(end)` and `end` is
    /// the step of length `h` (`stance::one_step_root`).
    fn nystrom_root(
        &self,
        s: &State<f64>,
        a0: &Vec3<f64>,
        h: f64,
        spring: PhaseSpring<f64>,
        g: Root,
        end: &End<f64>,
    ) -> f64 {
        let value = |s: &State<f64>, a: &Vec3<f64>| {
            let f = [s[3], s[4], s[5], a[0], a[1], a[2]];
            g.value(s, &f)
        };
        let (r, v) = ([s[0], s[1], s[2]], [s[3], s[4], s[5]]);
        one_step_root(value(s, a0), value(&end.state(), &end.a), h, |sigma| {
            let e = self.nystrom_step(&r, &v, a0, sigma, spring);
            value(&e.state(), &e.a)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Linear, Params};

    /// Integrate a fixed time with `n` steps.
    fn run(n: usize) -> (State<f64>, f64) {
        let params = Params::SPRINTER;
        let d = Dynamics {
            law: &Linear,
            params: &params,
        };
        let (mut r, mut v) = ([0.3, 0.05, 0.9], [8.0, 0.3, -1.0]);
        let mut a = d.accel(&r, PhaseSpring::plain(18770.0));
        let h = 0.3 / n as f64;
        let mut err = 0.0;
        for _ in 0..n {
            let e = d.nystrom_step(&r, &v, &a, h, PhaseSpring::plain(18770.0));
            (r, v, a) = (e.r, e.v, e.a);
            err += e.error;
        }
        ([r[0], r[1], r[2], v[0], v[1], v[2]], err)
    }

    #[test]
    fn converges_at_eighth_order_and_the_estimate_bounds_the_error() {
        // Halving the step divides an 8th-order solution's error by 256 (200 and more
        // on the way there); a wrong coefficient leaves order 2 or 3.
        let (a, ea) = run(4);
        let (b, eb) = run(8);
        let (c, _) = run(16);
        let diff = |p: &State<f64>, q: &State<f64>| {
            (0..6).map(|i| (p[i] - q[i]).abs()).fold(0.0, f64::max)
        };
        let (d1, d2) = (diff(&a, &b), diff(&b, &c));
        assert!(
            d1 / d2 > 150.0,
            "order: halving divides the error by {}",
            d1 / d2
        );
        // The summed estimate falls like h^8 too, and stays above the error it estimates
        // (the coarse run's error is its distance from the finer one).
        assert!(ea / eb > 100.0, "estimate ratio {}", ea / eb);
        assert!(
            ea > d1 && eb > d2,
            "estimates {ea:e} {eb:e} under errors {d1:e} {d2:e}"
        );
    }
}
