//! The symbol table `check` builds while it resolves a spec ([`super::check_symbols`]): every
//! definition (items, `let`s, `fit` parameters, `for` loop variables) with its span, every
//! name the checker resolved with the meaning it gave it, and the scope of every expression it
//! lowered. Editors read it (the language server's definition, references, hover, rename and
//! completion), so they cannot disagree with `slipc check`.
//!
//! Owns the table's shape, its queries, and the list of names valid in a recorded scope. It
//! decides nothing itself: entries are written where the checker decides (`mod.rs` records
//! items and `let`s as it binds them, `resolve.rs` every name it resolves and every scope it
//! lowers in, `fit.rs` and `equations.rs` parameters and loop variables); a name the checker
//! refused or never read (a forward reference, E0201) has no entry. The candidates of
//! [`Symbols::names_in`] apply the resolver's own rules ([`super::resolve::slot_allowed`]).

use std::collections::HashMap;

use super::RESERVED;
use super::resolve::{
    Binding, Controls, DimOf, MODEL_CONSTS, Place, Scope, apex_dim, control_by_name, control_dim,
    slot_allowed,
};
use super::units::Dim;
use crate::diag::{Code, Span};
use crate::expr::{
    ApexVar, Control, Expr, FUNCTION_NAMES, Func1, Func2, GaitConst, Reference, Slot,
};
use crate::syntax::ast::Keyword;

/// The index of a definition in [`Symbols::defs`].
pub type DefId = usize;

/// What a definition defines.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DefKind {
    /// A `model`, `gait`, `maneuver` or `problem`.
    Item(Keyword),
    /// A `let`, at top level or in an item.
    Let,
    /// A parameter of a problem's `fit { … }` block.
    Param,
    /// The variable of a `for` loop in `synergies`.
    LoopVar,
    /// A name declared in a declared hybrid model: a parameter, state, velocity's position,
    /// discrete state or control.
    Declared,
}

/// A name defined in the text.
#[derive(Debug, Clone)]
pub struct Def {
    pub name: String,
    pub kind: DefKind,
    /// Where the name is written.
    pub span: Span,
    /// The whole definition (a `let` statement, an item, a loop).
    pub full: Span,
    /// The item whose body holds it; `None` for items and top-level `let`s.
    pub item: Option<DefId>,
    /// A `let`'s (or parameter's) value as the checker bound it; `None` when its expression
    /// did not resolve.
    pub value: Option<(Expr, DimOf)>,
    /// The code of the checker's refusal when it did not bind the name (a reserved name, a
    /// name bound twice, an item defined twice: `E0202`); uses never resolve to it.
    pub refused: Option<Code>,
}

/// What the checker took a name to mean.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Meaning {
    /// A definition of the text.
    Def(DefId),
    /// `mass`, `leg` or `gravity` (the index in that order) of the model in reach.
    ModelConstant(usize),
    /// A component of the final apex (criteria).
    Apex(ApexVar),
    /// A constant of a circle gait (criteria).
    Gait(GaitConst),
    /// `ground`: in criteria the ground height of the last step; in a declared model's
    /// equations the height of the step's ground.
    Ground,
    /// `r` in a spring law.
    LegLength,
    /// `k` in a spring law.
    Modulation,
}

/// A name the checker resolved.
#[derive(Debug, Clone)]
pub struct Use {
    pub span: Span,
    pub name: String,
    pub meaning: Meaning,
}

/// Where an expression's names were looked up, as the checker's [`Place`] (owned).
#[derive(Debug, Clone, PartialEq)]
pub enum PlaceRecord {
    Constant,
    Spring,
    Criterion {
        has_centre: bool,
    },
    Synergy(ControlsRecord),
    ProblemLet {
        has_centre: bool,
        controls: ControlsRecord,
    },
    Hybrid,
    /// A criterion or synergy of a problem on a declared model.
    Declared(super::resolve::DeclaredControls),
}

/// The controls of a problem's step, as the checker's [`Controls`] (owned).
#[derive(Debug, Clone, PartialEq)]
pub struct ControlsRecord {
    pub horizon: usize,
    pub chart: Vec<Control>,
    pub chart_name: String,
    pub free: Vec<Control>,
}

