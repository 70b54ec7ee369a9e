//! A declared hybrid model (docs/models.md): a `model` whose statements say what each name
//! is — `parameter`, `position` (with its velocity), `state`, `discrete`, `control`,
//! `margin` — with `phase`, `event` and `section` blocks, compiled to `crate::hybrid::Model`.
//!
//! Owns the rules of a declared model: every name declared once; units of every equation
//! (`accel z` is the second derivative of `z`, `der q` the first of `q`, a reset has its
//! state's unit); every continuous state given its rate in every phase; events from and to
//! phases that exist, with guards that depend on the state; exactly one section; every state
//! a step reads either a section coordinate or set on every way into the phase that reads it;
//! every control used. Then one step from the declared state at the reference controls, so
//! that dynamics not finite there, a section never reached and a reset that leaves its own
//! guard satisfied (Zeno) are located errors here, not failures later. It must not integrate
//! beyond that one step (`crate::hybrid` does).

use super::Checker;
use super::resolve::{Binding, DimOf, Place, Scope};
use super::symbols::DefKind;
use super::units::Dim;
use crate::diag::{Code, Diagnostic, Span};
use crate::expr::{Expr, ParamName, Slot};
use crate::hybrid::{Direction, Event, Margin, Model, Phase, Target, Var, VarKind};
use crate::model::{Accuracy, DeclaredExit, Leave};
use crate::syntax::ast::{self, Decl, Entry, ExprKind, Ident, Stmt};

/// Fields of a declared model that take no word.
pub const HYBRID_FIELDS: [&str; 2] = ["coordinates", "longest_phase"];
/// Entries of an `event` or `section` block.
const EVENT_ENTRIES: [&str; 4] = ["from", "guard", "direction", "to"];
/// The default `longest_phase` (s).
const LONGEST_PHASE: f64 = 10.0;

/// Whether a model item is a declared hybrid model: any of its statements has a word.
pub fn is_declared(d: &Decl) -> bool {
    d.body.iter().any(|s| match s {
        Stmt::Field { word, .. } | Stmt::Block { word, .. } => word.is_some(),
        Stmt::Let(_) => false,
    })
}

/// A declared variable while checking: its place, name and dimension.
struct Declared {
    var: Var,
    dim: Dim,
    /// Where its name is written.
    at: Span,
    /// Its declared value (SI).
    value: f64,
}

fn unit_of(dim: Dim) -> String {
    match dim {
        Dim::STIFFNESS => return "N/m".into(),
        Dim::FORCE => return "N".into(),
        _ => {}
    }
    let mut num = Vec::new();
    let mut den = Vec::new();
    for (e, u) in dim.0.iter().zip(["kg", "m", "s"]) {
        match e.cmp(&0) {
            std::cmp::Ordering::Greater if *e == 1 => num.push(u.to_string()),
            std::cmp::Ordering::Greater => num.push(format!("{u}^{e}")),
            std::cmp::Ordering::Less if *e == -1 => den.push(u.to_string()),
            std::cmp::Ordering::Less => den.push(format!("{u}^{}", -e)),
            std::cmp::Ordering::Equal => {}
        }
    }
    let n = if num.is_empty() {
        "1".to_string()
    } else {
        num.join(" ")
    };
    match den.len() {
        0 if num.is_empty() => String::new(),
        0 => n,
        _ => format!("{n}/{}", den.join(" ")),
    }
}

