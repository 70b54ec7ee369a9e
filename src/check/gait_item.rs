//! `gait NAME = KIND MODEL { ... }` and `maneuver NAME = KIND GAIT { ... }`: the items read
//! through a kind table of `spec.rs` (`GAIT_KINDS`, `MANEUVER_KINDS`), every field a constant in
//! SI with the model's constants in scope.
//!
//! Owns the header (a known kind, a base item of the right sort that passed its own checks) and
//! the kind's fields: unknown, missing, and for a gait exactly as many as periodicity leaves. It
//! must not solve the gait (`src/gait/`) or give a kind's values a meaning beyond the table's
//! `build`.

use super::resolve::{Place, Scope};
use super::{Checker, FieldDef, GAIT_KINDS, Gait, MANEUVER_KINDS, Maneuver, Values};
use crate::diag::{Code, Diagnostic, did_you_mean};
use crate::syntax::ast::{Decl, Keyword, Stmt};

impl Checker<'_> {
    /// Reads a kind's fields into SI values; `None` if any is wrong.
    fn kind_fields(
        &mut self,
        d: &Decl,
        table: &'static [FieldDef],
        exactly: Option<usize>,
        what: &str,
        model: Option<[f64; 3]>,
    ) -> Option<Vec<(&'static str, f64)>> {
        let fields = self.fields(d);
        let globals = std::mem::take(&mut self.globals);
        let mut locals = Vec::new();
        for s in &d.body {
            if let Stmt::Let(l) = s
                && let Some(b) = self.binding(l, &locals, &globals, model, Place::Constant)
            {
                locals.push(b);
            }
        }
        let scope = Scope {
            locals: &locals,
            globals: &globals,
            model,
            place: Place::Constant,
        };
        let mut values = Vec::new();
        let mut ok = true;
        for (n, s) in &fields {
            let Some(def) = table.iter().find(|f| f.name == n.name) else {
                let names: Vec<&str> = table.iter().map(|f| f.name).collect();
                self.unknown_field(n, what, &names);
                ok = false;
                continue;
            };
            match self
                .single(n, s)
                .and_then(|e| self.constant(e, def.name, def.dim, def.rule, &scope))
            {
                Some(v) => values.push((def.name, v)),
                None => ok = false,
            }
        }
        self.globals = globals;
        for def in table.iter().filter(|f| f.required) {
            if !fields.iter().any(|(n, _)| n.name == def.name) {
                self.missing(d, def.name, what);
                ok = false;
            }
        }
        if let Some(n) = exactly
            && ok
            && values.len() != n
        {
            let names: Vec<&str> = table.iter().map(|f| f.name).collect();
            self.err(
                Diagnostic::new(
                    Code::MissingField,
                    d.name.span.clone(),
                    format!(
                        "{what} `{}` needs exactly {n} of {}, found {}",
                        d.name.name,
                        names.join(", "),
                        values.len()
                    ),
                )
                .label("wrong number of fields")
                .hint("periodicity is one equation: the gait stage solves for the value left out"),
            );
            ok = false;
        }
        ok.then_some(values)
    }

    pub(super) fn gait(&mut self, d: &Decl) {
        let Some((kind, base)) = &d.header else {
            let kinds: Vec<&str> = GAIT_KINDS.iter().map(|k| k.keyword).collect();
            self.err(
                Diagnostic::new(
                    Code::MissingField,
                    d.name.span.clone(),
                    format!("gait `{}` needs a kind and a model", d.name.name),
                )
                .label("no `= kind model`")
                .hint(format!(
                    "write `gait {} = KIND MODEL {{ ... }}` with KIND one of {}",
                    d.name.name,
                    kinds.join(", ")
                )),
            );
            return;
        };
        // A gait of a declared model (declared_problem.rs).
        if let Some(m) = self.hybrids.iter().find(|m| m.name == base.name).cloned() {
            self.declared_gait(d, kind, &m);
            return;
        }
        if kind.name == super::declared_problem::DECLARED_GAIT_KIND {
            if self.models.iter().any(|(m, _)| m.name == base.name) {
                self.err(
                    Diagnostic::new(
                        Code::WrongSort,
                        base.span.clone(),
                        format!(
                            "`{}` is a built-in SLIP model; `periodic` gaits are for declared models",
                            base.name
                        ),
                    )
                    .label("a built-in model")
                    .hint("name a declared `model` (docs/models.md), or use a gait kind of the built-in SLIP"),
                );
                return;
            }
            // A declared model that failed its own checks, or a name that is no model.
            if !self.resolve_item(base, Keyword::Model, None) || self.decls.contains_key(&base.name)
            {
                return;
            }
        }
        let Some(def) = GAIT_KINDS.iter().find(|k| k.keyword == kind.name) else {
            let kinds: Vec<&str> = GAIT_KINDS.iter().map(|k| k.keyword).collect();
            let hint = did_you_mean(&kind.name, kinds.iter().copied())
                .or_else(|| Some(format!("gait kinds: {}", kinds.join(", "))));
            self.err(
                Diagnostic::new(
                    Code::UnknownKind,
                    kind.span.clone(),
                    format!("unknown gait kind `{}`", kind.name),
                )
                .label("not a gait kind")
                .maybe_hint(hint),
            );
            return;
        };
        if !self.resolve_item(base, Keyword::Model, None) {
            return;
        }
        // A model that failed its own checks has been reported already; checking the gait
        // against it would only add errors that follow from those.
        let Some(model) = self
            .models
            .iter()
            .find(|(m, _)| m.name == base.name)
            .map(|(_, c)| *c)
        else {
            return;
        };
        let what = format!("a {} gait", def.keyword);
        let Some(values) = self.kind_fields(d, def.fields, def.exactly, &what, Some(model)) else {
            return;
        };
        let params = (def.build)(&Values(&values));
        self.gaits.push((
            Gait {
                name: d.name.name.clone(),
                span: d.name.span.clone(),
                model: base.name.clone(),
                kind: def.kind,
                params,
            },
            def,
        ));
    }

    pub(super) fn maneuver(&mut self, d: &Decl) {
        let kinds: Vec<&str> = MANEUVER_KINDS.iter().map(|k| k.keyword).collect();
        let Some((kind, base)) = &d.header else {
            self.err(
                Diagnostic::new(
                    Code::MissingField,
                    d.name.span.clone(),
                    format!("maneuver `{}` needs a kind and a gait", d.name.name),
                )
                .label("no `= kind gait`")
                .hint(format!(
                    "write `maneuver {} = KIND GAIT {{ ... }}` with KIND one of {}",
                    d.name.name,
                    kinds.join(", ")
                )),
            );
            return;
        };
        let Some(def) = MANEUVER_KINDS.iter().find(|k| k.keyword == kind.name) else {
            let hint = did_you_mean(&kind.name, kinds.iter().copied())
                .or_else(|| Some(format!("maneuver kinds: {}", kinds.join(", "))));
            self.err(
                Diagnostic::new(
                    Code::UnknownKind,
                    kind.span.clone(),
                    format!("unknown maneuver kind `{}`", kind.name),
                )
                .label("not a maneuver kind")
                .maybe_hint(hint),
            );
            return;
        };
        if !self.resolve_item(base, Keyword::Gait, None) {
            return;
        }
        // A gait that failed its own checks has been reported already.
        let Some(model) = self
            .gaits
            .iter()
            .find(|(g, _)| g.name == base.name)
            .and_then(|(g, _)| self.models.iter().find(|(m, _)| m.name == g.model))
            .map(|(_, c)| *c)
        else {
            return;
        };
        let what = format!("a {} maneuver", def.keyword);
        let Some(values) = self.kind_fields(d, def.fields, None, &what, Some(model)) else {
            return;
        };
        let params = (def.build)(&Values(&values));
        self.maneuvers.push(Maneuver {
            name: d.name.name.clone(),
            gait: base.name.clone(),
            kind: def.kind,
            params,
        });
    }
}
