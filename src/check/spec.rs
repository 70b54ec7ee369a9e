//! The resolved spec: what the checker hands to lowering (issue 4). Every number is in SI
//! units (angles in radians), every name is resolved, every expression is IR over slots.
//!
//! Owns these types and the tables that define gait kinds, maneuver kinds and criterion
//! presets, so that adding one is a single local change here. Where a concept belongs to a
//! later stage the checker builds that stage's type directly and only re-exports it here: the
//! control chart (`model::Chart`), the gait's defining values (`gait::GaitParams`), the spring
//! law (`expr::Spring`), the size limits (`model::map::MAX_HORIZON`, `solve::MAX_UNKNOWNS`).
//! It must not parse or report diagnostics (that is `check`), nor fit gaits or integrate (that
//! is the model and lowering).

use super::units::Dim;
use crate::diag::Span;
pub use crate::expr::Spring;
use crate::expr::{ApexVar, Control, Expr, Slot};
pub use crate::gait::GaitParams;
pub use crate::model::Chart;
use crate::model::Params;
use serde::Serialize;

/// A checked spec: its declarations by kind, each in source order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Spec {
    pub models: Vec<Model>,
    pub gaits: Vec<Gait>,
    pub maneuvers: Vec<Maneuver>,
    pub problems: Vec<Problem>,
    /// Declared hybrid models (docs/models.md).
    pub hybrids: Vec<crate::hybrid::Model>,
    /// Periodic gaits of declared models (`gait NAME = periodic MODEL { … }`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub declared_gaits: Vec<DeclaredGait>,
    /// Deadbeat problems on declared models' gaits.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub declared_problems: Vec<DeclaredProblem>,
}

impl Spec {
    pub fn model(&self, name: &str) -> Option<&Model> {
        self.models.iter().find(|m| m.name == name)
    }
    pub fn gait(&self, name: &str) -> Option<&Gait> {
        self.gaits.iter().find(|g| g.name == name)
    }
    pub fn maneuver(&self, name: &str) -> Option<&Maneuver> {
        self.maneuvers.iter().find(|m| m.name == name)
    }
    pub fn problem(&self, name: &str) -> Option<&Problem> {
        self.problems.iter().find(|p| p.name == name)
    }
    pub fn hybrid(&self, name: &str) -> Option<&crate::hybrid::Model> {
        self.hybrids.iter().find(|m| m.name == name)
    }
    pub fn declared_gait(&self, name: &str) -> Option<&DeclaredGait> {
        self.declared_gaits.iter().find(|g| g.name == name)
    }
    pub fn declared_problem(&self, name: &str) -> Option<&DeclaredProblem> {
        self.declared_problems.iter().find(|p| p.name == name)
    }
    /// The names of every problem, built-in or on a declared model, in the spec's order of
    /// checking (built-in first).
    pub fn problem_names(&self) -> Vec<&str> {
        self.problems
            .iter()
            .map(|p| p.name.as_str())
            .chain(self.declared_problems.iter().map(|p| p.name.as_str()))
            .collect()
    }
}

pub use crate::gait::declared::{DeclaredGait, GaitUnknown};

/// A deadbeat problem on a declared model's gait (docs/models.md): criteria of the final
/// section's coordinates (over [`crate::expr::Slot::Declared`] and
/// [`crate::expr::Slot::DeclaredReference`]), synergies of the declared controls (over
/// [`crate::expr::Slot::DeclaredControl`] and [`crate::expr::Slot::DeclaredReference`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeclaredProblem {
    pub name: String,
    #[serde(skip)]
    pub span: Span,
    pub gait: String,
    #[serde(skip)]
    pub gait_span: Span,
    pub model: String,
    pub horizon: usize,
    /// Positions (in the model's controls) of the free controls, in the model's order.
    pub free: Vec<usize>,
    pub criteria: Vec<Criterion>,
    pub synergies: Vec<Synergy>,
    /// Candidate synergy sets over the declared controls for `slipc synergies`.
    pub family: Option<super::family::Family>,
    /// The parameters of the `fit { … }` block, in order ([`Slot::Param`] indexes them).
    pub params: Vec<FitParam>,
    pub solver: SolverSettings,
    pub integrator: IntegratorSettings,
    pub condition_1: Condition1,
}

/// `model NAME { mass, leg, gravity, spring }`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Model {
    pub name: String,
    pub params: Params,
    pub spring: Spring,
}

