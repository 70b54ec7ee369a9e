//! The TextMate grammar (`editors/slip.tmLanguage.json`) against the pest grammar
//! (`grammar/slip.pest`): a small TextMate tokenizer (leftmost match wins, ties go to the
//! earlier pattern, as in vscode-textmate) runs over every spec, and every token kind the
//! pest parser produces must get its scope (a loop's `..` the range operator's), every
//! comment the comment scope. The specs include the declared models of `specs/models/`,
//! whose words (`parameter`, `phase`, `accel`, …) and the names they declare get scopes too.

use std::collections::HashMap;
use std::path::PathBuf;

use fancy_regex::Regex;
use pest::Parser;
use pest::iterators::Pair;
use serde_json::Value;

#[derive(pest_derive::Parser)]
#[grammar = "../../grammar/slip.pest"]
struct SlipParser;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

struct Pattern {
    regex: Regex,
    name: Option<String>,
    captures: Vec<(usize, String)>,
}

/// The grammar's top-level patterns, includes resolved, in order.
fn patterns(grammar: &Value) -> Vec<Pattern> {
    let repo = &grammar["repository"];
    let mut out = Vec::new();
    let top = grammar["patterns"].as_array().expect("patterns");
    for p in top {
        let rule = match p["include"].as_str() {
            Some(inc) => &repo[inc.trim_start_matches('#')],
            None => p,
        };
        assert!(rule.get("begin").is_none(), "single-line match rules only");
        let m = rule["match"].as_str().expect("a match rule");
        let captures = rule["captures"]
            .as_object()
            .map(|c| {
                c.iter()
                    .map(|(k, v)| {
                        (
                            k.parse().expect("numbered capture"),
                            v["name"].as_str().expect("named").to_string(),
                        )
                    })
                    .collect()
            })
            .unwrap_or_default();
        out.push(Pattern {
            regex: Regex::new(m).unwrap_or_else(|e| panic!("{m}: {e}")),
            name: rule["name"].as_str().map(str::to_string),
            captures,
        });
    }
    out
}

/// The innermost scope of every byte of `text` that some rule gives one.
fn tokenize(pats: &[Pattern], text: &str) -> HashMap<usize, String> {
    let mut scopes = HashMap::new();
    let mut line_start = 0;
    for line in text.split('\n') {
        let mut pos = 0;
        // Each round consumes at least one byte of the line.
        while pos < line.len() {
            let best = pats
                .iter()
                .filter_map(|p| {
                    let c = p.regex.captures_from_pos(line, pos).ok()??;
                    let m = c.get(0)?;
                    Some((m.start(), m.end(), p, c))
                })
                .min_by_key(|(s, _, _, _)| *s);
            let Some((start, end, p, caps)) = best else {
                break;
            };
            if let Some(n) = &p.name {
                for b in start..end {
                    scopes.insert(line_start + b, n.clone());
                }
            }
            for (i, n) in &p.captures {
                if let Some(g) = caps.get(*i) {
                    for b in g.start()..g.end() {
                        scopes.insert(line_start + b, n.clone());
                    }
                }
            }
            pos = end.max(start + 1);
        }
        line_start += line.len() + 1;
    }
    scopes
}

/// The scope a token of the pest grammar must get, by its rule and its parent's.
fn expected(
    rule: Rule,
    parent: Option<Rule>,
    nth_in_parent: usize,
    after_word: bool,
) -> Option<&'static str> {
    Some(match rule {
        // `margin` is a statement's word and a phase's entry's: one scope family for all.
        Rule::decl_word | Rule::entry_word => "storage.type.",
        Rule::block_word => "storage.type.block",
        Rule::keyword => "keyword.other.declaration",
        Rule::let_kw => "keyword.other.let",
        Rule::number | Rule::int => "constant.numeric",
        Rule::unit => "keyword.other.unit",
        Rule::reference => "variable.other.constant.reference",
        Rule::callee => "support.function",
        Rule::indexee => "variable.other.control",
        Rule::neg | Rule::add | Rule::sub | Rule::mul | Rule::div | Rule::pow => {
            "keyword.operator.arithmetic"
        }
        Rule::for_kw | Rule::in_kw => "keyword.control.loop",
        Rule::ident => match parent {
            Some(Rule::decl) => "entity.name.type",
            Some(Rule::header) if nth_in_parent == 0 => "support.type.kind",
            Some(Rule::header) => "entity.name.type",
            Some(Rule::let_stmt) => "variable.other.definition",
            Some(Rule::label) => "entity.name.label",
            // The name a declared model's word declares.
            Some(Rule::field) if after_word => "variable.other.definition",
            Some(Rule::block) if after_word => "entity.name.section",
            Some(Rule::field | Rule::block) => "variable.other.property",
            // A plain name in an expression; a setting's name reads as a property.
            _ => "variable.",
        },
        _ => return None,
    })
}

