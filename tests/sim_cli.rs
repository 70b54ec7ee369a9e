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
                assert_eq!(png_size(&bytes), (1000, 800), "{name}");
                assert!(bytes.len() > 20_000, "{name}: {} bytes", bytes.len());
            } else {
                let text = String::from_utf8(bytes).unwrap();
                assert_eq!(svg_size(&text), (1000, 800), "{name}");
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
        let st = fig.stats().unwrap();
        // The PNG the one renderer encodes decodes to the same pixels the counts were taken on.
        let png = slipc::plot::render(&fig, slipc::plot::Format::Png).unwrap();
        std::fs::write(dir.path().join(format!("{name}.png")), &png).unwrap();
        let decoded = image::load_from_memory(&png).unwrap().to_rgb8();
        assert_eq!(decoded.dimensions(), (1000, 800));
        assert_eq!(decoded.into_raw(), slipc::plot::pixels(&fig).unwrap());
        assert_eq!((st.width, st.height), (1000, 800));
        // Drawn at equal scale (a metre as long across as up), a hop in place is a narrow
        // trace: fewer pixels than a run, but more than a thousand of each phase.
        assert!(st.flight > 1000 && st.stance > 1000, "{name}: {st:?}");
        assert!(
            st.ink > st.flight + st.stance,
            "{name}: axes and labels: {st:?}"
        );
        if name != "fig5" {
            // Where the run is back on the reference it hides it (in place: all of it); at
            // equal scale the few centimetres where they differ are a few dozen pixels.
            assert!(st.reference > 20, "{name}: {st:?}");
        }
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
