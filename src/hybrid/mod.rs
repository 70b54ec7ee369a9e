//! Declared hybrid models (docs/models.md): a model written in the language — states,
//! parameters, per-step controls, phases with their dynamics, events with guards and resets,
//! the section where a step ends and the margins that must stay positive — compiled by the
//! checker into a [`Model`] whose section map `r_1` this module evaluates over any scalar.
//!
//! Owns the compiled form ([`Model`] and its parts), the step between two sections
//! ([`Model::step`], in `integrate.rs`: the Runge–Kutta–Nyström pair for a phase of the form
//! `r'' = f(r)`, DOP853 otherwise, both under error control; events located on real numbers
//! and corrected by one Newton step in the caller's scalar) and its Jacobians
//! (`jacobian.rs`). It must not know about source text (that is `check`), nor about problems,
//! criteria or solvers. The built-in SLIP (`src/model/`) stays the paper's fast path; a
//! declared model uses the same [`Accuracy`] and exits with the same [`Leave`] vocabulary,
//! its own names carried in the declared variants.
//!
//! Every decision (step sizes, which event fires, where) is taken on real parts, so a dual
//! evaluation follows the same discrete path as the `f64` one and its real part is the `f64`
//! result bit for bit.

mod integrate;
mod jacobian;
mod tape;

pub use jacobian::{MAX_DIRECTIONS, SectionJacobian};
pub use tape::Tape;

use crate::expr::Expr;
use crate::model::{Accuracy, Leave};
use num_dual::DualNum;
use serde::Serialize;

/// What a variable of a declared model is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum VarKind {
    /// A position of second-order dynamics; its velocity is the next variable.
    Position,
    /// The velocity of the position before it (named after it with a `d`: `z` → `zd`).
    Velocity,
    /// A state of first-order dynamics (`der q = …`).
    State,
    /// A state constant within each phase, changed only by resets (a foot's position).
    Discrete,
    /// A per-step control, constant over a step.
    Control,
}

/// A variable: its name, kind and unit as written (SI; for reports).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Var {
    pub name: String,
    pub kind: VarKind,
    pub unit: String,
}

/// Which way a guard must cross zero for its event to fire.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// From positive to zero or below.
    Down,
    /// From negative to zero or above.
    Up,
    /// Either way.
    Either,
}

impl Direction {
    /// Whether a guard going from `before` to `after` over a step crosses in this direction.
    pub fn crossed(self, before: f64, after: f64) -> bool {
        match self {
            Direction::Down => before > 0.0 && after <= 0.0,
            Direction::Up => before < 0.0 && after >= 0.0,
            Direction::Either => (before > 0.0 && after <= 0.0) || (before < 0.0 && after >= 0.0),
        }
    }

    /// Whether a guard at `value` is already past the crossing (a reset that leaves it
    /// there would fire its event again at once).
    pub fn satisfied(self, value: f64) -> bool {
        match self {
            Direction::Down => value <= 0.0,
            Direction::Up => value >= 0.0,
            Direction::Either => value == 0.0,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Direction::Down => "down",
            Direction::Up => "up",
            Direction::Either => "either",
        }
    }
}

/// A phase: the rate of every continuous state, and the margins that hold in it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Phase {
    pub name: String,
    /// `d s_i / dt` for every continuous state `s_i` (a position's is its velocity).
    pub rates: Vec<Expr>,
    /// Indices into [`Model::margins`] checked in this phase (the model's own and the phase's).
    pub margins: Vec<usize>,
    /// The rates compiled ([`Model::compile`]).
    #[serde(skip)]
    pub rates_tape: Tape,
    /// The phase's margins compiled, in the order of `margins`.
    #[serde(skip)]
    pub margins_tape: Tape,
    /// The phase's dynamics as `r'' = f(r)` where they are of that form ([`Model::compile`]):
    /// then it is integrated by the Runge–Kutta–Nyström pair, else by DOP853.
    #[serde(skip)]
    pub nystrom: Option<Nystrom>,
}

