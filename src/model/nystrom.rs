//! Stance in physical time by the Runge–Kutta–Nyström 8(6) pair of Dormand, El-Mikkawy and
//! Prince: eq. (6) is `r'' = f(r)` with no velocity on its right-hand side, so a Nyström
//! scheme needs the acceleration alone (three components, not six) at eight stages a step,
//! against DOP853's twelve stages of seven components in Sundman time.
//!
//! Owns the Nyström scheme of a stance phase ([`Nystrom`], a `pass::Scheme`): the step in
//! time with the embedded 6th-order estimate of its error, the event's root on an interpolant
//! of the grid points around it (or on the one-step map) for the last step shortened to it,
//! and the event's Newton step in the caller's scalar (exact event-time derivatives, as in
//! `stance`). The pass itself (equal steps up to the event, the checks after each) is
//! `pass`'s, shared with Sundman time. It must not choose resolutions or integrators:
//! `stance::Dynamics::phase` does, and falls back to Sundman time where equal time steps cannot
//! follow a nearly collapsed leg.
//!
//! The estimate is the embedded 6th-order solution's local error, an upper bound of the
//! 8th-order solution's (which is the one propagated) by a wide margin: the phase's summed
//! estimate meeting its budget is a conservative certificate. All decisions are taken on real
//! parts, so a dual evaluation follows the same discrete map as the `f64` one.

use num_dual::DualNum;

