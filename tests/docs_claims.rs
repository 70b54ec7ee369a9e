//! Claims the docs make about where a law ends, run as the docs state them (issue 12, item
//! 14): the lane change of `specs/lane_change.slip` and `docs/tutorial.md` solves up to a
//! 15 cm shift and folds from 16 cm on.

use crate::common;

use common::slipc;

fn shifted(cm: u32, args: &[&str]) -> (i32, String, String) {
    let set = format!("left_lane.shift={cm}cm");
    let mut a = args.to_vec();
    a.extend(["--set", &set]);
    slipc(&a)
}

#[test]
fn the_lane_change_solves_to_15_cm_and_folds_from_16_cm() {
    for cm in [10, 15] {
        let (status, _, err) = shifted(cm, &["solve", "specs/lane_change.slip"]);
        assert_eq!(status, 0, "{cm} cm: {err}");
        let (status, out, _) = shifted(
            cm,
            &[
                "simulate",
                "specs/lane_change.slip",
                "--steps",
                "4",
                "--policy",
                "schedule",
            ],
        );
        assert_eq!(status, 0, "{cm} cm: the schedule policy completes: {out}");
    }
    for cm in [16, 20] {
        let (status, _, err) = shifted(cm, &["solve", "specs/lane_change.slip"]);
        assert_eq!(status, 1, "{cm} cm");
        assert!(err.contains("folds"), "{cm} cm: {err}");
    }
    // The docs say both.
    let spec = std::fs::read_to_string("specs/lane_change.slip").unwrap();
    let tutorial = std::fs::read_to_string("docs/tutorial.md").unwrap();
    assert!(
        spec.contains("16 cm or more lies beyond a fold"),
        "specs/lane_change.slip"
    );
    assert!(
        tutorial.contains("15 cm but not for 16 cm"),
        "docs/tutorial.md"
    );
}

/// The README's examples do what their comments say.
#[test]
fn the_readme_examples_do_what_their_comments_say() {
    let readme = std::fs::read_to_string("README.md").unwrap();
    for line in [
        "slipc check specs/one_step_path.slip             # condition 3 fails: the 2×1 mediolateral block",
        "slipc solve specs/path.slip --perturb xd=-0.3    # beyond a fold: says where the law ends",
        "cargo run --release -- check specs/e1.slip",
        "slipc check specs/one_step_actuated.slip                     # five controls, one step: still the 2×1 block (Appendix B)",
    ] {
        assert!(readme.contains(line), "README no longer says: {line}");
    }
    // The gallery's figures are byte-compared with their commands' output by
    // tests/tutorial.rs (Figs. 7 and 8, the tutorial's own commands) and below (the walker):
    // the README shows those very commands.
    let tutorial = std::fs::read_to_string("docs/tutorial.md").unwrap();
    for line in [
        "slipc domain specs/e1.slip --slice x=-4:4,y=-4:4 --grid 201x201 --sheets 1,3 --figure docs/figures/fig7.png",
        "slipc simulate specs/e1.slip --perturb x=0.1,y=0.1 --steps 2 --figure docs/figures/fig8.png",
    ] {
        assert!(readme.contains(line) && tutorial.contains(line), "{line}");
    }
    assert!(readme.contains(
        "slipc simulate specs/models/walker.slip --problem speed --perturb xd=0.03 --steps 4 --policy schedule --figure docs/figures/walker_run.png"
    ));
    // The synergy panel's figure is byte-compared by tests/synergies_doc.rs with this command.
    let synergies = std::fs::read_to_string("docs/synergies.md").unwrap();
    let search = "slipc synergies specs/synergy_search.slip --slice x=-4:4,y=-4:4 --grid 41x41 --figure docs/figures/synergies_fig7.png";
    assert!(readme.contains(search) && synergies.contains(search));
    let (status, out, _) = slipc(&["check", "specs/one_step_path.slip"]);
    assert_eq!(status, 1);
    assert!(
        out.contains("condition 3 fails") && out.contains("2×1 block"),
        "{out}"
    );
    let (status, _, err) = slipc(&["solve", "specs/path.slip", "--perturb", "xd=-0.3"]);
    assert_eq!(status, 1);
    assert!(
        err.contains("folds") && err.contains("continued up to xd"),
        "{err}"
    );
    let (status, out, _) = slipc(&["check", "specs/one_step_actuated.slip"]);
    assert_eq!(status, 1);
    assert!(
        out.contains("5 unknowns (5 free controls x 1 step)")
            && out.contains("condition 3 fails")
            && out.contains("2×1 block"),
        "{out}"
    );
    let (status, out, _) = slipc(&["check", "specs/e1.slip"]);
    assert_eq!(status, 0);
    assert!(out.contains("all three conditions hold"), "{out}");
}

