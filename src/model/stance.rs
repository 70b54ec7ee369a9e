//! Stance in the foot frame (eq. 6): `r'' = (0, 0, -g) + f_lambda(|r|) r / (m |r|)`, integrated
//! with the 8th-order Dormand–Prince solution on a fixed number of steps in normalised time
//! `tau = t / T` per phase, where the phase duration `T` is the root of the event function.
//!
//! Owns the stance integrator and the location of the bottom (`r·v = 0`) and liftoff
//! (`|r| = l`) events. It must not know about apexes, flight or controls beyond the
//! modulation parameter of the phase.
//!
//! Why normalised time: a fixed number of steps over the exact phase duration makes the
//! discrete map smooth in its inputs everywhere (no step-count switches), so Newton,
//! continuation and central differences all see one smooth map.
//!
//! Exact event-time derivatives: the event is first located on real numbers (a scouting
//! pass), then the phase is integrated once in the caller's scalar over `T1` steps and
//! corrected by one Newton step of the event equation in that scalar,
//! `dT = -g(y(T1)) / (dg/dt)`, `y(T1 + dT) = y(T1) + y'(T1) dT`. The dual part of `dT` is the
//! implicit-function-theorem derivative `-(dg/dp) / (dg/dt)` of the event time.

use num_dual::{Dual64, DualNum};

use super::error::{Event, Leave};
use super::params::Params;
use super::spring::SpringLaw;
use super::tableau::{A, B, STAGES};

/// Stance state in the foot frame: `(xh, yh, z, xd, yd, zd)`.
pub type State<D> = [D; 6];

/// Integrator accuracy: steps of the 8th-order scheme per stance phase (compression and
/// decompression each).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Accuracy {
    pub steps_per_phase: usize,
}

impl Accuracy {
    /// At least one step per phase.
    pub fn new(steps_per_phase: usize) -> Self {
        Accuracy {
            steps_per_phase: steps_per_phase.max(1),
        }
    }

    /// A tighter setting for independent re-checks of a result.
    pub fn fine() -> Self {
        Accuracy::new(24)
    }
}

impl Default for Accuracy {
    /// 6 steps per phase: ≤ 1e-11 apex error at the sprinter gait (see the order test).
    fn default() -> Self {
        Accuracy::new(6)
    }
}

/// Scouting steps per quarter period of the radial oscillation.
const SCOUT_STEPS: f64 = 6.0;
/// Give up after this many scouting steps (about 50 quarter periods).
const SCOUT_LIMIT: usize = 400;
/// A leg shorter than this fraction of `l` has collapsed.
const COLLAPSE: f64 = 1e-3;
/// An event rate below this fraction of its natural scale is a tangency: the event time's
/// derivative `-(dg/dp)/(dg/dt)` would exceed a million times its natural size.
pub(crate) const GRAZING: f64 = 1e-6;

/// The right-hand side of eq. (6) for one phase.
pub(crate) struct Dynamics<'a, L> {
    pub law: &'a L,
    pub params: &'a Params,
}

impl<L: SpringLaw> Dynamics<'_, L> {
    #[inline]
    pub fn rhs<D: DualNum<Primitive = f64> + Copy>(&self, s: &State<D>, lambda: D) -> State<D> {
        let r = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
        // A product with the reciprocal, not a quotient: num-dual divides that way, so the
        // real part of a dual evaluation is bit for bit the f64 evaluation.
        let c = self.law.force(r, lambda, self.params.leg()) * (r * self.params.mass()).recip();
        [
            s[3],
            s[4],
            s[5],
            s[0] * c,
            s[1] * c,
            s[2] * c - self.params.gravity(),
        ]
    }

    /// One step of the 8th-order Dormand–Prince solution.
    #[inline]
    pub fn rk_step<D: DualNum<Primitive = f64> + Copy>(
        &self,
        y: &State<D>,
        h: f64,
        lambda: D,
    ) -> State<D> {
        let mut k = [[D::zero(); 6]; STAGES];
        for i in 0..STAGES {
            let mut yi = *y;
            for &(j, a) in A[i] {
                let ha = h * a;
                for c in 0..6 {
                    yi[c] += k[j][c] * ha;
                }
            }
            k[i] = self.rhs(&yi, lambda);
        }
        let mut out = *y;
        for &(j, b) in B {
            let hb = h * b;
            for c in 0..6 {
                out[c] += k[j][c] * hb;
            }
        }
        out
    }

    /// `n` equal steps from `y0` over duration `t`; `observe` sees every grid state.
    ///
    /// The duration is real: its derivative enters through the event correction in `phase`,
    /// which keeps the dual arithmetic here to scalings of the state.
    pub fn pass<D: DualNum<Primitive = f64> + Copy>(
        &self,
        y0: &State<D>,
        t: f64,
        n: usize,
        lambda: D,
        observe: &mut dyn FnMut(f64, &State<D>),
    ) -> State<D> {
        let h = t / n as f64;
        let mut y = *y0;
        observe(0.0, &y);
        for i in 0..n {
            y = self.rk_step(&y, h, lambda);
            observe(h * (i + 1) as f64, &y);
        }
        y
    }
}

