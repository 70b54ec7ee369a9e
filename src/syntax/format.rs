//! The canonical layout of a .slip spec (`slipc fmt`): one statement per line, four-space
//! indentation, single spaces around `=` and binary operators, none inside brackets, one
//! blank line between declarations, every comment kept.
//!
//! Owns layout only: it formats a spec that parses, driven by the tree's spans, and copies
//! numbers, units and parentheses exactly as written. Comments inside a statement move to the
//! line above it. It must not change meaning; `fmt` of `fmt` is `fmt` (tested on every spec).
//! It does no IO: `slipc fmt` on files is `crate::commands::fmt`.

use super::ast::*;
use super::parse::parse;
use crate::diag::Diagnostics;

/// Format a spec in canonical layout. Fails with the spec's syntax errors.
pub fn format_source(source: &str) -> Result<String, Diagnostics> {
    let ast = parse(source)?;
    let mut f = Formatter {
        src: source,
        comments: collect_comments(source),
        next_comment: 0,
        out: String::new(),
        indent: 0,
        trail_limit: usize::MAX,
    };
    f.file(&ast);
    Ok(f.out)
}

struct Comment {
    start: usize,
    text: String,
}

/// Every `#` comment with its offset (the grammar has no strings, so `#` always starts one).
fn collect_comments(src: &str) -> Vec<Comment> {
    let mut out = Vec::new();
    let mut rest = src;
    let mut offset = 0;
    while let Some(i) = rest.find('#') {
        let start = offset + i;
        let end = src[start..].find('\n').map_or(src.len(), |e| start + e);
        out.push(Comment {
            start,
            text: src[start..end].trim_end().to_string(),
        });
        offset = end;
        rest = &src[end..];
    }
    out
}

struct Formatter<'s> {
    src: &'s str,
    comments: Vec<Comment>,
    next_comment: usize,
    out: String,
    indent: usize,
    /// Where the next statement starts: a comment after it is not this statement's.
    trail_limit: usize,
}

