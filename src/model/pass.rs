//! One pass of a stance phase at one resolution, written once for both integrators: equal
//! steps up to the event, the probe on real numbers near it, the checks after each step (the
//! dynamics still finite, the error budget, the model's exits, a leg that turns back), the last
//! step shortened to the event and the event's Newton step.
//!
//! Owns this skeleton and the [`Scheme`] trait it is generic over: what one step of a scheme
//! is, where a grid point's time comes from, how the event's root within the last step is
//! found and how the event state is finished. The two schemes are the Runge–Kutta–Nyström pair
//! in time (`nystrom`) and DOP853 in Sundman time (`stance`). It must not choose grids or
//! schemes (`stance::Dynamics::phase` does) nor hold any coefficient (`tableau`).
//!
//! Every decision is taken on real parts, so a dual evaluation follows the same discrete map as
//! the `f64` one: the skeleton only moves the schemes' own numbers around, and each scheme's
//! pass is the one it had before the skeleton was shared, bit for bit.

use num_dual::DualNum;

use super::error::Leave;
use super::stance::{Goal, Pass, PhaseObserver, PhaseSpring, State, grid_exit};

/// A scheme's view of one grid point, in any scalar.
pub(super) trait Scheme {
    /// What the scheme carries from one grid point to the next (a state, and whatever the next
    /// step reuses), in scalar `D`.
    type Point<D: DualNum<Primitive = f64> + Copy>: Copy;

    /// The phase's first grid point, from the touchdown (or phase start) state.
    fn start<D: DualNum<Primitive = f64> + Copy>(
        &self,
        y0: &State<D>,
        spring: PhaseSpring<D>,
    ) -> Self::Point<D>;

    /// The real part of a grid point.
    fn re<D: DualNum<Primitive = f64> + Copy>(p: &Self::Point<D>) -> Self::Point<f64>;

    /// The foot-frame state `(xh, yh, z, xd, yd, zd)` at a grid point.
    fn state<D: DualNum<Primitive = f64> + Copy>(p: &Self::Point<D>) -> State<D>;

    /// Whether everything the scheme carries at a grid point is finite.
    fn finite(p: &Self::Point<f64>) -> bool;

    /// The phase time (s) at grid point `index` of step `h`, which is `p`.
    fn time(p: &Self::Point<f64>, index: usize, h: f64) -> f64;

    /// The phase time (s) at `end`, one step of `h` after a grid point at `t0`.
    fn time_after(t0: f64, end: &Self::Point<f64>, h: f64) -> f64;

    /// One step of length `h` from `p`, and the step's local error estimate (m) (real parts).
    fn step<D: DualNum<Primitive = f64> + Copy>(
        &self,
        p: &Self::Point<D>,
        h: f64,
        spring: PhaseSpring<D>,
    ) -> (Self::Point<D>, f64);

    /// Where the step from `p` (real part `pr`, at `t0`) to `end` crosses the goal `goal`
    /// (`crossed`) or turns back from it: the last step, shortened to the event, in the
    /// caller's scalar, with its error estimate and the time the event's Newton step starts
    /// from; `None` where the leg turns back before the goal within the step.
    #[allow(clippy::too_many_arguments)]
    fn last_step<D: DualNum<Primitive = f64> + Copy>(
        &mut self,
        p: &Self::Point<D>,
        pr: &Self::Point<f64>,
        end: &Self::Point<f64>,
        t0: f64,
        h: f64,
        spring: PhaseSpring<D>,
        goal: Goal<f64>,
        crossed: bool,
    ) -> Option<(Self::Point<D>, f64, f64)>;

    /// The event state from the last step's end `last`: transversality, then one Newton step
    /// of the event equation in the caller's scalar (`stance`'s module doc). `time` is the one
    /// `last_step` gave.
    fn finish<D: DualNum<Primitive = f64> + Copy>(
        &self,
        last: &Self::Point<D>,
        time: f64,
        spring: PhaseSpring<D>,
        goal: Goal<D>,
        err: f64,
        observe: &mut dyn FnMut(f64, &State<D>),
    ) -> Result<Pass<D>, Leave>;

