//! Stance in the foot frame (eq. 6): `r'' = (0, 0, -g) + f_lambda(|r|) r / (m |r|)`, integrated
//! under error control to the phase's goal: the bottom (`r·v = 0`), liftoff (`|r| = l`), or a
//! schedule switch of an `actuation` (a leg length or a time).
//!
//! Owns the resolution rule (`Dynamics::phase`: which scheme and which grid integrate a
//! phase), the phases' springs and goals, the event functions and root finders both schemes
//! share, and the fallback scheme, DOP853 in Sundman time. It must not know about apexes,
//! flight or controls beyond the phase's spring (its modulation parameter and a rest-length
//! shift) and its goal. The pass at one grid is written once for both schemes (`pass`); the
//! Nyström scheme's step and event root live in `nystrom`, the coefficients in `tableau`.
//!
//! The resolution rule: a phase is integrated first with the 8th-order Runge–Kutta–Nyström
//! pair in physical time (`nystrom`), at `10 (1e-10 / tolerance)^(1/8)` time steps per
//! quarter period of the leg's radial oscillation (`Dynamics::quarter`), on up to three grids
//! each 1.25, 1.56 or 1.95 times finer than the last (by how far the estimate missed, the error
//! scaling as `h^8`). A phase that would need more than twice the resolution, or whose dynamics
//! stop being finite, goes to DOP853 in Sundman's `s` with `dt = (|r| / l) ds`: equal steps in
//! `s` are short in time where the leg is short, which is where a nearly collapsed stance (the
//! G law's retarded end, Fig. 9B) moves fast. The time `t` is integrated there as a seventh
//! component, so phase durations carry exact derivatives. Sundman passes start at
//! `13 (1e-10 / tolerance)^(1/8)` steps per quarter period and refine by the same rule down to
//! 1/1024 of the first step, after which the step is [`Leave::Inaccurate`].
//!
//! Each pass takes equal steps until the event function changes sign, and a last step
//! shortened to the event (so the value is continuous where the step count changes: a step of
//! zero length is the identity). Each scheme's embedded solutions estimate each step's local
//! error (Hairer's combination: DOP853's 5th- and 3rd-order ones, the Nyström pair's 6th- and
//! 4th-order ones); their sum over the phase must meet the phase's share of
//! [`Accuracy::tolerance`], or the phase is integrated again on a finer grid. All decisions
//! (schemes, step counts, levels) are taken on real parts, so a dual evaluation follows the
//! same discrete map as the `f64` one and its derivatives are that map's derivatives.
//!
//! Exact event-time derivatives: the event is located on real numbers within the last step
//! (in Sundman time by safeguarded Newton on the one-step map; in time on an interpolant of
//! the grid points around the crossing, confirmed by the last step, else on the one-step map),
//! the last step is taken in the caller's scalar, and one Newton step of the event equation in
//! that scalar, `ds = -g(Y) / (dg/ds)`, `Y += F(Y) ds`, carries the implicit-function-theorem
//! derivative `-(dg/dp) / (dg/ds)` of the event into the state and the duration.

use num_dual::{Dual64, DualNum};

use super::error::{Event, Leave};
use super::nystrom::Nystrom;
use super::params::Params;
use super::pass::{Scheme, pass};
use super::spring::SpringLaw;
use super::tableau::{A, B, E3, E5, STAGES};

/// Stance state in the foot frame: `(xh, yh, z, xd, yd, zd)`.
pub type State<D> = [D; 6];

/// The integrated state: the stance state and the time since the phase started.
type Extended<D> = [D; 7];

/// The leg spring of a phase: the modulation parameter `lambda` and, from a rest-length change
/// at bottom on (`actuation`), the length `shift` of the actuator in series with the spring,
/// whose force is then `f_lambda(|r| - shift)`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PhaseSpring<D> {
    pub lambda: D,
    pub shift: Option<D>,
}

impl<D: DualNum<Primitive = f64> + Copy> PhaseSpring<D> {
    /// The paper's spring: modulation `lambda`, rest length `l`.
    pub fn plain(lambda: D) -> Self {
        PhaseSpring {
            lambda,
            shift: None,
        }
    }

    /// The leg force at leg length `r`.
    #[inline(always)]
    pub(super) fn force<L: SpringLaw>(&self, law: &L, r: D, leg: f64) -> D {
        match self.shift {
            None => law.force(r, self.lambda, leg),
            Some(s) => law.force(r - s, self.lambda, leg),
        }
    }

