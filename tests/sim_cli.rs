//! `slipc simulate` as a user runs it: the table (snapshot), the JSON contract, CSV that
//! round-trips, figures of Figs. 5, 8 and 9, exit statuses.

use std::path::Path;
use std::process::Command;

use serde::Deserialize;
use serde_json::Value;

fn slipc(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_slipc"))
        .args(args)
        .env("NO_COLOR", "1")
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the slipc binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

const SECOND_DISTURBANCE: [&str; 10] = [
    "simulate",
    "specs/e1.slip",
    "--perturb",
    "y=0.02,xd=-0.01",
    "--disturb",
    "1:y=0.01",
    "--steps",
    "4",
    "--policy",
    "schedule",
];

#[test]
fn simulate_table() {
    let (status, out, err) = slipc(&SECOND_DISTURBANCE);
    assert_eq!(status, 0, "{err}");
    insta::assert_snapshot!("sim_table_e1_schedule", out);
}

#[test]
fn simulate_json_follows_the_contract() {
    let mut args = SECOND_DISTURBANCE.to_vec();
    args.push("--json");
    let (status, out, _) = slipc(&args);
    assert_eq!(status, 0);
    let doc: Value = serde_json::from_str(&out).expect("valid JSON");
    assert_eq!(doc["schema"], 1);
    assert_eq!(doc["completed"], true);
    assert!(doc.get("reason").is_none());
    let steps = doc["steps"].as_array().expect("steps");
    assert_eq!(steps.len(), 4);
    for s in steps {
        for k in ["x", "xd", "y", "yd", "z"] {
            assert!(s["apex"][k].is_f64(), "apex.{k}");
        }
        for k in ["theta", "phi", "kc", "kd"] {
            assert!(s["controls"][k].is_f64(), "controls.{k}");
        }
        for k in ["touchdown", "bottom", "liftoff", "apex"] {
            assert!(s["times"][k].is_f64(), "times.{k}");
        }
        assert!(s["distance"].is_f64() && s["foot"].as_array().map(Vec::len) == Some(2));
    }
    assert_eq!(steps[0]["disturbance"]["y"], 0.01);
    assert_eq!(doc["disturbances"][0]["delta"]["y"], 0.01);
}

#[test]
fn a_run_that_stops_early_keeps_its_steps_and_exits_1() {
    let args = [
        "simulate",
        "specs/e1.slip",
        "--perturb",
        "y=0.01",
        "--disturb",
        "1:z=-0.05",
        "--steps",
        "4",
        "--json",
    ];
    let (status, out, _) = slipc(&args);
    assert_eq!(status, 1);
    let doc: Value = serde_json::from_str(&out).expect("valid JSON");
    assert_eq!(doc["completed"], false);
    assert_eq!(doc["steps"].as_array().map(Vec::len), Some(1));
    assert!(doc["reason"].as_str().is_some_and(|r| !r.is_empty()));
    assert_eq!(doc["stop"]["step"], 2);
    let (status, out, _) = slipc(&args[..8]);
    assert_eq!(status, 1);
    assert!(out.contains("stopped at step 2 of 4"), "{out}");
}

#[test]
fn wrong_arguments_exit_2() {
    for bad in [
        &["simulate", "specs/e1.slip", "--figure", "fig.txt"][..],
        &["simulate", "specs/e1.slip", "--disturb", "y=0.01"],
        &[
            "simulate",
            "specs/e1.slip",
            "--disturb",
            "9:y=0.01",
            "--steps",
            "3",
        ],
        &["simulate", "specs/e1.slip", "--policy", "both"],
        &["simulate", "specs/e1.slip", "--steps", "0"],
        &["simulate", "specs/e1.slip", "--noise", "-1"],
        &["simulate", "specs/e1.slip", "--problem", "nope"],
        &["simulate", "specs/missing.slip"],
    ] {
        let (status, _, _) = slipc(bad);
        assert_eq!(status, 2, "{bad:?}");
    }
}

#[derive(Debug, Deserialize)]
struct Row {
    step: usize,
    planned: bool,
    #[serde(rename = "x [m]")]
    x: f64,
    #[serde(rename = "y [m]")]
    y: f64,
    #[serde(rename = "z [m]")]
    z: f64,
    distance: f64,
    #[serde(rename = "kd [N/m]")]
    kd: f64,
    #[serde(rename = "foot_y [m]")]
    foot_y: f64,
    disturbed: bool,
}

#[test]
fn csv_round_trips_through_a_csv_reader() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("run.csv");
    let mut args = SECOND_DISTURBANCE.to_vec();
    let name = file.to_str().unwrap();
    args.extend(["--csv", name, "--json"]);
    let (status, out, _) = slipc(&args);
    assert_eq!(status, 0);
    let doc: Value = serde_json::from_str(&out).unwrap();
    let mut reader = csv::Reader::from_path(&file).expect("CSV written");
    let rows: Vec<Row> = reader
        .deserialize()
        .collect::<Result<_, _>>()
        .expect("rows");
    assert_eq!(rows.len(), 4);
    for (r, s) in rows.iter().zip(doc["steps"].as_array().unwrap()) {
        // CSV prints shortest round-trip numbers; serde_json parses them to within an ulp.
        let close = |a: f64, b: f64| (a - b).abs() <= 4.0 * f64::EPSILON * b.abs();
        assert_eq!(r.step as u64, s["step"].as_u64().unwrap());
        assert_eq!(r.planned, s["planned"].as_bool().unwrap());
        assert!(close(r.x, s["apex"]["x"].as_f64().unwrap()), "r.x");
        assert!(close(r.y, s["apex"]["y"].as_f64().unwrap()), "r.y");
        assert!(close(r.z, s["apex"]["z"].as_f64().unwrap()), "r.z");
        assert!(
            close(r.distance, s["distance"].as_f64().unwrap()),
            "r.distance"
        );
        assert!(close(r.kd, s["controls"]["kd"].as_f64().unwrap()), "r.kd");
        assert!(close(r.foot_y, s["foot"][1].as_f64().unwrap()), "r.foot_y");
        assert_eq!(r.disturbed, !s["disturbance"].is_null());
    }
    let leftovers: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(leftovers.len(), 1, "no temporary files left behind");
}

