//! One step of the SLIP, apex to apex (§2.1, §2.2): analytic descent to touchdown at
//! `z = l cos(theta)` with the foot of eqs. (2)–(3), stance (eq. 6) with `kc` until bottom and
//! `kd` after it until liftoff, analytic ascent to the next apex (`zd = 0`). This is the
//! one-step return map `r_1` of eq. (7). On uneven ground ([`step_on`], docs/terrain.md) the
//! step's ground has a height `h` and touchdown is `z - l cos(theta) = h`.
//!
//! Owns the sequencing of phases and the domain checks between them. Generic over the
//! scalar: the same code gives values (`f64`) and exact Jacobians (num-dual). It must not
//! compose steps (see `map`) nor know about problems.

use num_dual::DualNum;
use serde::Serialize;

use super::actuation::{Actuation, MAX_SWITCHES, REST_LENGTH_NAME, SWITCH_NAMES, Switch};
use super::error::{Event, Leave};
use super::params::{InvalidParameter, Params, finite, positive};
use super::spring::SpringLaw;
use super::stance::{Accuracy, COLLAPSE, Dynamics, GRAZING, Goal, PhaseSpring, State};
use super::state::{Apex, Chart, Controls};

/// The body at an event: time since the step's initial apex, inertial position and velocity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BodyState<D> {
    pub t: D,
    pub pos: [D; 3],
    pub vel: [D; 3],
}

impl<D: DualNum<Primitive = f64> + Copy> BodyState<D> {
    pub fn re(&self) -> BodyState<f64> {
        BodyState {
            t: self.t.re(),
            pos: self.pos.map(|v| v.re()),
            vel: self.vel.map(|v| v.re()),
        }
    }
}

/// Everything a step computes, in the caller's scalar.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step<D> {
    /// The apex this step ends at, `r_1(x, u)`.
    pub apex: Apex<D>,
    /// Foot position `(x^f, y^f)` (eqs. 2–3).
    pub foot: [D; 2],
    pub touchdown: BodyState<D>,
    pub bottom: BodyState<D>,
    /// The schedule's switches in order (`actuation`), `None` past the last.
    pub switches: [Option<BodyState<D>>; MAX_SWITCHES],
    pub liftoff: BodyState<D>,
    /// Time of the final apex since the initial one.
    pub apex_time: D,
    /// The integrator's estimate of the apex position error (m), within the tolerance.
    pub error: f64,
}

/// An observer of a step's stance grid states: the event that started the phase, the time
/// since it, the foot-frame state. Each phase begins with its state at time 0.
pub type StepObserver<'a, D> = &'a mut dyn FnMut(Event, f64, &State<D>);

/// A step as simulation and plots need it: events, foot, and stance samples, in `f64`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepRecord {
    pub initial: Apex<f64>,
    pub controls: Controls<f64>,
    pub apex: Apex<f64>,
    pub foot: [f64; 2],
    pub touchdown: BodyState<f64>,
    pub bottom: BodyState<f64>,
    /// The schedule's switches in order (`actuation`; none without a schedule).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub switches: Vec<BodyState<f64>>,
    pub liftoff: BodyState<f64>,
    pub apex_time: f64,
    /// Stance grid states of the integrator (compression then decompression), inertial.
    pub stance: Vec<BodyState<f64>>,
}

impl StepRecord {
    /// Body position and velocity at time `t` (since the initial apex) in flight: the
    /// analytic parabola of eq. (1) from the nearest flight endpoint. `None` during stance.
    pub fn flight_at(&self, t: f64, gravity: f64) -> Option<BodyState<f64>> {
        let from = if t <= self.touchdown.t {
            let a = &self.initial;
            BodyState {
                t: 0.0,
                pos: [a.x, a.y, a.z],
                vel: [a.xd, a.yd, 0.0],
            }
        } else if t >= self.liftoff.t {
            self.liftoff
        } else {
            return None;
        };
        let dt = t - from.t;
        Some(BodyState {
            t,
            pos: [
                from.pos[0] + from.vel[0] * dt,
                from.pos[1] + from.vel[1] * dt,
                from.pos[2] + from.vel[2] * dt - 0.5 * gravity * dt * dt,
            ],
            vel: [from.vel[0], from.vel[1], from.vel[2] - gravity * dt],
        })
    }

