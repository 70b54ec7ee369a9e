//! `docs/synergies.md` cannot drift: the study's commands (the Fig. 7 slice, the speed slice,
//! robustness) run here as the page writes them, every line of the output block the page shows
//! under each must be a line the command prints now, the figures it embeds are the bytes the
//! commands write, every cell of the verification table is the search's own measure to the
//! digits shown, and the numbers the prose quotes are the document's.

use crate::common;

use std::path::Path;

use common::slipc;
use serde_json::Value;

const PAGE: &str = "docs/synergies.md";

fn page() -> String {
    std::fs::read_to_string(PAGE).expect("docs/synergies.md")
}

/// The ```text block the page shows after the ```sh block whose one line is `command`.
fn shown<'a>(md: &'a str, command: &str) -> &'a str {
    let sh = format!("```sh\n{command}\n```\n");
    let at = md
        .find(&sh)
        .unwrap_or_else(|| panic!("{PAGE} no longer shows `{command}`"));
    let rest = &md[at + sh.len()..];
    let open = rest.find("```text\n").expect("an output block follows") + "```text\n".len();
    let block = &rest[open..];
    &block[..block.find("```").expect("the block ends")]
}

/// Run the page's `command` once, as one shard of one (`--shard 1/1 --out F`), and render its
/// result with `slipc synergies merge` three ways: the text, the `--json` document and the
/// figure (into a scratch folder). The merge of one shard is the run's own report, byte for
/// byte (`tests/synergy_search.rs`), so the search, the slow part, runs once. Returns the
/// text, the document and the figure's bytes, if the command draws one.
fn run(command: &str) -> (String, Value, Option<Vec<u8>>) {
    let dir = tempfile::tempdir().expect("scratch");
    let words: Vec<&str> = command.split_whitespace().skip(1).collect();
    let (mut search, mut merge, mut figure) = (Vec::new(), vec!["synergies", "merge"], None);
    let mut k = 0;
    while k < words.len() {
        match words[k] {
            "--figure" => {
                figure = Some(
                    dir.path()
                        .join(Path::new(words[k + 1]).file_name().expect("a figure file")),
                );
                k += 2;
            }
            "--rank-by" => {
                merge.extend(&words[k..k + 2]);
                k += 2;
            }
            w => {
                search.push(w);
                k += 1;
            }
        }
    }
    let state = dir.path().join("state.json");
    let state = state.to_str().expect("a UTF-8 scratch path");
    search.extend(["--shard", "1/1", "--out", state]);
    let (status, _, err) = slipc(&search);
    assert_eq!(status, 0, "{command}: {err}");
    merge.push(state);
    let (status, text, err) = slipc(&merge);
    assert_eq!(status, 0, "{command}, merged: {err}");
    let (status, doc, err) = slipc(&[merge.as_slice(), &["--json"]].concat());
    assert_eq!(status, 0, "{command}, merged --json: {err}");
    let bytes = figure.map(|f| {
        let to = f.to_str().expect("a UTF-8 scratch path");
        let (status, _, err) = slipc(&[merge.as_slice(), &["--figure", to]].concat());
        assert_eq!(status, 0, "{command}, merged --figure: {err}");
        std::fs::read(&f).expect("the figure is written")
    });
    (
        text,
        serde_json::from_str(&doc).expect("a JSON document"),
        bytes,
    )
}

fn every_line_is_printed(command: &str, block: &str, out: &str) {
    assert!(
        block.lines().count() >= 20,
        "{command}: the page shows too little"
    );
    for line in block.lines() {
        assert!(
            out.lines().any(|o| o == line),
            "{PAGE} shows a line `{command}` no longer prints:\n{line}\n---\n{out}"
        );
    }
}

fn figure_is_committed(command: &str, bytes: Option<Vec<u8>>) {
    let committed = command
        .split_whitespace()
        .skip_while(|w| *w != "--figure")
        .nth(1)
        .expect("the command draws a figure");
    assert!(
        bytes == std::fs::read(committed).ok(),
        "{committed} is not what `{command}` makes now: run it from the repository's root and commit the figure"
    );
}

