//! Text → [`Ast`]: splits the spec into top-level items, parses each with the pest grammar
//! (`grammar/slip.pest`) and builds the tree with spans.
//!
//! Owns error recovery and the guarantees that the parser never panics and never overflows
//! the stack: nesting is measured on the raw text before pest sees it, and operator chains are
//! folded iteratively (shunting-yard) with a depth bound. It must not resolve names or judge
//! values; that is the checker's job.

use super::ast::*;
use crate::diag::{Code, Diagnostic, Diagnostics, Span};
use pest::Parser;
use pest::iterators::Pair;

#[derive(pest_derive::Parser)]
#[grammar = "../grammar/slip.pest"]
struct SlipParser;

/// Deepest nesting of parentheses and brackets the parser accepts.
pub const MAX_NESTING: usize = 64;
/// Deepest expression tree (operators stacked on operators) the parser builds.
pub const MAX_EXPR_DEPTH: usize = 256;

/// Largest spec the parser reads, in bytes (1 MiB; the specs in `specs/` are about 1 KB).
/// pest holds about a hundred bytes per input byte before the operation (`E0106`) and depth
/// (`E0102`) limits apply, so a spec beyond this is refused (`E0107`) before pest sees it.
pub const MAX_SOURCE_BYTES: usize = 1 << 20;

/// The byte order mark some editors write first; a spec may start with it (it is skipped).
pub const BOM: char = '\u{feff}';

const TOP_KEYWORDS: [&str; 5] = ["model", "gait", "maneuver", "problem", "let"];

/// Parse a whole spec. Returns every syntax error found (at most one per top-level item).
pub fn parse(source: &str) -> Result<Ast, Diagnostics> {
    let (ast, errors) = parse_partial(source);
    if errors.is_empty() {
        Ok(ast)
    } else {
        Err(Diagnostics(errors))
    }
}

/// Parse what can be parsed: the items that are well formed, and the errors of the others.
pub fn parse_partial(source: &str) -> (Ast, Vec<Diagnostic>) {
    let mut ast = Ast::default();
    let mut errors = Vec::new();
    if source.len() > MAX_SOURCE_BYTES {
        return (ast, vec![too_large()]);
    }
    // A byte order mark first is skipped: spans stay offsets into `source`.
    let skip = if source.starts_with(BOM) {
        BOM.len_utf8()
    } else {
        0
    };
    if let Some(at) = source
        .char_indices()
        .skip(usize::from(skip > 0))
        .find(|(_, c)| c.is_control() && !matches!(c, '\n' | '\r' | '\t'))
        .map(|(i, _)| i)
    {
        let d = Diagnostic::new(Code::NotText, at..at + 1, "the file is not a text spec")
            .label("control character")
            .hint("a .slip spec is UTF-8 text; is this the right file?");
        return (ast, vec![d]);
    }
    for chunk in split_items(&source[skip..]) {
        let chunk = chunk.start + skip..chunk.end + skip;
        let text = &source[chunk.clone()];
        if let Some(d) = nesting_error(text, chunk.start) {
            errors.push(d);
            continue;
        }
        match SlipParser::parse(Rule::items, text) {
            Ok(pairs) => {
                for p in pairs {
                    let builder = Builder {
                        base: chunk.start,
                        errors: &mut errors,
                    };
                    if let Some(item) = builder.item(p) {
                        ast.items.push(item);
                    }
                }
            }
            Err(e) => errors.push(syntax_error(&e, text, chunk.start)),
        }
    }
    if ast.items.is_empty() && errors.is_empty() {
        errors.push(
            Diagnostic::new(
                Code::Empty,
                0..source.len().min(1),
                "the spec declares nothing",
            )
            .hint("start with a `model`, then a `gait` and a `problem` (see docs/language.md)"),
        );
    }
    (ast, errors)
}