    /// Duration of the stance phase.
    pub fn contact_time(&self) -> f64 {
        self.liftoff.t - self.touchdown.t
    }

    /// Duration of flight: apex to touchdown plus liftoff to apex.
    pub fn flight_time(&self) -> f64 {
        self.apex_time - self.contact_time()
    }
}

fn check_inputs(
    x: &Apex<f64>,
    u: &Controls<f64>,
    act: &Actuation,
    extra: &[f64],
) -> Result<(), Leave> {
    finite("apex x", x.x)?;
    finite("apex xd", x.xd)?;
    finite("apex y", x.y)?;
    finite("apex yd", x.yd)?;
    positive("apex z", x.z)?;
    finite("theta", u.theta)?;
    finite("phi", u.phi)?;
    positive("kc", u.kc)?;
    positive("kd", u.kd)?;
    if extra.len() != act.extra() {
        return Err(InvalidParameter {
            name: "controls",
            value: (4 + extra.len()) as f64,
            expected: "four controls and one more per extra actuation control",
        }
        .into());
    }
    for (name, v) in act.names().into_iter().zip(extra) {
        if name == REST_LENGTH_NAME {
            finite(name, *v)?;
        } else {
            positive(name, *v)?;
        }
    }
    Ok(())
}

/// The one-step return map `r_1(x, u)` (eq. 7) with its event data. `observe` sees the stance
/// grid states as `(phase start event, time since that event, foot-frame state)`.
pub fn step<D, L>(
    params: &Params,
    law: &L,
    x: &Apex<D>,
    u: &Controls<D>,
    acc: &Accuracy,
    observe: Option<StepObserver<'_, D>>,
) -> Result<Step<D>, Leave>
where
    D: DualNum<Primitive = f64> + Copy,
    L: SpringLaw,
{
    let c = [u.theta, u.phi, u.kc, u.kd];
    step_in(
        params,
        law,
        Chart::Angles,
        &Actuation::default(),
        x,
        &c,
        acc,
        observe,
    )
}