/// `gait NAME = KIND MODEL { fields }`: a reference gait, still to be fitted by the gait
/// stage. All numbers SI, angles in radians.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Gait {
    pub name: String,
    /// The gait's name in its declaration, for failures found when it is solved.
    #[serde(skip)]
    pub span: Span,
    pub model: String,
    pub kind: GaitKind,
    pub params: GaitParams,
}

/// The kinds of reference gait (paper §3.4, §3.6, Figs. 2, 4, 5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GaitKind {
    Fit,
    Neutral,
    Vertical,
    InPlace,
    Circle,
    BackAndForth,
    Alternating,
}

/// How a field's value must look (beyond its dimension).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ValueRule {
    Positive,
    /// A physical magnitude of a model or gait, in SI: from [`MIN_PHYSICAL`] to
    /// [`MAX_PHYSICAL`] (beyond, the model's arithmetic overflows or underflows).
    Physical,
    Finite,
    /// Finite, strictly between -pi/2 and pi/2 (a touchdown angle from the vertical).
    TouchdownAngle,
    /// Finite, `MIN_TURN` <= |value| < pi (a turning angle per step).
    TurnAngle,
    /// A whole number >= 0.
    Index,
    /// A whole number >= 1.
    Count,
    /// A whole number from 1 to [`MAX_ITERATIONS`] (Newton iterations per point).
    Iterations,
    /// 0 < value <= 1 (a fraction of the continuation segment).
    Fraction,
    /// An integrator tolerance within what the integrator can keep.
    Tolerance,
}

/// One field a declaration kind takes.
#[derive(Debug, Clone, Copy)]
pub struct FieldDef {
    pub name: &'static str,
    pub dim: Dim,
    pub rule: ValueRule,
    pub required: bool,
}

const fn field(name: &'static str, dim: Dim, rule: ValueRule) -> FieldDef {
    FieldDef {
        name,
        dim,
        rule,
        required: true,
    }
}

const fn optional(name: &'static str, dim: Dim, rule: ValueRule) -> FieldDef {
    FieldDef {
        name,
        dim,
        rule,
        required: false,
    }
}

/// Field values by name, as the checker collected them (SI); `get` of a required field is
/// always `Some` when a builder runs.
pub struct Values<'a>(pub &'a [(&'static str, f64)]);

impl Values<'_> {
    pub fn get(&self, name: &str) -> Option<f64> {
        self.0.iter().find(|(n, _)| *n == name).map(|(_, v)| *v)
    }

    /// A required field (the checker ran the table's `required` check first; NaN otherwise).
    fn req(&self, name: &str) -> f64 {
        self.get(name).unwrap_or(f64::NAN)
    }
}

/// One row of the gait table: how a `gait NAME = KEYWORD MODEL { ... }` reads.
pub struct GaitKindDef {
    pub kind: GaitKind,
    pub keyword: &'static str,
    pub fields: &'static [FieldDef],
    /// If set, exactly this many of the (optional) fields must be given.
    pub exactly: Option<usize>,
    /// The controls a problem on this gait leaves free unless it says otherwise.
    pub default_free: Option<&'static [Control]>,
    /// Whether criteria may use `centre_x`, `centre_y` and `radius` (circle gaits and their
    /// degenerate form, back-and-forth hopping).
    pub has_centre: bool,
    /// The chart a problem on this gait uses unless it says otherwise: the foot chart where
    /// the reference touchdown is vertical (theta* = 0, where the angle chart is singular).
    pub default_chart: Chart,
    pub build: fn(&Values) -> GaitParams,
}

use ValueRule::*;

impl std::fmt::Display for GaitKind {
    /// The keyword a spec writes (`kind = in_place`).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let k = GAIT_KINDS
            .iter()
            .find(|d| d.kind == *self)
            .map(|d| d.keyword);
        f.write_str(k.unwrap_or("unknown"))
    }
}

