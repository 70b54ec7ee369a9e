//! Gaits and deadbeat problems on a declared hybrid model (docs/models.md):
//! `gait NAME = periodic MODEL { free = …; periodic = …; NAME = VALUE … }` and a `problem`
//! whose `gait` is one of them.
//!
//! Owns what these items may say: a periodic gait's unknowns (section coordinates or
//! controls), its periodicity equations (coordinates that repeat) and the start values written
//! over the model's declared ones; a problem's horizon, free controls (the model's, by name),
//! criteria of the final section's coordinates and synergies of the controls (`name[j]`,
//! `name*`), with units checked as everywhere, and condition 1 counted. It must not solve the
//! gait (`src/gait/declared.rs`) or decide conditions 2 and 3 (`src/deadbeat/declared.rs`).

use super::resolve::{Binding, DeclaredControls, DeclaredUse, Place, Scope};
use super::units::Dim;
use super::{Checker, Condition1, DeclaredGait, DeclaredProblem, GaitUnknown, ValueRule};
use crate::diag::{Code, Diagnostic, Span, did_you_mean};
use crate::expr::{Expr, ParamName, Slot};

/// A checked declared model's names as its equations saw them, for the problems on it.
#[derive(Debug, Clone)]
pub(super) struct HybridScope {
    pub model: String,
    pub params: Vec<Binding>,
    /// One per variable, in the variable table's order.
    pub vars: Vec<Binding>,
}
use crate::hybrid::{Model, VarKind};
use crate::syntax::ast::{Decl, ExprKind, Ident, Stmt};

/// The gait kind of a declared model.
pub const DECLARED_GAIT_KIND: &str = "periodic";

/// Fields of a periodic gait besides the values of the model's variables.
pub const DECLARED_GAIT_FIELDS: [&str; 2] = ["free", "periodic"];

/// Fields of a problem on a declared model.
pub const DECLARED_PROBLEM_FIELDS: [&str; 9] = [
    "gait",
    "horizon",
    "free",
    "correct",
    "synergies",
    "family",
    "fit",
    "solver",
    "integrator",
];

