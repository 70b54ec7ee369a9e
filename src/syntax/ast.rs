//! The syntax tree of a .slip spec, exactly as written, with a byte span on every node.
//!
//! Owns the shape of the surface syntax only: no names are resolved, no units converted, no
//! numbers judged. The checker (src/check) gives the tree its meaning; nothing here may depend
//! on it.

use crate::diag::Span;
use serde::Serialize;

/// A name as written, with where.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

/// A unit as written after a number: factors `atom^power` joined by `/` (all after the first
/// are divided).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UnitAst {
    /// `(atom, power)` with the sign of the power already applied for divided factors.
    pub factors: Vec<(String, i32)>,
    pub text: String,
    pub span: Span,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
}

impl BinOp {
    pub fn symbol(self) -> &'static str {
        match self {
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
            BinOp::Pow => "^",
        }
    }

    /// Binding strength; unary minus sits between `* /` and `^` (so `-x^2 = -(x^2)`).
    pub fn precedence(self) -> u8 {
        match self {
            BinOp::Add | BinOp::Sub => 1,
            BinOp::Mul | BinOp::Div => 2,
            BinOp::Pow => 4,
        }
    }

    pub fn right_assoc(self) -> bool {
        self == BinOp::Pow
    }
}

/// Precedence of unary minus (see [`BinOp::precedence`]).
pub const NEG_PRECEDENCE: u8 = 3;

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
}

impl Expr {
    /// Every leaf of the expression (names, numbers, references, indexed controls) and every
    /// call (whose arguments follow it), in no particular order. Iterative: the parser bounds
    /// the depth, and an explicit stack keeps even that off the call stack.
    pub fn leaves(&self) -> Vec<&Expr> {
        let mut out = Vec::new();
        let mut stack = vec![self];
        // Each node is pushed once: the loop ends after visiting the finite tree.
        while let Some(x) = stack.pop() {
            match &x.kind {
                ExprKind::Neg(inner) => stack.push(inner),
                ExprKind::Binary { lhs, rhs, .. } => {
                    stack.push(lhs);
                    stack.push(rhs);
                }
                ExprKind::Call { args, .. } => {
                    out.push(x);
                    stack.extend(args.iter());
                }
                _ => out.push(x),
            }
        }
        out
    }
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum ExprKind {
    /// A number with an optional unit: `0.97 m`, `15`, `9.81 m/s^2`.
    Number {
        value: f64,
        unit: Option<UnitAst>,
    },
    /// A plain name: `leg`, `r`, `z`, a `let` binding, or an option word like `trajectory`.
    Name(String),
    /// A reference value: `theta*`, `k*` (the name without the star).
    Reference(String),
    /// A control variable at a step: `kd[1]`.
    Index {
        name: Ident,
        index: usize,
    },
    /// A control variable at a step given by a `for` loop's variable: `kd[j]`, `kc[j+1]`
    /// (`offset` 1). The checker replaces it by an [`ExprKind::Index`] for every step.
    LoopIndex {
        name: Ident,
        var: Ident,
        offset: i64,
    },
    /// A function call: `hypot(x, y)`.
    Call {
        func: Ident,
        args: Vec<Expr>,
    },
    Neg(Box<Expr>),
    Binary {
        op: BinOp,
        lhs: Box<Expr>,
        rhs: Box<Expr>,
    },
}

/// `let name = value`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Let {
    pub name: Ident,
    pub value: Expr,
    pub span: Span,
}

/// One line of a sub-block: an optional `label:` and a chain `e0 = e1 = ...` (one expression
/// for criteria, two or more for equations).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Entry {
    pub label: Option<Ident>,
    /// The word that says what a declared model's entry is (`accel`, `der`, `set`,
    /// `margin`), before its first side.
    pub word: Option<Ident>,
    pub sides: Vec<Expr>,
    pub span: Span,
    /// The `for` loop the entry is written in, if any (every entry of one loop carries a
    /// copy; the spans tell loops apart).
    pub repeat: Option<Box<Repeat>>,
}

/// `for var in from..to { … }`: the entries once for every `var` from `from` up to, not
/// including, `to`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Repeat {
    pub var: Ident,
    pub from: Bound,
    pub to: Bound,
    /// The whole loop, braces included.
    pub span: Span,
    /// `for var in from..to`, as written.
    pub header: Span,
}

/// A loop bound: a whole number, or a name (`horizon`) shifted by a whole number.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Bound {
    Int {
        value: usize,
        span: Span,
    },
    Name {
        name: Ident,
        offset: i64,
        span: Span,
    },
}

impl Bound {
    pub fn span(&self) -> &Span {
        match self {
            Bound::Int { span, .. } | Bound::Name { span, .. } => span,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Stmt {
    Let(Let),
    /// `[word] name = value, value, ...` (the word, `parameter`, `position`, `state`,
    /// `discrete`, `control` or `margin`, only in a declared model).
    Field {
        word: Option<Ident>,
        name: Ident,
        values: Vec<Expr>,
        span: Span,
    },
    /// `[word] name { entry ... }` (the word, `phase`, `event` or `section`, only in a
    /// declared model).
    Block {
        word: Option<Ident>,
        name: Ident,
        entries: Vec<Entry>,
        span: Span,
    },
}

impl Stmt {
    pub fn span(&self) -> &Span {
        match self {
            Stmt::Let(l) => &l.span,
            Stmt::Field { span, .. } | Stmt::Block { span, .. } => span,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Keyword {
    Model,
    Gait,
    Maneuver,
    Problem,
}

impl Keyword {
    pub fn as_str(self) -> &'static str {
        match self {
            Keyword::Model => "model",
            Keyword::Gait => "gait",
            Keyword::Maneuver => "maneuver",
            Keyword::Problem => "problem",
        }
    }
}

/// `keyword name [= kind base] { stmt ... }`
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Decl {
    pub keyword: Keyword,
    pub name: Ident,
    /// `= kind base`, e.g. `= fit sprinter` for a gait, `= lane_change neutral` for a maneuver.
    pub header: Option<(Ident, Ident)>,
    pub body: Vec<Stmt>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Item {
    Let(Let),
    Decl(Decl),
}

/// A whole spec: its items in source order.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Ast {
    pub items: Vec<Item>,
}