/// `r_1` with the controls of a step given in `chart` (see [`Chart`]) followed by the
/// actuation's extra controls (see [`Actuation`]): `c` holds `4 + act.extra()` numbers.
#[allow(clippy::too_many_arguments)]
pub fn step_in<D, L>(
    params: &Params,
    law: &L,
    chart: Chart,
    act: &Actuation,
    x: &Apex<D>,
    c: &[D],
    acc: &Accuracy,
    mut observe: Option<StepObserver<'_, D>>,
) -> Result<Step<D>, Leave>
where
    D: DualNum<Primitive = f64> + Copy,
    L: SpringLaw,
{
    if c.len() < 4 {
        return Err(InvalidParameter {
            name: "controls",
            value: c.len() as f64,
            expected: "at least the chart's four controls",
        }
        .into());
    }
    let (base, extra) = (&c[..4], &c[4..]);
    let angles = chart.to_angles(&[c[0].re(), c[1].re(), c[2].re(), c[3].re()], params.leg());
    let extra_re: Vec<f64> = extra.iter().map(|v| v.re()).collect();
    check_inputs(&x.re(), &Controls::from_array(angles), act, &extra_re)?;
    let (l, g) = (params.leg(), params.gravity());
    let leg = chart.leg(base, l)?;
    let (kc, kd) = (c[2], c[3]);

    // Descent: touchdown when z = l cos(theta).
    let reach = leg.reach;
    let drop = x.z - reach;
    if !(reach.re() > 0.0 && drop.re() > 0.0) {
        return Err(Leave::TouchdownUnreachable {
            apex_height: x.z.re(),
            reach: reach.re(),
        });
    }
    let t_td = (drop * (2.0 / g)).sqrt();
    // The touchdown event z - l cos(theta) crosses at rate g t_td: zero when the apex itself
    // is the touchdown, where the touchdown time has no derivative.
    let rate = g * t_td.re();
    if !(rate > GRAZING * (g * l).sqrt()) {
        return Err(Leave::Grazing {
            event: Event::Touchdown,
            rate: -rate,
        });
    }
    // Foot frame at touchdown (eqs. 2–5): r = body - foot.
    let xh = -leg.fx;
    let yh = -leg.fy;
    let body_td = [x.x + x.xd * t_td, x.y + x.yd * t_td, reach];
    let foot = [body_td[0] - xh, body_td[1] - yh];
    let y_td: State<D> = [xh, yh, reach, x.xd, x.yd, -(t_td * g)];
    let radial = xh * x.xd + yh * x.yd + reach * y_td[5];
    if !(radial.re() < 0.0) {
        return Err(Leave::NotCompressing {
            radial: radial.re(),
        });
    }

    let dynamics = Dynamics { law, params };
    // Compression with kc until bottom, then decompression with kd (and the schedule's later
    // stiffnesses) until liftoff, compression and decompression each with half the step's
    // error budget. The estimate overstates the apex error at least five times wherever it
    // was measured (docs/theory.md, tests/accuracy.rs): that is the room for the growth of
    // the compression's error through decompression and the ascent.
    let budget = acc.tolerance * 0.5;
    let mut phase =
        |y0: &State<D>, spring: PhaseSpring<D>, goal: Goal<D>, start: Event, budget: f64| {
            match observe.as_deref_mut() {
                Some(obs) => dynamics.phase(
                    y0,
                    spring,
                    goal,
                    budget,
                    acc,
                    Some(&mut |t, s| obs(start, t, s)),
                ),
                None => dynamics.phase(y0, spring, goal, budget, acc, None),
            }
        };
    let (y_b, t_c, e_c) = phase(
        &y_td,
        PhaseSpring::plain(kc),
        Goal::Bottom,
        Event::Touchdown,
        budget,
    )?;
    let (decompression, t_d, e_d) = decompress(&mut phase, params, act, &y_b, kd, extra, budget)?;
    let y_lo = decompression.liftoff;
    let zd = y_lo[5];
    if !(zd.re() > 0.0) {
        return Err(Leave::NoApex {
            vertical_speed: zd.re(),
        });
    }

    // Ascent to the next apex, zd = 0.
    let t_up = zd / g;
    let inertial = |s: &State<D>, t: D| BodyState {
        t,
        pos: [s[0] + foot[0], s[1] + foot[1], s[2]],
        vel: [s[3], s[4], s[5]],
    };
    let t_b = t_td + t_c;
    let t_lo = t_b + t_d;
    let touchdown = inertial(&y_td, t_td);
    let bottom = inertial(&y_b, t_b);
    let liftoff = inertial(&y_lo, t_lo);
    let mut switches = [None; MAX_SWITCHES];
    for (out, (s, t)) in switches.iter_mut().zip(decompression.switches) {
        *out = Some(inertial(&s, t_b + t));
    }
    let apex = Apex {
        x: liftoff.pos[0] + y_lo[3] * t_up,
        xd: y_lo[3],
        y: liftoff.pos[1] + y_lo[4] * t_up,
        yd: y_lo[4],
        z: y_lo[2] + zd * zd * (0.5 / g),
    };
    Ok(Step {
        apex,
        foot,
        touchdown,
        bottom,
        switches,
        liftoff,
        apex_time: t_lo + t_up,
        error: e_c + e_d,
    })
}