/// The gait kinds. Adding one: a `GaitKind` variant, a `GaitParams` variant, and a row here.
pub static GAIT_KINDS: &[GaitKindDef] = &[
    GaitKindDef {
        kind: GaitKind::Fit,
        keyword: "fit",
        fields: &[
            field("contact_time", Dim::TIME, Physical),
            field("flight_time", Dim::TIME, Physical),
            field("contact_speed", Dim::SPEED, Physical),
        ],
        exactly: None,
        default_free: None,
        has_centre: false,
        default_chart: Chart::Angles,
        build: |v| GaitParams::Fit {
            contact_time: v.req("contact_time"),
            flight_time: v.req("flight_time"),
            contact_speed: v.req("contact_speed"),
        },
    },
    GaitKindDef {
        kind: GaitKind::Neutral,
        keyword: "neutral",
        fields: &[
            optional("theta", Dim::NONE, TouchdownAngle),
            optional("k", Dim::STIFFNESS, Positive),
            optional("apex_height", Dim::LENGTH, Positive),
            optional("speed", Dim::SPEED, Positive),
        ],
        exactly: Some(3),
        default_free: None,
        has_centre: false,
        default_chart: Chart::Angles,
        build: |v| GaitParams::Neutral {
            theta: v.get("theta"),
            k: v.get("k"),
            apex_height: v.get("apex_height"),
            speed: v.get("speed"),
        },
    },
    GaitKindDef {
        kind: GaitKind::Vertical,
        keyword: "vertical",
        fields: &[
            field("apex_height", Dim::LENGTH, Physical),
            field("k", Dim::STIFFNESS, Physical),
        ],
        exactly: None,
        default_free: Some(&[Control::Kc, Control::Kd]),
        has_centre: false,
        default_chart: Chart::Angles,
        build: |v| GaitParams::Vertical {
            apex_height: v.req("apex_height"),
            k: v.req("k"),
        },
    },
    GaitKindDef {
        kind: GaitKind::InPlace,
        keyword: "in_place",
        fields: &[
            field("apex_height", Dim::LENGTH, Physical),
            field("k", Dim::STIFFNESS, Physical),
        ],
        exactly: None,
        default_free: None,
        has_centre: false,
        default_chart: Chart::Foot,
        build: |v| GaitParams::InPlace {
            apex_height: v.req("apex_height"),
            k: v.req("k"),
        },
    },
    GaitKindDef {
        kind: GaitKind::Circle,
        keyword: "circle",
        fields: &[
            field("speed", Dim::SPEED, Physical),
            field("apex_height", Dim::LENGTH, Physical),
            field("turn", Dim::NONE, TurnAngle),
            field("k", Dim::STIFFNESS, Physical),
        ],
        exactly: None,
        default_free: None,
        has_centre: true,
        default_chart: Chart::Angles,
        build: |v| GaitParams::Circle {
            speed: v.req("speed"),
            apex_height: v.req("apex_height"),
            turn: v.req("turn"),
            k: v.req("k"),
        },
    },
    GaitKindDef {
        kind: GaitKind::BackAndForth,
        keyword: "back_and_forth",
        fields: &[
            field("speed", Dim::SPEED, Physical),
            field("apex_height", Dim::LENGTH, Physical),
            field("k", Dim::STIFFNESS, Physical),
        ],
        exactly: None,
        default_free: None,
        has_centre: true,
        default_chart: Chart::Angles,
        build: |v| GaitParams::BackAndForth {
            speed: v.req("speed"),
            apex_height: v.req("apex_height"),
            k: v.req("k"),
        },
    },
    GaitKindDef {
        kind: GaitKind::Alternating,
        keyword: "alternating",
        fields: &[
            field("speed", Dim::SPEED, Physical),
            field("apex_height", Dim::LENGTH, Physical),
            field("sway", Dim::LENGTH, Physical),
            field("k", Dim::STIFFNESS, Physical),
        ],
        exactly: None,
        default_free: None,
        has_centre: false,
        default_chart: Chart::Angles,
        build: |v| GaitParams::Alternating {
            speed: v.req("speed"),
            apex_height: v.req("apex_height"),
            sway: v.req("sway"),
            k: v.req("k"),
        },
    },
];

/// `maneuver NAME = KIND GAIT { fields }`: step-dependent targets on a reference gait
/// (§3.6, eqs. 24–25).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Maneuver {
    pub name: String,
    pub gait: String,
    pub kind: ManeuverKind,
    pub params: ManeuverParams,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ManeuverKind {
    LaneChange,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ManeuverParams {
    /// Lane change: the lateral target `y*` of every apex from step `from_step` on (counting
    /// the problem's initial apex as step 0) is shifted by `shift` (m), positive to the left.
    LaneChange { shift: f64, from_step: usize },
}

/// One row of the maneuver table.
pub struct ManeuverKindDef {
    pub kind: ManeuverKind,
    pub keyword: &'static str,
    pub fields: &'static [FieldDef],
    pub build: fn(&Values) -> ManeuverParams,
}

/// The maneuver kinds. Adding one: a `ManeuverKind` variant, a `ManeuverParams` variant, a row.
pub static MANEUVER_KINDS: &[ManeuverKindDef] = &[ManeuverKindDef {
    kind: ManeuverKind::LaneChange,
    keyword: "lane_change",
    fields: &[
        field("shift", Dim::LENGTH, Finite),
        field("from_step", Dim::NONE, Index),
    ],
    build: |v| ManeuverParams::LaneChange {
        shift: v.req("shift"),
        // An Index field is a whole number >= 0 (checked), so the cast is exact.
        from_step: v.req("from_step") as usize,
    },
}];

/// A named set of correction criteria (§3.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CriteriaPreset {
    Trajectory,
    Path,
    Compass,
}