/// docs/models.md's corrected walker run ("Corrected runs") is what the command prints: every
/// line of its table, and the figure it names is the one the command writes.
#[test]
fn the_walkers_corrected_run_in_the_models_guide_is_the_commands_output() {
    let doc = std::fs::read_to_string("docs/models.md").unwrap();
    let start = doc
        .find("```text\nstep plan     xd [m/s]")
        .expect("docs/models.md shows the walker's run");
    let block = &doc[start + "```text\n".len()..];
    let block = &block[..block.find("```").expect("the block ends")];
    let dir = tempfile::tempdir().expect("scratch");
    let figure = dir.path().join("walker_run.png");
    let (status, out, err) = slipc(&[
        "simulate",
        "specs/models/walker.slip",
        "--problem",
        "speed",
        "--perturb",
        "xd=0.03",
        "--steps",
        "4",
        "--policy",
        "schedule",
        "--figure",
        figure.to_str().expect("a UTF-8 scratch path"),
    ]);
    assert_eq!(status, 0, "{err}");
    assert!(
        std::fs::read(&figure).ok() == std::fs::read("docs/figures/walker_run.png").ok(),
        "docs/figures/walker_run.png is not what the command in docs/models.md makes now: run it from the repository's root and commit the figure"
    );
    for line in block.lines() {
        assert!(
            out.contains(line),
            "docs/models.md shows a line the command no longer prints:\n{line}\n---\n{out}"
        );
    }
    assert!(block.lines().count() == 5);
}

/// docs/performance.md is the one page of timings: it states the machine and the commit it
/// was measured on, and holds every bench group of `benches/` (a new bench that the page does
/// not show fails here until `scripts/performance` is run again).
#[test]
fn the_performance_page_states_its_machine_and_holds_every_bench() {
    let page = std::fs::read_to_string("docs/performance.md").expect("docs/performance.md");
    assert!(page.contains("- **Machine:** ") && page.contains("- **Commit:** `"));
    assert!(page.contains("scripts/performance"));
    let readme = std::fs::read_to_string("README.md").unwrap();
    assert!(readme.contains("docs/performance.md"));
    let mut groups = 0;
    for entry in std::fs::read_dir("benches").expect("benches/") {
        let path = entry.expect("an entry").path();
        if path.extension().is_none_or(|e| e != "rs") {
            continue;
        }
        let text = std::fs::read_to_string(&path).expect("a bench");
        for (at, _) in text.match_indices("benchmark_group(\"") {
            let rest = &text[at + "benchmark_group(\"".len()..];
            let group = &rest[..rest.find('"').expect("a closing quote")];
            assert!(
                page.contains(&format!("| `{group}` |")),
                "docs/performance.md has no row of the bench group `{group}` ({}): run scripts/performance",
                path.display()
            );
            groups += 1;
        }
    }
    assert!(groups >= 7, "{groups} bench groups");
}

/// docs/terrain.md's survival study is what the command prints, and its figure is the one the
/// command draws (byte for byte: a change to the figure commits the new one).
#[test]
fn the_survival_study_in_the_terrain_guide_is_the_commands_output() {
    let doc = std::fs::read_to_string("docs/terrain.md").unwrap();
    let command = "slipc timelaw specs/time_based.slip --ground=-6cm:6cm:1cm --survival 2cm,4cm,5cm,6cm,7cm,8cm --seeds 20 --steps 40 --figure docs/figures/timelaw_survival.png";
    let start = doc
        .find(&format!("```\n$ {command}\n…\n"))
        .expect("docs/terrain.md shows the survival study");
    let block = &doc[start + format!("```\n$ {command}\n…\n").len()..];
    let block = &block[..block.find("```").expect("the block ends")];
    let dir = tempfile::tempdir().expect("scratch");
    let figure = dir.path().join("timelaw_survival.png");
    let mut args: Vec<&str> = command.split_whitespace().skip(1).collect();
    let last = args.len() - 1;
    let to = figure.to_str().expect("a UTF-8 scratch path");
    args[last] = to;
    let (status, out, err) = slipc(&args);
    assert_eq!(status, 0, "{err}");
    assert!(block.lines().count() >= 9);
    for line in block.lines() {
        assert!(
            out.lines().any(|o| o == line),
            "docs/terrain.md shows a line the command no longer prints:\n{line}\n---\n{out}"
        );
    }
    assert!(
        std::fs::read(&figure).ok() == std::fs::read("docs/figures/timelaw_survival.png").ok(),
        "docs/figures/timelaw_survival.png is not what the command in docs/terrain.md makes now: run it from the repository's root and commit the figure"
    );
    // Without --survival there is nothing to draw: refused before any work, in words.
    let (status, _, err) = slipc(&[
        "timelaw",
        "specs/time_based.slip",
        "--ground=-6cm:6cm:1cm",
        "--figure",
        to,
    ]);
    assert_eq!(status, 2);
    assert!(
        err.contains("--figure") && err.contains("--survival") && err.contains("--terrain"),
        "{err}"
    );
}