impl Formatter<'_> {
    fn line(&mut self, text: &str) {
        for _ in 0..self.indent {
            self.out.push_str("    ");
        }
        self.out.push_str(text);
        self.out.push('\n');
    }

    fn blank(&mut self) {
        if !self.out.is_empty() && !self.out.ends_with("\n\n") && !self.out.ends_with("{\n") {
            self.out.push('\n');
        }
    }

    /// Whether the source has a blank line somewhere in `a..b`.
    fn blank_between(&self, a: usize, b: usize) -> bool {
        let text = &self.src[a.min(b)..b];
        let mut lines = text.split('\n');
        lines.next();
        let mut inner: Vec<&str> = lines.collect();
        inner.pop();
        inner.iter().any(|l| l.trim().is_empty())
    }

    /// Emit, on their own lines, the comments that start before `pos`, keeping single blank
    /// lines that separated them in the source. `last_end` is where the previous node ended.
    fn comments_before(&mut self, pos: usize, mut last_end: usize) -> usize {
        while let Some(c) = self.comments.get(self.next_comment) {
            if c.start >= pos {
                break;
            }
            let (start, text) = (c.start, c.text.clone());
            if self.blank_between(last_end, start) {
                self.blank();
            }
            self.line(&text);
            last_end = start + text.len();
            self.next_comment += 1;
        }
        last_end
    }

    /// A comment after `end` on the same source line, appended to the line just written.
    fn trailing_comment(&mut self, end: usize) {
        self.trailing_comment_before(end, self.trail_limit);
    }

    /// As [`Self::trailing_comment`], but only a comment that starts before `before`.
    fn trailing_comment_before(&mut self, end: usize, before: usize) {
        if let Some(c) = self.comments.get(self.next_comment)
            && c.start >= end
            && c.start < before
            && !self.src[end..c.start].contains('\n')
        {
            let text = c.text.clone();
            self.next_comment += 1;
            if self.out.ends_with('\n') {
                self.out.pop();
            }
            self.out.push_str("  ");
            self.out.push_str(&text);
            self.out.push('\n');
        }
    }

    fn file(&mut self, ast: &Ast) {
        let mut last_end = 0;
        for (i, item) in ast.items.iter().enumerate() {
            let span = match item {
                Item::Let(l) => l.span.clone(),
                Item::Decl(d) => d.span.clone(),
            };
            let had_blank = i > 0 && self.blank_between(last_end, span.start);
            // Declarations are always separated by a blank line; lets keep the source's choice.
            let prev_decl = i > 0 && matches!(ast.items[i - 1], Item::Decl(_));
            let gap = had_blank || matches!(item, Item::Decl(_)) || prev_decl;
            let first_comment = self
                .comments
                .get(self.next_comment)
                .filter(|c| c.start < span.start)
                .map(|c| c.start);
            if i > 0 && gap {
                match first_comment {
                    Some(c) if !self.blank_between(last_end, c) && !had_blank => {}
                    _ => self.blank(),
                }
            }
            let after_comments = self.comments_before(span.start, last_end);
            if after_comments != last_end && self.blank_between(after_comments, span.start) {
                self.blank();
            }
            self.trail_limit = ast.items.get(i + 1).map_or(usize::MAX, |n| match n {
                Item::Let(l) => l.span.start,
                Item::Decl(d) => d.span.start,
            });
            match item {
                Item::Let(l) => self.let_stmt(l),
                Item::Decl(d) => self.decl(d),
            }
            last_end = span.end;
        }
        self.comments_before(usize::MAX, last_end);
    }

    fn let_stmt(&mut self, l: &Let) {
        let value = self.expr(&l.value);
        self.line(&format!("let {} = {value}", l.name.name));
        self.trailing_comment(l.span.end);
    }

    fn decl(&mut self, d: &Decl) {
        let mut head = format!("{} {}", d.keyword.as_str(), d.name.name);
        let mut after = d.name.span.end;
        if let Some((kind, base)) = &d.header {
            head.push_str(&format!(" = {} {}", kind.name, base.name));
            after = base.span.end;
        }
        let open = self.src[after..d.span.end]
            .find('{')
            .map_or(after, |i| after + i + 1);
        self.comments_inside(open);
        self.body(&head, open, d.span.end, &d.body);
    }

    /// Comments between two tokens of one line (e.g. inside a header) move above it.
    fn comments_inside(&mut self, to: usize) {
        while let Some(c) = self.comments.get(self.next_comment) {
            if c.start >= to {
                break;
            }
            let text = c.text.clone();
            self.line(&text);
            self.next_comment += 1;
        }
    }

    fn body(&mut self, head: &str, open: usize, end: usize, stmts: &[Stmt]) {
        let close = end.saturating_sub(1);
        let has_comment = self
            .comments
            .get(self.next_comment)
            .is_some_and(|c| c.start < close);
        if stmts.is_empty() && !has_comment {
            self.line(&format!("{head} {{}}"));
            self.trailing_comment(end);
            return;
        }
        self.line(&format!("{head} {{"));
        let first = stmts.first().map_or(close, |s| s.span().start);
        self.trailing_comment_before(open, first);
        self.indent += 1;
        let mut last_end = open;
        let outer_limit = self.trail_limit;
        for (i, s) in stmts.iter().enumerate() {
            let span = s.span().clone();
            if i > 0 && self.blank_between(last_end, span.start) {
                let first = self.comments.get(self.next_comment).map(|c| c.start);
                if first.is_none_or(|c| c >= span.start) {
                    self.blank();
                }
            }
            let after_comments = self.comments_before(span.start, last_end);
            if after_comments != last_end && self.blank_between(after_comments, span.start) {
                self.blank();
            }
            last_end = after_comments;
            self.trail_limit = stmts.get(i + 1).map_or(close, |n| n.span().start);
            self.stmt(s);
            last_end = last_end.max(span.end);
        }
        self.trail_limit = outer_limit;
        self.comments_before(close, last_end);
        self.indent -= 1;
        self.line("}");
        self.trailing_comment(end);
    }

    fn stmt(&mut self, s: &Stmt) {
        match s {
            Stmt::Let(l) => self.let_stmt(l),
            Stmt::Field {
                word,
                name,
                values,
                span,
            } => {
                let values: Vec<String> = values.iter().map(|v| self.expr(v)).collect();
                self.move_inner_comments(span);
                self.line(&format!(
                    "{}{} = {}",
                    worded(word),
                    name.name,
                    values.join(", ")
                ));
                self.trailing_comment(span.end);
            }
            Stmt::Block {
                word,
                name,
                entries,
                span,
            } => {
                let open = self.src[name.span.end..span.end]
                    .find('{')
                    .map_or(name.span.end, |i| name.span.end + i + 1);
                self.comments_inside(open);
                let close = span.end.saturating_sub(1);
                let has_comment = self
                    .comments
                    .get(self.next_comment)
                    .is_some_and(|c| c.start < close);
                if entries.is_empty() && !has_comment {
                    self.line(&format!("{}{} {{}}", worded(word), name.name));
                    self.trailing_comment(span.end);
                    return;
                }
                self.line(&format!("{}{} {{", worded(word), name.name));
                let first = entries.first().map_or(close, |e| e.span.start);
                self.trailing_comment_before(open, first);
                self.indent += 1;
                let mut last_end = open;
                let outer_limit = self.trail_limit;
                let loop_of =
                    |e: Option<&Entry>| e.and_then(|e| e.repeat.as_ref()).map(|r| r.span.clone());
                for (k, e) in entries.iter().enumerate() {
                    let this = loop_of(Some(e));
                    let opens = this.is_some()
                        && this != loop_of(k.checked_sub(1).and_then(|p| entries.get(p)));
                    if let (true, Some(r)) = (opens, &e.repeat) {
                        last_end = self.comments_before(r.span.start, last_end);
                        self.line(&format!(
                            "for {} in {}..{} {{",
                            r.var.name,
                            bound(&r.from),
                            bound(&r.to)
                        ));
                        last_end = last_end.max(r.header.end);
                        self.indent += 1;
                    }
                    last_end = self.comments_before(e.span.start, last_end);
                    self.trail_limit = entries.get(k + 1).map_or(close, |n| n.span.start);
                    self.entry(e, entries.get(k + 1));
                    last_end = last_end.max(e.span.end);
                    if let Some(r) = &e.repeat
                        && this != loop_of(entries.get(k + 1))
                    {
                        let end = r.span.end.saturating_sub(1);
                        last_end = self.comments_before(end, last_end);
                        self.indent -= 1;
                        self.line("}");
                        last_end = last_end.max(r.span.end);
                    }
                }
                self.trail_limit = outer_limit;
                self.comments_before(close, last_end);
                self.indent -= 1;
                self.line("}");
                self.trailing_comment(span.end);
            }
        }
    }

    /// Comments that sit inside a statement that spans lines move to the line above it.
    fn move_inner_comments(&mut self, span: &std::ops::Range<usize>) {
        while let Some(c) = self.comments.get(self.next_comment) {
            if c.start >= span.end || c.start < span.start {
                break;
            }
            let text = c.text.clone();
            self.line(&text);
            self.next_comment += 1;
        }
    }

    fn entry(&mut self, e: &Entry, next: Option<&Entry>) {
        let sides: Vec<String> = e.sides.iter().map(|s| self.expr(s)).collect();
        self.move_inner_comments(&e.span);
        let mut text = String::new();
        if let Some(l) = &e.label {
            text.push_str(&l.name);
            text.push_str(": ");
        }
        text.push_str(&worded(&e.word));
        text.push_str(&sides.join(" = "));
        // A next entry that opens with unary minus would continue this one across the line
        // break; the `;` keeps them apart.
        if next.is_some_and(|n| n.label.is_none() && self.src[n.span.clone()].starts_with('-')) {
            text.push(';');
        }
        self.line(&text);
        self.trailing_comment(e.span.end);
    }

    /// An expression re-spaced from its source text (parentheses and number spellings kept).
    fn expr(&self, e: &Expr) -> String {
        respace(&self.src[e.span.clone()])
    }
}