/// The criterion presets: name and the final-apex components they constrain. Adding one: a
/// `CriteriaPreset` variant and a row.
pub static CRITERIA_PRESETS: &[(CriteriaPreset, &str, &[ApexVar])] = &[
    (
        CriteriaPreset::Trajectory,
        "trajectory",
        &[ApexVar::X, ApexVar::Xd, ApexVar::Y, ApexVar::Yd, ApexVar::Z],
    ),
    (
        CriteriaPreset::Path,
        "path",
        &[ApexVar::Xd, ApexVar::Y, ApexVar::Yd, ApexVar::Z],
    ),
    (
        CriteriaPreset::Compass,
        "compass",
        &[ApexVar::Xd, ApexVar::Yd, ApexVar::Z],
    ),
];

/// One correction criterion: a function `h_i` of the final apex; its target is its value at
/// the reference final apex `x*_{j+N}` (computed by lowering).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Criterion {
    /// The label written in the spec, the component name for presets, or the expression.
    pub name: String,
    /// Over [`Slot::Apex`], [`Slot::Reference`] and [`Slot::Gait`] only.
    pub expr: Expr,
    /// Where it is written (the `correct = preset` field for presets), for diagnostics
    /// found later, e.g. which criteria a rank-deficient Jacobian blames.
    #[serde(skip)]
    pub span: Span,
}

/// One synergy `lhs = rhs`, kept as the residual `lhs - rhs` (zero when it holds).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Synergy {
    /// The equation as written (formatted), for reports.
    pub text: String,
    /// Over [`Slot::Control`] (free controls, steps < horizon) and [`Slot::Reference`] only.
    pub residual: Expr,
    /// Where the equation is written (a chain `a = b = c` gives each link its own span).
    #[serde(skip)]
    pub span: Span,
    /// The two sides as written (the residual is `lhs - rhs`), for the check that the
    /// synergy holds at the reference and for the form suggested when it does not.
    #[serde(skip)]
    pub lhs: Expr,
    #[serde(skip)]
    pub rhs: Expr,
}

/// Newton and continuation settings (§2.5); defaults when the spec says nothing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SolverSettings {
    /// Newton stops when the residual's max-norm is below this.
    pub tolerance: f64,
    /// Newton iterations per continuation point.
    pub max_iterations: usize,
    /// Smallest continuation increment (fraction of the segment) before giving up.
    pub min_increment: f64,
    /// First continuation increment (fraction of the segment). The paper's §2.5 takes the
    /// whole segment (1); the solver's branch-jump guard rejects a first step that lands on a
    /// branch not connected to the reference.
    pub initial_increment: f64,
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            tolerance: 1e-10,
            max_iterations: 25,
            min_increment: 1e-6,
            initial_increment: 1.0,
        }
    }
}

/// Integrator settings; defaults when the spec says nothing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IntegratorSettings {
    /// Bound on each step's apex position error (m).
    pub tolerance: f64,
}

impl Default for IntegratorSettings {
    fn default() -> Self {
        IntegratorSettings {
            tolerance: crate::model::Accuracy::default().tolerance,
        }
    }
}

/// The implicit function theorem's condition 1 (§2.3) as counted from the spec: unknowns
/// ≥ criteria and synergies = unknowns − criteria. Not a spec error: `slipc check` reports it
/// as a failed condition (exit 1).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Condition1 {
    pub unknowns: usize,
    pub criteria: usize,
    pub synergies: usize,
    pub holds: bool,
    pub message: String,
}

