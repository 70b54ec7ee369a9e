//! `problem NAME { ... }`: one deadbeat control problem, its fields checked in the order mod.rs
//! lists. This file checks the gait or maneuver, the horizon (1 to `MAX_HORIZON` steps, at most
//! `MAX_UNKNOWNS` unknowns), the chart, the problem's `let`s and the `solver` and `integrator`
//! settings itself, and hands each block to its file (`actuation.rs`, `free_hold.rs`, `fit.rs`,
//! `equations.rs`, `family.rs`); then it refuses repeated criteria or synergies and counts
//! condition 1.
//!
//! Owns the problem's field list, the order of its checks and the scope each part sees
//! (constants; the `let`s; the criteria; the synergies). It must not resolve expressions
//! (`resolve.rs`) or decide conditions 2 and 3 (`src/deadbeat/`), and it adds the problem to the
//! `Spec` only when none of its checks failed.

use super::resolve::{Controls, Place, Scope};
use super::units::Dim;
use super::{
    Chart, Checker, Condition1, IntegratorSettings, MAX_HORIZON, MAX_UNKNOWNS, Problem,
    SolverSettings, ValueRule, family,
};
use crate::diag::{Code, Diagnostic, Span};
use crate::expr::{Control, Slot};
use crate::syntax::ast::{Decl, ExprKind, Ident, Keyword, Stmt};

/// Fields of a problem, for "did you mean" (and editor completion).
pub const PROBLEM_FIELDS: [&str; 13] = [
    "gait",
    "horizon",
    "chart",
    "correct",
    "free",
    "hold",
    "synergies",
    "solver",
    "integrator",
    "let",
    "family",
    "fit",
    "actuation",
];

/// The settings of a problem's `solver { ... }` block: name, rule, dimension.
pub const SOLVER_SETTINGS: [(&str, ValueRule, Dim); 4] = [
    ("tolerance", ValueRule::Positive, Dim::NONE),
    ("max_iterations", ValueRule::Iterations, Dim::NONE),
    ("min_increment", ValueRule::Fraction, Dim::NONE),
    ("initial_increment", ValueRule::Fraction, Dim::NONE),
];

/// The settings of a problem's `integrator { ... }` block: the bound on each step's apex
/// position error.
pub const INTEGRATOR_SETTINGS: [(&str, ValueRule, Dim); 1] =
    [("tolerance", ValueRule::Tolerance, Dim::LENGTH)];