    pub(super) fn re(&self) -> PhaseSpring<f64> {
        PhaseSpring {
            lambda: self.lambda.re(),
            shift: self.shift.map(|s| s.re()),
        }
    }
}

/// Where a stance phase ends: its event function is negative before and crosses zero upwards.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Goal<D> {
    /// `r·v = 0`: maximal compression.
    Bottom,
    /// `|r|` reaches the leg's rest length (`l`, or `l + dl` after a rest-length change).
    Liftoff(D),
    /// Schedule switch `name` (`actuation`) when `|r|` reaches `length` from below.
    Length { length: D, name: &'static str },
    /// Schedule switch `name` when the phase has lasted `time`; the leg must not reach its
    /// rest length `guard` first.
    Time {
        time: D,
        guard: f64,
        name: &'static str,
    },
}

impl<D: DualNum<Primitive = f64> + Copy> Goal<D> {
    pub fn event(&self) -> Event {
        match self {
            Goal::Bottom => Event::Bottom,
            Goal::Liftoff(_) => Event::Liftoff,
            _ => Event::Switch,
        }
    }

    pub(super) fn re(&self) -> Goal<f64> {
        match *self {
            Goal::Bottom => Goal::Bottom,
            Goal::Liftoff(l) => Goal::Liftoff(l.re()),
            Goal::Length { length, name } => Goal::Length {
                length: length.re(),
                name,
            },
            Goal::Time { time, guard, name } => Goal::Time {
                time: time.re(),
                guard,
                name,
            },
        }
    }

    /// A leg-length goal, which the leg misses if it turns back (`r·v < 0`) first.
    pub(super) fn length(&self) -> Option<D> {
        match *self {
            Goal::Liftoff(l) | Goal::Length { length: l, .. } => Some(l),
            _ => None,
        }
    }

    /// The event function at foot-frame state `s` (its first six components) and phase
    /// time `t`.
    #[inline(always)]
    pub(crate) fn value(&self, s: &[D], t: D) -> D {
        match *self {
            Goal::Bottom => s[0] * s[3] + s[1] * s[4] + s[2] * s[5],
            Goal::Liftoff(l) | Goal::Length { length: l, .. } => {
                (s[0] * s[0] + s[1] * s[1] + s[2] * s[2] - l * l) * 0.5
            }
            Goal::Time { time, .. } => t - time,
        }
    }
}

impl Goal<f64> {
    /// The exit of a phase that ran out of steps without its event, `after` seconds in.
    pub(super) fn ran_out(&self, after: f64) -> Leave {
        match *self {
            Goal::Bottom => Leave::NoBottom { after },
            Goal::Liftoff(_) => Leave::NoLiftoff {
                after,
                reason: "the leg never returns to its rest length",
            },
            Goal::Length { name, .. } | Goal::Time { name, .. } => Leave::SwitchUnreached {
                control: name,
                after,
                reason: "the stance never reaches it",
            },
        }
    }

    /// The exit of a length goal the leg turned back from, `after` seconds in.
    pub(super) fn turned(&self, after: f64) -> Leave {
        match *self {
            Goal::Length { name, .. } => Leave::SwitchUnreached {
                control: name,
                after,
                reason: "the leg compresses again before it re-extends that far",
            },
            _ => Leave::NoLiftoff {
                after,
                reason: "the leg compresses again before reaching its rest length",
            },
        }
    }

    /// A time goal's exit where the leg reached its rest length at grid state `s` first.
    pub(super) fn guard(&self, s: &[f64], after: f64) -> Option<Leave> {
        let Goal::Time { time, guard, name } = *self else {
            return None;
        };
        let r2 = s[0] * s[0] + s[1] * s[1] + s[2] * s[2];
        (r2 >= guard * guard).then_some(Leave::SwitchAfterLiftoff {
            control: name,
            remaining: time - after,
            after,
        })
    }
}

/// An observer of the grid states of a phase: time since the phase start, state.
pub type PhaseObserver<'a, D> = &'a mut dyn FnMut(f64, &State<D>);

/// The tightest tolerance the integrator accepts: below it the estimate drowns in rounding.
pub const MIN_TOLERANCE: f64 = 1e-13;
/// The loosest tolerance: beyond it the events' Newton corrections lose their meaning.
pub const MAX_TOLERANCE: f64 = 1e-3;
/// Largest multiplier of the resolution a caller may ask for.
pub const MAX_REFINE: u32 = 64;

/// Integrator accuracy: the bound on each step's apex error, and an optional multiplier of the
/// resolution (for re-checks of a result on a finer grid, and for dense figure samples).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Accuracy {
    /// Bound on the apex position error of one step (m); speeds meet the same bound divided
    /// by `sqrt(l / g)`.
    pub tolerance: f64,
    /// The grid is this many times finer than the tolerance asks for (1 = as it asks).
    pub refine: u32,
}