fn candidate(doc: &Value, index: u64) -> &Value {
    doc["candidates"]
        .as_array()
        .expect("candidates")
        .iter()
        .find(|c| c["index"] == index)
        .unwrap_or_else(|| panic!("candidate {index}"))
}

fn number(c: &Value, key: &str) -> f64 {
    c[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} of candidate {}", c["index"]))
}

/// `value` written as the page's `cell` writes numbers: the same count of digits after the
/// point, in exponent form where the cell has one.
fn as_shown(value: f64, cell: &str) -> String {
    match cell.split_once('e') {
        Some((mantissa, _)) => {
            let digits = mantissa.split_once('.').map_or(0, |(_, d)| d.len());
            format!("{value:.digits$e}")
        }
        None => {
            let digits = cell.split_once('.').map_or(0, |(_, d)| d.len());
            format!("{value:.digits$}")
        }
    }
}

#[test]
fn as_shown_keeps_the_cells_digits() {
    assert_eq!(as_shown(3.944714741720904e-12, "3.9e-12"), "3.9e-12");
    assert_eq!(as_shown(13.855874561457473, "13.86"), "13.86");
    assert_eq!(as_shown(1.0000000000062206, "1.000"), "1.000");
    // A planted drift: the page's old value for G's greedy measure.
    assert_ne!(as_shown(3.944714741720904e-12, "2.4e-12"), "2.4e-12");
}

const FIG7: &str = "slipc synergies specs/synergy_search.slip --slice x=-4:4,y=-4:4 --grid 41x41 --figure docs/figures/synergies_fig7.png";
const SPEED: &str = "slipc synergies specs/synergy_search.slip --slice xd=-1:1,yd=-1:1 --grid 41x41 --figure docs/figures/synergies_speed.png";
const ROBUST: &str = "slipc synergies specs/synergy_search.slip --runs 40 --steps 10 --noise x=1cm,y=1cm,xd=5mm/s,yd=5mm/s,z=2mm --rank-by robustness";

/// Text a number of the prose is quoted in, and the document's value it quotes.
fn quoted(md: &str, phrase: &str) {
    assert!(md.contains(phrase), "{PAGE} no longer says: {phrase}");
}

#[test]
fn the_fig7_slice_study_is_the_commands_output() {
    let md = page();
    let (out, doc, figure) = run(FIG7);
    every_line_is_printed(FIG7, shown(&md, FIG7), &out);
    figure_is_committed(FIG7, figure);
    // E1 (45), E2 (38) and two others share one map, point for point.
    let e1 = candidate(&doc, 45);
    for other in [38, 39, 51] {
        let c = candidate(&doc, other);
        for key in [
            "domain_fraction",
            "other_sheets_fraction",
            "multiple",
            "max_one_step_distance",
        ] {
            let (a, b) = (number(e1, key), number(c, key));
            assert!(
                (a - b).abs() <= 1e-10 * a.abs().max(1.0),
                "{other} {key}: {a} {b}"
            );
        }
    }
    // G's domain is the smallest, and inside it G corrects in one step.
    let g = candidate(&doc, 54);
    let smallest = doc["candidates"]
        .as_array()
        .expect("candidates")
        .iter()
        .filter(|c| c["domain_mapped"] == true)
        .map(|c| number(c, "domain_fraction"))
        .fold(f64::INFINITY, f64::min);
    assert_eq!(number(g, "domain_fraction"), smallest);
    let d1 = number(g, "max_one_step_distance");
    quoted(
        &md,
        &format!("(largest one-step distance {})", as_shown(d1, "5.4e-11")),
    );
    assert!(d1 < 1e-9, "G's one-step distance {d1}");
    for (index, key, cell) in [
        (45, "domain_fraction", "`0.0845` of the slice"),
        (54, "domain_fraction", "(`0.0161`)"),
        (17, "domain_fraction", "covers `0.1237` of the Fig. 7 slice"),
        (47, "domain_fraction", "(`0.1672`)"),
    ] {
        let v = number(candidate(&doc, index), key);
        let digits = cell.split('`').nth(1).expect("a quoted number");
        assert_eq!(as_shown(v, digits), digits, "candidate {index} {key}: {v}");
        quoted(&md, cell);
    }
    // Candidate 17: no point of two solutions, one-step expressible, energy left 1.35.
    let c17 = candidate(&doc, 17);
    assert_eq!(c17["multiple"], 0);
    assert_eq!(c17["one_step_expressible"], true);
    let left = c17["properties"]["energy_check"]["measure"]
        .as_f64()
        .expect("the energy check");
    quoted(
        &md,
        &format!(
            "energy left after step 1 is {} times the perturbation's",
            as_shown(left, "1.35")
        ),
    );
}