impl ControlsRecord {
    fn of(c: &Controls) -> Self {
        ControlsRecord {
            horizon: c.horizon,
            chart: c.chart.to_vec(),
            chart_name: c.chart_name.to_string(),
            free: c.free.to_vec(),
        }
    }

    fn borrow(&self) -> Controls<'_> {
        Controls {
            horizon: self.horizon,
            chart: &self.chart,
            chart_name: &self.chart_name,
            free: &self.free,
        }
    }
}

impl PlaceRecord {
    fn of(p: &Place) -> Self {
        match p {
            Place::Constant => PlaceRecord::Constant,
            Place::Spring => PlaceRecord::Spring,
            Place::Hybrid => PlaceRecord::Hybrid,
            Place::Declared(d) => PlaceRecord::Declared((*d).clone()),
            Place::Criterion { has_centre } => PlaceRecord::Criterion {
                has_centre: *has_centre,
            },
            Place::Synergy(c) => PlaceRecord::Synergy(ControlsRecord::of(c)),
            Place::ProblemLet {
                has_centre,
                controls,
            } => PlaceRecord::ProblemLet {
                has_centre: *has_centre,
                controls: ControlsRecord::of(controls),
            },
        }
    }

    /// The checker's place again, to ask its rules.
    pub fn place(&self) -> Place<'_> {
        match self {
            PlaceRecord::Constant => Place::Constant,
            PlaceRecord::Spring => Place::Spring,
            PlaceRecord::Hybrid => Place::Hybrid,
            PlaceRecord::Declared(d) => Place::Declared(d),
            PlaceRecord::Criterion { has_centre } => Place::Criterion {
                has_centre: *has_centre,
            },
            PlaceRecord::Synergy(c) => Place::Synergy(c.borrow()),
            PlaceRecord::ProblemLet {
                has_centre,
                controls,
            } => Place::ProblemLet {
                has_centre: *has_centre,
                controls: controls.borrow(),
            },
        }
    }
}

/// The scope one expression was lowered in.
#[derive(Debug, Clone)]
pub struct ScopeRecord {
    /// The expression.
    pub span: Span,
    /// The bindings in reach, in the order the resolver looks them up (the first of a name
    /// is the one it finds).
    pub visible: Vec<DefId>,
    /// The bindings in reach as the resolver holds them, in the order of `visible`: the
    /// name each is bound to with its value. A position of a declared model binds two
    /// names to its one definition, its own and its velocity's (`z`, `zd`).
    pub bindings: Vec<VisibleBinding>,
    /// Whether `mass`, `leg` and `gravity` of a model are in reach.
    pub model: bool,
    pub place: PlaceRecord,
}

/// A binding in reach of a recorded scope: the name the resolver finds it by, the
/// definition whose statement made it, and its value with its dimension.
#[derive(Debug, Clone, PartialEq)]
pub struct VisibleBinding {
    pub name: String,
    pub def: DefId,
    pub value: (Expr, DimOf),
}

/// What a valid name of a scope is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NameKind {
    /// A `let` or a `fit` parameter in reach.
    Binding(DefId),
    ModelConstant,
    Apex,
    GaitConstant,
    /// `r` or `k` of a spring law.
    SpringVariable,
    /// A control at a step (`kc[0]`).
    Control(Control),
    /// A reference value (`theta*`, `k*`).
    Reference,
    /// `ground`: in a declared model's equations the step's ground height, in a criterion
    /// the last step's.
    Ground,
    Function,
}

/// A name (with what to write for it) the checker accepts in a scope.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidName {
    /// As written: `w`, `kc[0]`, `theta*`, `sqrt`.
    pub text: String,
    pub kind: NameKind,
    /// Its dimension, when it has one of its own (not a function).
    pub dim: Option<Dim>,
}

/// Definitions, resolved names and scopes of one spec, in the order the checker met them.
#[derive(Debug, Clone, Default)]
pub struct Symbols {
    pub defs: Vec<Def>,
    pub uses: Vec<Use>,
    pub scopes: Vec<ScopeRecord>,
    by_span: HashMap<(usize, usize), DefId>,
    used_at: HashMap<(usize, usize), usize>,
    scoped_at: HashMap<(usize, usize), usize>,
}

fn key(s: &Span) -> (usize, usize) {
    (s.start, s.end)
}

fn contains(span: &Span, at: usize) -> bool {
    span.start <= at && at <= span.end
}