/// A phase whose dynamics are `r'' = f(r)`: every continuous state a position or its
/// velocity, every position's rate its velocity, and no acceleration reading a velocity.
/// The Nyström pair then needs the accelerations alone at eight stages a step, against
/// DOP853's twelve stages of every rate (docs/models.md, "What a step is", **Integration**).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Nystrom {
    /// The positions' state indices.
    pub positions: Vec<usize>,
    /// Each position's velocity's state index, in the order of `positions`.
    pub velocities: Vec<usize>,
    /// The accelerations (the velocities' rates) compiled, in the order of `positions`.
    pub accel_tape: Tape,
    /// The accelerations read no state (a flight's `accel z = -gravity`): every step is then
    /// exact, whatever its length, so the phase's last step says nothing of the next phase's.
    pub constant: bool,
}

/// Where an event leads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(tag = "to", content = "phase", rename_all = "snake_case")]
pub enum Target {
    Phase(usize),
    /// The section: the step ends here.
    Section,
}

/// An event: it fires when its guard crosses zero in its direction during phase `from`;
/// its resets (assignments to states, all read before any is written) then apply.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Event {
    pub name: String,
    pub from: usize,
    pub guard: Expr,
    pub direction: Direction,
    pub to: Target,
    pub resets: Vec<(usize, Expr)>,
    /// The guard compiled ([`Model::compile`]).
    #[serde(skip)]
    pub guard_tape: Tape,
    /// The resets' right sides compiled, in the order of `resets`.
    #[serde(skip)]
    pub resets_tape: Tape,
}

/// A quantity that must stay positive, named for the boundary class it gives.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Margin {
    pub name: String,
    pub expr: Expr,
}

/// A declared hybrid model, compiled.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Model {
    pub name: String,
    /// Continuous states (positions each followed by its velocity, first-order states), then
    /// discrete states, then controls: the index space of [`crate::expr::Slot::Declared`].
    pub vars: Vec<Var>,
    pub n_cont: usize,
    pub n_disc: usize,
    pub n_ctrl: usize,
    pub phases: Vec<Phase>,
    /// Every event, the section's included (its target is [`Target::Section`]).
    pub events: Vec<Event>,
    pub margins: Vec<Margin>,
    /// The phase a step starts in.
    pub start: usize,
    /// The section's coordinates: indices of the states (continuous or discrete) that carry
    /// from one step to the next, in the order every Jacobian follows.
    pub coords: Vec<usize>,
    /// The declared value of every state (continuous, then discrete): the reference section
    /// state, whose non-coordinate entries every step starts from.
    pub reference: Vec<f64>,
    /// The controls' reference values.
    pub controls: Vec<f64>,
    /// The longest a phase may last before its events are declared never to fire (s).
    pub longest_phase: f64,
    /// Parameters with their SI values (folded into the expressions; kept for reports).
    pub params: Vec<(String, f64, String)>,
    /// Some equation reads `ground`, the height of the step's ground ([`Model::compile`]
    /// sets it): only then do the model's steps depend on the terrain.
    pub reads_ground: bool,
}

/// Why a step of a declared model ended where it did: each event in order, for reports and
/// trajectories.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EventRecord {
    pub event: String,
    /// Time since the step began (s).
    pub time: f64,
    /// Every state right after the event's resets.
    pub state: Vec<f64>,
}

/// The record of one step: the events it passed and its duration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepRecord {
    pub events: Vec<EventRecord>,
    pub duration: f64,
}

impl Model {
    /// Compile every expression to its tape (the checker does, once).
    pub fn compile(mut self) -> Model {
        let ns = self.n_cont + self.n_disc;
        let nc = self.n_ctrl;
        for ph in &mut self.phases {
            let rates: Vec<&Expr> = ph.rates.iter().collect();
            ph.rates_tape = Tape::new(&rates, ns, nc);
            let margins: Vec<&Expr> = ph.margins.iter().map(|&i| &self.margins[i].expr).collect();
            ph.margins_tape = Tape::new(&margins, ns, nc);
            ph.nystrom = nystrom_form(&self.vars[..self.n_cont], &ph.rates, ns, nc);
        }
        for e in &mut self.events {
            e.guard_tape = Tape::new(&[&e.guard], ns, nc);
            let resets: Vec<&Expr> = e.resets.iter().map(|(_, x)| x).collect();
            e.resets_tape = Tape::new(&resets, ns, nc);
        }
        self.reads_ground = self.equations_read_ground();
        self
    }