impl Checker<'_> {
    fn model_error(
        &mut self,
        span: &Span,
        code: Code,
        msg: String,
        label: &str,
        hint: Option<String>,
    ) {
        self.err(
            Diagnostic::new(code, span.clone(), msg)
                .label(label)
                .maybe_hint(hint),
        );
    }

    /// Check a declared model; on success it joins the spec's declared models.
    pub(super) fn hybrid(&mut self, d: &Decl) {
        self.no_header(d);
        let errors_before = self.errors.len();
        let globals = std::mem::take(&mut self.globals);
        let mut locals: Vec<Binding> = Vec::new();
        let mut vars: Vec<Declared> = Vec::new();
        let mut params = Vec::new();
        let mut param_bindings: Vec<Binding> = Vec::new();
        let mut seen: Vec<(String, Span)> = Vec::new();
        // Pass 1: parameters, states and controls, in the order written (a value may use the
        // parameters and top-level lets before it).
        for s in &d.body {
            let Stmt::Field {
                word: Some(word),
                name,
                values,
                span,
            } = s
            else {
                continue;
            };
            if word.name == "margin" {
                continue;
            }
            if !self.fresh_name(name, &mut seen) {
                continue;
            }
            let scope = Scope {
                locals: &locals,
                globals: &globals,
                model: None,
                place: Place::Constant,
            };
            let max_values = if word.name == "position" { 2 } else { 1 };
            if values.len() > max_values {
                self.model_error(
                    &values[max_values].span,
                    Code::Syntax,
                    format!(
                        "`{} {}` takes {}",
                        word.name,
                        name.name,
                        if max_values == 2 {
                            "its value and optionally its velocity's: `position z = 1 m, 0 m/s`"
                        } else {
                            "one value"
                        }
                    ),
                    "extra value",
                    None,
                );
                continue;
            }
            let mut lowered = Vec::new();
            for v in values {
                match self.lowerer().lower(v, &scope) {
                    Some((Expr::Const(c), d)) if c.is_finite() => {
                        lowered.push((c, d, v.span.clone()))
                    }
                    Some(_) => {
                        self.model_error(
                            &v.span,
                            Code::NotConstant,
                            format!("the declared value of `{}` must be a finite constant", name.name),
                            "not a constant",
                            Some("a declared value may use numbers, parameters declared before it and top-level lets".into()),
                        );
                    }
                    None => {}
                }
            }
            if lowered.len() != values.len() || lowered.is_empty() {
                continue;
            }
            let (value, dim, _) = lowered[0].clone();
            let dim = dim.unwrap_or(Dim::NONE);
            if name.name.len() > ParamName::MAX {
                self.model_error(
                    &name.span,
                    Code::InvalidOption,
                    format!(
                        "the name `{}` is longer than {} bytes",
                        name.name,
                        ParamName::MAX
                    ),
                    "too long",
                    None,
                );
                continue;
            }
            let id = self
                .symbols
                .define(&name.name, DefKind::Declared, &name.span, span, None);
            let kind = match word.name.as_str() {
                "parameter" => {
                    let expr = Expr::Const(value);
                    self.symbols.bind(id, (expr.clone(), Some(dim)));
                    locals.push(Binding {
                        name: name.name.clone(),
                        at: name.span.clone(),
                        expr,
                        dim: Some(dim),
                    });
                    params.push((name.name.clone(), value, unit_of(dim)));
                    param_bindings.push(Binding {
                        name: name.name.clone(),
                        at: name.span.clone(),
                        expr: Expr::Const(value),
                        dim: Some(dim),
                    });
                    continue;
                }
                "position" => VarKind::Position,
                "state" => VarKind::State,
                "discrete" => VarKind::Discrete,
                _ => VarKind::Control,
            };
            vars.push(Declared {
                var: Var {
                    name: name.name.clone(),
                    kind,
                    unit: unit_of(dim),
                },
                dim,
                at: name.span.clone(),
                value,
            });
            if kind == VarKind::Position {
                let vname = format!("{}d", name.name);
                let vdim = dim.per(Dim::TIME).unwrap_or(Dim::NONE);
                let v = match lowered.get(1) {
                    Some((v, vd, vspan)) => {
                        if let Some(vd) = vd
                            && *vd != vdim
                        {
                            self.model_error(
                                vspan,
                                Code::Dimension,
                                format!("the velocity `{vname}` is {vdim}, but this is {vd}"),
                                "wrong unit",
                                None,
                            );
                        }
                        *v
                    }
                    None => 0.0,
                };
                let clash = seen.iter().any(|(n, _)| *n == vname);
                if clash {
                    self.model_error(
                        &name.span,
                        Code::Duplicate,
                        format!(
                            "the velocity of `{}` is named `{vname}`, which is declared too",
                            name.name
                        ),
                        "velocity name taken",
                        None,
                    );
                }
                seen.push((vname.clone(), name.span.clone()));
                vars.push(Declared {
                    var: Var {
                        name: vname,
                        kind: VarKind::Velocity,
                        unit: unit_of(vdim),
                    },
                    dim: vdim,
                    at: name.span.clone(),
                    value: v,
                });
            }
        }
        // The variable table: continuous states (declaration order), discrete, controls.
        let order = |k: VarKind| match k {
            VarKind::Position | VarKind::Velocity | VarKind::State => 0,
            VarKind::Discrete => 1,
            VarKind::Control => 2,
        };
        vars.sort_by_key(|v| order(v.var.kind));
        let n_cont = vars.iter().filter(|v| order(v.var.kind) == 0).count();
        let n_disc = vars
            .iter()
            .filter(|v| v.var.kind == VarKind::Discrete)
            .count();
        let n_ctrl = vars.len() - n_cont - n_disc;
        for (index, v) in vars.iter().enumerate() {
            // Checked above: at most ParamName::MAX bytes (a velocity's name adds one `d`,
            // refused below if it no longer fits).
            let Some(name) = ParamName::new(&v.var.name) else {
                self.model_error(
                    &v.at,
                    Code::InvalidOption,
                    format!(
                        "the name `{}` is longer than {} bytes",
                        v.var.name,
                        ParamName::MAX
                    ),
                    "too long",
                    None,
                );
                continue;
            };
            locals.push(Binding {
                name: v.var.name.clone(),
                at: v.at.clone(),
                expr: Expr::Slot(Slot::Declared { index, name }),
                dim: Some(v.dim),
            });
        }
        // Model lets see every declared name.
        for s in &d.body {
            if let Stmt::Let(l) = s {
                if !self.fresh_name(&l.name, &mut seen) {
                    continue;
                }
                let id =
                    self.symbols
                        .define(&l.name.name, DefKind::Let, &l.name.span, &l.span, None);
                let scope = Scope {
                    locals: &locals,
                    globals: &globals,
                    model: None,
                    place: Place::Hybrid,
                };
                if let Some((expr, dim)) = self.lowerer().lower(&l.value, &scope) {
                    self.symbols.bind(id, (expr.clone(), dim));
                    locals.push(Binding {
                        name: l.name.name.clone(),
                        at: l.name.span.clone(),
                        expr,
                        dim,
                    });
                }
            }
        }
        let scope = Scope {
            locals: &locals,
            globals: &globals,
            model: None,
            place: Place::Hybrid,
        };
        // Phases first, so that events can name them.
        let phase_blocks: Vec<(&Ident, &Vec<Entry>, &Span)> = d
            .body
            .iter()
            .filter_map(|s| match s {
                Stmt::Block {
                    word: Some(w),
                    name,
                    entries,
                    span,
                } if w.name == "phase" => Some((name, entries, span)),
                _ => None,
            })
            .collect();
        let mut phase_names: Vec<String> = Vec::new();
        for (name, _, _) in &phase_blocks {
            if phase_names.contains(&name.name) {
                self.model_error(
                    &name.span,
                    Code::Duplicate,
                    format!("phase `{}` is declared twice", name.name),
                    "declared again",
                    None,
                );
            }
            phase_names.push(name.name.clone());
        }
        // Model margins, then each phase's.
        let mut margins: Vec<Margin> = Vec::new();
        let mut margin_spans: Vec<Span> = Vec::new();
        for s in &d.body {
            if let Stmt::Field {
                word: Some(w),
                name,
                values,
                ..
            } = s
                && w.name == "margin"
                && let [v] = values.as_slice()
                && let Some((expr, _)) = self.lowerer().lower(v, &scope)
            {
                margins.push(Margin {
                    name: name.name.clone(),
                    expr,
                });
                margin_spans.push(v.span.clone());
            }
        }
        let model_margins = margins.len();
        let mut phases: Vec<Phase> = Vec::new();
        for (name, entries, _) in &phase_blocks {
            let mut rates: Vec<Option<Expr>> = vec![None; n_cont];
            let mut own = (0..model_margins).collect::<Vec<_>>();
            for e in entries.iter() {
                let Some((word, target, rhs)) = self.worded_entry(e, &["accel", "der", "margin"])
                else {
                    continue;
                };
                let lowered = self.lowerer().lower(rhs, &scope);
                let Some((rexpr, rdim)) = lowered else {
                    // Reported where it failed; the dynamics count as given, so that no
                    // "missing" error follows from it.
                    if word != "margin"
                        && let Some(i) = vars.iter().position(|v| v.var.name == target.name)
                    {
                        let slot = if word == "accel" { i + 1 } else { i };
                        if slot < n_cont {
                            rates[slot] = Some(Expr::Const(0.0));
                        }
                    }
                    continue;
                };
                if word == "margin" {
                    own.push(margins.len());
                    margins.push(Margin {
                        name: target.name.clone(),
                        expr: rexpr,
                    });
                    margin_spans.push(rhs.span.clone());
                    continue;
                }
                let Some(i) = vars.iter().position(|v| v.var.name == target.name) else {
                    self.unknown_state(&target, &vars);
                    continue;
                };
                let v = &vars[i];
                let (slot, want) = match (word, v.var.kind) {
                    ("accel", VarKind::Position) => {
                        (i + 1, v.dim.per(Dim::TIME).and_then(|d| d.per(Dim::TIME)))
                    }
                    ("der", VarKind::State) => (i, v.dim.per(Dim::TIME)),
                    (w, k) => {
                        let hint = match k {
                            VarKind::Position => {
                                format!("a position's dynamics are `accel {} = …`", v.var.name)
                            }
                            VarKind::State => format!(
                                "a first-order state's dynamics are `der {} = …`",
                                v.var.name
                            ),
                            VarKind::Velocity => {
                                "a velocity's rate is its position's `accel`".into()
                            }
                            VarKind::Discrete => {
                                "a discrete state changes only in an event's `set`".into()
                            }
                            VarKind::Control => "a control is constant over a step".into(),
                        };
                        self.model_error(
                            &target.span,
                            Code::OutOfContext,
                            format!(
                                "`{w} {}`: `{}` is not a {}",
                                v.var.name,
                                v.var.name,
                                if w == "accel" {
                                    "position"
                                } else {
                                    "first-order state"
                                }
                            ),
                            "no such dynamics",
                            Some(hint),
                        );
                        continue;
                    }
                };
                self.same_dim(rdim, want, &rhs.span, &format!("`{word} {}`", v.var.name));
                if rates[slot].is_some() {
                    self.model_error(
                        &target.span,
                        Code::Duplicate,
                        format!("phase `{}` gives `{word} {}` twice", name.name, v.var.name),
                        "given again",
                        None,
                    );
                }
                rates[slot] = Some(rexpr);
            }
            // A position's rate is its velocity.
            for i in 0..n_cont {
                if vars[i].var.kind == VarKind::Position
                    && let Some(vn) = ParamName::new(&vars[i + 1].var.name)
                {
                    rates[i] = Some(Expr::Slot(Slot::Declared {
                        index: i + 1,
                        name: vn,
                    }));
                }
            }
            let missing: Vec<String> = (0..n_cont)
                .filter(|&i| rates[i].is_none())
                .map(|i| match vars[i].var.kind {
                    VarKind::Velocity => format!("accel {}", vars[i - 1].var.name),
                    _ => format!("der {}", vars[i].var.name),
                })
                .collect();
            if !missing.is_empty() {
                self.model_error(
                    &name.span,
                    Code::MissingField,
                    format!("phase `{}` gives no `{}`", name.name, missing.join("`, `")),
                    "dynamics missing",
                    Some("every continuous state needs its dynamics in every phase (write `accel x = 0 m/s^2` for one at rest)".into()),
                );
            }
            phases.push(Phase {
                rates_tape: Default::default(),
                margins_tape: Default::default(),
                nystrom: None,
                name: name.name.clone(),
                rates: rates
                    .into_iter()
                    .map(|r| r.unwrap_or(Expr::Const(0.0)))
                    .collect(),
                margins: own,
            });
        }
        if phases.is_empty() {
            self.model_error(
                &d.name.span,
                Code::MissingField,
                format!("declared model `{}` has no phase", d.name.name),
                "no dynamics",
                Some("declare at least one `phase NAME { accel x = … }`".into()),
            );
        }
        // Events and the section.
        let mut events: Vec<Event> = Vec::new();
        let mut event_spans: Vec<(Span, Span)> = Vec::new();
        let mut section: Option<(usize, Span)> = None;
        for s in &d.body {
            let Stmt::Block {
                word: Some(w),
                name,
                entries,
                ..
            } = s
            else {
                continue;
            };
            if w.name == "phase" {
                continue;
            }
            let is_section = w.name == "section";
            if is_section && let Some((_, first)) = &section {
                let hint = format!("the first is at {}", self.where_(first));
                self.model_error(
                    &name.span,
                    Code::Duplicate,
                    "a declared model has one section".into(),
                    "second section",
                    Some(hint),
                );
                continue;
            }
            if let Some(e) = self.event(name, entries, is_section, &phase_names, &vars, &scope) {
                if is_section {
                    section = Some((events.len(), name.span.clone()));
                }
                event_spans.push((name.span.clone(), e.1));
                events.push(e.0);
            }
        }
        // Words out of place: a block or field without one, or one that is not ours.
        for s in &d.body {
            match s {
                Stmt::Field { word: None, name, values, .. } => {
                    if !HYBRID_FIELDS.contains(&name.name.as_str()) {
                        let hint = if ["mass", "leg", "gravity", "spring"].contains(&name.name.as_str()) {
                            Some(format!("in a declared model every constant is a parameter: `parameter {} = …`", name.name))
                        } else {
                            Some(format!("a declared model takes `parameter`, `position`, `state`, `discrete`, `control`, `margin`, `phase`, `event`, `section`, and the fields {}", HYBRID_FIELDS.join(", ")))
                        };
                        self.model_error(
                            &name.span,
                            Code::UnknownField,
                            format!("unknown field `{}` in a declared model", name.name),
                            "unknown field",
                            hint,
                        );
                    }
                    let _ = values;
                }
                Stmt::Block { word: None, name, .. } => self.model_error(
                    &name.span,
                    Code::UnknownField,
                    format!("block `{}` in a declared model needs a word: `phase`, `event` or `section`", name.name),
                    "no word",
                    None,
                ),
                _ => {}
            }
        }
        let Some((section_index, section_span)) = section else {
            if self.errors.len() == errors_before {
                self.model_error(
                    &d.name.span,
                    Code::MissingField,
                    format!("declared model `{}` has no section: where does a step end?", d.name.name),
                    "no section",
                    Some("declare one, e.g. the apex: `section apex { from = flight; guard = zd; direction = down; set zd = 0 m/s }`".into()),
                );
            }
            self.globals = globals;
            return;
        };
        // The section's coordinates: written, or every continuous state it does not set.
        let section_sets: Vec<usize> = events[section_index]
            .resets
            .iter()
            .map(|(i, _)| *i)
            .collect();
        let mut coords: Vec<usize> = Vec::new();
        let field = d.body.iter().find_map(|s| match s {
            Stmt::Field {
                word: None,
                name,
                values,
                ..
            } if name.name == "coordinates" => Some(values),
            _ => None,
        });
        match field {
            Some(values) => {
                for v in values {
                    let ExprKind::Name(n) = &v.kind else {
                        self.model_error(
                            &v.span,
                            Code::Syntax,
                            "a coordinate is a state's name".into(),
                            "not a name",
                            None,
                        );
                        continue;
                    };
                    match vars.iter().position(|x| &x.var.name == n) {
                        Some(i) if i < n_cont + n_disc => {
                            if coords.contains(&i) {
                                self.model_error(&v.span, Code::Duplicate, format!("`{n}` is listed twice"), "again", None);
                            }
                            coords.push(i);
                            if let Some(b) = locals.iter().find(|b| &b.name == n) {
                                self.symbols.resolved_binding(&v.span, b);
                            }
                        }
                        Some(_) => self.model_error(&v.span, Code::OutOfContext, format!("`{n}` is a control, not a state"), "control", Some("the section's coordinates are states; controls are chosen each step".into())),
                        None => self.unknown_state(&Ident { name: n.clone(), span: v.span.clone() }, &vars),
                    }
                }
            }
            None => coords.extend((0..n_cont).filter(|i| !section_sets.contains(i))),
        }
        let longest_phase = d
            .body
            .iter()
            .find_map(|s| match s {
                Stmt::Field {
                    word: None,
                    name,
                    values,
                    ..
                } if name.name == "longest_phase" => Some((name, values)),
                _ => None,
            })
            .map_or(Some(LONGEST_PHASE), |(n, values)| {
                let [v] = values.as_slice() else { return None };
                self.constant(
                    v,
                    &n.name,
                    Dim::TIME,
                    super::ValueRule::Physical,
                    &Scope {
                        locals: &locals,
                        globals: &globals,
                        model: None,
                        place: Place::Constant,
                    },
                )
            });
        self.globals = globals;
        if self.errors.len() != errors_before {
            return;
        }
        let Some(longest_phase) = longest_phase else {
            return;
        };
        let start = match events[section_index].to {
            Target::Phase(p) => p,
            Target::Section => events[section_index].from,
        };
        events[section_index].to = Target::Section;
        let model = Model {
            name: d.name.name.clone(),
            n_cont,
            n_disc,
            n_ctrl,
            reference: vars[..n_cont + n_disc].iter().map(|v| v.value).collect(),
            controls: vars[n_cont + n_disc..].iter().map(|v| v.value).collect(),
            vars: vars.iter().map(|v| v.var.clone()).collect(),
            phases,
            events,
            margins,
            start,
            coords,
            longest_phase,
            params,
            reads_ground: false,
        }
        .compile();
        if model.directions() > crate::hybrid::MAX_DIRECTIONS {
            let ground = if model.reads_ground {
                " (and the ground height it reads)"
            } else {
                ""
            };
            self.model_error(
                &d.name.span,
                Code::TooLarge,
                format!("declared model `{}` has {} section coordinates and controls{ground}; at most {} are supported", d.name.name, model.directions(), crate::hybrid::MAX_DIRECTIONS),
                "too many",
                None,
            );
            return;
        }
        if !self.reads_defined(&model, &vars, &section_span, &phase_blocks, &event_spans)
            || !self.controls_used(&model, &vars)
        {
            return;
        }
        self.reference_step(&model, d, &phase_blocks, &event_spans);
        if self.errors.len() == errors_before {
            // The gaits and problems on it see these names (declared_problem.rs).
            let n_vars = model.vars.len();
            let var_bindings: Vec<Binding> = locals
                .iter()
                .filter(|b| matches!(b.expr, Expr::Slot(Slot::Declared { .. })))
                .take(n_vars)
                .cloned()
                .collect();
            self.hybrid_scopes
                .push(super::declared_problem::HybridScope {
                    model: model.name.clone(),
                    params: param_bindings,
                    vars: var_bindings,
                });
            self.hybrids.push(model);
        }
    }

    /// A declared name not seen before (else a located duplicate).
    fn fresh_name(&mut self, name: &Ident, seen: &mut Vec<(String, Span)>) -> bool {
        if let Some((_, first)) = seen.iter().find(|(n, _)| *n == name.name) {
            let hint = format!("first declared at {}", self.where_(first));
            self.model_error(
                &name.span,
                Code::Duplicate,
                format!("`{}` is declared twice", name.name),
                "declared again",
                Some(hint),
            );
            return false;
        }
        if crate::expr::Func1::by_name(&name.name).is_some()
            || crate::expr::Func2::by_name(&name.name).is_some()
        {
            self.model_error(
                &name.span,
                Code::Duplicate,
                format!("`{}` is a function", name.name),
                "function name",
                Some("choose another name".into()),
            );
            return false;
        }
        if name.name == "ground" {
            self.model_error(
                &name.span,
                Code::Duplicate,
                "`ground` is the height of the step's ground, which every equation of a model can read".to_string(),
                "built-in name",
                Some("choose another name; write `ground` where the model meets the ground (docs/models.md, \"The ground\")".into()),
            );
            return false;
        }
        seen.push((name.name.clone(), name.span.clone()));
        true
    }

    fn unknown_state(&mut self, target: &Ident, vars: &[Declared]) {
        let hint =
            crate::diag::did_you_mean(&target.name, vars.iter().map(|v| v.var.name.as_str()));
        self.model_error(
            &target.span,
            Code::UnknownName,
            format!("no state named `{}`", target.name),
            "not declared",
            hint,
        );
    }

    fn same_dim(&mut self, got: DimOf, want: Option<Dim>, span: &Span, what: &str) {
        if let (Some(g), Some(w)) = (got, want)
            && g != w
        {
            self.model_error(
                span,
                Code::Dimension,
                format!("{what} must be {w}, but this is {g}"),
                "wrong dimension",
                None,
            );
        }
    }

    /// An entry `word name = expr` with one of `words`: its word, name and right side.
    fn worded_entry<'e>(
        &mut self,
        e: &'e Entry,
        words: &[&str],
    ) -> Option<(&'static str, Ident, &'e ast::Expr)> {
        let word = match &e.word {
            Some(w) => w,
            None => {
                self.model_error(
                    &e.span,
                    Code::Syntax,
                    "an entry here says what it declares: `accel x = …`, `der q = …`, `set s = …` or `margin name = …`".into(),
                    "no word",
                    None,
                );
                return None;
            }
        };
        let Some(&w) = ["accel", "der", "set", "margin"]
            .iter()
            .find(|w| **w == word.name && words.contains(w))
        else {
            self.model_error(
                &word.span,
                Code::OutOfContext,
                format!("`{}` cannot be used here", word.name),
                "out of place",
                Some(format!("here: {}", words.join(", "))),
            );
            return None;
        };
        match e.sides.as_slice() {
            [lhs, rhs] => match &lhs.kind {
                ExprKind::Name(n) => Some((
                    w,
                    Ident {
                        name: n.clone(),
                        span: lhs.span.clone(),
                    },
                    rhs,
                )),
                _ => {
                    self.model_error(
                        &lhs.span,
                        Code::Syntax,
                        format!("`{w}` takes a name: `{w} NAME = …`"),
                        "not a name",
                        None,
                    );
                    None
                }
            },
            _ => {
                self.model_error(
                    &e.span,
                    Code::Syntax,
                    format!("`{w}` takes one equation: `{w} NAME = …`"),
                    "one equation",
                    None,
                );
                None
            }
        }
    }

    /// An `event` or `section` block: the event and its `from` entry's span.
    fn event(
        &mut self,
        name: &Ident,
        entries: &[Entry],
        is_section: bool,
        phases: &[String],
        vars: &[Declared],
        scope: &Scope,
    ) -> Option<(Event, Span)> {
        let what = if is_section { "section" } else { "event" };
        let mut from = None;
        let mut to = None;
        let mut guard = None;
        let mut direction = Direction::Either;
        let mut resets: Vec<(usize, Expr)> = Vec::new();
        let mut from_span = name.span.clone();
        let mut ok = true;
        for e in entries {
            if e.word.is_some() {
                let Some((_, target, rhs)) = self.worded_entry(e, &["set"]) else {
                    ok = false;
                    continue;
                };
                let Some(i) = vars.iter().position(|v| v.var.name == target.name) else {
                    self.unknown_state(&target, vars);
                    ok = false;
                    continue;
                };
                if vars[i].var.kind == VarKind::Control {
                    self.model_error(
                        &target.span,
                        Code::OutOfContext,
                        format!("`{}` is a control: a reset sets states", target.name),
                        "control",
                        None,
                    );
                    ok = false;
                    continue;
                }
                if resets.iter().any(|(j, _)| *j == i) {
                    self.model_error(
                        &target.span,
                        Code::Duplicate,
                        format!("`{}` is set twice", target.name),
                        "again",
                        None,
                    );
                    ok = false;
                    continue;
                }
                let Some((x, d)) = self.lowerer().lower(rhs, scope) else {
                    ok = false;
                    continue;
                };
                self.same_dim(
                    d,
                    Some(vars[i].dim),
                    &rhs.span,
                    &format!("`set {}`", target.name),
                );
                resets.push((i, x));
                continue;
            }
            let [lhs, rhs] = e.sides.as_slice() else {
                self.model_error(&e.span, Code::Syntax, format!("an {what} takes `from = PHASE`, `guard = …`, `direction = down|up|either`, `to = PHASE` and `set STATE = …`"), "not an entry", None);
                ok = false;
                continue;
            };
            let ExprKind::Name(key) = &lhs.kind else {
                self.model_error(
                    &lhs.span,
                    Code::Syntax,
                    format!(
                        "an {what} entry starts with one of {}",
                        EVENT_ENTRIES.join(", ")
                    ),
                    "not an entry",
                    None,
                );
                ok = false;
                continue;
            };
            match key.as_str() {
                "from" | "to" => {
                    let target = match &rhs.kind {
                        ExprKind::Name(n) => phases.iter().position(|p| p == n),
                        _ => None,
                    };
                    let Some(p) = target else {
                        let hint = crate::diag::did_you_mean(
                            &self.source[rhs.span.clone()],
                            phases.iter().map(String::as_str),
                        )
                        .or_else(|| Some(format!("the phases: {}", phases.join(", "))));
                        self.model_error(
                            &rhs.span,
                            Code::UnknownName,
                            format!("no phase named `{}`", &self.source[rhs.span.clone()]),
                            "not a phase",
                            hint,
                        );
                        ok = false;
                        continue;
                    };
                    if key == "from" {
                        from = Some(p);
                        from_span = rhs.span.clone();
                    } else {
                        to = Some(p);
                    }
                }
                "guard" => match self.lowerer().lower(rhs, scope) {
                    Some((g, _)) => {
                        if !g.slots().iter().any(|s| matches!(s, Slot::Declared { index, .. } if *index < vars.iter().filter(|v| v.var.kind != VarKind::Control).count())) {
                            self.model_error(
                                &rhs.span,
                                Code::EventNeverFires,
                                format!("the guard of `{}` depends on no state, so the {what} can never fire", name.name),
                                "constant guard",
                                Some("a guard is a function of the state that crosses zero when the event happens, e.g. `z - leg * cos(theta)`".into()),
                            );
                            ok = false;
                        }
                        guard = Some(g);
                    }
                    None => ok = false,
                },
                "direction" => {
                    direction = match &self.source[rhs.span.clone()] {
                        "down" => Direction::Down,
                        "up" => Direction::Up,
                        "either" => Direction::Either,
                        other => {
                            self.model_error(
                                &rhs.span,
                                Code::InvalidOption,
                                format!("unknown direction `{other}`"),
                                "not a direction",
                                Some(
                                    "down (positive to zero), up (negative to zero) or either"
                                        .into(),
                                ),
                            );
                            ok = false;
                            continue;
                        }
                    }
                }
                other => {
                    let hint = crate::diag::did_you_mean(other, EVENT_ENTRIES.iter().copied())
                        .or_else(|| {
                            Some(format!(
                                "an {what} takes {}, and `set STATE = …`",
                                EVENT_ENTRIES.join(", ")
                            ))
                        });
                    self.model_error(
                        &lhs.span,
                        Code::UnknownField,
                        format!("unknown {what} entry `{other}`"),
                        "unknown",
                        hint,
                    );
                    ok = false;
                }
            }
        }
        let (Some(from), Some(guard)) = (from, guard) else {
            if ok {
                self.model_error(
                    &name.span,
                    Code::MissingField,
                    format!(
                        "{what} `{}` needs `from = PHASE` and `guard = …`",
                        name.name
                    ),
                    "incomplete",
                    None,
                );
            }
            return None;
        };
        if !ok {
            return None;
        }
        let to = match (to, is_section) {
            (Some(p), _) => Target::Phase(p),
            (None, true) => Target::Section,
            (None, false) => {
                self.model_error(
                    &name.span,
                    Code::MissingField,
                    format!("event `{}` needs `to = PHASE`", name.name),
                    "incomplete",
                    Some(
                        "a step ends only at the section; every other event leads to a phase"
                            .into(),
                    ),
                );
                return None;
            }
        };
        Some((
            Event {
                guard_tape: Default::default(),
                resets_tape: Default::default(),
                name: name.name.clone(),
                from,
                guard,
                direction,
                to,
                resets,
            },
            from_span,
        ))
    }

    /// Every state an expression of a phase reads is a section coordinate or set on every
    /// way into the phase (else the step would depend on a declared value silently); every
    /// phase is entered.
    fn reads_defined(
        &mut self,
        m: &Model,
        vars: &[Declared],
        section_span: &Span,
        phase_blocks: &[(&Ident, &Vec<Entry>, &Span)],
        event_spans: &[(Span, Span)],
    ) -> bool {
        let ns = m.n_cont + m.n_disc;
        let section = m.events.iter().position(|e| e.to == Target::Section);
        let mut base = vec![false; ns];
        for &i in &m.coords {
            base[i] = true;
        }
        if let Some(s) = section {
            for (i, _) in &m.events[s].resets {
                base[*i] = true;
            }
        }
        // Must-defined sets, by fixed point over the phase graph (bounded: each round only
        // removes names, so at most ns × phases rounds change anything).
        let np = m.phases.len();
        let mut def: Vec<Option<Vec<bool>>> = vec![None; np];
        def[m.start] = Some(base.clone());
        for _ in 0..=(ns + 1) * (np + 1) {
            let mut changed = false;
            for e in &m.events {
                let Target::Phase(q) = e.to else { continue };
                let Some(din) = def[e.from].clone() else {
                    continue;
                };
                let mut out = din;
                for (i, _) in &e.resets {
                    out[*i] = true;
                }
                let new = match &def[q] {
                    None => out,
                    Some(old) => old.iter().zip(&out).map(|(a, b)| *a && *b).collect(),
                };
                let new = if q == m.start {
                    new.iter().zip(&base).map(|(a, b)| *a && *b).collect()
                } else {
                    new
                };
                if def[q].as_ref() != Some(&new) {
                    def[q] = Some(new);
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        let mut ok = true;
        for (p, ph) in m.phases.iter().enumerate() {
            let span = phase_blocks[p].0.span.clone();
            let Some(dp) = &def[p] else {
                self.model_error(&span, Code::EventNeverFires, format!("phase `{}` is never entered: no event leads to it from the phase a step starts in", ph.name), "unreachable", None);
                ok = false;
                continue;
            };
            let mut exprs: Vec<&Expr> = ph.rates.iter().collect();
            exprs.extend(ph.margins.iter().map(|&i| &m.margins[i].expr));
            for e in m.events.iter().filter(|e| e.from == p) {
                exprs.push(&e.guard);
                exprs.extend(e.resets.iter().map(|(_, x)| x));
            }
            let mut unread: Vec<&str> = Vec::new();
            for x in exprs {
                for s in x.slots() {
                    if let Slot::Declared { index, .. } = s
                        && index < ns
                        && !dp[index]
                        && !unread.contains(&vars[index].var.name.as_str())
                    {
                        unread.push(vars[index].var.name.as_str());
                    }
                }
            }
            if !unread.is_empty() {
                let _ = section_span;
                let _ = event_spans;
                self.model_error(
                    &span,
                    Code::OutOfContext,
                    format!(
                        "phase `{}` reads `{}`, which is neither a section coordinate nor set on every way into the phase: a step would start from its declared value whatever the state",
                        ph.name,
                        unread.join("`, `")
                    ),
                    "reads a state no one sets",
                    Some("list it in `coordinates = …`, or `set` it in the event that enters the phase (or in the section)".into()),
                );
                ok = false;
            }
        }
        ok
    }

    /// Every control appears in some equation.
    fn controls_used(&mut self, m: &Model, vars: &[Declared]) -> bool {
        let first = m.n_cont + m.n_disc;
        let mut used = vec![false; m.n_ctrl];
        let mut mark = |x: &Expr| {
            for s in x.slots() {
                if let Slot::Declared { index, .. } = s
                    && index >= first
                {
                    used[index - first] = true;
                }
            }
        };
        for ph in &m.phases {
            ph.rates.iter().for_each(&mut mark);
        }
        for e in &m.events {
            mark(&e.guard);
            e.resets.iter().for_each(|(_, x)| mark(x));
        }
        m.margins.iter().for_each(|g| mark(&g.expr));
        let mut ok = true;
        for (k, u) in used.iter().enumerate() {
            if !u {
                let v = &vars[first + k];
                self.model_error(
                    &v.at,
                    Code::UnusedControl,
                    format!("control `{}` is used by no equation, guard, reset or margin", v.var.name),
                    "unused",
                    Some("a control the dynamics never read cannot correct anything: use it, or remove it".into()),
                );
                ok = false;
            }
        }
        ok
    }

    /// One step from the declared state at the reference controls: where it fails, say so
    /// at the part of the model that failed; a reset that leaves its own guard satisfied
    /// while re-entering the phase it left is Zeno.
    fn reference_step(
        &mut self,
        m: &Model,
        d: &Decl,
        phase_blocks: &[(&Ident, &Vec<Entry>, &Span)],
        event_spans: &[(Span, Span)],
    ) {
        let coords = m.reference_coords();
        let phase_span = |name: &str| {
            phase_blocks
                .iter()
                .find(|(n, _, _)| n.name == name.split(' ').next().unwrap_or(name))
                .map_or(d.name.span.clone(), |(n, _, _)| n.span.clone())
        };
        match m.step_recorded(
            &coords,
            &m.controls,
            &Accuracy::default(),
            &mut |_, _, _| {},
        ) {
            Ok((_, record)) => {
                for r in &record.events {
                    let Some(k) = m.events.iter().position(|e| e.name == r.event) else {
                        continue;
                    };
                    let e = &m.events[k];
                    if e.to == Target::Phase(e.from) {
                        let g = crate::expr::Expr::eval::<f64, _>(&e.guard, &|s| match s {
                            Slot::Declared { index, .. } if index < r.state.len() => r.state[index],
                            Slot::Declared { index, .. } => m
                                .controls
                                .get(index - r.state.len())
                                .copied()
                                .unwrap_or(f64::NAN),
                            // The reference step is on the flat ground.
                            Slot::Ground => 0.0,
                            _ => f64::NAN,
                        });
                        if e.direction.satisfied(g) {
                            self.model_error(
                                &event_spans[k].0,
                                Code::Zeno,
                                format!("after its reset, the guard of `{}` is {g:.6e}, still past zero in the phase it fires from: it would fire again at once (Zeno)", e.name),
                                "reset leaves the guard satisfied",
                                Some("a reset must move the state off the guard, e.g. reverse the velocity that crossed it".into()),
                            );
                        }
                    }
                }
            }
            Err(leave) => {
                let exit = match &leave {
                    Leave::Declared(e) => Some(e.as_ref()),
                    _ => None,
                };
                let (span, code) = match exit {
                    Some(DeclaredExit::NoEvent { phase, .. }) => {
                        (phase_span(phase), Code::EventNeverFires)
                    }
                    Some(DeclaredExit::NonFinite { phase, .. }) => {
                        (phase_span(phase), Code::ModelAtReference)
                    }
                    Some(DeclaredExit::Margin { phase, .. }) => {
                        (phase_span(phase), Code::ModelAtReference)
                    }
                    Some(DeclaredExit::TooManyEvents { .. }) => {
                        (d.name.span.clone(), Code::EventNeverFires)
                    }
                    _ => (d.name.span.clone(), Code::ModelAtReference),
                };
                let what = match exit {
                    Some(DeclaredExit::NoEvent { .. } | DeclaredExit::TooManyEvents { .. }) => {
                        "the section is never reached"
                    }
                    _ => "the model leaves its domain",
                };
                self.model_error(
                    &span,
                    code,
                    format!("{what} on the step from the declared state at the reference controls: {leave}"),
                    "here",
                    Some("the declared values of the states and controls are the reference a step starts from: check them, the guards' directions and `longest_phase`".into()),
                );
            }
        }
    }
}