/// The dimension of a built-in name: a component of the final apex, a control (at a step or
/// as its reference value), a model constant, a circle constant, `r` and `k` of a spring law.
pub fn builtin_dim(name: &str) -> Option<Dim> {
    if let Some(a) = ApexVar::ALL.into_iter().find(|a| a.name() == name) {
        return Some(apex_dim(a));
    }
    if let Some(c) = control_by_name(name) {
        return Some(control_dim(c));
    }
    if let Some((_, d)) = MODEL_CONSTS.iter().find(|(n, _)| *n == name) {
        return Some(*d);
    }
    match name {
        "centre_x" | "centre_y" | "radius" | "r" | "ground" => Some(Dim::LENGTH),
        "k" => Some(Dim::STIFFNESS),
        _ => None,
    }
}

/// Whether `let name` is refused as hiding a built-in name (`E0202`).
pub fn is_reserved(name: &str) -> bool {
    RESERVED.contains(&name)
}

impl Symbols {
    // ------------------------------------------------------------ recording (the checker)

    /// Record a definition (the first at a span wins: unrolled loops and items checked twice
    /// record once).
    pub(super) fn define(
        &mut self,
        name: &str,
        kind: DefKind,
        span: &Span,
        full: &Span,
        refused: Option<Code>,
    ) -> DefId {
        if let Some(&id) = self.by_span.get(&key(span)) {
            return id;
        }
        let item = match kind {
            DefKind::Item(_) => None,
            _ => self.item_at(span.start),
        };
        let id = self.defs.len();
        self.defs.push(Def {
            name: name.to_string(),
            kind,
            span: span.clone(),
            full: full.clone(),
            item,
            value: None,
            refused,
        });
        self.by_span.insert(key(span), id);
        id
    }

    /// The value a definition was bound to.
    pub(super) fn bind(&mut self, id: DefId, value: (Expr, DimOf)) {
        if let Some(d) = self.defs.get_mut(id) {
            d.value = Some(value);
        }
    }

    /// Record that the name at `span` was resolved to `meaning` (once per span).
    pub(super) fn resolved(&mut self, span: &Span, name: &str, meaning: Meaning) {
        if self.used_at.contains_key(&key(span)) {
            return;
        }
        self.used_at.insert(key(span), self.uses.len());
        self.uses.push(Use {
            span: span.clone(),
            name: name.to_string(),
            meaning,
        });
    }

    /// Record that the definition whose name is written at `def` was used at `span`.
    pub(super) fn resolved_at(&mut self, span: &Span, name: &str, def: &Span) {
        if let Some(&id) = self.by_span.get(&key(def)) {
            self.resolved(span, name, Meaning::Def(id));
        }
    }

    /// Record that `binding` was used at `span`.
    pub(super) fn resolved_binding(&mut self, span: &Span, b: &Binding) {
        if let Some(&id) = self.by_span.get(&key(&b.at)) {
            self.resolved(span, &b.name, Meaning::Def(id));
        }
    }

    /// Record the scope the expression at `span` is lowered in (once per span).
    pub(super) fn scope(&mut self, span: &Span, scope: &Scope) {
        if self.scoped_at.contains_key(&key(span)) {
            return;
        }
        let mut visible: Vec<DefId> = Vec::new();
        let mut bindings: Vec<VisibleBinding> = Vec::new();
        let mut names: Vec<&str> = Vec::new();
        for b in scope.locals.iter().rev().chain(scope.globals.iter().rev()) {
            if names.contains(&b.name.as_str()) {
                continue;
            }
            names.push(&b.name);
            if let Some(&id) = self.by_span.get(&key(&b.at)) {
                visible.push(id);
                bindings.push(VisibleBinding {
                    name: b.name.clone(),
                    def: id,
                    value: (b.expr.clone(), b.dim),
                });
            }
        }
        self.scoped_at.insert(key(span), self.scopes.len());
        self.scopes.push(ScopeRecord {
            span: span.clone(),
            visible,
            bindings,
            model: scope.model.is_some(),
            place: PlaceRecord::of(&scope.place),
        });
    }

    // ------------------------------------------------------------ queries (editors)

    /// The definition whose name is written at `span` exactly.
    pub fn def_with_span(&self, span: &Span) -> Option<DefId> {
        self.by_span.get(&key(span)).copied()
    }