/// docs/terrain.md's figure of a run over rough ground is what its command draws, and a run
/// and a survival study in one call are refused a figure (which would it draw?).
#[test]
fn the_run_over_rough_ground_in_the_terrain_guide_is_the_commands_figure() {
    let doc = std::fs::read_to_string("docs/terrain.md").unwrap();
    let command = "slipc timelaw specs/time_based.slip --ground=-5cm:6cm:1cm --terrain random:uniform:5cm:seed=7 --steps 8 --figure docs/figures/timelaw_run.png";
    assert!(
        doc.contains(&format!("```sh\n{command}\n```")),
        "docs/terrain.md shows the command"
    );
    assert!(doc.contains("](figures/timelaw_run.png)"));
    let dir = tempfile::tempdir().expect("scratch");
    let figure = dir.path().join("timelaw_run.png");
    let to = figure.to_str().expect("a UTF-8 scratch path");
    let mut args: Vec<&str> = command.split_whitespace().skip(1).collect();
    let last = args.len() - 1;
    args[last] = to;
    let (status, _, err) = slipc(&args);
    assert_eq!(status, 0, "{err}");
    assert!(
        std::fs::read(&figure).ok() == std::fs::read("docs/figures/timelaw_run.png").ok(),
        "docs/figures/timelaw_run.png is not what the command in docs/terrain.md makes now: run it from the repository's root and commit the figure"
    );
    // The figure shows the run: flight, stance, the compared run and the ground all inked.
    let rgb = image::open(&figure).expect("a PNG").to_rgb8();
    let count = |c: [u8; 3]| rgb.pixels().filter(|p| p.0 == c).count();
    for (what, c) in [
        ("flight", [31, 90, 200]),
        ("stance", [210, 30, 30]),
        ("leg placement", [230, 140, 20]),
        ("ground", [130, 90, 50]),
    ] {
        assert!(count(c) > 300, "{what}: {} pixels", count(c));
    }
    let refused = dir.path().join("both.png");
    let refused_to = refused.to_str().expect("a UTF-8 scratch path");
    args[last] = refused_to;
    args.extend(["--survival", "4cm"]);
    let (status, _, err) = slipc(&args);
    assert_eq!(status, 2);
    assert!(err.contains("not both"), "{err}");
    assert!(!refused.exists(), "a refused figure is not written");
}

/// docs/terrain.md's lane change on rough ground: its figure is what its command draws, and
/// the lines the page quotes are what the command prints.
#[test]
fn the_lane_change_on_unseen_ground_in_the_terrain_guide_is_the_commands_output() {
    let doc = std::fs::read_to_string("docs/terrain.md").unwrap();
    let command = "slipc timelaw specs/time_based_lane_change.slip --ground=-6cm:6cm:1cm --terrain random:uniform:4cm:seed=7 --steps 8 --figure docs/figures/timelaw_lane_run.png";
    assert!(
        doc.contains(&format!("```sh\n{command}\n```")),
        "docs/terrain.md shows the command"
    );
    assert!(doc.contains("](figures/timelaw_lane_run.png)"));
    let dir = tempfile::tempdir().expect("scratch");
    let figure = dir.path().join("timelaw_lane_run.png");
    let to = figure.to_str().expect("a UTF-8 scratch path");
    let mut args: Vec<&str> = command.split_whitespace().skip(1).collect();
    let last = args.len() - 1;
    args[last] = to;
    let (status, out, err) = slipc(&args);
    assert_eq!(status, 0, "{err}");
    assert!(
        std::fs::read(&figure).ok() == std::fs::read("docs/figures/timelaw_lane_run.png").ok(),
        "docs/figures/timelaw_lane_run.png is not what the command in docs/terrain.md makes now: run it from the repository's root and commit the figure"
    );
    let block = doc
        .split(&format!("```sh\n{command}\n```\n\n```\n…\n"))
        .nth(1)
        .and_then(|rest| rest.split("```").next())
        .expect("the page quotes the command's last lines");
    for line in block.lines() {
        assert!(
            out.contains(line),
            "the command no longer prints `{line}`:\n{out}"
        );
    }
}