use super::error::Leave;
use super::pass::Scheme;
use super::spring::SpringLaw;
use super::stance::{
    Dynamics, GRAZING, Goal, Pass, PhaseSpring, Root, State, event_rate, one_step_root, unit_root,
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
#[derive(Clone, Copy)]
pub(super) struct End<D> {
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
        let q = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
        let len = q.sqrt();
        // 1/|r| as |r| / q: the division waits for q, not for the square root.
        let c = force(len) * (len * (q * self.params.mass()).recip());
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

/// The Nyström pair in time as a [`Scheme`]: a grid point is position, velocity and
/// acceleration (the next step's first stage); the pass remembers the grid point before the
/// current one for the event's interpolant.
pub(super) struct Nystrom<'d, 'a, L> {
    d: &'d Dynamics<'a, L>,
    /// The previous grid point (real parts).
    before: Option<Node3>,
}

impl<'d, 'a, L> Nystrom<'d, 'a, L> {
    pub(super) fn new(d: &'d Dynamics<'a, L>) -> Self {
        Nystrom { d, before: None }
    }
}

impl<L: SpringLaw> Scheme for Nystrom<'_, '_, L> {
    type Point<D: DualNum<Primitive = f64> + Copy> = End<D>;

    fn start<D: DualNum<Primitive = f64> + Copy>(
        &self,
        y0: &State<D>,
        spring: PhaseSpring<D>,
    ) -> End<D> {
        let r: Vec3<D> = [y0[0], y0[1], y0[2]];
        End {
            r,
            v: [y0[3], y0[4], y0[5]],
            a: self.d.accel(&r, spring),
            error: 0.0,
        }
    }

    fn re<D: DualNum<Primitive = f64> + Copy>(p: &End<D>) -> End<f64> {
        End {
            r: re3(&p.r),
            v: re3(&p.v),
            a: re3(&p.a),
            error: p.error,
        }
    }

    fn state<D: DualNum<Primitive = f64> + Copy>(p: &End<D>) -> State<D> {
        p.state()
    }

    /// The state only, as the pass has always checked: a non-finite acceleration makes the
    /// next step's state non-finite.
    fn finite(p: &End<f64>) -> bool {
        p.state().iter().all(|x| x.is_finite())
    }

    /// Equal steps in time: grid point `index` is at `index h`.
    fn time(_p: &End<f64>, index: usize, h: f64) -> f64 {
        index as f64 * h
    }

    fn time_after(t0: f64, _end: &End<f64>, h: f64) -> f64 {
        t0 + h
    }

    #[inline]
    fn step<D: DualNum<Primitive = f64> + Copy>(
        &self,
        p: &End<D>,
        h: f64,
        spring: PhaseSpring<D>,
    ) -> (End<D>, f64) {
        let e = self.d.nystrom_step(&p.r, &p.v, &p.a, h, spring);
        let error = e.error;
        (e, error)
    }

    /// The crossing's root on the interpolant through this step and the one before, kept where
    /// the last step to it confirms it, else Newton on the one-step map. The time the event's
    /// Newton step starts from is `t0` plus the root first found.
    fn last_step<D: DualNum<Primitive = f64> + Copy>(
        &mut self,
        p: &End<D>,
        pr: &End<f64>,
        end: &End<f64>,
        t0: f64,
        h: f64,
        spring: PhaseSpring<D>,
        goal: Goal<f64>,
        crossed: bool,
    ) -> Option<(End<D>, f64, f64)> {
        let d = self.d;
        let spring_re = spring.re();
        let (rr, vr, ar) = (pr.r, pr.v, pr.a);
        let sr = pr.state();
        let mut estimate = None;
        let sigma = if let (true, Goal::Time { time, .. }) = (crossed, goal) {
            // A time is reached at a known step length.
            (time - t0).clamp(0.0, h)
        } else if let Some(sigma) = self.before.as_ref().filter(|_| crossed).and_then(|b| {
            let ends = (end.r, end.v, end.a);
            interpolated_root([b, &(rr, vr, ar), &ends], h, &goal)
        }) {
            estimate = Some(sigma);
            sigma
        } else if crossed {
            d.nystrom_root(&sr, &ar, h, spring_re, Root::Goal(goal), end)
        } else {
            let top = d.nystrom_root(&sr, &ar, h, spring_re, Root::Top, end);
            let at_top = d.nystrom_step(&rr, &vr, &ar, top, spring_re);
            if !(goal.value(&at_top.state(), t0 + top) >= 0.0) {
                return None;
            }
            d.nystrom_root(&sr, &ar, top, spring_re, Root::Goal(goal), &at_top)
        };
        let mut last = d.nystrom_step(&p.r, &p.v, &p.a, sigma, spring);
        if estimate.is_some() && !confirmed(&last, Root::Goal(goal), h) {
            let sigma = d.nystrom_root(&sr, &ar, h, spring_re, Root::Goal(goal), end);
            last = d.nystrom_step(&p.r, &p.v, &p.a, sigma, spring);
        }
        let error = last.error;
        // After a re-located root the last step ends at the new root while the event's Newton
        // step still starts from the interpolated one's time, as the pass always did: the
        // duration is then off by the difference of the two roots (a known defect, kept here
        // so that this skeleton's bits are the old pass's; fixing it changes those phases).
        Some((last, error, t0 + sigma))
    }

    /// The event state from the last step's end, in time.
    fn finish<D: DualNum<Primitive = f64> + Copy>(
        &self,
        last: &End<D>,
        time: f64,
        spring: PhaseSpring<D>,
        goal: Goal<D>,
        err: f64,
        observe: &mut dyn FnMut(f64, &State<D>),
    ) -> Result<Pass<D>, Leave> {
        let d = self.d;
        let leg = d.params.leg();
        let y1 = last.state();
        let s1 = y1.map(|x| x.re());
        let f1 = d.rhs(&s1, spring.re());
        let speed = (d.params.gravity() * leg).sqrt();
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

    fn advance(&mut self, pr: &End<f64>) {
        self.before = Some((pr.r, pr.v, pr.a));
    }
}

/// The largest event-time correction, relative to the step, that the event's Newton step
/// (`Nystrom::finish`) may make after a last step to an interpolated root: the event state is
/// then off by its square times the dynamics' rate (below 1e-18 m), and the event-time
/// derivatives by it times the step over the stance's time scale (below 1e-9 relative,
/// under the Jacobians' 1e-10 at the first grid).
const CONFIRMED: f64 = 1e-9;

/// Whether the event's Newton step after `last` corrects the event time by at most
/// [`CONFIRMED`] of the step `h`.
fn confirmed<D: DualNum<Primitive = f64> + Copy>(last: &End<D>, g: Root, h: f64) -> bool {
    let (rr, vr, ar) = (re3(&last.r), re3(&last.v), re3(&last.a));
    let y = [rr[0], rr[1], rr[2], vr[0], vr[1], vr[2]];
    let f = [vr[0], vr[1], vr[2], ar[0], ar[1], ar[2]];
    let (value, rate) = g.value(&y, &f);
    (value / rate).abs() <= CONFIRMED * h
}

/// The monomial coefficients of the degree-8 Hermite interpolant on `θ = -1, 0, 1` of a value,
/// its first and its second derivative at each (in that order, nine numbers): row `k` gives
/// the coefficient of `θ^k`.
#[rustfmt::skip]
const HERMITE8: [[f64; 9]; 9] = [
    [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0],
    [-35.0 / 16.0, -11.0 / 16.0, -1.0 / 16.0, 0.0, -3.0, 0.0, 35.0 / 16.0, -11.0 / 16.0, 1.0 / 16.0],
    [3.0, 13.0 / 16.0, 1.0 / 16.0, -6.0, 0.0, -1.5, 3.0, -13.0 / 16.0, 1.0 / 16.0],
    [21.0 / 8.0, 9.0 / 8.0, 1.0 / 8.0, 0.0, 3.0, 0.0, -21.0 / 8.0, 9.0 / 8.0, -1.0 / 8.0],
    [-4.0, -11.0 / 8.0, -1.0 / 8.0, 8.0, 0.0, 1.5, -4.0, 11.0 / 8.0, -1.0 / 8.0],
    [-15.0 / 16.0, -7.0 / 16.0, -1.0 / 16.0, 0.0, -1.0, 0.0, 15.0 / 16.0, -7.0 / 16.0, 1.0 / 16.0],
    [1.5, 9.0 / 16.0, 1.0 / 16.0, -3.0, 0.0, -0.5, 1.5, -9.0 / 16.0, 1.0 / 16.0],
];

/// Position, velocity and acceleration at one grid point (real parts).
type Node3 = (Vec3<f64>, Vec3<f64>, Vec3<f64>);

/// Root `sigma` in `[0, h]` of a leg-length goal or of the bottom on the degree-8 Hermite
/// interpolant of `G = |r|² / 2` through the grid points before, at and after the step, where
/// `G' = r·v` and `G'' = v·v + r·a` are known exactly: no evaluation of the dynamics. A length
/// goal is a root of `G - length² / 2`, the bottom one of `G'`. The interpolant's error is of
/// order `h^9` in `G` and `h^8` in `G'`, below 1e-10 of the step in the event time over
/// the Fig. 7 slice at the first grid; the last step to the root confirms it ([`confirmed`]).
/// `None` for a goal of another kind.
fn interpolated_root(nodes: [&Node3; 3], h: f64, goal: &Goal<f64>) -> Option<f64> {
    let dot = |x: &Vec3<f64>, y: &Vec3<f64>| x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
    let mut data = [0.0; 9];
    for (n, (r, v, a)) in nodes.iter().enumerate() {
        data[3 * n] = 0.5 * dot(r, r);
        data[3 * n + 1] = dot(r, v) * h;
        data[3 * n + 2] = (dot(v, v) + dot(r, a)) * h * h;
    }
    // P(θ) = Σ c_k θ^k, θ = (t - t_start) / h.
    let mut c = [0.0; 9];
    for (k, row) in HERMITE8.iter().enumerate() {
        for m in 0..9 {
            c[k] += row[m] * data[m];
        }
    }
    // The goal as a polynomial `q` in θ, and whether it is `P` (else `P'`).
    let (offset, derivative) = match *goal {
        Goal::Liftoff(l) | Goal::Length { length: l, .. } => (0.5 * l * l, false),
        Goal::Bottom => (0.0, true),
        Goal::Time { .. } => return None,
    };
    let q = |t: f64| -> (f64, f64) {
        let (mut p, mut dp, mut ddp) = (0.0, 0.0, 0.0);
        for k in c.iter().rev() {
            ddp = ddp * t + 2.0 * dp;
            dp = dp * t + p;
            p = p * t + k;
        }
        if derivative {
            (dp, ddp)
        } else {
            (p - offset, dp)
        }
    };
    let (q0, q1) = (q(0.0).0, q(1.0).0);
    if !(q0 < 0.0 && q1 >= 0.0) {
        return None;
    }
    // 1e-13 of the step is below the interpolant's error.
    Some(unit_root(q, q0 / (q0 - q1), 1e-13) * h)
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

    /// A quartic motion: `G = |r|²/2` is of degree 8, which the interpolant reproduces, so its
    /// roots are the motion's own to rounding (a wrong coefficient of `HERMITE8` moves them by
    /// a sizeable part of the step).
    #[test]
    fn the_interpolated_root_is_exact_for_a_quartic_motion() {
        // r(t) per component: Σ k_j t^j.
        let k = [
            [-0.5, 1.0, 0.0, 0.05, -0.02],
            [0.1, 0.2, -0.1, 0.0, 0.0],
            [0.9, 0.0, -0.1, 0.0, 0.03],
        ];
        let node = |t: f64| -> Node3 {
            let at = |c: usize, d: usize| -> f64 {
                (d..5)
                    .map(|j| {
                        let falling: f64 = (j + 1 - d..=j).map(|x| x as f64).product();
                        k[c][j] * falling * t.powi((j - d) as i32)
                    })
                    .sum()
            };
            let v = |d: usize| [at(0, d), at(1, d), at(2, d)];
            (v(0), v(1), v(2))
        };
        let dot = |x: &Vec3<f64>, y: &Vec3<f64>| x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
        let g = |t: f64| 0.5 * dot(&node(t).0, &node(t).0);
        let dg = |t: f64| dot(&node(t).0, &node(t).1);
        let bisect = |f: &dyn Fn(f64) -> f64, mut lo: f64, mut hi: f64| {
            assert!(f(lo) < 0.0 && f(hi) > 0.0, "no sign change in [{lo}, {hi}]");
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if f(mid) < 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            0.5 * (lo + hi)
        };
        let h = 0.3;
        let root = |t0: f64, goal: Goal<f64>| {
            let n = [node(t0 - h), node(t0), node(t0 + h)];
            interpolated_root([&n[0], &n[1], &n[2]], h, &goal).map(|s| t0 + s)
        };
        // The bottom, where `G'` turns positive in the step [0.5, 0.8].
        let want = bisect(&dg, 0.5, 0.8);
        let got = root(0.5, Goal::Bottom).unwrap();
        assert!((got - want).abs() <= 1e-13, "bottom at {got}, not {want}");
        // A liftoff in the step [0.8, 1.1] at the length the leg has at 0.93.
        let l = (2.0 * g(0.93)).sqrt();
        let want = bisect(&|t| g(t) - 0.5 * l * l, 0.8, 1.1);
        let got = root(0.8, Goal::Liftoff(l)).unwrap();
        assert!((got - want).abs() <= 1e-13, "liftoff at {got}, not {want}");
        // No crossing in the step: no root.
        assert!(root(1.2, Goal::Liftoff(l)).is_none());
    }
}