    /// The derivative directions a Jacobian pass carries: every section coordinate and
    /// control, and the ground height when the model reads it.
    pub fn directions(&self) -> usize {
        self.dim() + self.n_ctrl + usize::from(self.reads_ground)
    }

    /// Number of section coordinates.
    pub fn dim(&self) -> usize {
        self.coords.len()
    }

    /// Names of the section coordinates in Jacobian order.
    pub fn coord_names(&self) -> Vec<&str> {
        self.coords
            .iter()
            .map(|&i| self.vars[i].name.as_str())
            .collect()
    }

    /// Names of the controls in Jacobian order.
    pub fn control_names(&self) -> Vec<&str> {
        let first = self.n_cont + self.n_disc;
        self.vars[first..].iter().map(|v| v.name.as_str()).collect()
    }

    /// The controls' units, as declared (blank where dimensionless).
    pub fn control_units(&self) -> Vec<String> {
        let first = self.n_cont + self.n_disc;
        self.vars[first..].iter().map(|v| v.unit.clone()).collect()
    }

    /// The period of each control in its own unit, where it has one: a dimensionless control
    /// (an angle) that every expression of the model (rates, margins, guards, resets) reads
    /// only as the argument of `sin`, `cos` or `tan`, so that the control and the control
    /// plus `2 pi` are the same step. Two solutions of a law that differ by whole periods of such a
    /// control are one solution (the domain explorer's and `solve --all`'s identity); an
    /// angle read any other way (`theta * k`, a rate of it) has no period.
    pub fn control_periods(&self) -> Vec<Option<f64>> {
        let first = self.n_cont + self.n_disc;
        let exprs: Vec<&Expr> = self
            .phases
            .iter()
            .flat_map(|ph| ph.rates.iter())
            .chain(self.margins.iter().map(|m| &m.expr))
            .chain(
                self.events
                    .iter()
                    .flat_map(|e| std::iter::once(&e.guard).chain(e.resets.iter().map(|(_, x)| x))),
            )
            .collect();
        (0..self.n_ctrl)
            .map(|c| {
                let v = first + c;
                // Angles are stored dimensionless (`rad` is a pure number).
                let angle = self
                    .vars
                    .get(v)
                    .is_some_and(|var| matches!(var.unit.as_str(), "" | "1" | "rad"));
                let read = exprs.iter().any(|e| reads(e, v));
                (angle && read && exprs.iter().all(|e| only_in_trig(e, v)))
                    .then_some(std::f64::consts::TAU)
            })
            .collect()
    }

    /// The reference section coordinates.
    pub fn reference_coords(&self) -> Vec<f64> {
        self.coords.iter().map(|&i| self.reference[i]).collect()
    }

    /// `r_1`: the section coordinates one step after `coords` under `controls`, in any
    /// scalar, on the flat ground at height 0.
    pub fn step<D: DualNum<Primitive = f64> + Copy>(
        &self,
        coords: &[D],
        controls: &[D],
        accuracy: &Accuracy,
    ) -> Result<Vec<D>, Leave> {
        self.step_on(coords, controls, D::zero(), accuracy)
    }

    /// [`Model::step`] on a ground at height `ground` (m, from the reference's flat ground
    /// at 0): the value `ground` takes in the model's equations (docs/models.md, "The
    /// ground"). In the caller's scalar, so a dual height gives exact derivatives.
    pub fn step_on<D: DualNum<Primitive = f64> + Copy>(
        &self,
        coords: &[D],
        controls: &[D],
        ground: D,
        accuracy: &Accuracy,
    ) -> Result<Vec<D>, Leave> {
        self.step_recorded_on(coords, controls, ground, accuracy, &mut |_, _, _| {})
            .map(|(x, _)| x)
    }

    /// `r_1` with the step's record, calling `observe(phase, time, state)` at every accepted
    /// integration step (real parts; `phase` indexes [`Model::phases`], `time` is since the
    /// step's start, `state` every continuous and discrete state) for trajectories. A phase's
    /// first call is at its start, after the resets of the event that began it. On the flat
    /// ground at height 0.
    pub fn step_recorded<D: DualNum<Primitive = f64> + Copy>(
        &self,
        coords: &[D],
        controls: &[D],
        accuracy: &Accuracy,
        observe: &mut dyn FnMut(usize, f64, &[f64]),
    ) -> Result<(Vec<D>, StepRecord), Leave> {
        self.step_recorded_on(coords, controls, D::zero(), accuracy, observe)
    }