    /// The item (model, gait, maneuver, problem) whose text holds `at`.
    pub fn item_at(&self, at: usize) -> Option<DefId> {
        self.defs.iter().position(|d| {
            matches!(d.kind, DefKind::Item(_)) && d.refused.is_none() && contains(&d.full, at)
        })
    }

    /// The definition whose name is at `at`.
    pub fn def_at(&self, at: usize) -> Option<DefId> {
        self.defs.iter().position(|d| contains(&d.span, at))
    }

    /// The resolved name at `at`.
    pub fn use_at(&self, at: usize) -> Option<&Use> {
        self.uses.iter().find(|u| contains(&u.span, at))
    }

    /// The definition named at `at`: written there, or a name there resolved to it.
    pub fn symbol_at(&self, at: usize) -> Option<DefId> {
        self.def_at(at).or_else(|| match self.use_at(at)?.meaning {
            Meaning::Def(d) => Some(d),
            _ => None,
        })
    }

    /// The uses the checker resolved to `def`.
    pub fn uses_of(&self, def: DefId) -> impl Iterator<Item = &Use> {
        self.uses
            .iter()
            .filter(move |u| u.meaning == Meaning::Def(def))
    }

    /// Every place `def` is named: its definition first, then its uses in source order.
    pub fn occurrences(&self, def: DefId) -> Vec<Span> {
        let mut uses: Vec<Span> = self.uses_of(def).map(|u| u.span.clone()).collect();
        uses.sort_by_key(|s| s.start);
        self.defs
            .get(def)
            .map(|d| d.span.clone())
            .into_iter()
            .chain(uses)
            .collect()
    }

    /// The item `item` stands on, as the checker resolved it: a problem's gait or maneuver
    /// (`gait = …`), a gait's model or a maneuver's gait (`= kind base`).
    pub fn base_of(&self, item: DefId) -> Option<DefId> {
        let full = &self.defs.get(item)?.full;
        self.uses.iter().find_map(|u| match u.meaning {
            Meaning::Def(t)
                if t != item
                    && contains(full, u.span.start)
                    && matches!(self.defs.get(t).map(|x| x.kind), Some(DefKind::Item(_))) =>
            {
                Some(t)
            }
            _ => None,
        })
    }

    /// The model an item sees: itself, its gait's (a gait's base), its maneuver's gait's.
    pub fn model_of(&self, item: DefId) -> Option<DefId> {
        let mut cur = item;
        // problem → maneuver → gait → model: at most three links.
        for _ in 0..4 {
            match self.defs.get(cur)?.kind {
                DefKind::Item(Keyword::Model) => return Some(cur),
                DefKind::Item(_) => cur = self.base_of(cur)?,
                _ => return None,
            }
        }
        None
    }

    /// The names the resolver bound to `def` in the scopes it recorded, each once, with its
    /// value: a `let`'s or a declared parameter's own name; a declared state's, as the slot
    /// the model's equations read; a position's and its velocity's (`z`, `zd`).
    pub fn bindings_of(&self, def: DefId) -> Vec<&VisibleBinding> {
        let mut out: Vec<&VisibleBinding> = Vec::new();
        for b in self.scopes.iter().flat_map(|s| s.bindings.iter()) {
            if b.def == def && !out.iter().any(|o| o.name == b.name) {
                out.push(b);
            }
        }
        out
    }

    /// The declared name `name` of the declared model `item`: the definition of a name its
    /// statements declare, or of the position whose velocity the resolver binds to `name`.
    /// What the word of an entry (`accel z`, `der q`, `set zd`) names.
    pub fn declared_in(&self, item: DefId, name: &str) -> Option<DefId> {
        let full = &self.defs.get(item)?.full;
        let own = |id: DefId| {
            self.defs.get(id).is_some_and(|d| {
                d.kind == DefKind::Declared && d.refused.is_none() && d.item == Some(item)
            })
        };
        (0..self.defs.len())
            .find(|&id| own(id) && self.defs[id].name == name)
            .or_else(|| {
                self.scopes
                    .iter()
                    .filter(|s| contains(full, s.span.start))
                    .flat_map(|s| s.bindings.iter())
                    .find(|b| b.name == name && own(b.def))
                    .map(|b| b.def)
            })
    }