/// `r_1` on a ground at height `ground` (m, in the caller's scalar, from the reference's flat
/// ground at 0): touchdown where `z - l cos(theta) = ground`. The SLIP is invariant under
/// vertical translations (uniform gravity, stance in the foot's frame), so the step is the
/// flat step ([`step_in`]) from the apex lowered by `ground`, raised by `ground` again: every
/// height it reports (apex, events) is absolute, and a derivative with respect to `ground`
/// is exact in a dual scalar. At `ground = 0` the values are [`step_in`]'s bit for bit
/// (`z - 0` and `z + 0` are `z` for every height the step accepts, all positive).
#[allow(clippy::too_many_arguments)]
pub fn step_on<D, L>(
    params: &Params,
    law: &L,
    chart: Chart,
    act: &Actuation,
    x: &Apex<D>,
    c: &[D],
    ground: D,
    acc: &Accuracy,
    observe: Option<StepObserver<'_, D>>,
) -> Result<Step<D>, Leave>
where
    D: DualNum<Primitive = f64> + Copy,
    L: SpringLaw,
{
    let lowered = Apex {
        z: x.z - ground,
        ..*x
    };
    let mut s = step_in(params, law, chart, act, &lowered, c, acc, observe)
        .map_err(|leave| on_ground(leave, ground.re(), x.z.re()))?;
    s.apex.z += ground;
    for event in [&mut s.touchdown, &mut s.bottom, &mut s.liftoff]
        .into_iter()
        .chain(s.switches.iter_mut().flatten())
    {
        event.pos[2] += ground;
    }
    Ok(s)
}

/// A flat step's exit told on a ground at `ground` from an apex `apex_height` high: where the
/// ground is not the reference's, an apex too low for touchdown is a ground out of the leg's
/// reach (or above the apex itself), said in absolute heights.
pub fn on_ground(leave: Leave, ground: f64, apex_height: f64) -> Leave {
    if ground == 0.0 {
        return leave;
    }
    match leave {
        Leave::TouchdownUnreachable { reach, .. } => Leave::GroundOutOfReach {
            ground,
            apex_height,
            reach,
        },
        Leave::InvalidParameter(InvalidParameter { name: "apex z", .. })
            if apex_height.is_finite() && ground.is_finite() =>
        {
            Leave::ApexBelowGround {
                ground,
                apex_height,
            }
        }
        other => other,
    }
}

/// The states a decompression reached: each schedule switch (foot frame, time since bottom)
/// and liftoff.
struct Decompression<D> {
    switches: Vec<(State<D>, D)>,
    liftoff: State<D>,
}

/// Decompression from the bottom state `y_b`: `kd` until the first switch, each switch's stiffness until the next, the last until
/// liftoff at the rest length, which a rest-length change `dl` moves to `l + dl` from bottom
/// on. Returns the states, the duration since bottom and the error estimate.
#[allow(clippy::too_many_arguments)]
fn decompress<D, F>(
    phase: &mut F,
    params: &Params,
    act: &Actuation,
    y_b: &State<D>,
    kd: D,
    extra: &[D],
    budget: f64,
) -> Result<(Decompression<D>, D, f64), Leave>
where
    D: DualNum<Primitive = f64> + Copy,
    F: FnMut(&State<D>, PhaseSpring<D>, Goal<D>, Event, f64) -> Result<(State<D>, D, f64), Leave>,
{
    let l = params.leg();
    let r_b = (y_b[0] * y_b[0] + y_b[1] * y_b[1] + y_b[2] * y_b[2]).sqrt();
    let shift = act.rest_length_index().map(|i| extra[i]);
    let rest = match shift {
        Some(dl) => {
            let rest = dl + l;
            let reason = if !(r_b.re() - dl.re() > COLLAPSE * l) {
                Some("the actuator would be longer than the leg at bottom")
            } else if !(rest.re() > r_b.re()) {
                Some("the new rest length is no longer than the leg at bottom")
            } else {
                None
            };
            if let Some(reason) = reason {
                return Err(Leave::RestLength {
                    dl: dl.re(),
                    bottom: r_b.re(),
                    rest: rest.re(),
                    reason,
                });
            }
            rest
        }
        None => D::from(l),
    };
    let n = act.switches().len();
    // Without a schedule the one decompression phase has the budget it always had; a
    // schedule shares it among its phases.
    let share = budget / (n + 1) as f64;
    let mut y = *y_b;
    let mut elapsed = D::zero();
    let mut err = 0.0;
    let mut start = Event::Bottom;
    let mut stiffness = kd;
    let mut previous = "kd";
    let mut switches = Vec::with_capacity(n);
    for (i, sw) in act.switches().iter().enumerate() {
        let name = SWITCH_NAMES[i];
        let r = (y[0] * y[0] + y[1] * y[1] + y[2] * y[2]).sqrt();
        let goal = match *sw {
            Switch::Extension { fraction } => {
                let length = r_b + (rest - r_b) * fraction;
                if !(length.re() > r.re()) {
                    return Err(Leave::SwitchOutOfOrder {
                        control: name,
                        previous,
                    });
                }
                Goal::Length { length, name }
            }
            Switch::After { time } => {
                let remaining = -elapsed + time;
                if !(remaining.re() > 0.0) {
                    return Err(Leave::SwitchOutOfOrder {
                        control: name,
                        previous,
                    });
                }
                Goal::Time {
                    time: remaining,
                    guard: rest.re(),
                    name,
                }
            }
        };
        let spring = PhaseSpring {
            lambda: stiffness,
            shift,
        };
        let (next, t, e) = phase(&y, spring, goal, start, share)?;
        elapsed += t;
        err += e;
        y = next;
        switches.push((y, elapsed));
        start = Event::Switch;
        stiffness = extra[i];
        previous = name;
    }
    let spring = PhaseSpring {
        lambda: stiffness,
        shift,
    };
    let (liftoff, t, e) = phase(&y, spring, Goal::Liftoff(rest), start, share)?;
    Ok((Decompression { switches, liftoff }, elapsed + t, err + e))
}