/// The event function of a phase, negative before the event and crossing zero upwards.
#[inline]
pub(crate) fn event_value<D: DualNum<Primitive = f64> + Copy>(
    event: Event,
    s: &State<D>,
    leg: f64,
) -> D {
    match event {
        // Bottom: r·v = 0 (maximal compression).
        Event::Bottom => s[0] * s[3] + s[1] * s[4] + s[2] * s[5],
        // Liftoff: |r|² = l².
        _ => (s[0] * s[0] + s[1] * s[1] + s[2] * s[2] - leg * leg) * 0.5,
    }
}

/// Time derivative of the event function along the flow, with its natural scale for the
/// grazing test.
fn event_rate(event: Event, s: &State<f64>, ds: &State<f64>) -> (f64, f64) {
    let rv = s[0] * ds[0] + s[1] * ds[1] + s[2] * ds[2];
    let r = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
    let v2 = s[3] * s[3] + s[4] * s[4] + s[5] * s[5];
    match event {
        Event::Bottom => {
            let ra = s[0] * ds[3] + s[1] * ds[4] + s[2] * ds[5];
            let a = (ds[3] * ds[3] + ds[4] * ds[4] + ds[5] * ds[5]).sqrt();
            (v2 + ra, v2 + r * a)
        }
        _ => (rv, r * v2.sqrt()),
    }
}

/// Root in `[0, 1]` of the cubic Hermite interpolant of values `g0 < 0 <= g1` and scaled
/// slopes `d0`, `d1`, by bisection-safeguarded Newton (cheap: no integration involved).
fn hermite_root(g0: f64, g1: f64, d0: f64, d1: f64) -> f64 {
    let p = |s: f64| {
        let (s2, s3) = (s * s, s * s * s);
        let v = (2.0 * s3 - 3.0 * s2 + 1.0) * g0
            + (s3 - 2.0 * s2 + s) * d0
            + (-2.0 * s3 + 3.0 * s2) * g1
            + (s3 - s2) * d1;
        let dv = (6.0 * s2 - 6.0 * s) * g0
            + (3.0 * s2 - 4.0 * s + 1.0) * d0
            + (-6.0 * s2 + 6.0 * s) * g1
            + (3.0 * s2 - 2.0 * s) * d1;
        (v, dv)
    };
    let (mut lo, mut hi) = (0.0, 1.0);
    let mut s = g0 / (g0 - g1);
    for _ in 0..30 {
        let (v, dv) = p(s);
        if v < 0.0 {
            lo = s;
        } else {
            hi = s;
        }
        let newton = v / dv;
        if newton.abs() < 1e-14 {
            return (s - newton).clamp(lo, hi);
        }
        s -= newton;
        if !(s > lo && s < hi) {
            s = 0.5 * (lo + hi);
        }
    }
    s
}

fn re6<D: DualNum<Primitive = f64> + Copy>(s: &State<D>) -> State<f64> {
    s.map(|v| v.re())
}