/// The `E0107` diagnostic of a spec beyond [`MAX_SOURCE_BYTES`].
pub fn too_large() -> Diagnostic {
    Diagnostic::new(
        Code::SourceTooLarge,
        0..0,
        format!("the spec is larger than the limit of {MAX_SOURCE_BYTES} bytes (1 MiB)"),
    )
    .label("not parsed")
    .hint("a spec is a few kilobytes; is this the right file?")
}

/// Byte ranges of the top-level items. A new item starts at a line whose first word is a
/// top-level keyword followed by a name, when braces are balanced, or at column 0 whatever
/// the braces say (so a missing `}` costs one item, not the rest of the file).
fn split_items(source: &str) -> Vec<Span> {
    let bytes = source.as_bytes();
    let mut starts = Vec::new();
    let mut depth: i64 = 0;
    let mut i = 0;
    let mut line_start = true;
    let mut indent = 0;
    while i < bytes.len() {
        let c = bytes[i];
        if line_start && (c == b' ' || c == b'\t') {
            indent += 1;
            i += 1;
            continue;
        }
        if line_start {
            line_start = false;
            // `let` also starts statements inside blocks, so only braces decide for it.
            let is_let = source[i..].starts_with("let");
            if starts_item(&source[i..]) && (depth <= 0 || (indent == 0 && !is_let)) {
                starts.push(i);
                depth = 0;
            }
        }
        match c {
            b'#' => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
                continue;
            }
            b'\n' => {
                line_start = true;
                indent = 0;
            }
            b'{' => depth += 1,
            b'}' => depth -= 1,
            _ => {}
        }
        i += 1;
    }
    let mut spans = Vec::new();
    // Text before the first item is parsed too, unless it is only blanks and comments.
    let first = starts.first().copied().unwrap_or(source.len());
    if !is_blank(&source[..first]) {
        spans.push(0..first);
    }
    for (k, &s) in starts.iter().enumerate() {
        let e = starts.get(k + 1).copied().unwrap_or(source.len());
        spans.push(s..e);
    }
    spans
}

fn starts_item(rest: &str) -> bool {
    TOP_KEYWORDS.iter().any(|kw| {
        rest.strip_prefix(kw).is_some_and(|after| {
            let trimmed = after.trim_start_matches([' ', '\t']);
            after.len() > trimmed.len()
                && trimmed
                    .chars()
                    .next()
                    .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        })
    })
}

fn is_blank(text: &str) -> bool {
    text.lines().all(|l| {
        let t = l.trim();
        t.is_empty() || t.starts_with('#')
    })
}