/// Width and height from a PNG's IHDR chunk.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "a PNG signature");
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    (be(&bytes[16..20]), be(&bytes[20..24]))
}

fn svg_size(text: &str) -> (u32, u32) {
    let attr = |name: &str| -> u32 {
        let i = text.find(&format!("{name}=\"")).expect("attribute") + name.len() + 2;
        text[i..].split('"').next().unwrap().parse().unwrap()
    };
    (attr("width"), attr("height"))
}

/// The figure commands of the tutorial, one per figure of the paper.
const FIGURES: [(&str, &[&str]); 3] = [
    ("fig5", &["specs/lane_change_in_place.slip", "--steps", "4"]),
    (
        "fig8",
        &[
            "specs/e1.slip",
            "--perturb",
            "x=0.05,y=0.05",
            "--steps",
            "4",
        ],
    ),
    (
        "fig9",
        &["specs/g.slip", "--perturb", "x=-0.05", "--steps", "4"],
    ),
];

#[test]
fn figures_5_8_and_9_are_drawn_as_png_and_svg() {
    let dir = tempfile::tempdir().unwrap();
    for (name, spec_args) in FIGURES {
        for ext in ["png", "svg"] {
            let file = dir.path().join(format!("{name}.{ext}"));
            let mut args = vec!["simulate"];
            args.extend(spec_args);
            args.extend(["--figure", file.to_str().unwrap()]);
            let (status, _, err) = slipc(&args);
            assert_eq!(status, 0, "{name}: {err}");
            let bytes = std::fs::read(&file).expect("figure written");
            if ext == "png" {
                // A third panel (the deviation from the reference) where the correction is
                // small against the run.
                assert!(
                    [(1000, 800), (1000, 1100)].contains(&png_size(&bytes)),
                    "{name}"
                );
                assert!(bytes.len() > 20_000, "{name}: {} bytes", bytes.len());
            } else {
                let text = String::from_utf8(bytes).unwrap();
                assert!(
                    [(1000, 800), (1000, 1100)].contains(&svg_size(&text)),
                    "{name}"
                );
                assert!(
                    text.matches("<polyline").count() > 20,
                    "{name}: paths drawn"
                );
                assert!(text.matches("<circle").count() >= 5, "{name}: apexes drawn");
            }
        }
    }
    let leftovers = std::fs::read_dir(dir.path()).unwrap().count();
    assert_eq!(leftovers, 6, "no temporary files left behind");
}

