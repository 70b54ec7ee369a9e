//! Pages whose commands the tests run (`docs/tutorial.md`, `docs/fitting.md`): every
//! `slipc …` line of their ```sh blocks, run with the built binary in a scratch folder holding
//! a copy of `specs/`, its exit status checked.

use std::path::Path;
use std::process::{Command, Output};

/// A command of a page: its arguments after `slipc` and the exit status it must have.
#[derive(Debug)]
pub struct Line {
    pub args: Vec<String>,
    pub status: i32,
    pub text: String,
}

/// Split like a POSIX shell for the little the tutorial uses: blanks, '…' and "…".
fn words(s: &str) -> Vec<String> {
    let (mut out, mut cur, mut quote, mut any) = (Vec::new(), String::new(), None, false);
    for c in s.chars() {
        match (quote, c) {
            (None, '\'' | '"') => {
                quote = Some(c);
                any = true;
            }
            (Some(q), c) if c == q => quote = None,
            (None, c) if c.is_whitespace() => {
                if any {
                    out.push(std::mem::take(&mut cur));
                    any = false;
                }
            }
            (_, c) => {
                cur.push(c);
                any = true;
            }
        }
    }
    if any {
        out.push(cur);
    }
    out
}

/// The `slipc …` lines of the page's ```sh blocks, with the exit status each documents
/// (`# exit N` at the end of a line, else 0); `cargo` setup lines are skipped.
pub fn commands(md: &str) -> Vec<Line> {
    let mut lines = Vec::new();
    let mut in_sh = false;
    let mut pending = String::new();
    for raw in md.lines() {
        let t = raw.trim();
        if t.starts_with("```") {
            in_sh = !in_sh && t == "```sh";
            continue;
        }
        if !in_sh || t.is_empty() {
            continue;
        }
        // Continuation lines end in a backslash.
        if let Some(head) = t.strip_suffix('\\') {
            pending.push_str(head);
            pending.push(' ');
            continue;
        }
        let full = std::mem::take(&mut pending) + t;
        let (cmd, comment) = match full.split_once('#') {
            Some((c, k)) => (c.trim().to_string(), k.trim().to_string()),
            None => (full.trim().to_string(), String::new()),
        };
        if cmd.is_empty() {
            continue;
        }
        let status = comment
            .strip_prefix("exit ")
            .and_then(|n| n.trim().parse().ok())
            .unwrap_or(0);
        let w = words(&cmd);
        match w.first().map(String::as_str) {
            Some("slipc") => lines.push(Line {
                args: w[1..].to_vec(),
                status,
                text: full.clone(),
            }),
            // Setup lines a reader runs once; the test has the binary already.
            Some("cargo") => {}
            _ => panic!("the page runs `{cmd}`, which this test cannot check"),
        }
    }
    lines
}

/// Copy `from` into `to`, with its folders (bounded by the tree of `specs/`).
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let kind = e.file_type().unwrap();
        if kind.is_file() {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        } else if kind.is_dir() {
            // `specs/models/` too: a page's commands fit and solve declared models.
            copy_dir(&e.path(), &to.join(e.file_name()));
        }
    }
}

/// Run every command of `md` in `dir` (which holds a copy of `specs/`): the commands, their
/// outputs, and a line for each whose exit status is not the documented one.
pub fn run_page(md: &str, dir: &Path) -> (Vec<Line>, Vec<Output>, Vec<String>) {
    let lines = commands(md);
    let mut failures = Vec::new();
    let mut outputs = Vec::new();
    for l in &lines {
        let out = Command::new(env!("CARGO_BIN_EXE_slipc"))
            .args(&l.args)
            .current_dir(dir)
            .env("NO_COLOR", "1")
            .output()
            .expect("the slipc binary runs");
        let got = out.status.code().unwrap_or(-1);
        if got != l.status {
            failures.push(format!(
                "`{}`: exit {got}, documented {}\n{}",
                l.text,
                l.status,
                String::from_utf8_lossy(&out.stderr)
            ));
        }
        outputs.push(out);
    }
    (lines, outputs, failures)
}