fn nesting_error(text: &str, base: usize) -> Option<Diagnostic> {
    let mut depth = 0usize;
    let mut in_comment = false;
    for (i, c) in text.char_indices() {
        match c {
            '#' => in_comment = true,
            '\n' => in_comment = false,
            '(' | '[' if !in_comment => {
                depth += 1;
                if depth > MAX_NESTING {
                    return Some(too_deep(base + i));
                }
            }
            ')' | ']' if !in_comment => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    None
}

fn too_deep(at: usize) -> Diagnostic {
    Diagnostic::new(
        Code::TooDeep,
        at..at + 1,
        format!("expression nests deeper than {MAX_NESTING} levels"),
    )
    .label("too deep")
    .hint("split the expression with `let` bindings")
}

fn rule_name(rule: Rule) -> Option<&'static str> {
    Some(match rule {
        Rule::expr | Rule::primary | Rule::paren | Rule::call | Rule::indexed => "an expression",
        Rule::ident | Rule::reference | Rule::callee | Rule::indexee => "a name",
        Rule::number | Rule::quantity | Rule::int => "a number",
        Rule::unit | Rule::unit_atom | Rule::unit_factor => "a unit",
        Rule::unit_power => "a unit power",
        Rule::keyword | Rule::decl => "`model`, `gait`, `maneuver` or `problem`",
        Rule::let_stmt
        | Rule::field
        | Rule::block
        | Rule::stmt
        | Rule::decl_word
        | Rule::block_word => "a field (`name = value`), a block or `}`",
        Rule::entry | Rule::label | Rule::entry_word => "an equation, an expression or `}`",
        Rule::header => "`= kind base`",
        Rule::add | Rule::sub | Rule::mul | Rule::div | Rule::pow => "an operator",
        Rule::neg => "`-`",
        Rule::EOI => "end of input",
        _ => return None,
    })
}

fn syntax_error(e: &pest::error::Error<Rule>, text: &str, base: usize) -> Diagnostic {
    use pest::error::{ErrorVariant, InputLocation};
    let pos = match e.location {
        InputLocation::Pos(p) => p,
        InputLocation::Span((a, _)) => a,
    };
    let mut expected: Vec<String> = Vec::new();
    if let ErrorVariant::ParsingError { positives, .. } = &e.variant {
        for r in positives {
            if let Some(n) = rule_name(*r) {
                expected.push(n.to_string());
            }
        }
    }
    expected.sort();
    expected.dedup();
    let found = found_at(text, pos);
    let message = if expected.is_empty() {
        format!("unexpected {found}")
    } else {
        format!("expected {}, found {found}", join_or(&expected))
    };
    let end = pos
        + text[pos..]
            .chars()
            .next()
            .filter(|c| !c.is_whitespace())
            .map_or(0, char::len_utf8);
    let hint = syntax_hint(text, pos);
    Diagnostic::new(Code::Syntax, base + pos..base + end, message)
        .label("here")
        .maybe_hint(hint)
}

fn join_or(items: &[String]) -> String {
    match items.len() {
        0 => String::new(),
        1 => items[0].clone(),
        n => format!("{} or {}", items[..n - 1].join(", "), items[n - 1]),
    }
}

fn found_at(text: &str, pos: usize) -> String {
    let rest = &text[pos..];
    match rest.chars().next() {
        None => "end of input".into(),
        Some(c) if c.is_whitespace() => "end of line".into(),
        Some(_) => {
            let word: String = rest
                .chars()
                .take_while(|c| !c.is_whitespace())
                .take(20)
                .collect();
            format!("`{word}`")
        }
    }
}

fn syntax_hint(text: &str, pos: usize) -> Option<String> {
    let rest = &text[pos..];
    let word: String = rest
        .chars()
        .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
        .collect();
    if !word.is_empty() && !TOP_KEYWORDS.contains(&word.as_str()) {
        let at_line_start = text[..pos]
            .rsplit('\n')
            .next()
            .is_some_and(|l| l.trim().is_empty());
        if at_line_start && let Some(h) = crate::diag::did_you_mean(&word, TOP_KEYWORDS) {
            return Some(h);
        }
    }
    if rest.starts_with('=') {
        return Some(
            "is a value missing before this? statements end at a new line or `;`, but an \
             expression may continue on the next line"
                .into(),
        );
    }
    let before = text[..pos].trim_end();
    if before.chars().last().is_some_and(|c| c.is_ascii_digit())
        && rest.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
    {
        return Some(
            "units are kg, m, cm, mm, km, s, ms, N, kN, rad, deg and their quotients and powers \
             (`m/s^2`); to multiply by a name write `*`"
                .into(),
        );
    }
    if rest.is_empty() && text.matches('{').count() > text.matches('}').count() {
        return Some("a `}` is missing".into());
    }
    None
}

/// Turns pest pairs into the tree. `base` shifts chunk offsets to file offsets.
struct Builder<'e> {
    base: usize,
    errors: &'e mut Vec<Diagnostic>,
}