    /// The pass moves on from grid point `pr` (real part) to the next.
    fn advance(&mut self, _pr: &Self::Point<f64>) {}
}

/// One pass of a phase with `scheme` at step `h` with at most `limit` steps, its error estimate
/// summed against `budget` (m). `leg` is the model's rest length, for the exits.
#[allow(clippy::too_many_arguments)]
pub(super) fn pass<S: Scheme, D: DualNum<Primitive = f64> + Copy>(
    scheme: &mut S,
    leg: f64,
    y0: &State<D>,
    spring: PhaseSpring<D>,
    goal: Goal<D>,
    h: f64,
    limit: usize,
    budget: f64,
    observe: PhaseObserver<'_, D>,
) -> Result<Pass<D>, Leave> {
    let (spring_re, gr) = (spring.re(), goal.re());
    let event = goal.event();
    let mut p = scheme.start(y0, spring);
    let mut err = 0.0;
    let mut g_prev: Option<f64> = None;
    observe(0.0, y0);
    // A phase to a leg length may turn back (|r| has a maximum below it) within a step: the
    // event is then missed unless that maximum is looked at.
    let ends = |s: &State<f64>, t: f64| {
        let crossed = gr.value(s, t) >= 0.0;
        let turned = gr.length().is_some() && Goal::Bottom.value(s, t) < 0.0;
        (crossed, turned)
    };
    for index in 0..limit {
        let pr = S::re(&p);
        let t0 = S::time(&pr, index, h);
        let sr = S::state(&pr);
        let g = gr.value(&sr, t0);
        // Within a step of the event (at the rate of the last one), an evaluation with
        // derivatives takes the step on real numbers first: a step that reaches the event is
        // replaced by a shortened one, and its dual stages would be wasted. The real part of a
        // dual step is this very real step, so the numbers are the same either way. (Two steps
        // ahead probed twice as often for the same bits: 2% more instructions in a Jacobian,
        // 1% in the Fig. 7 map.)
        let near = D::NDERIV > 0 && g_prev.is_some_and(|gp| g + (g - gp) >= 0.0);
        g_prev = Some(g);
        let probe = near
            .then(|| scheme.step(&pr, h, spring_re))
            .filter(|(e, _)| {
                let (c, t) = ends(&S::state(e), S::time_after(t0, e, h));
                c || t
            });
        let (next, end, e) = match probe {
            Some((end, e)) => (None, end, e),
            None => {
                let (next, e) = scheme.step(&p, h, spring);
                (Some(next), S::re(&next), e)
            }
        };
        if !S::finite(&end) || !e.is_finite() {
            let length = (sr[0] * sr[0] + sr[1] * sr[1] + sr[2] * sr[2]).sqrt();
            return Ok(Pass::NonFinite(Leave::NonFinite {
                event,
                length,
                time: t0,
            }));
        }
        let (s1, t1) = (S::state(&end), S::time_after(t0, &end, h));
        let (crossed, turned) = ends(&s1, t1);
        // The last step shortened to the event, unless the leg turned back before it.
        if (crossed || turned)
            && let Some((last, e, time)) =
                scheme.last_step(&p, &pr, &end, t0, h, spring, gr, crossed)
        {
            let total = err + e;
            if !(total <= budget) {
                return Ok(Pass::Refine(total));
            }
            return scheme.finish(&last, time, spring, goal, total, observe);
        }
        err += e;
        // An exit is trusted only while the integration so far met its budget.
        if !(err <= budget) {
            return Ok(Pass::Refine(err));
        }
        if let Some(exit) = grid_exit(&s1, t1, leg).or_else(|| gr.guard(&s1, t1)) {
            return Err(exit);
        }
        // Without a crossing or a turn the step was taken in the caller's scalar.
        let Some(next) = next.filter(|_| !turned) else {
            return Err(gr.turned(t1));
        };
        scheme.advance(&pr);
        p = next;
        observe(t1, &S::state(&p));
    }
    Err(gr.ran_out(S::time(&S::re(&p), limit, h)))
}