#[test]
fn figures_have_flight_stance_and_reference_ink() {
    use slipc::deadbeat::law::Perturbation;
    use slipc::sim::figure::Figure;
    use slipc::sim::{Policy, RunConfig, Simulator};
    let dir = tempfile::tempdir().unwrap();
    for (name, spec, perturb) in [
        ("fig5", "lane_change_in_place", ""),
        ("fig8", "e1", "x=0.05,y=0.05"),
        ("fig9", "g", "x=-0.05"),
    ] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("specs/{spec}.slip"));
        let spec = slipc::check::check_source(&std::fs::read_to_string(path).unwrap()).unwrap();
        let map = slipc::lower::TargetMap::lower(&spec, &spec.problems[0]).unwrap();
        let sim = Simulator::new(&map, 4).unwrap();
        let run = sim
            .run(&RunConfig {
                steps: 4,
                policy: Policy::FirstStep,
                initial: Perturbation::parse(perturb).unwrap(),
                disturbances: vec![],
            })
            .unwrap();
        let fig = Figure::of_run(&sim, &run, name).unwrap();
        assert_eq!(fig.run.feet.len(), 4);
        assert_eq!(fig.run.apexes.len(), 5);
        assert_eq!(fig.run.stance.len(), 4);
        assert!(
            fig.run.stance.iter().all(|s| s.len() > 40),
            "dense stance samples"
        );
        let style = slipc::plot::Style::default();
        let st = fig.stats(&style).unwrap();
        // The PNG the one renderer encodes decodes to the same pixels the counts were taken on.
        let png = slipc::plot::render(&fig, slipc::plot::Format::Png, &style).unwrap();
        std::fs::write(dir.path().join(format!("{name}.png")), &png).unwrap();
        let decoded = image::load_from_memory(&png).unwrap().to_rgb8();
        let size = slipc::plot::Drawing::size(&fig, &style);
        assert_eq!(decoded.dimensions(), size);
        assert_eq!(
            decoded.into_raw(),
            slipc::plot::pixels(&fig, &style).unwrap()
        );
        assert_eq!((st.width, st.height), size);
        assert!(st.flight > 1000 && st.stance > 1000, "{name}: {st:?}");
        assert!(
            st.ink > st.flight + st.stance,
            "{name}: axes and labels: {st:?}"
        );
        if name != "fig5" {
            // Where the run is back on the reference it hides it (in place: all of it).
            assert!(st.reference > 20, "{name}: {st:?}");
        }
    }
}