impl Builder<'_> {
    /// The node's span without the blanks and comments pest lets trail after it.
    fn span(&self, p: &Pair<Rule>) -> Span {
        let s = p.as_span();
        let start = self.base + s.start();
        start..start + trimmed_len(p.as_str())
    }

    fn ident(&self, p: Pair<Rule>) -> Ident {
        Ident {
            name: p.as_str().to_string(),
            span: self.span(&p),
        }
    }

    fn item(mut self, p: Pair<Rule>) -> Option<Item> {
        match p.as_rule() {
            Rule::let_stmt => self.let_stmt(p).map(Item::Let),
            Rule::decl => self.decl(p).map(Item::Decl),
            _ => None,
        }
    }

    fn decl(&mut self, p: Pair<Rule>) -> Option<Decl> {
        let span = self.span(&p);
        let mut inner = p.into_inner();
        let keyword = match inner.next()?.as_str().trim() {
            "model" => Keyword::Model,
            "gait" => Keyword::Gait,
            "maneuver" => Keyword::Maneuver,
            _ => Keyword::Problem,
        };
        let name = self.ident(inner.next()?);
        let mut header = None;
        let mut body = Vec::new();
        for q in inner {
            match q.as_rule() {
                Rule::header => {
                    let mut h = q.into_inner();
                    let kind = self.ident(h.next()?);
                    let base = self.ident(h.next()?);
                    header = Some((kind, base));
                }
                _ => body.extend(self.stmt(q)),
            }
        }
        Some(Decl {
            keyword,
            name,
            header,
            body,
            span,
        })
    }

    fn stmt(&mut self, p: Pair<Rule>) -> Option<Stmt> {
        let span = self.span(&p);
        match p.as_rule() {
            Rule::let_stmt => self.let_stmt(p).map(Stmt::Let),
            Rule::field => {
                let mut inner = p.into_inner().peekable();
                let word = inner
                    .next_if(|q| q.as_rule() == Rule::decl_word)
                    .map(|q| self.ident(q));
                let name = self.ident(inner.next()?);
                let values = inner.filter_map(|q| self.expr(q, 0)).collect();
                Some(Stmt::Field {
                    word,
                    name,
                    values,
                    span,
                })
            }
            Rule::block => {
                let mut inner = p.into_inner().peekable();
                let word = inner
                    .next_if(|q| q.as_rule() == Rule::block_word)
                    .map(|q| self.ident(q));
                let name = self.ident(inner.next()?);
                let mut entries = Vec::new();
                for q in inner {
                    if q.as_rule() == Rule::repeat {
                        entries.extend(self.repeat(q)?);
                    } else if let Some(e) = self.entry(q) {
                        entries.push(e);
                    }
                }
                Some(Stmt::Block {
                    word,
                    name,
                    entries,
                    span,
                })
            }
            _ => None,
        }
    }

    fn let_stmt(&mut self, p: Pair<Rule>) -> Option<Let> {
        let span = self.span(&p);
        let mut inner = p.into_inner().filter(|q| q.as_rule() != Rule::let_kw);
        let name = self.ident(inner.next()?);
        let value = self.expr(inner.next()?, 0)?;
        Some(Let { name, value, span })
    }

    fn entry(&mut self, p: Pair<Rule>) -> Option<Entry> {
        let span = self.span(&p);
        let mut label = None;
        let mut word = None;
        let mut sides = Vec::new();
        for q in p.into_inner() {
            match q.as_rule() {
                Rule::label => label = q.into_inner().next().map(|i| self.ident(i)),
                Rule::entry_word => word = Some(self.ident(q)),
                _ => sides.push(self.expr(q, 0)?),
            }
        }
        Some(Entry {
            label,
            word,
            sides,
            span,
            repeat: None,
        })
    }

    /// `for var in from..to { entry … }`: the entries, each carrying the loop.
    fn repeat(&mut self, p: Pair<Rule>) -> Option<Vec<Entry>> {
        let span = self.span(&p);
        let mut inner = p
            .into_inner()
            .filter(|q| !matches!(q.as_rule(), Rule::for_kw | Rule::in_kw));
        let var = self.ident(inner.next()?);
        let range = inner.next()?;
        let header = span.start..self.span(&range).end;
        let mut bounds = range.into_inner();
        let from = self.bound(bounds.next()?)?;
        let to = self.bound(bounds.next()?)?;
        let repeat = Repeat {
            var,
            from,
            to,
            span,
            header,
        };
        let mut entries = Vec::new();
        for q in inner {
            let mut e = self.entry(q)?;
            e.repeat = Some(Box::new(repeat.clone()));
            entries.push(e);
        }
        if entries.is_empty() {
            self.errors.push(
                Diagnostic::new(
                    Code::Syntax,
                    repeat.header.clone(),
                    "a `for` loop without entries",
                )
                .label("repeats nothing")
                .hint("write the synergies it repeats inside its braces, e.g. `kc[j] = k*`"),
            );
            return None;
        }
        Some(entries)
    }

    fn bound(&mut self, p: Pair<Rule>) -> Option<Bound> {
        let span = self.span(&p);
        let mut inner = p.into_inner();
        let first = inner.next()?;
        if first.as_rule() == Rule::int {
            let value = self.whole(&first)?;
            return Some(Bound::Int { value, span });
        }
        let name = self.ident(first);
        let offset = self.offset(&mut inner)?;
        Some(Bound::Name { name, offset, span })
    }

    /// `(+|-) int` after a name, as a signed shift (0 when absent).
    fn offset(&mut self, inner: &mut pest::iterators::Pairs<Rule>) -> Option<i64> {
        let Some(op) = inner.next() else {
            return Some(0);
        };
        let n = inner.next()?;
        let v = i64::try_from(self.whole(&n)?).ok()?;
        Some(if op.as_rule() == Rule::sub { -v } else { v })
    }

    /// A whole number that fits a step index.
    fn whole(&mut self, p: &Pair<Rule>) -> Option<usize> {
        match p.as_str().parse::<usize>() {
            Ok(v) if v <= 1_000_000 => Some(v),
            _ => {
                self.errors.push(
                    Diagnostic::new(Code::NumberRange, self.span(p), "step index too large")
                        .label("index")
                        .hint("steps are numbered 0, 1, ... up to the horizon minus one"),
                );
                None
            }
        }
    }

    /// Folds `neg* primary (op neg* primary)*` with an explicit operator stack, so long
    /// chains cost heap, not native stack. `nest` counts enclosing parentheses and calls.
    fn expr(&mut self, p: Pair<Rule>, nest: usize) -> Option<Expr> {
        enum Op {
            Neg(usize),
            Bin(BinOp),
        }
        fn prec(op: &Op) -> u8 {
            match op {
                Op::Neg(_) => NEG_PRECEDENCE,
                Op::Bin(b) => b.precedence(),
            }
        }
        let mut out: Vec<(Expr, usize)> = Vec::new();
        let mut ops: Vec<Op> = Vec::new();
        let mut too_deep_at = None;
        // Pops one operator into `out`; depth tracks tree height to bound later recursion.
        let reduce = |out: &mut Vec<(Expr, usize)>, op: Op| -> Option<usize> {
            match op {
                Op::Neg(start) => {
                    let (e, d) = out.pop()?;
                    let span = start..e.span.end;
                    out.push((
                        Expr {
                            kind: ExprKind::Neg(Box::new(e)),
                            span,
                        },
                        d + 1,
                    ));
                    Some(d + 1)
                }
                Op::Bin(b) => {
                    let (rhs, dr) = out.pop()?;
                    let (lhs, dl) = out.pop()?;
                    let span = lhs.span.start..rhs.span.end;
                    let d = dl.max(dr) + 1;
                    out.push((
                        Expr {
                            kind: ExprKind::Binary {
                                op: b,
                                lhs: Box::new(lhs),
                                rhs: Box::new(rhs),
                            },
                            span,
                        },
                        d,
                    ));
                    Some(d)
                }
            }
        };
        for q in p.into_inner() {
            let op = match q.as_rule() {
                Rule::neg => {
                    ops.push(Op::Neg(self.span(&q).start));
                    continue;
                }
                Rule::add => BinOp::Add,
                Rule::sub => BinOp::Sub,
                Rule::mul => BinOp::Mul,
                Rule::div => BinOp::Div,
                Rule::pow => BinOp::Pow,
                _ => {
                    let (e, d) = self.primary(q, nest)?;
                    out.push((e, d));
                    continue;
                }
            };
            while let Some(top) = ops.last() {
                let pt = prec(top);
                let pb = op.precedence();
                let pops = match top {
                    Op::Neg(_) => pt > pb,
                    Op::Bin(_) => pt > pb || (pt == pb && !op.right_assoc()),
                };
                if !pops {
                    break;
                }
                let top = ops.pop()?;
                if reduce(&mut out, top)? > MAX_EXPR_DEPTH {
                    too_deep_at = out.last().map(|(e, _)| e.span.start);
                    break;
                }
            }
            if too_deep_at.is_some() {
                break;
            }
            ops.push(Op::Bin(op));
        }
        while too_deep_at.is_none() {
            let Some(top) = ops.pop() else { break };
            if reduce(&mut out, top)? > MAX_EXPR_DEPTH {
                too_deep_at = out.last().map(|(e, _)| e.span.start);
            }
        }
        // Stop as soon as the tree is too tall: a taller one would cost stack to drop.
        if let Some(at) = too_deep_at {
            self.errors.push(
                Diagnostic::new(
                    Code::TooDeep,
                    at..at + 1,
                    format!("expression is more than {MAX_EXPR_DEPTH} operators deep"),
                )
                .label("too deep")
                .hint("split the expression with `let` bindings"),
            );
            return None;
        }
        let (e, _) = out.pop()?;
        Some(e)
    }

    fn primary(&mut self, p: Pair<Rule>, nest: usize) -> Option<(Expr, usize)> {
        let span = self.span(&p);
        if nest > MAX_NESTING {
            self.errors.push(too_deep(span.start));
            return None;
        }
        let kind = match p.as_rule() {
            Rule::quantity => return self.quantity(p).map(|e| (e, 1)),
            Rule::ident => ExprKind::Name(p.as_str().to_string()),
            Rule::reference => ExprKind::Reference(p.as_str().trim_end_matches('*').to_string()),
            Rule::indexed => {
                let mut inner = p.into_inner();
                let name = self.ident(inner.next()?);
                let idx = inner.next()?;
                if idx.as_rule() == Rule::loop_index {
                    let mut li = idx.into_inner();
                    let var = self.ident(li.next()?);
                    let offset = self.offset(&mut li)?;
                    return Some((
                        Expr {
                            kind: ExprKind::LoopIndex { name, var, offset },
                            span,
                        },
                        1,
                    ));
                }
                let index = match idx.as_str().parse::<usize>() {
                    Ok(i) => i,
                    Err(_) => {
                        self.errors.push(
                            Diagnostic::new(
                                Code::NumberRange,
                                self.span(&idx),
                                "step index too large",
                            )
                            .label("index")
                            .hint("steps are numbered 0, 1, ... up to the horizon minus one"),
                        );
                        return None;
                    }
                };
                ExprKind::Index { name, index }
            }
            Rule::call => {
                let mut inner = p.into_inner();
                let func = self.ident(inner.next()?);
                let mut args = Vec::new();
                let mut depth = 1;
                for a in inner {
                    let e = self.expr(a, nest + 1)?;
                    depth = depth.max(expr_depth_hint(&e));
                    args.push(e);
                }
                return Some((
                    Expr {
                        kind: ExprKind::Call { func, args },
                        span,
                    },
                    depth + 1,
                ));
            }
            Rule::paren => {
                let inner = p.into_inner().next()?;
                let mut e = self.expr(inner, nest + 1)?;
                // Parentheses leave no node (the tree's shape says what they said), but the
                // span keeps them so that text cut from it stays balanced.
                e.span = span;
                let d = expr_depth_hint(&e);
                return Some((e, d));
            }
            _ => return None,
        };
        Some((Expr { kind, span }, 1))
    }

    fn quantity(&mut self, p: Pair<Rule>) -> Option<Expr> {
        let span = self.span(&p);
        let mut inner = p.into_inner();
        let num = inner.next()?;
        let value: f64 = match num.as_str().parse() {
            Ok(v) => v,
            Err(_) => {
                self.errors.push(Diagnostic::new(
                    Code::Syntax,
                    self.span(&num),
                    "malformed number",
                ));
                return None;
            }
        };
        if !value.is_finite() {
            self.errors.push(
                Diagnostic::new(Code::NumberRange, self.span(&num), "number is too large")
                    .label("overflows to infinity")
                    .hint("numbers are 64-bit floats: at most about 1.8e308"),
            );
            return None;
        }
        let unit = match inner.next() {
            Some(u) => Some(self.unit(u)?),
            None => None,
        };
        Some(Expr {
            kind: ExprKind::Number { value, unit },
            span,
        })
    }

    fn unit(&mut self, p: Pair<Rule>) -> Option<UnitAst> {
        let span = self.span(&p);
        let text = p.as_str().to_string();
        let mut factors = Vec::new();
        for (k, f) in p.into_inner().enumerate() {
            let fspan = self.span(&f);
            let mut fi = f.into_inner();
            let atom = fi.next()?.as_str().to_string();
            let power = match fi.next() {
                Some(pw) => match pw.as_str().parse::<i32>() {
                    Ok(v) if v.abs() <= 9 => v,
                    _ => {
                        self.errors.push(
                            Diagnostic::new(Code::BadUnit, fspan, "unit power out of range")
                                .label("power")
                                .hint("unit powers are whole numbers from -9 to 9"),
                        );
                        return None;
                    }
                },
                None => 1,
            };
            factors.push((atom, if k == 0 { power } else { -power }));
        }
        Some(UnitAst {
            factors,
            text,
            span,
        })
    }
}

