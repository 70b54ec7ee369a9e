//! `model NAME { mass, leg, gravity, spring }`: the SLIP's constants (paper §2.1) and its spring
//! law, `linear`, `air` or an expression of `r` and `k` that must be a force.
//!
//! Owns the model item's fields and the scope its `let`s and spring law see (`r`, `k` and the
//! model's constants). §2.1's requirements on a written law are decided in `spring.rs`, the
//! physics of the constants in `crate::model::Params::new`. It must not integrate, or check the
//! gaits that name the model (`gait_item.rs`).

use super::resolve::{Binding, Place, Scope};
use super::units::Dim;
use super::{Checker, Model, Spring, ValueRule, spring};
use crate::diag::{Code, Diagnostic};
use crate::expr::ExprLaw;
use crate::model::Params;
use crate::syntax::ast::{self, Decl, ExprKind, Stmt};

/// Fields of a model.
pub const MODEL_FIELDS: [&str; 4] = ["mass", "leg", "gravity", "spring"];

impl Checker<'_> {
    pub(super) fn model(&mut self, d: &Decl) {
        self.no_header(d);
        let fields = self.fields(d);
        let globals = std::mem::take(&mut self.globals);
        let mut consts = [f64::NAN; 3];
        let mut ok = true;
        let consts_scope = Scope {
            locals: &[],
            globals: &globals,
            model: None,
            place: Place::Constant,
        };
        for (i, (fname, dim)) in [
            ("mass", Dim::MASS),
            ("leg", Dim::LENGTH),
            ("gravity", Dim::ACCELERATION),
        ]
        .into_iter()
        .enumerate()
        {
            match fields.iter().find(|(n, _)| n.name == fname) {
                Some((n, s)) => match self
                    .single(n, s)
                    .and_then(|e| self.constant(e, fname, dim, ValueRule::Physical, &consts_scope))
                {
                    Some(v) => consts[i] = v,
                    None => ok = false,
                },
                None => {
                    self.missing(d, fname, "model");
                    ok = false;
                }
            }
        }
        for (n, _) in &fields {
            if !MODEL_FIELDS.contains(&n.name.as_str()) {
                self.unknown_field(n, "a model", &MODEL_FIELDS);
            }
        }
        let params = match Params::new(consts[0], consts[1], consts[2]) {
            Ok(p) => Some(p),
            Err(e) => {
                if ok {
                    self.err(Diagnostic::new(
                        Code::NonPhysical,
                        d.name.span.clone(),
                        e.to_string(),
                    ));
                }
                None
            }
        };
        let model_consts = params.map(|_| consts);
        // Model lets and the spring law see r, k and the model constants.
        let mut locals = Vec::new();
        let mut spring = Some(Spring::Linear);
        for s in &d.body {
            match s {
                Stmt::Let(l) => {
                    if let Some(b) = self.binding(l, &locals, &globals, model_consts, Place::Spring)
                    {
                        locals.push(b);
                    }
                }
                Stmt::Field { name, .. }
                    if name.name == "spring"
                        && fields
                            .iter()
                            .any(|(n, st)| n.name == "spring" && std::ptr::eq(*st, s)) =>
                {
                    spring = self
                        .single(name, s)
                        .and_then(|e| self.spring(e, &locals, &globals, model_consts, params));
                }
                _ => {}
            }
        }
        self.globals = globals;
        if let (Some(params), Some(spring)) = (params, spring) {
            self.models.push((
                Model {
                    name: d.name.name.clone(),
                    params,
                    spring,
                },
                consts,
            ));
        }
    }

    fn spring(
        &mut self,
        e: &ast::Expr,
        locals: &[Binding],
        globals: &[Binding],
        model: Option<[f64; 3]>,
        params: Option<Params>,
    ) -> Option<Spring> {
        if let ExprKind::Name(n) = &e.kind
            && !locals.iter().chain(globals).any(|b| &b.name == n)
        {
            match n.as_str() {
                "linear" => return Some(Spring::Linear),
                "air" => return Some(Spring::Air),
                _ => {}
            }
        }
        let scope = Scope {
            locals,
            globals,
            model,
            place: Place::Spring,
        };
        let (expr, d) = self.lowerer().lower(e, &scope)?;
        if let Some(d) = d
            && d != Dim::FORCE
        {
            self.err(
                Diagnostic::new(
                    Code::Dimension,
                    e.span.clone(),
                    format!("a spring law must be a force (N), found {d}"),
                )
                .label("not a force")
                .hint("with r in m and k in N/m, `k * (leg - r)` is a force"),
            );
            return None;
        }
        let law = ExprLaw { expr };
        let params = params?;
        if let Err((code, msg)) = spring::check_law(&law, &params) {
            self.err(Diagnostic::new(code, e.span.clone(), msg).label("this law").hint("paper §2.1: f must be positive on (0, leg), decreasing in r, increasing in k, and 0 at r = leg"));
            return None;
        }
        Some(Spring::Expr(law))
    }
}
