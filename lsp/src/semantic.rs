//! Semantic tokens: highlighting from the syntax tree, for editors without a TextMate engine
//! (Neovim colours them by default). The token kinds follow `grammar/slip.pest` as the
//! TextMate grammar does: declaration keywords and `let`, declaration names, kinds, fields,
//! labels, names, reference values, controls, functions, numbers with their units, comments,
//! and `for` loops (keywords, the variable, the bounds and the `..` range operator). In a
//! declared model: its words (`parameter`, `phase`, `accel`, …) as keywords, the names it
//! declares by what they are (a control as a control, a parameter read-only, a margin as a
//! label), phases as namespaces, events and the section as events, an event's settings as
//! properties; a declared name where an expression uses it gets its kind from the checker's
//! table (what the name was resolved to).
//!
//! Owns the legend and the encoding (sorted, non-overlapping, UTF-16 relative positions). It
//! must not judge the spec: a token's kind is its place in the tree, never whether it checks.

use lsp_types::{SemanticToken, SemanticTokenModifier, SemanticTokenType, SemanticTokensLegend};
use slipc::check::symbols::{DefKind, Meaning};
use slipc::diag::Span;
use slipc::syntax::ast::{Bound, Expr, ExprKind, Ident, Item, Repeat, Stmt};

use crate::analysis::Analysis;

/// The legend's token types, in index order.
pub const TYPES: [SemanticTokenType; 13] = [
    SemanticTokenType::KEYWORD,
    SemanticTokenType::TYPE,
    SemanticTokenType::ENUM_MEMBER,
    SemanticTokenType::PROPERTY,
    SemanticTokenType::VARIABLE,
    SemanticTokenType::FUNCTION,
    SemanticTokenType::NUMBER,
    SemanticTokenType::COMMENT,
    SemanticTokenType::PARAMETER,
    SemanticTokenType::new("label"),
    SemanticTokenType::OPERATOR,
    SemanticTokenType::NAMESPACE,
    SemanticTokenType::EVENT,
];

const KEYWORD: u32 = 0;
const TYPE: u32 = 1;
const KIND: u32 = 2;
const PROPERTY: u32 = 3;
const VARIABLE: u32 = 4;
const FUNCTION: u32 = 5;
const NUMBER: u32 = 6;
const COMMENT: u32 = 7;
const CONTROL: u32 = 8;
const LABEL: u32 = 9;
const OPERATOR: u32 = 10;
const PHASE: u32 = 11;
const EVENT: u32 = 12;

/// Modifier bits: 1 declaration, 2 readonly (a reference value).
const DECLARATION: u32 = 1;
const READONLY: u32 = 2;

pub fn legend() -> SemanticTokensLegend {
    SemanticTokensLegend {
        token_types: TYPES.to_vec(),
        token_modifiers: vec![
            SemanticTokenModifier::DECLARATION,
            SemanticTokenModifier::READONLY,
        ],
    }
}