/// A declared model's word before a name, with the one space after it (or nothing).
fn worded(word: &Option<Ident>) -> String {
    word.as_ref()
        .map_or(String::new(), |w| format!("{} ", w.name))
}

/// A loop bound as the canonical layout writes it: `3`, `horizon`, `horizon - 1`.
fn bound(b: &Bound) -> String {
    match b {
        Bound::Int { value, .. } => value.to_string(),
        Bound::Name { name, offset, .. } => match offset.cmp(&0) {
            std::cmp::Ordering::Equal => name.name.clone(),
            std::cmp::Ordering::Greater => format!("{} + {offset}", name.name),
            std::cmp::Ordering::Less => format!("{} - {}", name.name, -offset),
        },
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Tok {
    Operand,
    /// A number with a unit: a `^` right after it would read as the unit's power.
    WithUnit,
    Open,
    Close,
    Comma,
    BinOp,
    Unary,
    Start,
}

const UNIT_ATOMS: [&str; 11] = [
    "kg", "kN", "km", "cm", "mm", "ms", "rad", "deg", "m", "s", "N",
];

fn is_ident_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// Length of a unit atom at the start of `s` (followed by no identifier character).
fn unit_atom_len(s: &str) -> Option<usize> {
    UNIT_ATOMS.iter().find_map(|a| {
        s.strip_prefix(a)
            .filter(|rest| !rest.starts_with(is_ident_char))
            .map(|_| a.len())
    })
}

/// Length of a unit factor `atom(^-?digits)?` at the start of `s`.
fn unit_factor_len(s: &str) -> Option<usize> {
    let mut n = unit_atom_len(s)?;
    if let Some(rest) = s[n..].strip_prefix('^') {
        let digits_from = usize::from(rest.starts_with('-'));
        let digits = rest[digits_from..]
            .chars()
            .take_while(char::is_ascii_digit)
            .count();
        if digits > 0 {
            n += 1 + digits_from + digits;
        }
    }
    Some(n)
}

/// Re-space one expression's source text (comments inside are dropped here; the caller has
/// already moved them above the statement).
pub(crate) fn respace(text: &str) -> String {
    let mut out = String::new();
    let mut prev = Tok::Start;
    let mut i = 0;
    while i < text.len() {
        let rest = &text[i..];
        let Some(c) = rest.chars().next() else { break };
        if c.is_whitespace() {
            i += c.len_utf8();
            continue;
        }
        if c == '#' {
            i += rest.find('\n').unwrap_or(rest.len());
            continue;
        }
        if c.is_ascii_digit() {
            let mut n = rest.chars().take_while(char::is_ascii_digit).count();
            if rest[n..].starts_with('.') {
                n += 1;
                n += rest[n..].chars().take_while(char::is_ascii_digit).count();
            }
            if rest[n..].starts_with(['e', 'E']) {
                let mut m = n + 1;
                if rest[m..].starts_with(['+', '-']) {
                    m += 1;
                }
                let d = rest[m..].chars().take_while(char::is_ascii_digit).count();
                if d > 0 {
                    n = m + d;
                }
            }
            let mut token = rest[..n].to_string();
            let after = &rest[n..];
            let pad = after.len() - after.trim_start_matches([' ', '\t']).len();
            prev = Tok::Operand;
            if let Some(mut u) = unit_factor_len(&after[pad..]) {
                let unit_src = &after[pad..];
                while let Some(more) = unit_src[u..].strip_prefix('/').and_then(unit_factor_len) {
                    u += 1 + more;
                }
                token.push(' ');
                token.push_str(&unit_src[..u]);
                n += pad + u;
                prev = Tok::WithUnit;
            }
            out.push_str(&token);
            i += n;
            continue;
        }
        if c.is_ascii_alphabetic() || c == '_' {
            let n = rest.chars().take_while(|c| is_ident_char(*c)).count();
            let mut token = rest[..n].to_string();
            let after = &rest[n..];
            let mut used = n;
            if let Some(star_rest) = after.strip_prefix('*') {
                let next = star_rest.trim_start_matches([' ', '\t']);
                let operand_follows =
                    next.starts_with(|c: char| is_ident_char(c) || c == '(' || c == '.');
                if !operand_follows {
                    token.push('*');
                    used += 1;
                }
            }
            out.push_str(&token);
            prev = Tok::Operand;
            i += used;
            continue;
        }
        match c {
            '(' | '[' => {
                out.push(c);
                prev = Tok::Open;
            }
            ')' | ']' => {
                out.push(c);
                prev = Tok::Close;
            }
            ',' => {
                out.push_str(", ");
                prev = Tok::Comma;
            }
            '^' if prev == Tok::WithUnit => {
                out.push_str(" ^ ");
                prev = Tok::BinOp;
            }
            '^' => {
                out.push('^');
                prev = Tok::BinOp;
            }
            '-' if matches!(
                prev,
                Tok::Start | Tok::Open | Tok::Comma | Tok::BinOp | Tok::Unary
            ) =>
            {
                out.push('-');
                prev = Tok::Unary;
            }
            '+' | '-' | '*' | '/' => {
                out.push(' ');
                out.push(c);
                out.push(' ');
                prev = Tok::BinOp;
            }
            _ => {
                out.push(c);
                prev = Tok::Operand;
            }
        }
        i += c.len_utf8();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn respaces_expressions() {
        assert_eq!(respace("k*(leg-r)"), "k * (leg - r)");
        assert_eq!(
            respace("kd[0]+0.4*(kc[0]-10)^2"),
            "kd[0] + 0.4 * (kc[0] - 10)^2"
        );
        assert_eq!(respace("-x ^ -2"), "-x^-2");
        assert_eq!(respace("9.81   m/s^2"), "9.81 m/s^2");
        assert_eq!(respace("k*-1"), "k* - 1");
        assert_eq!(respace("9.81 m/s^ 2 m"), "9.81 m/s ^ 2 m");
        assert_eq!(respace("hypot( x ,y )"), "hypot(x, y)");
    }

    #[test]
    fn formats_and_keeps_comments() {
        let src = "# head\nmodel a{mass=1 kg;leg=1 m # trailing\n# own\ngravity=1 m/s^2}\nproblem p { synergies { kc[0]=k*; kd[0] = k* } }";
        let out = format_source(src).unwrap_or_default();
        assert_eq!(
            out,
            "# head\nmodel a {\n    mass = 1 kg\n    leg = 1 m  # trailing\n    # own\n    gravity = 1 m/s^2\n}\n\nproblem p {\n    synergies {\n        kc[0] = k*\n        kd[0] = k*\n    }\n}\n"
        );
        assert_eq!(format_source(&out).unwrap_or_default(), out);
    }
}