/// An accuracy setting outside what the integrator can keep.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AccuracyError {
    #[error(
        "integrator tolerance {0:e} m is out of range: it must lie in [{MIN_TOLERANCE:e}, {MAX_TOLERANCE:e}] m"
    )]
    Tolerance(f64),
    #[error("resolution multiplier {0} is out of range: it must lie in 1..={MAX_REFINE}")]
    Refine(u32),
}

impl Accuracy {
    /// `tolerance` (m) in `[MIN_TOLERANCE, MAX_TOLERANCE]`.
    pub fn new(tolerance: f64) -> Result<Self, AccuracyError> {
        if !(MIN_TOLERANCE..=MAX_TOLERANCE).contains(&tolerance) {
            return Err(AccuracyError::Tolerance(tolerance));
        }
        Ok(Accuracy {
            tolerance,
            refine: 1,
        })
    }

    /// The same tolerance on a grid `factor` times finer.
    pub fn refined(self, factor: u32) -> Result<Self, AccuracyError> {
        if !(1..=MAX_REFINE).contains(&factor) {
            return Err(AccuracyError::Refine(factor));
        }
        Ok(Accuracy {
            refine: factor,
            ..self
        })
    }

    /// A tighter setting for independent re-checks of a result: a hundred times the
    /// tolerance (never below the tightest) on a grid twice as fine.
    pub fn fine(&self) -> Self {
        Accuracy {
            tolerance: (self.tolerance * 1e-2).max(MIN_TOLERANCE),
            refine: 2,
        }
    }

    /// The tightest setting on a grid four times finer: the reference for accuracy tests.
    pub fn tightest() -> Self {
        Accuracy {
            tolerance: MIN_TOLERANCE,
            refine: 4,
        }
    }

    /// Sundman steps per quarter period at the coarsest level: 8th order, so the step count
    /// scales as `tolerance^(-1/8)`. 13 was chosen while DOP853 in Sundman time integrated every
    /// phase (it met the estimate's 1e-10 m at the sprinter with a margin of eight); it now
    /// starts the fallback for the phases the Nyström passes hand on.
    fn base_steps(&self) -> f64 {
        (13.0 * (1e-10 / self.tolerance).powf(0.125))
            .ceil()
            .max(2.0)
            * f64::from(self.refine)
    }
}

impl Accuracy {
    /// Time steps per quarter period of the first Nyström pass, as `base_steps`.
    fn nystrom_steps(&self) -> f64 {
        (NYSTROM_BASE * (1e-10 / self.tolerance).powf(0.125))
            .ceil()
            .max(2.0)
            * f64::from(self.refine)
    }
}

/// Nyström steps per quarter period at 1e-10 m. 8 meet the sprinter's budget, but most
/// phases of the Fig. 7 slice then miss their first grid; the 41x41 map takes the fewest
/// instructions with 10 (callgrind: 12 and 9 take 15% and 13% more, 8 a third more).
const NYSTROM_BASE: f64 = 10.0;
/// Nyström passes tried before Sundman time takes over.
const NYSTROM_PASSES: usize = 3;

impl Default for Accuracy {
    /// 1e-10 m on apex positions.
    fn default() -> Self {
        Accuracy {
            tolerance: 1e-10,
            refine: 1,
        }
    }
}

/// Refinements the error control may take, each by 1.25 to 2 times.
pub const MAX_LEVEL: u32 = 31;
/// The finest resolution, relative to the first.
const FINEST: f64 = 1024.0;
/// A phase longer than this many quarter periods of the leg's oscillation has no event.
const PHASE_QUARTERS: f64 = 50.0;
/// A leg shorter than this fraction of `l` has collapsed: the body has reached the foot.
pub(crate) const COLLAPSE: f64 = 1e-3;
/// The body reaching the ground with the leg compressed below this fraction of `l` is the leg
/// collapsing (the body reaches the foot, Fig. 9B), not the body falling beside a standing
/// leg. At G's retarded end Newton's trial steps meet the ground 8 to 9 cm from the foot.
const FOOT: f64 = 0.1;
/// An event rate below this fraction of its natural scale is a tangency: the event time's
/// derivative `-(dg/dp)/(dg/dt)` would exceed a million times its natural size.
pub(crate) const GRAZING: f64 = 1e-6;