/// `r_1` on values, with the full record of the step (events, foot, stance samples).
pub fn record<L: SpringLaw>(
    params: &Params,
    law: &L,
    x: &Apex<f64>,
    u: &Controls<f64>,
    acc: &Accuracy,
) -> Result<StepRecord, Leave> {
    record_in(
        params,
        law,
        Chart::Angles,
        &Actuation::default(),
        x,
        &u.to_array(),
        acc,
    )
}

/// [`record`] with the controls in `chart`, followed by the actuation's extra controls.
pub fn record_in<L: SpringLaw>(
    params: &Params,
    law: &L,
    chart: Chart,
    act: &Actuation,
    x: &Apex<f64>,
    c: &[f64],
    acc: &Accuracy,
) -> Result<StepRecord, Leave> {
    record_on(params, law, chart, act, x, c, 0.0, acc)
}

/// [`record_in`] on a ground at height `ground` ([`step_on`]): every height absolute.
#[allow(clippy::too_many_arguments)]
pub fn record_on<L: SpringLaw>(
    params: &Params,
    law: &L,
    chart: Chart,
    act: &Actuation,
    x: &Apex<f64>,
    c: &[f64],
    ground: f64,
    acc: &Accuracy,
) -> Result<StepRecord, Leave> {
    let mut samples: Vec<(Event, f64, State<f64>)> = Vec::new();
    let s = step_on(
        params,
        law,
        chart,
        act,
        x,
        c,
        ground,
        acc,
        Some(&mut |e, t, y: &State<f64>| samples.push((e, t, *y))),
    )?;
    let switches: Vec<BodyState<f64>> = s.switches.iter().flatten().copied().collect();
    // Each phase begins with its state at time 0: the k-th schedule phase starts at the k-th
    // switch.
    let mut phase_switch = 0;
    let stance = samples
        .iter()
        .map(|&(e, t, y)| {
            let t0 = match e {
                Event::Touchdown => s.touchdown.t,
                Event::Bottom => s.bottom.t,
                _ => {
                    if t == 0.0 {
                        phase_switch += 1;
                    }
                    switches
                        .get(phase_switch.max(1) - 1)
                        .map_or(s.bottom.t, |b| b.t)
                }
            };
            BodyState {
                t: t0 + t,
                pos: [y[0] + s.foot[0], y[1] + s.foot[1], y[2] + ground],
                vel: [y[3], y[4], y[5]],
            }
        })
        .collect();
    let base = [c[0], c[1], c[2], c[3]];
    Ok(StepRecord {
        initial: *x,
        controls: Controls::from_array(chart.to_angles(&base, params.leg())),
        apex: s.apex,
        foot: s.foot,
        touchdown: s.touchdown,
        bottom: s.bottom,
        switches,
        liftoff: s.liftoff,
        apex_time: s.apex_time,
        stance,
    })
}
