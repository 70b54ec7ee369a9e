//! `docs/tutorial.md` cannot rot: every `slipc …` line of its ```sh blocks is run with the
//! built binary in a scratch folder holding a copy of `specs/` (so figures and CSV land there,
//! not in the repository), and its exit status is checked (`# exit N` at the end of a line,
//! else 0). Every figure the page embeds must exist in `docs/figures/` and be, byte for
//! byte, what one of its commands writes.

use crate::common;

use std::path::Path;

use common::doc::{commands, copy_dir, run_page};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

#[test]
fn every_tutorial_command_runs_with_the_documented_exit_status() {
    let md = std::fs::read_to_string(Path::new(ROOT).join("docs/tutorial.md")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    copy_dir(&Path::new(ROOT).join("specs"), &dir.path().join("specs"));
    std::fs::create_dir_all(dir.path().join("docs/figures")).unwrap();
    let (lines, outputs, failures) = run_page(&md, dir.path());
    assert!(lines.len() >= 25, "{} commands", lines.len());
    assert!(failures.is_empty(), "{}", failures.join("\n"));

    // docs/domain.md quotes the summary of the 201×201 Fig. 7 map this page makes: every line
    // it shows is one the command printed here (the map is too long to run twice).
    let fig7 = lines
        .iter()
        .position(|l| {
            l.text
                .contains("--grid 201x201 --sheets 1,3 --figure docs/figures/fig7.png")
        })
        .expect("the tutorial makes Fig. 7 at 201x201");
    let printed = String::from_utf8_lossy(&outputs[fig7].stdout).to_string();
    let domain = std::fs::read_to_string(Path::new(ROOT).join("docs/domain.md")).unwrap();
    let quoted: Vec<&str> = domain
        .split("checks each line):\n\n```\n")
        .nth(1)
        .and_then(|b| b.split("```").next())
        .expect("docs/domain.md quotes the Fig. 7 summary")
        .lines()
        .collect();
    assert!(quoted.len() >= 6, "{quoted:?}");
    for line in quoted {
        assert!(
            printed.lines().any(|p| p == line),
            "docs/domain.md quotes a line the Fig. 7 command no longer prints:\n{line}\n---\n{printed}"
        );
    }

    // Every embedded figure is committed and made by a command of the page.
    let mut embedded = 0;
    for (i, _) in md.match_indices("](figures/") {
        let rest = &md[i + 2..];
        let name = &rest[..rest.find(')').unwrap()];
        embedded += 1;
        let committed = Path::new(ROOT).join("docs").join(name);
        let bytes = std::fs::read(&committed).unwrap_or_else(|_| panic!("{name} is committed"));
        let made = std::fs::read(dir.path().join("docs").join(name))
            .unwrap_or_else(|_| panic!("{name} is made by a tutorial command"));
        // Byte for byte: the figures are drawn with the embedded font and encoded in memory,
        // the maps are the same bytes on any thread count, so a change that alters a figure
        // must commit the figure its command now makes (`slipc … --figure docs/figures/…`
        // from the repository's root, as the page says).
        assert!(
            bytes == made,
            "docs/{name} is not what its command makes now: run the page's command for it from the repository's root and commit the figure"
        );
    }
    assert!(embedded >= 4, "figures embedded: {embedded}");
    assert!(md.contains("## Domain maps (Figs. 7 and 9)") && md.contains("docs/domain.md"));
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