/// `(byte span, type, modifiers)` of every token, in source order, none overlapping.
pub fn raw_tokens(a: &Analysis) -> Vec<(Span, u32, u32)> {
    let mut out: Vec<(Span, u32, u32)> = Vec::new();
    let text = a.text.as_str();
    let word = |at: usize, w: &str| text.get(at..at + w.len()) == Some(w);
    let exprs = |out: &mut Vec<(Span, u32, u32)>, e: &Expr| {
        for leaf in e.leaves() {
            match &leaf.kind {
                ExprKind::Number { .. } => out.push((leaf.span.clone(), NUMBER, 0)),
                ExprKind::Name(_) => {
                    let (kind, mods) = declared_use(a, &leaf.span).unwrap_or((VARIABLE, 0));
                    out.push((leaf.span.clone(), kind, mods));
                }
                ExprKind::Reference(_) => out.push((leaf.span.clone(), VARIABLE, READONLY)),
                ExprKind::Index { name, .. } => {
                    out.push((name.span.clone(), CONTROL, 0));
                    let rest = name.span.end..leaf.span.end;
                    // `[n]`: the number between the brackets.
                    if let Some(open) = text.get(rest.clone()).and_then(|s| s.find('['))
                        && let Some(close) = text.get(rest.clone()).and_then(|s| s.find(']'))
                        && open + 1 < close
                    {
                        out.push((rest.start + open + 1..rest.start + close, NUMBER, 0));
                    }
                }
                ExprKind::LoopIndex { name, var, .. } => {
                    out.push((name.span.clone(), CONTROL, 0));
                    out.push((var.span.clone(), VARIABLE, 0));
                }
                ExprKind::Call { func, .. } => out.push((func.span.clone(), FUNCTION, 0)),
                ExprKind::Neg(_) | ExprKind::Binary { .. } => {}
            }
        }
    };
    let let_kw = |out: &mut Vec<(Span, u32, u32)>, at: usize| {
        if word(at, "let") {
            out.push((at..at + 3, KEYWORD, 0));
        }
    };
    for item in &a.ast.items {
        match item {
            Item::Let(l) => {
                let_kw(&mut out, l.span.start);
                out.push((l.name.span.clone(), VARIABLE, DECLARATION));
                exprs(&mut out, &l.value);
            }
            Item::Decl(d) => {
                let kw = d.keyword.as_str();
                if word(d.span.start, kw) {
                    out.push((d.span.start..d.span.start + kw.len(), KEYWORD, 0));
                }
                out.push((d.name.span.clone(), TYPE, DECLARATION));
                if let Some((kind, base)) = &d.header {
                    out.push((kind.span.clone(), KIND, 0));
                    out.push((base.span.clone(), TYPE, 0));
                }
                for s in &d.body {
                    match s {
                        Stmt::Let(l) => {
                            let_kw(&mut out, l.span.start);
                            out.push((l.name.span.clone(), VARIABLE, DECLARATION));
                            exprs(&mut out, &l.value);
                        }
                        Stmt::Field {
                            word, name, values, ..
                        } => {
                            match word {
                                Some(w) => {
                                    out.push((w.span.clone(), KEYWORD, 0));
                                    let kind = declared_kind(&w.name);
                                    out.push((name.span.clone(), kind.0, kind.1 | DECLARATION));
                                }
                                None => out.push((name.span.clone(), PROPERTY, 0)),
                            }
                            for v in values {
                                exprs(&mut out, v);
                            }
                        }
                        Stmt::Block {
                            word: Some(w),
                            name,
                            entries,
                            ..
                        } => {
                            out.push((w.span.clone(), KEYWORD, 0));
                            let kind = if w.name == "phase" { PHASE } else { EVENT };
                            out.push((name.span.clone(), kind, DECLARATION));
                            for e in entries {
                                worded_entry(&mut out, e.word.as_ref(), &e.sides);
                                for side in &e.sides {
                                    exprs(&mut out, side);
                                }
                            }
                        }
                        Stmt::Block {
                            word: None,
                            name,
                            entries,
                            ..
                        } => {
                            out.push((name.span.clone(), PROPERTY, 0));
                            let mut loops: Vec<&Span> = Vec::new();
                            for r in entries.iter().filter_map(|e| e.repeat.as_deref()) {
                                if !loops.contains(&&r.span) {
                                    loops.push(&r.span);
                                    repeat(&mut out, text, r);
                                }
                            }
                            for e in entries {
                                if let Some(l) = &e.label {
                                    out.push((l.span.clone(), LABEL, 0));
                                }
                                for side in &e.sides {
                                    exprs(&mut out, side);
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    // Comments: `#` to the end of the line (the language has no strings).
    for (i, _) in text.match_indices('#') {
        let end = text[i..].find('\n').map_or(text.len(), |n| i + n);
        let end = if text[..end].ends_with('\r') {
            end - 1
        } else {
            end
        };
        out.push((i..end, COMMENT, 0));
    }
    out.sort_by_key(|(s, _, _)| (s.start, s.end));
    // Drop anything overlapping an earlier token (a broken tree can repeat a span).
    let mut kept: Vec<(Span, u32, u32)> = Vec::with_capacity(out.len());
    for t in out {
        if t.0.start < t.0.end && kept.last().is_none_or(|k| k.0.end <= t.0.start) {
            kept.push(t);
        }
    }
    kept
}

/// The token of a name a declared model's statement declares, by its word.
fn declared_kind(word: &str) -> (u32, u32) {
    match word {
        "control" => (CONTROL, 0),
        "parameter" => (VARIABLE, READONLY),
        "margin" => (LABEL, 0),
        _ => (VARIABLE, 0),
    }
}

/// The token of a name an expression uses, when the checker resolved it to a name of a
/// declared model (a velocity is its position's: a state).
fn declared_use(a: &Analysis, span: &Span) -> Option<(u32, u32)> {
    let u = a.symbols.use_at(span.start).filter(|u| &u.span == span)?;
    let Meaning::Def(def) = u.meaning else {
        return None;
    };
    if a.symbols.defs.get(def)?.kind != DefKind::Declared {
        return None;
    }
    let (word, _) = a.declared_stmt(def)?;
    Some(declared_kind(word))
}

/// An entry of a declared model's block: its word (a keyword) and, for a margin, the name
/// it declares; without a word, the setting it starts with (`from`, `guard`, …), which comes
/// first and so wins over the name token its expression gives it, and the phase `from` and
/// `to` name or the word `direction` takes.
fn worded_entry(out: &mut Vec<(Span, u32, u32)>, word: Option<&Ident>, sides: &[Expr]) {
    let first = sides.first().map(|e| (&e.kind, &e.span));
    match (word, first) {
        (Some(w), Some((ExprKind::Name(_), span))) => {
            out.push((w.span.clone(), KEYWORD, 0));
            if w.name == "margin" {
                out.push((span.clone(), LABEL, DECLARATION));
            }
        }
        (Some(w), _) => out.push((w.span.clone(), KEYWORD, 0)),
        (None, Some((ExprKind::Name(key), span))) if sides.len() == 2 => {
            out.push((span.clone(), PROPERTY, 0));
            if let Some(v) = sides.get(1)
                && matches!(v.kind, ExprKind::Name(_))
            {
                match key.as_str() {
                    "from" | "to" => out.push((v.span.clone(), PHASE, 0)),
                    "direction" => out.push((v.span.clone(), KIND, 0)),
                    _ => {}
                }
            }
        }
        _ => {}
    }
}

/// `for j in 0..horizon {`: the keywords, the variable (a declaration), the bounds (a number,
/// or a name shifted by a number) and the range operator.
fn repeat(out: &mut Vec<(Span, u32, u32)>, text: &str, r: &Repeat) {
    let h = &r.header;
    if text.get(h.start..h.start + 3) == Some("for") {
        out.push((h.start..h.start + 3, KEYWORD, 0));
    }
    out.push((r.var.span.clone(), VARIABLE, DECLARATION));
    let from = r.from.span();
    if let Some(i) = text
        .get(r.var.span.end..from.start)
        .and_then(|s| s.find("in"))
    {
        let at = r.var.span.end + i;
        out.push((at..at + 2, KEYWORD, 0));
    }
    if let Some(i) = text
        .get(from.end..r.to.span().start)
        .and_then(|s| s.find(".."))
    {
        let at = from.end + i;
        out.push((at..at + 2, OPERATOR, 0));
    }
    for b in [&r.from, &r.to] {
        match b {
            Bound::Int { span, .. } => out.push((span.clone(), NUMBER, 0)),
            Bound::Name { name, span, offset } => {
                // `horizon`: the problem's field.
                out.push((name.span.clone(), PROPERTY, 0));
                if *offset != 0 {
                    // `horizon - 1`: the operator, then the number at the bound's end.
                    let rest = text.get(name.span.end..span.end).unwrap_or("");
                    if let Some(o) = rest.find(['+', '-']) {
                        let at = name.span.end + o;
                        out.push((at..at + 1, OPERATOR, 0));
                    }
                    let digits =
                        rest.len() - rest.trim_start_matches(|c: char| !c.is_ascii_digit()).len();
                    let at = name.span.end + digits;
                    if at < span.end {
                        out.push((at..span.end, NUMBER, 0));
                    }
                }
            }
        }
    }
}

/// The tokens in the protocol's relative encoding (UTF-16 columns; a token never spans
/// lines, as comments end at the line's end and names and numbers hold no newline).
pub fn tokens(a: &Analysis) -> Vec<SemanticToken> {
    let mut out = Vec::new();
    let (mut line, mut col) = (0u32, 0u32);
    for (span, kind, mods) in raw_tokens(a) {
        let start = a.index.position(&a.text, span.start);
        let end = a.index.position(&a.text, span.end);
        if end.line != start.line {
            continue;
        }
        let delta_line = start.line - line;
        let delta_start = if delta_line == 0 {
            start.character - col
        } else {
            start.character
        };
        out.push(SemanticToken {
            delta_line,
            delta_start,
            length: end.character - start.character,
            token_type: kind,
            token_modifiers_bitset: mods,
        });
        (line, col) = (start.line, start.character);
    }
    out
}
