//! `docs/fitting.md` cannot rot: every `slipc …` line of its ```sh blocks is run with the
//! built binary in a scratch folder holding a copy of `specs/` (so the synthetic CSV files
//! land there), and its exit status is checked (`# exit N` at the end of a line, else 0).
//! The mechanism is `tests/tutorial.rs`'s (`tests/common/doc.rs`).

use crate::common;

use std::path::Path;

use common::doc::{copy_dir, run_page};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

#[test]
fn every_fitting_guide_command_runs_with_the_documented_exit_status() {
    let md = std::fs::read_to_string(Path::new(ROOT).join("docs/fitting.md")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    copy_dir(&Path::new(ROOT).join("specs"), &dir.path().join("specs"));
    let (lines, outs, failures) = run_page(&md, dir.path());
    assert!(lines.len() >= 12, "{} commands", lines.len());
    let outputs: Vec<String> = outs
        .iter()
        .map(|o| String::from_utf8_lossy(&o.stdout).to_string())
        .collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // The numbers the page quotes are the commands' own.
    let fit = lines
        .iter()
        .position(|l| l.args == ["fit", "specs/fit_e1_family.slip", "e1_data.csv"])
        .expect("the first fit is on the page");
    // Every line of the report the page shows is the command's own (the elided residual rows
    // aside): a number that drifts fails here.
    let shown = md
        .find("```sh\nslipc fit specs/fit_e1_family.slip e1_data.csv\n```\n\n```text\n")
        .map(|i| &md[i..])
        .and_then(|rest| {
            rest.find("```text\n")
                .map(|j| &rest[j + "```text\n".len()..])
        })
        .and_then(|block| block.find("```").map(|k| &block[..k]))
        .expect("the page shows the first fit's report");
    for line in shown.lines().filter(|l| l.trim() != "…") {
        assert!(
            outputs[fit].lines().any(|o| o == line),
            "docs/fitting.md shows a line the fit no longer prints:\n{line}\n---\n{}",
            outputs[fit]
        );
    }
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