/// Length of `text` once trailing blanks and comments are cut off.
fn trimmed_len(text: &str) -> usize {
    let mut t = text.trim_end();
    loop {
        let line_start = t.rfind('\n').map_or(0, |i| i + 1);
        match t[line_start..].find('#') {
            Some(h) => t = t[..line_start + h].trim_end(),
            None => return t.len(),
        }
    }
}

/// Height of an already built tree, bounded by construction (see `MAX_EXPR_DEPTH`), so this
/// recursion is safe.
fn expr_depth_hint(e: &Expr) -> usize {
    match &e.kind {
        ExprKind::Neg(a) => 1 + expr_depth_hint(a),
        ExprKind::Binary { lhs, rhs, .. } => 1 + expr_depth_hint(lhs).max(expr_depth_hint(rhs)),
        ExprKind::Call { args, .. } => 1 + args.iter().map(expr_depth_hint).max().unwrap_or(0),
        _ => 1,
    }
}

/// A lone quantity as a command line writes one (`5cm`, `-0.03 m/s`, `27deg`, `0.05`): its
/// number (sign applied) and unit, or a diagnostic whose span is a byte range of `text`.
/// The grammar's own `quantity` rule reads it, so the command line and the spec agree on
/// what a unit is.
pub fn parse_quantity(text: &str) -> Result<(f64, Option<UnitAst>), Diagnostic> {
    let body = text.trim_start();
    let lead = text.len() - body.len();
    let (sign, rest, at) = match body.strip_prefix('-') {
        Some(r) => (
            -1.0,
            r.trim_start(),
            lead + 1 + (r.len() - r.trim_start().len()),
        ),
        None => match body.strip_prefix('+') {
            Some(r) => (
                1.0,
                r.trim_start(),
                lead + 1 + (r.len() - r.trim_start().len()),
            ),
            None => (1.0, body, lead),
        },
    };
    let rest = rest.trim_end();
    let not_number = |end: usize| {
        Diagnostic::new(Code::Syntax, at..end.max(at + 1), "expected a number")
            .label("expected a number, e.g. `0.05`, `5cm`, `27deg`")
    };
    let pair = match SlipParser::parse(Rule::quantity, rest) {
        Ok(mut pairs) => pairs.next().ok_or_else(|| not_number(text.len()))?,
        Err(_) => return Err(not_number(text.len())),
    };
    let used = pair.as_str().len();
    if used < rest.len() {
        let tail = &rest[used..];
        let d = Diagnostic::new(
            Code::BadUnit,
            at + used..at + rest.len(),
            format!("`{tail}` is not a unit"),
        )
        .label("not a unit");
        return Err(d);
    }
    let mut errors = Vec::new();
    let built = Builder {
        base: at,
        errors: &mut errors,
    }
    .quantity(pair);
    match (built, errors.pop()) {
        (_, Some(d)) => Err(d),
        (
            Some(Expr {
                kind: ExprKind::Number { value, unit },
                ..
            }),
            None,
        ) => Ok((sign * value, unit)),
        _ => Err(not_number(text.len())),
    }
}