#[allow(clippy::too_many_arguments)]
fn check(
    pair: Pair<Rule>,
    parent: Option<Rule>,
    nth: usize,
    after_word: bool,
    scopes: &HashMap<usize, String>,
    text: &str,
    seen: &mut Vec<Rule>,
    file: &str,
) {
    let rule = pair.as_rule();
    if let Some(want) = expected(rule, parent, nth, after_word) {
        let span = pair.as_span();
        let line_start = text[..span.start()].rfind('\n').map_or(0, |i| i + 1);
        let line = text[line_start..].split('\n').next().unwrap_or("");
        for b in span.start()..span.end() {
            let got = scopes.get(&b).map(String::as_str).unwrap_or("(none)");
            assert!(
                got.starts_with(want),
                "{file}: `{}` ({rule:?} in {parent:?}) at byte {b} is {got}, wants {want}\n  line: {line}",
                span.as_str(),
            );
        }
        if !seen.contains(&rule) {
            seen.push(rule);
        }
        // A unit's factors and powers are inside its scope already.
        if rule == Rule::unit {
            return;
        }
    }
    // A loop's range: the `..` between its bounds is the range operator (not a number's point).
    if rule == Rule::for_range {
        let span = pair.as_span();
        let bounds: Vec<_> = pair.clone().into_inner().map(|b| b.as_span()).collect();
        if let [from, to] = bounds.as_slice() {
            let between = &text[from.end()..to.start()];
            let dots = from.end() + between.find("..").expect("a range has `..`");
            for b in dots..dots + 2 {
                let got = scopes.get(&b).map(String::as_str).unwrap_or("(none)");
                assert!(
                    got.starts_with("keyword.operator.range"),
                    "{file}: `..` of `{}` at byte {b} is {got}",
                    span.as_str()
                );
            }
            if !seen.contains(&rule) {
                seen.push(rule);
            }
        }
    }
    let mut idents = 0;
    let mut word = false;
    for inner in pair.into_inner() {
        let k = if inner.as_rule() == Rule::ident {
            idents
        } else {
            0
        };
        if inner.as_rule() == Rule::ident {
            idents += 1;
        }
        let is_word = matches!(inner.as_rule(), Rule::decl_word | Rule::block_word);
        check(inner, Some(rule), k, word, scopes, text, seen, file);
        word = is_word;
    }
}

#[test]
fn the_textmate_grammar_scopes_every_pest_token_kind_on_every_spec() {
    let raw =
        std::fs::read_to_string(root().join("editors/slip.tmLanguage.json")).expect("grammar");
    let copy = std::fs::read_to_string(root().join("editors/vscode/syntaxes/slip.tmLanguage.json"))
        .expect("the extension's copy");
    assert_eq!(
        raw, copy,
        "editors/vscode/syntaxes holds a copy of editors/slip.tmLanguage.json"
    );
    let grammar: Value = serde_json::from_str(&raw).expect("JSON");
    assert_eq!(grammar["scopeName"], "source.slip");
    let pats = patterns(&grammar);
    let mut seen = Vec::new();
    // Every spec, the declared models of `specs/models/` among them.
    let mut files: Vec<PathBuf> = ["specs", "specs/models"]
        .iter()
        .flat_map(|dir| std::fs::read_dir(root().join(dir)).expect("specs"))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "slip"))
        .collect();
    assert!(
        files.iter().any(|p| p.ends_with("models/slip3d.slip")),
        "the declared models are among the specs"
    );
    files.sort();
    // A snippet with the constructs the specs happen not to use.
    let extra = "let half = 0.5 # a plain number\nmodel m {\n    mass = 1 kg; leg = 1 m\n    let a = sqrt(leg / 2 m^-1 * 1 km/s^2)\n    spring = k * (leg - r) ^ 1\n}\nproblem p {\n    synergies {\n        for j in 0..2 { kc[j] = k* }\n        for i in 1..horizon - 1 { kd[i] = kc[i-1] }\n        for n in 0..horizon{ kd[n+1] = 1.5 }\n    }\n}\n";
    let mut texts: Vec<(String, String)> = files
        .iter()
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read_to_string(p).expect("text"),
            )
        })
        .collect();
    texts.push(("(snippet)".into(), extra.into()));
    // A declared model's constructs slip3d does not use: first-order states, words after
    // `;` and `{` on one line.
    let declared = "model q {\n    parameter a = 1 kg; state s = 1 m\n    control c = 2 m/s; position z = 1 m, 0 m/s\n    phase p { accel z = -c / 1 s; der s = c; margin low = s }\n    section e { from = p; guard = s - z; direction = either; set s = 1 m }\n    coordinates = z, zd\n    longest_phase = 10 s\n}\n";
    texts.push(("(declared snippet)".into(), declared.into()));
    for (file, text) in &texts {
        let scopes = tokenize(&pats, text);
        let pairs = SlipParser::parse(Rule::items, text).unwrap_or_else(|e| panic!("{file}: {e}"));
        for p in pairs {
            check(p, None, 0, false, &scopes, text, &mut seen, file);
        }
        // Comments: `#` to the end of the line (the language has no strings).
        for (i, _) in text.match_indices('#') {
            let end = text[i..].find('\n').map_or(text.len(), |n| i + n);
            for b in i..end {
                let got = scopes.get(&b).map(String::as_str).unwrap_or("(none)");
                assert!(
                    got.starts_with("comment.line"),
                    "{file}: byte {b} of a comment is {got}"
                );
            }
        }
    }
    // Every token kind of the grammar was met and checked.
    for r in [
        Rule::keyword,
        Rule::let_kw,
        Rule::ident,
        Rule::number,
        Rule::int,
        Rule::unit,
        Rule::reference,
        Rule::callee,
        Rule::indexee,
        Rule::neg,
        Rule::add,
        Rule::sub,
        Rule::mul,
        Rule::div,
        Rule::pow,
        Rule::for_kw,
        Rule::in_kw,
        Rule::for_range,
        Rule::decl_word,
        Rule::block_word,
        Rule::entry_word,
    ] {
        assert!(seen.contains(&r), "no {r:?} token was checked");
    }
}