impl<L: SpringLaw> Dynamics<'_, L> {
    /// Stiffness scale `-df/dr` at leg length `r`, for the scouting step size.
    fn stiffness(&self, r: f64, lambda: f64) -> f64 {
        let f = self
            .law
            .force(Dual64::new(r, 1.0), Dual64::from(lambda), self.params.leg());
        -f.eps
    }

    /// Locate the event on real numbers: scout with fixed real-time steps until the event
    /// function changes sign, then solve for the root within the last step.
    fn locate(&self, y0: &State<f64>, lambda: f64, event: Event) -> Result<f64, Leave> {
        let p = self.params;
        let leg = p.leg();
        let r0 = (y0[0] * y0[0] + y0[1] * y0[1] + y0[2] * y0[2]).sqrt();
        let omega2 = (self.stiffness(r0, lambda) / p.mass()).max(p.gravity() / leg);
        let h = std::f64::consts::FRAC_PI_2 / omega2.sqrt() / SCOUT_STEPS;

        let mut y = *y0;
        let mut g = event_value(event, &y, leg);
        let mut t = 0.0;
        for _ in 0..SCOUT_LIMIT {
            let next = self.rk_step(&y, h, lambda);
            let g_next = event_value(event, &next, leg);
            let r_next = (next[0] * next[0] + next[1] * next[1] + next[2] * next[2]).sqrt();
            if !next.iter().all(|v| v.is_finite()) || !(r_next > COLLAPSE * leg) {
                return Err(Leave::LegCollapse {
                    length: r_next,
                    time: t + h,
                });
            }
            if next[2] <= 0.0 {
                // Reaching the ground at the foot itself is the leg collapsing.
                let horizontal = (next[0] * next[0] + next[1] * next[1]).sqrt();
                return Err(if horizontal > COLLAPSE * leg {
                    Leave::BodyReachesGround {
                        z: next[2],
                        time: t + h,
                    }
                } else {
                    Leave::LegCollapse {
                        length: r_next,
                        time: t + h,
                    }
                });
            }
            if g_next >= 0.0 {
                return Ok(t + self.root_in_step(&y, &next, g, g_next, h, lambda, event));
            }
            if event == Event::Liftoff && event_value(Event::Bottom, &next, leg) < 0.0 {
                return Err(Leave::NoLiftoff {
                    after: t + h,
                    reason: "the leg compresses again before reaching its rest length",
                });
            }
            y = next;
            g = g_next;
            t += h;
        }
        Err(match event {
            Event::Bottom => Leave::NoBottom { after: t },
            _ => Leave::NoLiftoff {
                after: t,
                reason: "the leg never returns to its rest length",
            },
        })
    }

    /// Root `s` in `[0, h]` of `g(step(y, s))`, given `g(y) < 0 <= g(step(y, h))`:
    /// safeguarded Newton on the one-step map, started from the cubic Hermite estimate.
    #[allow(clippy::too_many_arguments)]
    fn root_in_step(
        &self,
        y: &State<f64>,
        next: &State<f64>,
        g0: f64,
        g1: f64,
        h: f64,
        lambda: f64,
        event: Event,
    ) -> f64 {
        let leg = self.params.leg();
        let (d0, _) = event_rate(event, y, &self.rhs(y, lambda));
        let (d1, _) = event_rate(event, next, &self.rhs(next, lambda));
        let (mut lo, mut hi) = (0.0, h);
        let mut s = hermite_root(g0, g1, d0 * h, d1 * h) * h;
        for _ in 0..12 {
            let ys = self.rk_step(y, s, lambda);
            let gs = event_value(event, &ys, leg);
            if gs < 0.0 {
                lo = s;
            } else {
                hi = s;
            }
            let (rate, _) = event_rate(event, &ys, &self.rhs(&ys, lambda));
            let newton = gs / rate;
            // Newton converges quadratically: after a correction of 1e-6 h the root is known
            // to about 1e-12 h, far inside the scouting pass's own integration error (about
            // 1e-10), which the dual correction in `phase` removes anyway. Test before the
            // safeguard: a converged iterate may sit on the bracket's end.
            if newton.abs() <= 1e-6 * h {
                return (s - newton).clamp(lo, hi);
            }
            s -= newton;
            if !(s > lo && s < hi) {
                s = 0.5 * (lo + hi);
            }
        }
        s
    }

    /// Integrate one stance phase from `y0` with modulation `lambda` to its event, in the
    /// caller's scalar. Returns the state at the event and the phase duration, both carrying
    /// exact derivatives. `observe` sees the grid states (times from the phase start).
    pub fn phase<D: DualNum<Primitive = f64> + Copy>(
        &self,
        y0: &State<D>,
        lambda: D,
        event: Event,
        acc: &Accuracy,
        observe: &mut dyn FnMut(f64, &State<D>),
    ) -> Result<(State<D>, D), Leave> {
        let leg = self.params.leg();
        let t1 = self.locate(&re6(y0), lambda.re(), event)?;
        let y1 = self.pass(y0, t1, acc.steps_per_phase, lambda, observe);
        let y1r = re6(&y1);
        let dy = self.rhs(&y1r, lambda.re());
        let (rate, scale) = event_rate(event, &y1r, &dy);
        // The crossing must be upward and transversal; near a tangency the scouting pass and
        // the normalised pass may even disagree on whether the event happens at all.
        if !(rate > GRAZING * scale) {
            return Err(Leave::Grazing { event, rate });
        }
        // One Newton step of the event equation in the caller's scalar (module doc).
        let dt = -event_value(event, &y1, leg) / rate;
        // Transversal crossings put the scouted and the normalised roots within rounding of
        // each other; a large correction means the crossing is close to tangent.
        if !(dt.re().abs() <= 1e-6 * t1) {
            return Err(Leave::Grazing { event, rate });
        }
        let mut y = y1;
        for c in 0..6 {
            y[c] += dt * dy[c];
        }
        Ok((y, dt + t1))
    }
}
