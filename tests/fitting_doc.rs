//! `docs/fitting.md` cannot rot: every `slipc …` line of its ```sh blocks is run with the
//! built binary in a scratch folder holding a copy of `specs/` (so the synthetic CSV files
//! land there), and its exit status is checked (`# exit N` at the end of a line, else 0).
//! The mechanism is `tests/tutorial.rs`'s, copied.

use std::path::Path;
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// A command of the tutorial: its arguments after `slipc` and the exit status it must have.
#[derive(Debug)]
struct Line {
    args: Vec<String>,
    status: i32,
    text: String,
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

fn commands(md: &str) -> Vec<Line> {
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
            _ => panic!("the tutorial runs `{cmd}`, which this test cannot check"),
        }
    }
    lines
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_file() {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

#[test]
fn every_fitting_guide_command_runs_with_the_documented_exit_status() {
    let md = std::fs::read_to_string(Path::new(ROOT).join("docs/fitting.md")).unwrap();
    let lines = commands(&md);
    assert!(lines.len() >= 12, "{} commands", lines.len());
    let dir = tempfile::tempdir().unwrap();
    copy_dir(&Path::new(ROOT).join("specs"), &dir.path().join("specs"));
    let mut failures = Vec::new();
    let mut outputs = Vec::new();
    for l in &lines {
        let out = Command::new(env!("CARGO_BIN_EXE_slipc"))
            .args(&l.args)
            .current_dir(dir.path())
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
        outputs.push(String::from_utf8_lossy(&out.stdout).to_string());
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // The numbers the page quotes are the commands' own.
    let fit = lines
        .iter()
        .position(|l| l.args == ["fit", "specs/fit_e1_family.slip", "e1_data.csv"])
        .expect("the first fit is on the page");
    for quoted in [
        "a: 0.301028391 +/- 0.002564537",
        "reduced chi-square 0.997174205",
    ] {
        assert!(
            outputs[fit].contains(quoted),
            "{quoted} not in\n{}",
            outputs[fit]
        );
        assert!(md.contains(quoted), "{quoted}");
    }
}

#[test]
fn the_command_parser_reads_quotes_continuations_and_exit_marks() {
    let md =
        "text\n```sh\nslipc solve 'a b' \\\n  --json    # exit 1\n```\n```text\nslipc no\n```\n";
    let l = commands(md);
    assert_eq!(l.len(), 1);
    assert_eq!(l[0].args, ["solve", "a b", "--json"]);
    assert_eq!(l[0].status, 1);
}