impl Checker<'_> {
    /// `gait NAME = periodic MODEL { … }` on the declared model `model`.
    pub(super) fn declared_gait(&mut self, d: &Decl, kind: &Ident, model: &Model) {
        if kind.name != DECLARED_GAIT_KIND {
            self.err(
                Diagnostic::new(
                    Code::UnknownKind,
                    kind.span.clone(),
                    format!(
                        "a gait of the declared model `{}` is `{DECLARED_GAIT_KIND}`, not `{}`",
                        model.name, kind.name
                    ),
                )
                .label("not a kind for a declared model")
                .hint(format!(
                    "write `gait {} = {DECLARED_GAIT_KIND} {} {{ free = …; periodic = … }}` (docs/models.md)",
                    d.name.name, model.name
                )),
            );
            return;
        }
        let Some(dims) = self.dims_of(&model.name) else {
            return;
        };
        let errors_before = self.errors.len();
        let coords = model.coord_names();
        let controls = model.control_names();
        let states = model.n_cont + model.n_disc;
        let mut state = model.reference.clone();
        let mut control_values = model.controls.clone();
        let mut free = Vec::new();
        let mut periodic = Vec::new();
        let fields = self.fields(d);
        let globals = std::mem::take(&mut self.globals);
        let scope = Scope {
            locals: &[],
            globals: &globals,
            model: None,
            place: Place::Constant,
        };
        let mut periodic_given = false;
        let mut periodic_bad = false;
        for (n, s) in &fields {
            match n.name.as_str() {
                "free" => {
                    for (name, span) in self.name_list(n, s) {
                        self.record_var(model, &name, &span);
                        if let Some(i) = coords.iter().position(|c| *c == name) {
                            push_new(&mut free, GaitUnknown::Coordinate(i));
                        } else if let Some(i) = controls.iter().position(|c| *c == name) {
                            push_new(&mut free, GaitUnknown::Control(i));
                        } else {
                            self.not_in_model(
                                &name,
                                span,
                                model,
                                "a section coordinate or a control",
                                coords.iter().chain(controls.iter()).copied(),
                            );
                        }
                    }
                }
                "periodic" => {
                    periodic_given = true;
                    for (name, span) in self.name_list(n, s) {
                        self.record_var(model, &name, &span);
                        match coords.iter().position(|c| *c == name) {
                            Some(i) => push_new(&mut periodic, i),
                            None => {
                                // The count below would only repeat this error.
                                periodic_bad = true;
                                self.not_in_model(
                                    &name,
                                    span,
                                    model,
                                    "a section coordinate",
                                    coords.iter().copied(),
                                )
                            }
                        }
                    }
                }
                other => {
                    let Some(v) = model.vars.iter().position(|v| v.name == other) else {
                        let mut known: Vec<&str> = DECLARED_GAIT_FIELDS.to_vec();
                        known.extend(model.vars.iter().map(|v| v.name.as_str()));
                        self.unknown_field(n, "a periodic gait", &known);
                        continue;
                    };
                    self.record_var(model, &n.name, &n.span);
                    let Some(e) = self.single(n, s) else { continue };
                    if let Some(value) = self.constant(e, other, dims[v], ValueRule::Finite, &scope)
                    {
                        if v < states {
                            state[v] = value;
                        } else {
                            control_values[v - states] = value;
                        }
                    }
                }
            }
        }
        self.globals = globals;
        if !periodic_given {
            self.missing(d, "periodic", "a periodic gait");
        }
        if periodic_given && !periodic_bad && free.len() > periodic.len() {
            self.err(
                Diagnostic::new(
                    Code::MissingField,
                    d.name.span.clone(),
                    format!(
                        "gait `{}` varies {} value{} but asks only {} coordinate{} to repeat: its periodic state is not determined",
                        d.name.name,
                        free.len(),
                        if free.len() == 1 { "" } else { "s" },
                        periodic.len(),
                        if periodic.len() == 1 { "" } else { "s" }
                    ),
                )
                .label("underdetermined")
                .hint("list at least as many coordinates in `periodic` as values in `free`"),
            );
        }
        if self.errors.len() > errors_before {
            return;
        }
        self.declared_gaits.push(DeclaredGait {
            name: d.name.name.clone(),
            span: d.name.span.clone(),
            model: model.name.clone(),
            state,
            controls: control_values,
            free,
            periodic,
        });
    }

    /// The declared gait a problem's `gait = NAME` names, if it names one.
    pub(super) fn declared_gait_of(&self, d: &Decl) -> Option<DeclaredGait> {
        d.body.iter().find_map(|s| match s {
            Stmt::Field { name, values, .. } if name.name == "gait" => {
                match values.first().map(|v| &v.kind) {
                    Some(ExprKind::Name(g)) => {
                        self.declared_gaits.iter().find(|x| &x.name == g).cloned()
                    }
                    _ => None,
                }
            }
            _ => None,
        })
    }

    /// A `problem` whose gait is the declared gait `gait`.
    pub(super) fn declared_problem(&mut self, d: &Decl, gait: DeclaredGait) {
        let Some(model) = self.hybrids.iter().find(|m| m.name == gait.model).cloned() else {
            return;
        };
        let Some(dims) = self.dims_of(&model.name) else {
            return;
        };
        let fields = self.fields(d);
        let get = |name: &str| fields.iter().find(|(n, _)| n.name == name).copied();
        for (n, _) in &fields {
            if !DECLARED_PROBLEM_FIELDS.contains(&n.name.as_str()) {
                self.unknown_field(n, "a problem on a declared model", &DECLARED_PROBLEM_FIELDS);
            }
        }
        let errors_before = self.errors.len();
        let gait_span = get("gait").map_or(d.name.span.clone(), |(_, s)| s.span().clone());
        let globals = std::mem::take(&mut self.globals);
        let cscope = Scope {
            locals: &[],
            globals: &globals,
            model: None,
            place: Place::Constant,
        };

        let horizon = self.horizon_field(d, get("horizon"), &cscope);
        // fit { … }: parameters of the synergies and criteria (check/fit.rs), visible to both
        // and to the lets, as on the built-in SLIP.
        let (fit_params, fit_bindings) = self.fit_params(get("fit"), &cscope);

        // free = NAME, …: the model's controls (every one when not given), in its order.
        let controls = model.control_names();
        let states = model.n_cont + model.n_disc;
        let mut free: Vec<usize> = match get("free") {
            None => (0..controls.len()).collect(),
            Some((n, s)) => {
                let mut out = Vec::new();
                for (name, span) in self.name_list(n, s) {
                    self.record_var(&model, &name, &span);
                    match controls.iter().position(|c| *c == name) {
                        Some(i) if out.contains(&i) => self.err(
                            Diagnostic::new(
                                Code::Duplicate,
                                span,
                                format!("`{name}` is listed twice"),
                            )
                            .label("repeated"),
                        ),
                        Some(i) => out.push(i),
                        None => self.not_in_model(
                            &name,
                            span,
                            &model,
                            "a control",
                            controls.iter().copied(),
                        ),
                    }
                }
                out
            }
        };
        free.sort_unstable();
        self.unknowns_limit(horizon, get("horizon"), free.len());
        let control_dims: Vec<(String, Dim)> = controls
            .iter()
            .enumerate()
            .map(|(i, c)| (c.to_string(), dims[states + i]))
            .collect();
        let vars = self.var_bindings(&model);
        let defined: Vec<Span> = (0..controls.len())
            .map(|i| vars.get(states + i).map_or(0..0, |b| b.at.clone()))
            .collect();
        let place = |using| DeclaredControls {
            using,
            controls: control_dims.clone(),
            defined: defined.clone(),
            free: free.clone(),
            // An invalid horizon was reported; do not add index errors measured against a guess.
            horizon: horizon.unwrap_or(usize::MAX),
            model: model.name.clone(),
        };
        // The model's parameters, and for criteria its section coordinates.
        let mut params = self.param_bindings(&model);
        params.extend(fit_bindings);
        let mut coordinates = params.clone();
        coordinates.extend(model.coords.iter().filter_map(|&v| vars.get(v).cloned()));
        // The problem's lets, in order: each may read the section coordinates, the controls
        // by step and the reference values, and is checked where it is used (a let of the
        // final section in a synergy is refused there).
        let let_place = place(DeclaredUse::Let);
        let mut lets: Vec<super::resolve::Binding> = Vec::new();
        for s in &d.body {
            let Stmt::Let(l) = s else { continue };
            if let Some(c) = controls.iter().find(|c| **c == l.name.name) {
                self.err(
                    Diagnostic::new(
                        Code::Duplicate,
                        l.name.span.clone(),
                        format!(
                            "`let {c}` would hide control `{c}` of model `{}`",
                            model.name
                        ),
                    )
                    .label("a control's name")
                    .hint("choose another name"),
                );
                continue;
            }
            let mut visible = coordinates.clone();
            visible.extend(lets.iter().cloned());
            if let Some(b) = self.binding(l, &visible, &globals, None, Place::Declared(&let_place))
            {
                lets.push(b);
            }
        }
        coordinates.extend(lets.iter().cloned());
        params.extend(lets);
        let criterion_place = place(DeclaredUse::Criterion);
        let criteria_scope = Scope {
            locals: &coordinates,
            globals: &globals,
            model: None,
            place: Place::Declared(&criterion_place),
        };
        let criteria = match get("correct") {
            Some((n, s @ Stmt::Field { .. })) => {
                let word = self.single(n, s).and_then(|e| match &e.kind {
                    ExprKind::Name(w) => Some((w.clone(), e.span.clone())),
                    _ => None,
                });
                match word {
                    Some((w, span)) if w == "trajectory" => model
                        .coords
                        .iter()
                        .filter_map(|&v| {
                            let name = ParamName::new(&model.vars[v].name)?;
                            Some(super::Criterion {
                                name: model.vars[v].name.clone(),
                                expr: Expr::Slot(Slot::Declared { index: v, name }),
                                span: span.clone(),
                            })
                        })
                        .collect(),
                    other => {
                        let span = other.map_or_else(|| s.span().clone(), |(_, sp)| sp);
                        self.err(
                            Diagnostic::new(
                                Code::InvalidOption,
                                span,
                                format!(
                                    "a problem on the declared model `{}` corrects `trajectory` (every section coordinate) or a block of criteria",
                                    model.name
                                ),
                            )
                            .label("not a criteria preset of a declared model")
                            .hint(format!(
                                "write `correct {{ {} }}` with expressions of the final section's coordinates",
                                model.coord_names().join("; ")
                            )),
                        );
                        Vec::new()
                    }
                }
            }
            other => self.correct(d, other, &criteria_scope).1,
        };
        let synergy_place = place(DeclaredUse::Synergy);
        let synergy_scope = Scope {
            locals: &params,
            globals: &globals,
            model: None,
            place: Place::Declared(&synergy_place),
        };
        let synergies = self.synergies(get("synergies"), &synergy_scope, horizon);

        // family { ... }: candidate synergy sets over the declared controls (family.rs), the
        // unknowns in the lowering's order (step-major, the free controls in the model's).
        let names = &controls;
        let unknown_slots: Vec<Slot> = (0..horizon.unwrap_or(0))
            .flat_map(|step| {
                free.iter().filter_map(move |&index| {
                    Some(Slot::DeclaredControl {
                        index,
                        step,
                        name: ParamName::new(names.get(index)?)?,
                    })
                })
            })
            .collect();
        let units: Vec<String> = (0..controls.len())
            .map(|i| model.vars[states + i].unit.clone())
            .collect();
        let family = get("family").and_then(|(n, s)| {
            let cx = super::family::Context {
                unknowns: &unknown_slots,
                criteria: criteria.len(),
                fixed: synergies.len(),
                declared_units: &units,
            };
            self.family(n, s, &synergy_scope, &cx)
        });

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
        let Some(horizon) = horizon else { return };
        let condition_1 = Condition1::count(free.len(), horizon, criteria.len(), synergies.len());
        self.declared_problems.push(DeclaredProblem {
            name: d.name.name.clone(),
            span: d.name.span.clone(),
            gait: gait.name,
            gait_span,
            model: model.name.clone(),
            horizon,
            free,
            criteria,
            synergies,
            family,
            params: fit_params,
            solver,
            integrator,
            condition_1,
        });
    }

    /// The dimensions of a declared model's variables, in its variable table's order.
    fn dims_of(&self, model: &str) -> Option<Vec<Dim>> {
        let s = self.hybrid_scopes.iter().find(|s| s.model == model)?;
        Some(s.vars.iter().map(|b| b.dim.unwrap_or(Dim::NONE)).collect())
    }

    /// The model's parameters as the constants its equations saw.
    fn param_bindings(&self, model: &Model) -> Vec<Binding> {
        self.hybrid_scopes
            .iter()
            .find(|s| s.model == model.name)
            .map(|s| s.params.clone())
            .unwrap_or_default()
    }

    /// The model's variables as its equations saw them (by the variable table's index).
    fn var_bindings(&self, model: &Model) -> Vec<Binding> {
        self.hybrid_scopes
            .iter()
            .find(|s| s.model == model.name)
            .map(|s| s.vars.clone())
            .unwrap_or_default()
    }

    /// Record that a name of the model's (a variable) is used at `span`, for editors.
    fn record_var(&mut self, model: &Model, name: &str, span: &Span) {
        let vars = self.var_bindings(model);
        if let Some(b) = vars.iter().find(|b| b.name == name) {
            self.symbols.resolved_binding(span, b);
        }
    }

    /// The names of a `name = a, b, c` field.
    fn name_list(&mut self, n: &Ident, s: &Stmt) -> Vec<(String, Span)> {
        let Stmt::Field { values, .. } = s else {
            self.err(
                Diagnostic::new(
                    Code::UnknownField,
                    s.span().clone(),
                    format!("`{}` is a field, not a block", n.name),
                )
                .label("block")
                .hint(format!("write `{} = a, b`", n.name)),
            );
            return Vec::new();
        };
        let mut out = Vec::new();
        for v in values {
            match &v.kind {
                ExprKind::Name(w) => out.push((w.clone(), v.span.clone())),
                _ => self.err(
                    Diagnostic::new(
                        Code::InvalidOption,
                        v.span.clone(),
                        format!("`{}` lists names", n.name),
                    )
                    .label("not a name"),
                ),
            }
        }
        out
    }

    /// `name` is not a `what` of `model`.
    fn not_in_model<'a>(
        &mut self,
        name: &str,
        span: Span,
        model: &Model,
        what: &str,
        known: impl Iterator<Item = &'a str> + Clone,
    ) {
        let list: Vec<&str> = known.clone().collect();
        let kind = model
            .vars
            .iter()
            .find(|v| v.name == name)
            .map(|v| match v.kind {
                VarKind::Control => "a control",
                VarKind::Discrete | VarKind::Position | VarKind::Velocity | VarKind::State => {
                    "a state that is not a section coordinate"
                }
            });
        let message = match kind {
            Some(k) => format!("`{name}` is {k} of model `{}`, not {what}", model.name),
            None => format!("`{name}` is not {what} of model `{}`", model.name),
        };
        let hint =
            did_you_mean(name, known).or_else(|| Some(format!("{what}: {}", list.join(", "))));
        self.err(
            Diagnostic::new(Code::UnknownName, span, message)
                .label(format!("not {what}"))
                .maybe_hint(hint),
        );
    }
}

fn push_new<T: PartialEq>(v: &mut Vec<T>, x: T) {
    if !v.contains(&x) {
        v.push(x);
    }
}