/// The right-hand side of eq. (6) for one phase.
pub(crate) struct Dynamics<'a, L> {
    pub law: &'a L,
    pub params: &'a Params,
}

/// A phase's grid: equal steps of `h` in time (Nyström) or in Sundman's `s` (DOP853), at
/// most `limit` of them.
#[derive(Debug, Clone, Copy)]
enum Grid {
    Time { h: f64, limit: usize },
    Sundman { h: f64, limit: usize },
}

/// What a pass at one resolution found.
pub(super) enum Pass<D> {
    /// The event was reached within the error budget: state, duration, error estimate.
    Event(State<D>, D, f64),
    /// The error estimate exceeded the budget (the estimate so far): refine.
    Refine(f64),
    /// The dynamics stopped being finite: the law, or a step too coarse; refine a few times
    /// before blaming the law.
    NonFinite(Leave),
}

/// The stage sums `Σ E5_j k_j` and `Σ E3_j k_j` of a step's stance components.
struct Embedded {
    e5: [f64; 6],
    e3: [f64; 6],
}

/// Extra halvings tried after the dynamics first stop being finite.
pub(super) const NON_FINITE_RETRIES: u32 = 3;

impl<L: SpringLaw> Dynamics<'_, L> {
    /// Eq. (6) in time: velocity and acceleration.
    #[inline]
    pub fn rhs<D: DualNum<Primitive = f64> + Copy>(
        &self,
        s: &State<D>,
        spring: PhaseSpring<D>,
    ) -> State<D> {
        let r = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
        // A product with the reciprocal, not a quotient: num-dual divides that way, so the
        // real part of a dual evaluation is bit for bit the f64 evaluation.
        let c = spring.force(self.law, r, self.params.leg()) * (r * self.params.mass()).recip();
        [
            s[3],
            s[4],
            s[5],
            s[0] * c,
            s[1] * c,
            s[2] * c - self.params.gravity(),
        ]
    }

    /// Eq. (6) in Sundman's variable: `d/ds = (|r| / l) d/dt`, with `dt/ds` last.
    #[inline]
    fn rhs_s<D: DualNum<Primitive = f64> + Copy>(
        &self,
        y: &Extended<D>,
        spring: PhaseSpring<D>,
    ) -> Extended<D> {
        let leg = self.params.leg();
        let r = (y[0] * y[0] + y[1] * y[1] + y[2] * y[2]).sqrt();
        let w = r * leg.recip();
        // (|r| / l) f(r) r / (m |r|) = f(r) r / (m l): the Sundman factor cancels the 1/|r|.
        let c = spring.force(self.law, r, leg) * (self.params.mass() * leg).recip();
        [
            y[3] * w,
            y[4] * w,
            y[5] * w,
            y[0] * c,
            y[1] * c,
            y[2] * c - w * self.params.gravity(),
            w,
        ]
    }

    /// One step of the 8th-order solution, with the embedded estimates' stage sums (real
    /// parts; the stages themselves stay here, as copying them out costs more than this).
    #[inline]
    fn rk_step<D: DualNum<Primitive = f64> + Copy>(
        &self,
        y: &Extended<D>,
        h: f64,
        spring: PhaseSpring<D>,
    ) -> (Extended<D>, Embedded) {
        let mut k = [[D::zero(); 7]; STAGES];
        for i in 0..STAGES {
            let mut yi = *y;
            for &(j, a) in A[i] {
                let ha = h * a;
                for c in 0..7 {
                    yi[c] += k[j][c] * ha;
                }
            }
            k[i] = self.rhs_s(&yi, spring);
        }
        let mut out = *y;
        for &(j, b) in B {
            let hb = h * b;
            for c in 0..7 {
                out[c] += k[j][c] * hb;
            }
        }
        let sum = |w: &[(usize, f64)]| -> [f64; 6] {
            std::array::from_fn(|c| w.iter().map(|&(j, b)| b * k[j][c].re()).sum())
        };
        (
            out,
            Embedded {
                e5: sum(E5),
                e3: sum(E3),
            },
        )
    }

    /// The local error (m) of a step of length `h` from its stages (real parts): positions as
    /// they are, speeds times the time over which a speed error becomes an apex position
    /// error (`sqrt(l / g)` plus `|v| / g`, the ascent's lever on the in-line position), by
    /// Hairer's combination of the two embedded estimates.
    fn step_error<D: DualNum<Primitive = f64> + Copy>(
        &self,
        y: &Extended<D>,
        est: &Embedded,
        h: f64,
    ) -> f64 {
        let g = self.params.gravity();
        let speed = (y[3].re() * y[3].re() + y[4].re() * y[4].re() + y[5].re() * y[5].re()).sqrt();
        let lever = (self.params.leg() / g).sqrt() + speed / g;
        let (mut e5, mut e3) = (0.0, 0.0);
        for (c, (a, b)) in est.e5.iter().zip(&est.e3).enumerate() {
            let scale = if c < 3 { 1.0 } else { lever };
            let (a, b) = (a * scale, b * scale);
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

    /// A quarter period (s) of the leg's radial oscillation at the rest length, the phase's
    /// natural duration: the step size's scale.
    pub(super) fn quarter(&self, lambda: f64) -> f64 {
        let p = self.params;
        let leg = p.leg();
        let stiffness = -self
            .law
            .force(Dual64::new(leg, 1.0), Dual64::from(lambda), leg)
            .eps;
        let omega2 = (stiffness / p.mass()).max(p.gravity() / leg);
        // A law with no finite stiffness at the rest length falls back to gravity's scale.
        let omega2 = if omega2.is_finite() {
            omega2
        } else {
            p.gravity() / leg
        };
        std::f64::consts::FRAC_PI_2 / omega2.sqrt()
    }

    /// Integrate one stance phase from `y0` with modulation `lambda` to its event, in the
    /// caller's scalar, within an error budget (m). Returns the state at the event and the
    /// phase duration, both carrying exact derivatives, and the error estimate (m). `observe`
    /// sees the grid states of the accepted resolution (times from the phase start).
    pub fn phase<D: DualNum<Primitive = f64> + Copy>(
        &self,
        y0: &State<D>,
        spring: PhaseSpring<D>,
        goal: Goal<D>,
        budget: f64,
        acc: &Accuracy,
        observe: Option<PhaseObserver<'_, D>>,
    ) -> Result<(State<D>, D, f64), Leave> {
        let (y0r, spring_re, gr) = (y0.map(|v| v.re()), spring.re(), goal.re());
        let event = goal.event();
        // The search runs on real numbers, whose passes are the real parts of the caller's.
        // A dual caller tries the first grid in its own scalar (most phases meet their budget
        // there), and otherwise takes the grid the search accepts, once: its failed passes
        // cost real numbers only. An observer sees the accepted grid's states (records and
        // figures only, never on the hot path).
        let result = match observe {
            None if D::NDERIV == 0 => {
                let (_, (y, t, err)) = self.search(&y0r, spring_re, gr, budget, acc)?;
                Pass::Event(y.map(D::from), D::from(t), err)
            }
            None => match self.run(
                self.first(spring_re, acc),
                y0,
                spring,
                goal,
                budget,
                &mut |_, _| {},
            )? {
                Pass::Event(y, t, err) => Pass::Event(y, t, err),
                _ => {
                    let (grid, _) = self.search(&y0r, spring_re, gr, budget, acc)?;
                    self.run(grid, y0, spring, goal, budget, &mut |_, _| {})?
                }
            },
            Some(obs) => {
                let (grid, _) = self.search(&y0r, spring_re, gr, budget, acc)?;
                self.run(grid, y0, spring, goal, budget, obs)?
            }
        };
        match result {
            Pass::Event(y, t, err) => Ok((y, t, err)),
            // Unreachable while real parts decide alike; a pass that disagrees with its own
            // real parts is inaccurate, never a solution.
            _ => Err(Leave::Inaccurate {
                event,
                tolerance: budget,
                estimate: f64::INFINITY,
            }),
        }
    }

    /// The first grid the resolution rule tries.
    fn first(&self, spring: PhaseSpring<f64>, acc: &Accuracy) -> Grid {
        let n = acc.nystrom_steps();
        Grid::Time {
            h: self.quarter(spring.lambda) / n,
            limit: (PHASE_QUARTERS * n) as usize,
        }
    }

    /// One pass of `grid` in the caller's scalar.
    fn run<D: DualNum<Primitive = f64> + Copy>(
        &self,
        grid: Grid,
        y0: &State<D>,
        spring: PhaseSpring<D>,
        goal: Goal<D>,
        budget: f64,
        observe: &mut dyn FnMut(f64, &State<D>),
    ) -> Result<Pass<D>, Leave> {
        let leg = self.params.leg();
        match grid {
            Grid::Time { h, limit } => pass(
                &mut Nystrom::new(self),
                leg,
                y0,
                spring,
                goal,
                h,
                limit,
                budget,
                observe,
            ),
            Grid::Sundman { h, limit } => pass(
                &mut Sundman(self),
                leg,
                y0,
                spring,
                goal,
                h,
                limit,
                budget,
                observe,
            ),
        }
    }

    /// The resolution rule on real numbers: the first grid whose pass meets the budget, with
    /// that pass's event state, duration and estimate.
    #[allow(clippy::type_complexity)]
    fn search(
        &self,
        y0: &State<f64>,
        spring: PhaseSpring<f64>,
        goal: Goal<f64>,
        budget: f64,
        acc: &Accuracy,
    ) -> Result<(Grid, (State<f64>, f64, f64)), Leave> {
        let event = goal.event();
        let quarter = self.quarter(spring.lambda);
        // Equal steps in time first (`nystrom`): cheapest wherever the leg stays long.
        let mut n = acc.nystrom_steps();
        for _ in 0..NYSTROM_PASSES {
            let grid = Grid::Time {
                h: quarter / n,
                limit: (PHASE_QUARTERS * n) as usize,
            };
            match self.run(grid, y0, spring, goal, budget, &mut |_, _| {})? {
                Pass::Event(y, t, err) => return Ok((grid, (y, t, err))),
                Pass::Refine(err) => {
                    // The estimate scales as h^8, as in Sundman time below. A phase that
                    // needs more than twice the resolution is one whose leg gets short and
                    // fast: Sundman time follows it with far fewer steps.
                    let want = 1.1 * (err / budget).powf(0.125);
                    if want > 2.0 {
                        break;
                    }
                    let k = (want.ln() / 1.25f64.ln()).ceil().clamp(1.0, 3.0);
                    n *= 1.25f64.powi(k as i32);
                }
                // Whether the law or the step is to blame is Sundman's passes' to decide.
                Pass::NonFinite(_) => break,
            }
        }
        let base = acc.base_steps();
        let mut estimate = f64::INFINITY;
        let mut first_non_finite: Option<u32> = None;
        n = base;
        for level in 0..=MAX_LEVEL {
            if n > base * FINEST {
                break;
            }
            let grid = Grid::Sundman {
                h: quarter / n,
                limit: (PHASE_QUARTERS * n) as usize,
            };
            match self.run(grid, y0, spring, goal, budget, &mut |_, _| {})? {
                Pass::Event(y, t, err) => return Ok((grid, (y, t, err))),
                Pass::Refine(err) => {
                    estimate = err;
                    // The error scales as h^8: a phase that missed its budget narrowly needs
                    // a little more resolution, not twice as much. The grids are powers of
                    // 1.25 times the first, so the resolution is locally constant in the
                    // inputs and the derivative stays that of the map.
                    let want = 1.1 * (err / budget).powf(0.125);
                    let k = (want.ln() / 1.25f64.ln()).ceil().clamp(1.0, 3.0);
                    n *= 1.25f64.powi(k as i32);
                }
                Pass::NonFinite(leave) => {
                    let first = *first_non_finite.get_or_insert(level);
                    if level >= first + NON_FINITE_RETRIES {
                        return Err(leave);
                    }
                    n *= 2.0;
                }
            }
        }
        Err(Leave::Inaccurate {
            event,
            tolerance: budget,
            estimate,
        })
    }

    /// Root `sigma` in `[0, h]` of `g(step(y, sigma))` for a function `g` with
    /// `g(y) < 0 <= g(step(y, h))`: Newton on the one-step map (each iterate is one step of
    /// the scheme, so the root is that of the very map integrated), with the rate of `g`
    /// along the flow as slope, safeguarded by bisection.
    fn root(&self, y: &Extended<f64>, h: f64, spring: PhaseSpring<f64>, g: Root) -> f64 {
        let value = |s: &Extended<f64>| g.value(s, &self.rhs_s(s, spring));
        let (g0, d0) = value(y);
        let (g1, d1) = value(&self.rk_step(y, h, spring).0);
        one_step_root((g0, d0), (g1, d1), h, |s| {
            value(&self.rk_step(y, s, spring).0)
        })
    }
}

/// DOP853 in Sundman time as a [`Scheme`]: a grid point is the stance state with the time
/// since the phase start as a seventh component.
struct Sundman<'d, 'a, L>(&'d Dynamics<'a, L>);

impl<L: SpringLaw> Scheme for Sundman<'_, '_, L> {
    type Point<D: DualNum<Primitive = f64> + Copy> = Extended<D>;

    fn start<D: DualNum<Primitive = f64> + Copy>(
        &self,
        y0: &State<D>,
        _spring: PhaseSpring<D>,
    ) -> Extended<D> {
        [y0[0], y0[1], y0[2], y0[3], y0[4], y0[5], D::zero()]
    }

    fn re<D: DualNum<Primitive = f64> + Copy>(p: &Extended<D>) -> Extended<f64> {
        p.map(|v| v.re())
    }

    fn state<D: DualNum<Primitive = f64> + Copy>(p: &Extended<D>) -> State<D> {
        head(p)
    }

    fn finite(p: &Extended<f64>) -> bool {
        p.iter().all(|v| v.is_finite())
    }

    fn time(p: &Extended<f64>, _index: usize, _h: f64) -> f64 {
        p[6]
    }

    fn time_after(_t0: f64, end: &Extended<f64>, _h: f64) -> f64 {
        end[6]
    }

    #[inline]
    fn step<D: DualNum<Primitive = f64> + Copy>(
        &self,
        p: &Extended<D>,
        h: f64,
        spring: PhaseSpring<D>,
    ) -> (Extended<D>, f64) {
        let (next, k) = self.0.rk_step(p, h, spring);
        (next, self.0.step_error(p, &k, h))
    }

    fn last_step<D: DualNum<Primitive = f64> + Copy>(
        &mut self,
        p: &Extended<D>,
        pr: &Extended<f64>,
        _end: &Extended<f64>,
        _t0: f64,
        h: f64,
        spring: PhaseSpring<D>,
        goal: Goal<f64>,
        crossed: bool,
    ) -> Option<(Extended<D>, f64, f64)> {
        let d = self.0;
        let spring_re = spring.re();
        let sigma = if crossed {
            d.root(pr, h, spring_re, Root::Goal(goal))
        } else {
            // The leg's longest length within the step, where r·v = 0.
            let top = d.root(pr, h, spring_re, Root::Top);
            let (at_top, _) = d.rk_step(pr, top, spring_re);
            if !(goal.value(&at_top, at_top[6]) >= 0.0) {
                return None;
            }
            d.root(pr, top, spring_re, Root::Goal(goal))
        };
        let (last, e) = self.step(p, sigma, spring);
        Some((last, e, 0.0))
    }

    /// The event state from the state `y1` at the located root (its own time is the event
    /// time's start).
    fn finish<D: DualNum<Primitive = f64> + Copy>(
        &self,
        y1: &Extended<D>,
        _time: f64,
        spring: PhaseSpring<D>,
        goal: Goal<D>,
        err: f64,
        observe: &mut dyn FnMut(f64, &State<D>),
    ) -> Result<Pass<D>, Leave> {
        let d = self.0;
        let leg = d.params.leg();
        let event = goal.event();
        let y1r = y1.map(|v| v.re());
        let dy = d.rhs_s(&y1r, spring.re());
        let s1 = head(&y1r);
        let speed = (d.params.gravity() * leg).sqrt();
        let (rate, scale) = event_rate(&goal.re(), &s1, &d.rhs(&s1, spring.re()), speed);
        // The crossing must be upward and transversal: a rate that vanishes is a graze, and
        // only then (the event time's derivative would be unbounded).
        if !(rate > GRAZING * scale) {
            return Err(Leave::Grazing { event, rate });
        }
        // The rate in `s` is the rate in time times dt/ds.
        let ds = -goal.value(y1, y1[6]) * (rate * dy[6]).recip();
        let mut y = *y1;
        for c in 0..7 {
            y[c] += ds * dy[c];
        }
        let state = head(&y);
        observe(y[6].re(), &state);
        Ok(Pass::Event(state, y[6], err))
    }
}

/// Root `sigma` in `[0, h]` of `g(step(sigma))`, given `g` and its rate at both ends of the
/// step (`g0 < 0 <= g1`) and `at(sigma)`, the value and rate after a step of `sigma`: Newton
/// on the one-step map (each iterate is one step of the scheme, so the root is that of the
/// very map integrated) from the cubic Hermite estimate, safeguarded by bisection.
pub(super) fn one_step_root(
    (g0, d0): (f64, f64),
    (g1, d1): (f64, f64),
    h: f64,
    mut at: impl FnMut(f64) -> (f64, f64),
) -> f64 {
    if !(g0 < 0.0) {
        return 0.0;
    }
    if !(g1 >= 0.0) {
        return h;
    }
    let (mut lo, mut hi) = (0.0, h);
    let mut s = hermite_root(g0, g1, d0 * h, d1 * h) * h;
    for _ in 0..40 {
        let (gs, ds) = at(s);
        if gs < 0.0 {
            lo = s;
        } else {
            hi = s;
        }
        let newton = gs / ds;
        // Quadratic convergence: after a correction of 1e-4 h the root is known to about
        // 1e-8 h, and the event's Newton step leaves an error of its square. Test before
        // the safeguard: a converged iterate may sit on the bracket.
        if newton.abs() <= 1e-4 * h {
            return (s - newton).clamp(lo, hi);
        }
        s -= newton;
        if !(s > lo && s < hi) {
            s = 0.5 * (lo + hi);
        }
        if hi - lo <= 1e-14 * h {
            break;
        }
    }
    s
}

/// The model's exit at a grid state `s` (foot frame) reached at `time`, if any: the leg
/// collapsed, or the body reached the ground. Reaching the ground next to the foot is the leg
/// collapsing: the body reaches the foot (Fig. 9B), whichever of the two a step sees first.
pub(super) fn grid_exit(s: &[f64], time: f64, leg: f64) -> Option<Leave> {
    let length = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
    if !(length > COLLAPSE * leg) || (s[2] <= 0.0 && length <= FOOT * leg) {
        return Some(Leave::LegCollapse { length, time });
    }
    (s[2] <= 0.0).then_some(Leave::BodyReachesGround {
        z: s[2],
        length,
        time,
    })
}

/// A function whose root within a step is sought, with its rate along the flow in `s`.
#[derive(Clone, Copy)]
pub(super) enum Root {
    Goal(Goal<f64>),
    /// `-(r·v)`: the leg's longest length.
    Top,
}

impl Root {
    /// Value and rate at state `y` (`xh, yh, z, xd, yd, zd`, and in Sundman time `t`) whose
    /// derivative along the flow is `f`.
    pub(super) fn value(self, y: &[f64], f: &[f64]) -> (f64, f64) {
        // d(r·v)/ds = r'·v + r·v'; d(|r|² - l²)/2/ds = r·r'; d(t - time)/ds = dt/ds.
        let rv = y[0] * y[3] + y[1] * y[4] + y[2] * y[5];
        let drv = f[0] * y[3] + f[1] * y[4] + f[2] * y[5] + y[0] * f[3] + y[1] * f[4] + y[2] * f[5];
        match self {
            Root::Goal(Goal::Bottom) => (rv, drv),
            Root::Goal(g @ (Goal::Liftoff(_) | Goal::Length { .. })) => {
                (g.value(y, 0.0), y[0] * f[0] + y[1] * f[1] + y[2] * f[2])
            }
            Root::Goal(g @ Goal::Time { .. }) => (g.value(y, y[6]), f[6]),
            Root::Top => (-rv, -drv),
        }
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
    unit_root(p, g0 / (g0 - g1), 1e-14)
}

/// Root in `[0, 1]` of `q` (value and derivative), `q(0) < 0 <= q(1)`, by Newton from `start`
/// safeguarded by bisection: each of at most 60 iterations shrinks the bracket or converges
/// quadratically; stops at a Newton correction below `tol`.
pub(super) fn unit_root(q: impl Fn(f64) -> (f64, f64), start: f64, tol: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    let mut s = start;
    for _ in 0..60 {
        let (v, dv) = q(s);
        if v < 0.0 {
            lo = s;
        } else {
            hi = s;
        }
        let newton = v / dv;
        if newton.abs() < tol {
            return (s - newton).clamp(lo, hi);
        }
        s -= newton;
        if !(s > lo && s < hi) {
            s = 0.5 * (lo + hi);
        }
    }
    s
}

fn head<D: Copy>(y: &Extended<D>) -> State<D> {
    [y[0], y[1], y[2], y[3], y[4], y[5]]
}

/// Time derivative of the event function along the flow, with its natural scale for the
/// grazing test (`speed` is the model's natural speed `sqrt(g l)`: a liftoff whose radial
/// speed vanishes grazes even when the body is nearly at rest).
pub(super) fn event_rate(
    goal: &Goal<f64>,
    s: &State<f64>,
    ds: &State<f64>,
    speed: f64,
) -> (f64, f64) {
    let rv = s[0] * ds[0] + s[1] * ds[1] + s[2] * ds[2];
    let r = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
    let v2 = s[3] * s[3] + s[4] * s[4] + s[5] * s[5];
    match goal {
        Goal::Bottom => {
            let ra = s[0] * ds[3] + s[1] * ds[4] + s[2] * ds[5];
            let a = (ds[3] * ds[3] + ds[4] * ds[4] + ds[5] * ds[5]).sqrt();
            (v2 + ra, v2 + r * a)
        }
        // A time never grazes: it runs at unit rate.
        Goal::Time { .. } => (1.0, 1.0),
        _ => (rv, r * v2.sqrt().max(speed)),
    }
}