    /// [`Model::step_recorded`] on a ground at height `ground` ([`Model::step_on`]).
    pub fn step_recorded_on<D: DualNum<Primitive = f64> + Copy>(
        &self,
        coords: &[D],
        controls: &[D],
        ground: D,
        accuracy: &Accuracy,
        observe: &mut dyn FnMut(usize, f64, &[f64]),
    ) -> Result<(Vec<D>, StepRecord), Leave> {
        // A library caller may hand any slices: refuse the wrong lengths in words, never index
        // past them.
        if coords.len() != self.coords.len() || controls.len() != self.n_ctrl {
            return Err(Leave::from(crate::model::error::DeclaredExit::Dimensions {
                coords: coords.len(),
                controls: controls.len(),
                want_coords: self.coords.len(),
                want_controls: self.n_ctrl,
            }));
        }
        // Every tape reads the ground height as the input after the controls.
        let mut inputs = Vec::with_capacity(controls.len() + 1);
        inputs.extend_from_slice(controls);
        inputs.push(ground);
        integrate::step(self, coords, &inputs, accuracy, observe).map_err(Leave::from)
    }

    /// Whether any equation of the model (a rate, margin, guard or reset) reads `ground`, the
    /// height of the step's ground.
    fn equations_read_ground(&self) -> bool {
        let reads = |e: &Expr| {
            e.slots()
                .iter()
                .any(|s| matches!(s, crate::expr::Slot::Ground))
        };
        self.phases.iter().flat_map(|ph| ph.rates.iter()).any(reads)
            || self.margins.iter().any(|m| reads(&m.expr))
            || self
                .events
                .iter()
                .any(|e| reads(&e.guard) || e.resets.iter().any(|(_, x)| reads(x)))
    }
}

/// The Nyström form of a phase with `rates` over continuous variables `cont`, where it
/// has one ([`Nystrom`]).
fn nystrom_form(cont: &[Var], rates: &[Expr], states: usize, controls: usize) -> Option<Nystrom> {
    use crate::expr::Slot;
    if cont.is_empty() || rates.len() != cont.len() {
        return None;
    }
    let (mut positions, mut velocities) = (Vec::new(), Vec::new());
    let mut i = 0;
    while i < cont.len() {
        let paired = cont[i].kind == VarKind::Position
            && cont.get(i + 1).is_some_and(|v| v.kind == VarKind::Velocity);
        // A position's rate is its velocity, read as such and nothing else.
        let rate_is_velocity = matches!(
            &rates[i],
            Expr::Slot(Slot::Declared { index, .. }) if *index == i + 1
        );
        if !paired || !rate_is_velocity {
            return None;
        }
        positions.push(i);
        velocities.push(i + 1);
        i += 2;
    }
    let accels: Vec<&Expr> = velocities.iter().map(|&v| &rates[v]).collect();
    if accels
        .iter()
        .any(|e| velocities.iter().any(|&v| reads(e, v)))
    {
        return None;
    }
    let constant = accels.iter().all(|e| (0..states).all(|v| !reads(e, v)));
    Some(Nystrom {
        positions,
        velocities,
        accel_tape: Tape::new(&accels, states, controls),
        constant,
    })
}

/// `e` reads the model's variable `v`.
fn reads(e: &Expr, v: usize) -> bool {
    e.slots()
        .iter()
        .any(|s| matches!(s, crate::expr::Slot::Declared { index, .. } if *index == v))
}

/// Every reading of variable `v` in `e` is the whole argument of `sin`, `cos` or `tan`.
fn only_in_trig(e: &Expr, v: usize) -> bool {
    use crate::expr::{Func1, Slot};
    let is_v = |x: &Expr| matches!(x, Expr::Slot(Slot::Declared { index, .. }) if *index == v);
    match e {
        Expr::Const(_) => true,
        Expr::Slot(_) => !is_v(e),
        Expr::Unary(Func1::Sin | Func1::Cos | Func1::Tan, a) if is_v(a) => true,
        Expr::Unary(_, a) | Expr::Powi(a, _) | Expr::Powf(a, _) => only_in_trig(a, v),
        Expr::Binary(_, a, b) => only_in_trig(a, v) && only_in_trig(b, v),
    }
}