/// The run's largest deviation from the reference covers at least a third of the vertical
/// span of a panel that shows it (issue: a 10 cm correction must not be a hairline on a
/// metre-scale axis), the panels share the coordinate of travel, and `--aspect equal` gives
/// every panel one length per pixel with the side view on the ground.
#[test]
fn the_correction_covers_a_third_of_a_panel_and_the_panels_line_up() {
    use slipc::deadbeat::law::Perturbation;
    use slipc::plot::{Aspect, Style};
    use slipc::sim::figure::Figure;
    use slipc::sim::{Policy, RunConfig, Simulator};
    for (spec, perturb, steps) in [
        ("lane_change_in_place", "", 4),
        ("e1", "x=0.1,y=0.1", 2),
        ("e1", "y=0.02", 4),
        ("g", "x=-0.15", 2),
        ("g", "x=0.15", 2),
        ("e2", "z=0.05", 3),
    ] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("specs/{spec}.slip"));
        let spec_ = slipc::check::check_source(&std::fs::read_to_string(path).unwrap()).unwrap();
        let map = slipc::lower::TargetMap::lower(&spec_, &spec_.problems[0]).unwrap();
        let sim = Simulator::new(&map, steps).unwrap();
        let run = sim
            .run(&RunConfig {
                steps,
                policy: Policy::FirstStep,
                initial: Perturbation::parse(perturb).unwrap(),
                disturbances: vec![],
            })
            .unwrap();
        let fig = Figure::of_run(&sim, &run, spec).unwrap();
        let layout = fig.layout(&Style::default());
        let span = |r: (f64, f64)| r.1 - r.0;
        // The run's own extent against the reference, per coordinate, from its samples.
        let run_pts: Vec<[f64; 3]> = fig
            .run
            .flight
            .iter()
            .chain(&fig.run.stance)
            .flatten()
            .copied()
            .collect();
        let ext = |c: usize| {
            let (lo, hi) = run_pts
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                    (a.min(p[c]), b.max(p[c]))
                });
            hi - lo
        };
        // The correction: the run's deviation from the nearest reference sample along the
        // coordinate of travel (brute force, independent of the figure's interpolation).
        let reference: Vec<[f64; 3]> = fig
            .reference
            .flight
            .iter()
            .chain(&fig.reference.stance)
            .flatten()
            .copied()
            .collect();
        let a = layout.across;
        let travels = {
            let (lo, hi) = reference
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
                    (l.min(p[a]), h.max(p[a]))
                });
            hi - lo > 0.1
        };
        let correction = |c: usize| {
            let (lo, hi) = run_pts
                .iter()
                .filter_map(|p| {
                    let q = reference
                        .iter()
                        .min_by(|u, v| (u[a] - p[a]).abs().total_cmp(&(v[a] - p[a]).abs()))?;
                    ((q[a] - p[a]).abs() < 0.01).then_some(p[c] - q[c])
                })
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), d| {
                    (l.min(d), h.max(d))
                });
            if lo <= hi { hi - lo } else { 0.0 }
        };
        let (top, side) = (span(layout.top_range), span(layout.side_range));
        if travels {
            let (e_top, e_side) = (correction(layout.top), correction(2));
            let in_views = e_top >= top / 3.0 || e_side >= side / 3.0;
            let in_deviation = layout
                .deviation
                .is_some_and(|d| e_top.max(e_side) >= span(d) / 3.0);
            assert!(
                in_views || in_deviation,
                "{spec} {perturb}: the correction ({e_top}, {e_side}) is a hairline: {layout:?}"
            );
        } else {
            // In place the correction is the whole motion: a view shows it.
            assert!(
                ext(layout.top) >= top / 3.0 || ext(2) >= side / 3.0,
                "{spec}: {layout:?}"
            );
        }
        // Every point drawn lies inside its panel's ranges.
        for p in &run_pts {
            let inside = |r: (f64, f64), v: f64| r.0 <= v && v <= r.1;
            assert!(
                inside(layout.across_range, p[layout.across]),
                "{spec}: {p:?}"
            );
            assert!(inside(layout.top_range, p[layout.top]), "{spec}: {p:?}");
            assert!(inside(layout.side_range, p[2]), "{spec}: {p:?}");
        }
        // Equal aspect: one length per pixel across and up in both panels, ground in view.
        let equal = fig.layout(&Style {
            aspect: Some(Aspect::Equal),
            ..Style::default()
        });
        assert!(equal.deviation.is_none());
        assert_eq!(equal.side_range.0, 0.0);
        let (w, h) = (
            f64::from(1000 - 2 * 12 - 64),
            (800.0 - 36.0) / 2.0 - f64::from(2 * 12 + 40),
        );
        let per = |r: (f64, f64), px: f64| span(r) / px;
        let a = per(equal.across_range, w);
        for v in [per(equal.top_range, h), per(equal.side_range, h)] {
            assert!((a - v).abs() <= 1e-9 * a, "{spec}: {a} vs {v}");
        }
        // A range asked for is kept as given.
        let fixed = fig.layout(&Style {
            ranges: vec![("z".into(), (0.5, 1.2))],
            ..Style::default()
        });
        assert_eq!(fixed.side_range, (0.5, 1.2));
    }
}

#[test]
fn a_robustness_study_reports_both_policies_and_ignores_the_thread_count() {
    let args = [
        "simulate",
        "specs/e2.slip",
        "--steps",
        "3",
        "--noise",
        "y=0.003,z=0.002",
        "--runs",
        "8",
        "--seed",
        "3",
        "--json",
    ];
    let run = |threads: &str| {
        let out = Command::new(env!("CARGO_BIN_EXE_slipc"))
            .args(args)
            .env("RAYON_NUM_THREADS", threads)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0));
        String::from_utf8(out.stdout).unwrap()
    };
    let one = run("1");
    assert_eq!(one, run("2"));
    let doc: Value = serde_json::from_str(&one).unwrap();
    assert_eq!(doc["schema"], 1);
    let policies = doc["policies"].as_array().unwrap();
    let names: Vec<&str> = policies
        .iter()
        .map(|p| p["policy"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["first-step", "schedule"]);
    for p in policies {
        assert_eq!(p["runs"], 8);
        let f = p["fraction_completed"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&f));
        for k in ["mean", "q50", "q90", "q99", "max"] {
            assert!(p["distance"][k].is_f64(), "distance.{k}");
        }
    }
    // --csv and --plot describe one run.
    let mut bad = args[..10].to_vec();
    bad.extend(["--figure", "x.png"]);
    assert_eq!(slipc(&bad).0, 2);
}