impl Checker<'_> {
    pub(super) fn problem(&mut self, d: &Decl) {
        self.no_header(d);
        if let Some(g) = self.declared_gait_of(d) {
            self.declared_problem(d, g);
            return;
        }
        let fields = self.fields(d);
        let get = |name: &str| fields.iter().find(|(n, _)| n.name == name).copied();
        for (n, _) in &fields {
            if !PROBLEM_FIELDS.contains(&n.name.as_str()) {
                self.unknown_field(n, "a problem", &PROBLEM_FIELDS);
            }
        }
        let errors_before = self.errors.len();

        // gait = GAIT | MANEUVER
        let mut gait_name = None;
        let mut maneuver = None;
        let gait_span = get("gait").map_or(d.name.span.clone(), |(_, s)| s.span().clone());
        match get("gait") {
            None => self.missing(d, "gait", "problem"),
            Some((n, s)) => {
                if let Some(e) = self.single(n, s) {
                    match &e.kind {
                        ExprKind::Name(g) => {
                            let id = Ident {
                                name: g.clone(),
                                span: e.span.clone(),
                            };
                            if self.resolve_item(&id, Keyword::Gait, Some(Keyword::Maneuver)) {
                                if let Some(m) = self.maneuvers.iter().find(|m| &m.name == g) {
                                    maneuver = Some(m.name.clone());
                                    gait_name = Some(m.gait.clone());
                                } else {
                                    gait_name = Some(g.clone());
                                }
                            }
                        }
                        _ => self.err(
                            Diagnostic::new(
                                Code::WrongSort,
                                e.span.clone(),
                                "`gait` must name a gait or a maneuver",
                            )
                            .label("not a name"),
                        ),
                    }
                }
            }
        }
        let gait = gait_name
            .as_ref()
            .and_then(|g| self.gaits.iter().find(|(x, _)| &x.name == g))
            .map(|(g, def)| (g.clone(), *def));
        // The gait (or maneuver) exists but failed its own checks: those errors say it all.
        let named = get("gait").and_then(|(n, s)| match s {
            Stmt::Field { values, .. } => match values.first().map(|v| &v.kind) {
                Some(ExprKind::Name(g)) => Some((n, g.clone())),
                _ => None,
            },
            _ => None,
        });
        if let Some((_, g)) = &named
            && gait.is_none()
            && self
                .decls
                .get(g)
                .is_some_and(|(k, _)| matches!(k, Keyword::Gait | Keyword::Maneuver))
        {
            return;
        }
        let model = gait
            .as_ref()
            .and_then(|(g, _)| self.models.iter().find(|(m, _)| m.name == g.model))
            .map(|(m, c)| (m.name.clone(), *c));
        let model_consts = model.as_ref().map(|(_, c)| *c);
        let globals = std::mem::take(&mut self.globals);
        let cscope = Scope {
            locals: &[],
            globals: &globals,
            model: model_consts,
            place: Place::Constant,
        };

        // horizon
        let horizon = self.horizon_field(d, get("horizon"), &cscope);

        // chart
        let chart = match get("chart") {
            None => Some(
                gait.as_ref()
                    .map_or(Chart::Angles, |(_, def)| def.default_chart),
            ),
            Some((n, s)) => self
                .single(n, s)
                .and_then(|e| self.option(e, "chart", &Chart::ALL)),
        };
        let chart_v = chart.unwrap_or(Chart::Angles);
        let chart_name = Chart::ALL
            .iter()
            .find(|(c, _)| *c == chart_v)
            .map_or("angles", |(_, n)| *n);
        // actuation { … }: controls beyond the chart's four (Appendix B)
        let (actuation, extra_controls) = self.actuation(get("actuation"), &cscope);
        let step_controls: Vec<Control> = chart_v
            .controls()
            .into_iter()
            .chain(extra_controls)
            .collect();

        // free / hold
        let free = self.free_controls(
            d,
            get("free"),
            get("hold"),
            &step_controls,
            chart_name,
            gait.as_ref().and_then(|(_, def)| def.default_free),
        );

        self.unknowns_limit(horizon, get("horizon"), free.len());
        let has_centre = gait.as_ref().is_some_and(|(_, def)| def.has_centre);
        // An invalid horizon was reported; do not add index errors measured against a guess.
        let horizon_v = horizon.unwrap_or(usize::MAX);
        let controls = Controls {
            horizon: horizon_v,
            chart: &step_controls,
            chart_name,
            free: &free,
        };

        // fit { a = … }: parameters visible to the lets, criteria and synergies below.
        let (params, mut locals) = self.fit_params(get("fit"), &cscope);
        // problem lets, in order
        for s in &d.body {
            if let Stmt::Let(l) = s
                && let Some(b) = self.binding(
                    l,
                    &locals,
                    &globals,
                    model_consts,
                    Place::ProblemLet {
                        has_centre,
                        controls,
                    },
                )
            {
                locals.push(b);
            }
        }

        // correct = PRESET | correct { criteria } (equations.rs)
        let criteria_scope = Scope {
            locals: &locals,
            globals: &globals,
            model: model_consts,
            place: Place::Criterion { has_centre },
        };
        let (preset, criteria) = self.correct(d, get("correct"), &criteria_scope);

        // synergies { lhs = rhs ... }, loops unrolled (equations.rs)
        let synergy_scope = Scope {
            locals: &locals,
            globals: &globals,
            model: model_consts,
            place: Place::Synergy(controls),
        };
        let synergies = self.synergies(get("synergies"), &synergy_scope, horizon);

        // family { ... }: candidate synergy sets for `slipc synergies` (family.rs)
        let unknown_slots: Vec<Slot> = (0..horizon.unwrap_or(0))
            .flat_map(|step| free.iter().map(move |&var| Slot::Control { var, step }))
            .collect();
        let family = get("family").and_then(|(n, s)| {
            let scope = Scope {
                locals: &locals,
                globals: &globals,
                model: model_consts,
                place: Place::Synergy(controls),
            };
            let cx = family::Context {
                unknowns: &unknown_slots,
                criteria: criteria.len(),
                fixed: synergies.len(),
                declared_units: &[],
            };
            self.family(n, s, &scope, &cx)
        });

        // solver { ... } and integrator { ... }
        let (solver, integrator) = self.solver_fields(get("solver"), get("integrator"), &cscope);
        self.globals = globals;

        self.repeated(
            &criteria,
            |c| (c.expr.to_string(), c.span.clone()),
            "criterion",
        );
        self.repeated(
            &synergies,
            |y| (y.residual.to_string(), y.span.clone()),
            "synergy",
        );
        if self.errors.len() > errors_before {
            return;
        }
        let (Some((gait, _)), Some((model, _)), Some(horizon), Some(chart)) =
            (gait, model, horizon, chart)
        else {
            return;
        };
        let held: Vec<Control> = step_controls
            .iter()
            .copied()
            .filter(|c| !free.contains(c))
            .collect();
        let unknowns = (0..horizon)
            .flat_map(|step| free.iter().map(move |&var| Slot::Control { var, step }))
            .collect();
        let condition_1 = Condition1::count(free.len(), horizon, criteria.len(), synergies.len());
        self.problems.push(Problem {
            name: d.name.name.clone(),
            span: d.name.span.clone(),
            gait: gait.name,
            gait_span,
            maneuver,
            model,
            horizon,
            chart,
            free,
            held,
            unknowns,
            preset,
            criteria,
            synergies,
            solver,
            integrator,
            condition_1,
            family,
            params,
            actuation,
        });
    }

    /// `horizon = N`: from 1 to `MAX_HORIZON` steps.
    pub(super) fn horizon_field(
        &mut self,
        d: &Decl,
        field: Option<(&Ident, &Stmt)>,
        cscope: &Scope,
    ) -> Option<usize> {
        match field {
            None => {
                self.missing(d, "horizon", "problem");
                None
            }
            Some((n, s)) => self
                .single(n, s)
                .and_then(|e| self.constant(e, "horizon", Dim::NONE, ValueRule::Count, cscope))
                .and_then(|v| {
                    if (1.0..=MAX_HORIZON as f64).contains(&v) {
                        // Whole and within 1..=MAX_HORIZON (checked): the cast is exact.
                        Some(v as usize)
                    } else {
                        self.err(
                            Diagnostic::new(
                                Code::NotInteger,
                                s.span().clone(),
                                format!(
                                    "`horizon` must be from 1 to {MAX_HORIZON} steps, found {v}"
                                ),
                            )
                            .label("out of range"),
                        );
                        None
                    }
                }),
        }
    }

    /// At most `MAX_UNKNOWNS` unknowns: `horizon` steps of `free` controls each.
    pub(super) fn unknowns_limit(
        &mut self,
        horizon: Option<usize>,
        field: Option<(&Ident, &Stmt)>,
        free: usize,
    ) {
        if let (Some(h), Some((n, s))) = (horizon, field)
            && h.saturating_mul(free) > MAX_UNKNOWNS
        {
            self.err(
                Diagnostic::new(
                    Code::TooLarge,
                    s.span().clone(),
                    format!(
                        "{h} steps of {free} free control{} make {} unknowns: at most {MAX_UNKNOWNS} are allowed",
                        if free == 1 { "" } else { "s" },
                        h * free
                    ),
                )
                .label("too many unknowns")
                .hint(format!(
                    "`{}` may have at most {} steps with these free controls; hold some controls or shorten the horizon",
                    n.name,
                    MAX_UNKNOWNS / free.max(1)
                )),
            );
        }
    }

    /// `solver { … }` and `integrator { … }`: each setting a constant checked by its rule.
    pub(super) fn solver_fields(
        &mut self,
        solver_field: Option<(&Ident, &Stmt)>,
        integrator_field: Option<(&Ident, &Stmt)>,
        cscope: &Scope,
    ) -> (SolverSettings, IntegratorSettings) {
        let mut solver = SolverSettings::default();
        if let Some((n, s)) = solver_field {
            for (k, v) in self.settings(n, s, &SOLVER_SETTINGS, cscope) {
                match k {
                    "tolerance" => solver.tolerance = v,
                    // Whole, from 1 to MAX_ITERATIONS (checked): the cast is exact.
                    "max_iterations" => solver.max_iterations = v as usize,
                    "min_increment" => solver.min_increment = v,
                    _ => solver.initial_increment = v,
                }
            }
        }
        let mut integrator = IntegratorSettings::default();
        if let Some((n, s)) = integrator_field {
            for (_, v) in self.settings(n, s, &INTEGRATOR_SETTINGS, cscope) {
                integrator.tolerance = v;
            }
        }
        (solver, integrator)
    }

    /// A repeated criterion or synergy adds an equation but no information: the Jacobian
    /// would be singular by construction.
    pub(super) fn repeated<T>(
        &mut self,
        items: &[T],
        key: impl Fn(&T) -> (String, Span),
        what: &str,
    ) {
        let keys: Vec<(String, Span)> = items.iter().map(key).collect();
        for (i, (k, span)) in keys.iter().enumerate() {
            if let Some((_, first)) = keys[..i].iter().find(|(j, _)| j == k) {
                let hint = format!("the same {what} is at {}", self.where_(first));
                self.err(
                    Diagnostic::new(
                        Code::Duplicate,
                        span.clone(),
                        format!("this {what} repeats an earlier one"),
                    )
                    .label("repeated")
                    .hint(hint),
                );
            }
        }
    }
}