impl Condition1 {
    pub fn count(free_per_step: usize, horizon: usize, criteria: usize, synergies: usize) -> Self {
        let unknowns = free_per_step * horizon;
        let needed = unknowns.checked_sub(criteria);
        let holds = needed == Some(synergies);
        let counts = format!(
            "{} ({} x {}), {}, {}",
            plural(unknowns, "unknown"),
            plural(free_per_step, "free control"),
            plural(horizon, "step"),
            plural(criteria, "criterion"),
            plural(synergies, "synergy"),
        );
        let message = match needed {
            _ if holds => format!("condition 1 holds: {counts}"),
            None => format!(
                "condition 1 fails: {counts}; fewer unknowns than criteria (a longer horizon or \
                 fewer criteria is needed)"
            ),
            Some(n) => format!(
                "condition 1 fails: {counts}; unknowns - criteria = {n}, so {} {} needed",
                plural(n, "synergy"),
                if n == 1 { "is" } else { "are" }
            ),
        };
        Condition1 {
            unknowns,
            criteria,
            synergies,
            holds,
            message,
        }
    }
}

impl Problem {
    /// Position of a control slot among the unknowns (`None` for a held control, a step
    /// beyond the horizon, or a slot that is not a control).
    pub fn unknown_index(&self, slot: Slot) -> Option<usize> {
        match slot {
            Slot::Control { var, step } if step < self.horizon => {
                let k = self.free.iter().position(|c| *c == var)?;
                Some(step * self.free.len() + k)
            }
            _ => None,
        }
    }
}

fn plural(n: usize, word: &str) -> String {
    match (n, word) {
        (1, w) => format!("1 {w}"),
        (n, "criterion") => format!("{n} criteria"),
        (n, "synergy") => format!("{n} synergies"),
        (n, w) => format!("{n} {w}s"),
    }
}

/// The limits of a problem's size live with the concepts they bound: the longest horizon with
/// the return map `r_N` (`model::map`), the most unknowns with the solver's rank decision
/// (`solve`).
pub use crate::model::map::MAX_HORIZON;
pub use crate::solve::MAX_UNKNOWNS;
/// The range of a model's or gait's physical magnitudes (mass, leg, gravity, times, speeds,
/// heights, stiffnesses, sway) in SI units.
pub const MIN_PHYSICAL: f64 = 1e-6;
pub const MAX_PHYSICAL: f64 = 1e9;

/// The most Newton iterations per continuation point a problem may ask for.
pub const MAX_ITERATIONS: usize = 1000;

/// `problem NAME { ... }`: one deadbeat control problem, ready for lowering.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Problem {
    pub name: String,
    /// The problem's name in the source, for diagnostics about the whole problem (e.g. a
    /// failed condition rendered with `slipc::diag`).
    #[serde(skip)]
    pub span: Span,
    /// The reference gait (the maneuver's gait when the problem names a maneuver).
    pub gait: String,
    /// Where `gait = NAME` is written, for failures of the gait found by later stages.
    #[serde(skip)]
    pub gait_span: Span,
    pub maneuver: Option<String>,
    pub model: String,
    /// Number of steps N.
    pub horizon: usize,
    pub chart: Chart,
    /// Free controls per step, in chart order; the others are held at their reference values.
    pub free: Vec<Control>,
    pub held: Vec<Control>,
    /// The unknowns in order: step-major, free controls in chart order within a step.
    pub unknowns: Vec<Slot>,
    /// The preset the criteria came from, if any.
    pub preset: Option<CriteriaPreset>,
    pub criteria: Vec<Criterion>,
    pub synergies: Vec<Synergy>,
    pub solver: SolverSettings,
    pub integrator: IntegratorSettings,
    pub condition_1: Condition1,
    /// Candidate synergy sets for `slipc synergies` (`family { … }`); other commands use the
    /// problem's own `synergies` and ignore it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub family: Option<super::family::Family>,
    /// The parameters of the `fit { … }` block, in order ([`Slot::Param`] indexes them).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub params: Vec<FitParam>,
    /// Leg actuation beyond the chart's four controls (`actuation { … }`, Appendix B); its
    /// controls follow the chart's in every step.
    #[serde(skip_serializing_if = "crate::model::Actuation::is_none")]
    pub actuation: crate::model::Actuation,
}

/// A parameter of a problem's synergies or criteria, to be fitted to observations (SI).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitParam {
    pub name: String,
    /// The declared start of the fit.
    pub start: f64,
    pub lower: Option<f64>,
    pub upper: Option<f64>,
    pub dim: crate::check::units::Dim,
    #[serde(skip)]
    pub span: Span,
}
