//! The figure options of docs/figures.md: its commands run and write what they say (PNG, PDF
//! by the extension), an option a figure cannot honour is refused in words with nothing
//! written, `--color-range` at a map's own maximum draws the default figure byte for byte,
//! and `--font-size` scales the text.

use crate::common;

use std::path::Path;

use common::doc::{copy_dir, run_page};
use serde_json::Value;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The `--figure` files of a command line.
fn figure_files(args: &[String]) -> Vec<String> {
    args.windows(2)
        .filter(|w| w[0] == "--figure")
        .map(|w| w[1].clone())
        .collect()
}

#[test]
fn the_pages_commands_write_their_figures_in_the_extensions_format() {
    let md = std::fs::read_to_string(Path::new(ROOT).join("docs/figures.md")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    copy_dir(&Path::new(ROOT).join("specs"), &dir.path().join("specs"));
    let (lines, _, failures) = run_page(&md, dir.path());
    assert!(lines.len() >= 6, "{} commands", lines.len());
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    let mut pdfs = 0;
    for l in &lines {
        for f in figure_files(&l.args) {
            let bytes = std::fs::read(dir.path().join(&f)).unwrap_or_else(|_| panic!("{f}"));
            if f.ends_with(".pdf") {
                pdfs += 1;
                assert!(bytes.starts_with(b"%PDF-"), "{f}");
                let text = String::from_utf8_lossy(&bytes);
                // A page of the figure's size in points, its text in the embedded font.
                assert!(
                    text.contains("/MediaBox [0 0 1000 800]")
                        || text.contains("/MediaBox [0 0 1000 1100]"),
                    "{f}"
                );
                assert!(text.contains("DejaVuSans"), "{f}: the font is embedded");
            } else {
                assert!(bytes.starts_with(b"\x89PNG"), "{f}");
            }
        }
    }
    assert!(pdfs >= 2, "the page shows PDF output");
    // The same run as PNG and PDF: the PDF is a page of the PNG's size.
    let png = std::fs::read(dir.path().join("fig8.png")).unwrap();
    let w = u32::from_be_bytes(png[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(png[20..24].try_into().unwrap());
    let pdf = std::fs::read(dir.path().join("fig8.pdf")).unwrap();
    assert!(String::from_utf8_lossy(&pdf).contains(&format!("/MediaBox [0 0 {w} {h}]")));
}

#[test]
fn options_a_figure_cannot_honour_are_refused_in_words_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("f.png");
    let f = out.to_str().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (
            &[
                "simulate",
                "specs/e1.slip",
                "--figure",
                f,
                "--range",
                "q=0:1",
            ],
            "no axis q; its axes are x, y, z, deviation",
        ),
        (
            &[
                "simulate",
                "specs/e1.slip",
                "--figure",
                f,
                "--color-range",
                "0:1",
            ],
            "no colour scale",
        ),
        (
            &[
                "simulate",
                "specs/e1.slip",
                "--figure",
                f,
                "--range",
                "y=1:0",
            ],
            "the range is empty",
        ),
        (
            &[
                "simulate",
                "specs/e1.slip",
                "--figure",
                f,
                "--range",
                "y=0:1",
                "--range",
                "y=2:3",
            ],
            "given twice",
        ),
        (
            // Bounded: a span near the largest double made plotters' tick search run on.
            &[
                "simulate",
                "specs/e1.slip",
                "--figure",
                f,
                "--range",
                "x=-1e308:1e308",
            ],
            "within ±1e6",
        ),
        (
            &[
                "simulate",
                "specs/e1.slip",
                "--figure",
                f,
                "--aspect",
                "square",
            ],
            "expected equal or auto",
        ),
        (
            &[
                "simulate",
                "specs/e1.slip",
                "--figure",
                f,
                "--font-size",
                "200",
            ],
            "from 4 to 72 pixels",
        ),
        (
            &["simulate", "specs/e1.slip", "--font-size", "18"],
            "ask for one with --figure FILE",
        ),
        (
            &["simulate", "specs/e1.slip", "--figure", "f.jpg"],
            "must end in .png, .svg or .pdf",
        ),
        (
            &[
                "domain",
                "specs/compass.slip",
                "--slice",
                "xd=-1:1,z=-0.5:0.5",
                "--grid",
                "3x3",
                "--figure",
                f,
                "--aspect",
                "equal",
            ],
            "Δxd is in m/s, Δz in m",
        ),
        (
            &[
                "domain",
                "specs/e1.slip",
                "--slice",
                "x=-1:1,y=-1:1",
                "--grid",
                "3x3",
                "--figure",
                f,
                "--color-range",
                "-1:2",
            ],
            "LO must be at least 0",
        ),
        (
            &[
                "reach",
                "specs/lane_change_in_place_actuated.slip",
                "--samples",
                "10",
                "--figure",
                f,
                "--aspect",
                "equal",
            ],
            "displacement is in m, speed in m/s",
        ),
    ];
    for (args, says) in cases {
        let (status, _, err) = common::slipc(args);
        assert_eq!(status, 2, "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?} wrote the figure");
    }
}

/// The default colour scale is `0..` the largest one-step distance drawn: asking for exactly
/// that range draws the same bytes, and another range draws other ones.
#[test]
fn a_colour_range_at_the_maps_own_maximum_is_the_default_figure() {
    let dir = tempfile::tempdir().unwrap();
    let path = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    let map = [
        "domain",
        "specs/e1.slip",
        "--slice",
        "x=-2:2,y=-2:2",
        "--grid",
        "9x9",
    ];
    let mut args: Vec<String> = map.iter().map(|s| s.to_string()).collect();
    args.extend(["--json".into(), "--figure".into(), path("default.png")]);
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let (status, json, err) = common::slipc(&refs);
    assert_eq!(status, 0, "{err}");
    let doc: Value = serde_json::from_str(&json).unwrap();
    let max = doc["points"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|p| p["solutions"].as_array().unwrap().iter())
        .map(|s| s["one_step_distance"].as_f64().unwrap())
        .fold(0.0, f64::max);
    assert!(max > 1.0, "{max}");
    for (name, range) in [
        ("same.png", format!("0:{max:?}")),
        ("other.png", "0:40".into()),
    ] {
        let mut a: Vec<String> = map.iter().map(|s| s.to_string()).collect();
        a.extend(["--color-range".into(), range, "--figure".into(), path(name)]);
        let refs: Vec<&str> = a.iter().map(String::as_str).collect();
        let (status, _, err) = common::slipc(&refs);
        assert_eq!(status, 0, "{err}");
    }
    let read = |n: &str| std::fs::read(dir.path().join(n)).unwrap();
    assert!(read("same.png") == read("default.png"));
    assert!(read("other.png") != read("default.png"));
}

/// `--font-size` sets the tick labels' size; the other texts keep their proportion.
#[test]
fn the_font_size_scales_every_text_of_a_figure() {
    let dir = tempfile::tempdir().unwrap();
    let sizes = |extra: &[&str]| -> Vec<f64> {
        let out = dir.path().join("f.svg");
        let mut args = vec![
            "simulate",
            "specs/e1.slip",
            "--steps",
            "1",
            "--figure",
            out.to_str().unwrap(),
        ];
        args.extend(extra);
        let (status, _, err) = common::slipc(&args);
        assert_eq!(status, 0, "{err}");
        let svg = std::fs::read_to_string(&out).unwrap();
        let mut v: Vec<f64> = svg
            .split("font-size=\"")
            .skip(1)
            .map(|s| s[..s.find('"').unwrap()].parse().unwrap())
            .collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    let plain = sizes(&[]);
    let big = sizes(&["--font-size", "21"]);
    assert_eq!(plain.len(), big.len(), "{plain:?} {big:?}");
    for (a, b) in plain.iter().zip(&big) {
        assert!((b / a - 1.5).abs() < 1e-9, "{plain:?} → {big:?}");
    }
}

/// Every committed figure has its row in docs/figures.md, and each row's command is the one a
/// page whose commands the tests run (and whose figures they compare) shows, so the table
/// cannot drift from the commands that make the files.
#[test]
fn the_table_names_every_committed_figure_with_its_tested_command() {
    let md = std::fs::read_to_string(Path::new(ROOT).join("docs/figures.md")).unwrap();
    let pages: String = ["tutorial", "actuation", "synergies", "terrain", "models"]
        .iter()
        .map(|p| std::fs::read_to_string(Path::new(ROOT).join(format!("docs/{p}.md"))).unwrap())
        .collect::<Vec<_>>()
        .join("\n")
        .replace("\\\n", " ");
    let squash = |s: &str| s.split_whitespace().collect::<Vec<_>>().join(" ");
    let pages = squash(&pages);
    let mut named = Vec::new();
    for cell in md.split('`').skip(1).step_by(2) {
        if cell.starts_with("slipc ") && cell.contains("--figure docs/figures/") {
            assert!(
                pages.contains(&squash(cell)),
                "`{cell}` is not a command of the pages that make the figures"
            );
            let f = cell.split("--figure docs/figures/").nth(1).unwrap();
            named.push(f.split_whitespace().next().unwrap().to_string());
        }
    }
    for e in std::fs::read_dir(Path::new(ROOT).join("docs/figures")).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().to_string();
        let row = named.contains(&name) || md.contains(&format!("`{name}`"));
        assert!(row, "docs/figures/{name} has no row in docs/figures.md");
    }
}