/// Whether `text` is one value or a comma-separated list of them, as a field takes (for
/// `--set NAME=VALUE`): the number of values, or a syntax diagnostic located in `text`.
pub fn parse_values(text: &str) -> Result<usize, Diagnostic> {
    if let Some(d) = nesting_error(text, 0) {
        return Err(d);
    }
    if let Some(at) = text.find(['\n', '\r', '#', ';']) {
        return Err(Diagnostic::new(
            Code::Syntax,
            at..at + 1,
            "a value set on the command line is one line of expressions, without `;` or comments",
        )
        .label("not allowed here"));
    }
    match SlipParser::parse(Rule::values, text) {
        Ok(pairs) => Ok(pairs.filter(|p| p.as_rule() == Rule::expr).count()),
        Err(e) => Err(syntax_error(&e, text, 0)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn precedence_and_units() {
        let ast = parse("let a = -x^2 * 3 m/s^2 + 2^-1").unwrap_or_default();
        let Some(Item::Let(l)) = ast.items.first() else {
            panic!("no let parsed")
        };
        let ExprKind::Binary {
            op: BinOp::Add,
            lhs,
            ..
        } = &l.value.kind
        else {
            panic!("top is not +")
        };
        assert!(matches!(lhs.kind, ExprKind::Binary { op: BinOp::Mul, .. }));
    }

    #[test]
    fn reference_versus_product() {
        let ast = parse("let a = k* - k*x").unwrap_or_default();
        let Some(Item::Let(l)) = ast.items.first() else {
            panic!("no let parsed")
        };
        let ExprKind::Binary {
            op: BinOp::Sub,
            lhs,
            rhs,
        } = &l.value.kind
        else {
            panic!("top is not -")
        };
        assert!(matches!(lhs.kind, ExprKind::Reference(_)));
        assert!(matches!(rhs.kind, ExprKind::Binary { op: BinOp::Mul, .. }));
    }

    #[test]
    fn recovers_per_item() {
        let src = "model a {\n  mass = = 1\n}\nmodel b {\n  leg = (\n}\nmodel c { mass = 1 kg }\n";
        let (ast, errors) = parse_partial(src);
        assert_eq!(errors.len(), 2);
        assert_eq!(ast.items.len(), 1);
    }

    #[test]
    fn deep_nesting_is_reported() {
        let src = format!("let a = {}1{}", "(".repeat(10_000), ")".repeat(10_000));
        let errors = parse(&src).err().map(|d| d.0).unwrap_or_default();
        assert_eq!(errors[0].code, Code::TooDeep);
        let src = format!("let a = {}1", "-".repeat(10_000));
        let errors = parse(&src).err().map(|d| d.0).unwrap_or_default();
        assert_eq!(errors[0].code, Code::TooDeep);
    }
}