    /// The scope of the lowered expression that starts at `at` (the widest one there).
    pub fn scope_starting_at(&self, at: usize) -> Option<&ScopeRecord> {
        self.scopes
            .iter()
            .filter(|s| s.span.start == at)
            .max_by_key(|s| s.span.end)
    }

    /// The innermost recorded scope whose expression holds `at`.
    pub fn scope_at(&self, at: usize) -> Option<&ScopeRecord> {
        self.scopes
            .iter()
            .filter(|s| contains(&s.span, at))
            .min_by_key(|s| s.span.end - s.span.start)
    }

    /// Every name the checker accepts in `scope`, by the resolver's rules: the bindings in
    /// reach whose value may be used there, the model's constants, the place's variables
    /// (spring law, final apex, circle constants), the controls at step 0 a synergy may
    /// name, the reference values of the step's controls, the functions.
    pub fn names_in(&self, scope: &ScopeRecord) -> Vec<ValidName> {
        let place = scope.place.place();
        let allowed = |s: Slot| slot_allowed(s, place).is_ok();
        let mut out = Vec::new();
        let push = |text: String, kind: NameKind, dim: Option<Dim>, out: &mut Vec<ValidName>| {
            if !out.iter().any(|n: &ValidName| n.text == text) {
                out.push(ValidName { text, kind, dim });
            }
        };
        for b in &scope.bindings {
            let (expr, dim) = &b.value;
            if expr.slots().into_iter().all(allowed) {
                push(b.name.clone(), NameKind::Binding(b.def), *dim, &mut out);
            }
        }
        if scope.model {
            for (n, dim) in MODEL_CONSTS {
                push(n.to_string(), NameKind::ModelConstant, Some(dim), &mut out);
            }
        }
        let (criterion_like, has_centre) = match &scope.place {
            PlaceRecord::Criterion { has_centre } | PlaceRecord::ProblemLet { has_centre, .. } => {
                (true, *has_centre)
            }
            _ => (false, false),
        };
        if criterion_like {
            for a in ApexVar::ALL {
                push(a.name().into(), NameKind::Apex, Some(apex_dim(a)), &mut out);
            }
            if has_centre {
                for g in [GaitConst::CentreX, GaitConst::CentreY, GaitConst::Radius] {
                    push(
                        g.name().into(),
                        NameKind::GaitConstant,
                        Some(Dim::LENGTH),
                        &mut out,
                    );
                }
            }
        }
        if allowed(Slot::Ground) {
            push(
                "ground".into(),
                NameKind::Ground,
                Some(Dim::LENGTH),
                &mut out,
            );
        }
        if scope.place == PlaceRecord::Spring {
            push(
                "r".into(),
                NameKind::SpringVariable,
                Some(Dim::LENGTH),
                &mut out,
            );
            push(
                "k".into(),
                NameKind::SpringVariable,
                Some(Dim::STIFFNESS),
                &mut out,
            );
        }
        // A criterion names the reference values of a chart's controls (the actuation's
        // belong to problems that declare them, whose synergies and lets know them).
        let plain: Vec<Control> = Control::ALL
            .into_iter()
            .filter(|c| !c.is_actuation())
            .collect();
        let (step_controls, referenced): (&[Control], &[Control]) = match &scope.place {
            PlaceRecord::Synergy(c) | PlaceRecord::ProblemLet { controls: c, .. } => {
                (&c.chart, &c.chart)
            }
            _ => (&[], &plain),
        };
        for &c in step_controls {
            if allowed(Slot::Control { var: c, step: 0 }) {
                push(
                    format!("{}[0]", c.name()),
                    NameKind::Control(c),
                    Some(control_dim(c)),
                    &mut out,
                );
            }
        }
        for &c in referenced {
            if allowed(Slot::Reference(Reference::Control(c))) {
                push(
                    format!("{}*", c.name()),
                    NameKind::Reference,
                    Some(control_dim(c)),
                    &mut out,
                );
            }
        }
        if allowed(Slot::Reference(Reference::K)) {
            push(
                "k*".into(),
                NameKind::Reference,
                Some(Dim::STIFFNESS),
                &mut out,
            );
        }
        for f in FUNCTION_NAMES {
            if Func1::by_name(f).is_some() || Func2::by_name(f).is_some() {
                push(f.to_string(), NameKind::Function, None, &mut out);
            }
        }
        out
    }
}