#[test]
fn the_speed_slice_study_is_the_commands_output() {
    let md = page();
    let (out, doc, figure) = run(SPEED);
    every_line_is_printed(SPEED, shown(&md, SPEED), &out);
    figure_is_committed(SPEED, figure);
    for (index, cell) in [
        (11, "(`0.6282` of the square"),
        (54, "G reaches `0.2802`"),
        (38, "E2 `0.0833`"),
        (45, "E1 `0.0744`"),
        (17, "and `0.5318`"),
    ] {
        let v = number(candidate(&doc, index), "domain_fraction");
        let digits = cell.split('`').nth(1).expect("a quoted number");
        assert_eq!(as_shown(v, digits), digits, "candidate {index}: {v}");
        quoted(&md, cell);
    }
    assert_eq!(candidate(&doc, 17)["multiple"], 0);
}

#[test]
fn the_robustness_study_is_the_commands_output() {
    let md = page();
    let (out, doc, _) = run(ROBUST);
    every_line_is_printed(ROBUST, shown(&md, ROBUST), &out);
    let robust: Vec<f64> = doc["candidates"]
        .as_array()
        .expect("candidates")
        .iter()
        .filter_map(|c| c["robustness"].as_f64())
        .collect();
    assert_eq!(robust.len(), 20);
    let all = robust.iter().filter(|&&r| r == 1.0).count();
    quoted(
        &md,
        &format!("{all} of the 20 laws keep all 40 runs in their domain, E1 and G among them"),
    );
    for index in [45, 54, 17] {
        assert_eq!(candidate(&doc, index)["robustness"], 1.0, "{index}");
    }
}

/// The verification table (E1, E2, G): each cell is the search's measure, to its digits.
#[test]
fn the_verification_table_is_the_searchs_measures() {
    let md = page();
    let (status, doc, err) = slipc(&["synergies", "specs/synergy_search.slip", "--json"]);
    assert_eq!(status, 0, "{err}");
    let doc: Value = serde_json::from_str(&doc).expect("JSON");
    assert_eq!(doc["count"], 56);
    assert_eq!(doc["conditions_hold"], 20);
    quoted(&md, "**20 of the 56 pass all three conditions");
    let rows = [
        ("first-step policy's miss of `x*_2`", "expressible_check"),
        (
            "law's miss of `x*_1` on sagittal perturbations",
            "greedy_check",
        ),
        (
            "energy left after step 1 / energy perturbation",
            "energy_check",
        ),
    ];
    for (label, check) in rows {
        let line = md
            .lines()
            .find(|l| l.starts_with(&format!("| {label}")))
            .unwrap_or_else(|| panic!("{PAGE}: the row {label}"));
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        // | label | E1 | E2 | G |
        for (cell, index) in cells[2..5].iter().zip([45, 38, 54]) {
            let v = candidate(&doc, index)["properties"][check]["measure"]
                .as_f64()
                .unwrap_or_else(|| panic!("{check} of {index}"));
            assert_eq!(
                &as_shown(v, cell),
                cell,
                "{PAGE}, {label}, candidate {index}: the search measures {v}"
            );
        }
    }
}
