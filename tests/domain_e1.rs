//! `slipc domain` on the sprinter's control laws (paper §3.4): small slices of E1 (Figs. 7–8)
//! and G (Fig. 9), through the command line, with resume, shards, threads and the figures.

use serde_json::Value;

fn slipc(args: &[&str]) -> (i32, String, String) {
    let mut out = Vec::new();
    let mut err = Vec::new();
    let mut all = vec!["slipc".to_string()];
    all.extend(args.iter().map(|s| s.to_string()));
    let status = slipc::cli::main_with(all, &mut out, &mut err);
    (
        status,
        String::from_utf8_lossy(&out).into_owned(),
        String::from_utf8_lossy(&err).into_owned(),
    )
}

const E1: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/specs/e1.slip");
const G: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/specs/g.slip");
const SLICE: &str = "x=-0.03:0.03,y=-0.03:0.03";

fn json(args: &[&str]) -> Value {
    let (status, out, err) = slipc(args);
    assert_eq!(status, 0, "{err}{out}");
    serde_json::from_str(&out).unwrap()
}

fn points(v: &Value) -> &Vec<Value> {
    v["points"].as_array().unwrap()
}

#[test]
fn e1_small_slice_contains_the_reference_and_is_symmetric_in_y() {
    let v = json(&["domain", E1, "--slice", SLICE, "--grid", "21x21", "--json"]);
    assert_eq!(v["schema"], 1);
    assert_eq!(v["grid"], serde_json::json!([21, 21]));
    let ps = points(&v);
    let at = |i: usize, j: usize| &ps[j * 21 + i];
    // The reference is the grid point (10, 10): one-step correction, the reference controls.
    let r = at(10, 10);
    assert_eq!(r["value"], serde_json::json!([0.0, 0.0]));
    let d = r["solutions"][0]["one_step_distance"].as_f64().unwrap();
    assert!(d < 1e-9, "{d}");
    for i in 0..21 {
        for j in 0..21 {
            let (p, q) = (at(i, j), at(i, 20 - j));
            let (sp, sq) = (&p["solutions"][0], &q["solutions"][0]);
            let dp = sp["one_step_distance"].as_f64().unwrap();
            let dq = sq["one_step_distance"].as_f64().unwrap();
            assert!((dp - dq).abs() < 1e-8, "({i},{j}): {dp} vs {dq}");
            for (cp, cq) in sp["controls"]
                .as_array()
                .unwrap()
                .iter()
                .zip(sq["controls"].as_array().unwrap())
            {
                let f = |c: &Value, k: &str| c[k].as_f64().unwrap();
                assert!((f(cp, "phi") + f(cq, "phi")).abs() < 1e-8);
                assert!((f(cp, "theta") - f(cq, "theta")).abs() < 1e-8);
                assert!((f(cp, "kd") - f(cq, "kd")).abs() < 1e-4);
            }
        }
    }
}

#[test]
fn g_corrects_in_one_step_along_the_x_axis() {
    let v = json(&["domain", G, "--slice", SLICE, "--grid", "21x11", "--json"]);
    let ps = points(&v);
    for p in ps.iter().filter(|p| p["j"] == 5) {
        assert_eq!(p["value"][1], 0.0);
        let d = p["solutions"][0]["one_step_distance"].as_f64().unwrap();
        assert!(d <= 1e-9, "{p}");
    }
    // Off the axis the correction takes two steps.
    let off = ps.iter().find(|p| p["j"] == 0 && p["i"] == 10).unwrap();
    assert!(off["solutions"][0]["one_step_distance"].as_f64().unwrap() > 1e-3);
}

#[test]
fn threads_resume_and_shards_give_the_same_document() {
    let dir = tempfile::tempdir().unwrap();
    let path = |n: &str| dir.path().join(n).to_string_lossy().into_owned();
    let base = [
        "domain",
        E1,
        "--slice",
        SLICE,
        "--grid",
        "15x15",
        "--stripes",
        "2",
    ];
    let with = |extra: &[&str]| {
        let mut a: Vec<&str> = base.to_vec();
        a.extend(extra);
        a.iter().map(|s| s.to_string()).collect::<Vec<_>>()
    };
    let run = |extra: &[&str]| {
        let a = with(extra);
        json(&a.iter().map(String::as_str).collect::<Vec<_>>())
    };
    let one = run(&["--threads", "1", "--json"]);
    let two = run(&["--threads", "2", "--json"]);
    assert_eq!(one, two);

    // Killed after some solutions (test hook), then resumed.
    let cp = path("e1.state");
    let a = with(&["--checkpoint", &cp, "--stop-after", "60"]);
    let (status, _, err) = slipc(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(status, 3, "{err}");
    let resumed = run(&["--checkpoint", &cp, "--resume", "--json"]);
    assert_eq!(resumed, one);

    // Two shards, merged.
    let (s1, s2, m) = (path("s1"), path("s2"), path("merged"));
    for (k, f) in [("1/2", &s1), ("2/2", &s2)] {
        let a = with(&["--shard", k, "--checkpoint", f]);
        let (status, _, err) = slipc(&a.iter().map(String::as_str).collect::<Vec<_>>());
        assert_eq!(status, 0, "{err}");
    }
    let merged = json(&["domain", "merge", &s1, &s2, "--out", &m, "--json"]);
    assert_eq!(merged, one);
    // A missing shard is an error in the arguments (exit 2), not a partial map.
    let (status, _, err) = slipc(&["domain", "merge", &s1, "--out", &m]);
    assert_eq!(status, 2);
    assert!(err.contains("missing"), "{err}");
}

/// The summary's results (every line but the work counters, and the global search's finds
/// without its evaluation count), and its work counters by name: how much the explorer did
/// changes with any tuning of the search while the results must not, so the snapshot holds the
/// results and the counters are checked against bounds.
fn results_and_work(out: &str) -> (String, Vec<(String, f64)>) {
    let mut results = String::new();
    let mut work = Vec::new();
    // `363 continuations, 966 neighbour steps …`: each number with the word after it.
    let mut counters = |text: &str| {
        let words: Vec<&str> = text.split_whitespace().collect();
        for w in words.windows(2) {
            let n = w[0].trim_start_matches('(');
            if let Ok(v) = n.parse::<f64>() {
                let name = w[1].trim_end_matches([',', ')']);
                work.push((name.to_string(), v));
            }
        }
    };
    for line in out.lines() {
        if let Some(rest) = line.trim_start().strip_prefix("work:") {
            counters(rest);
        } else if let Some((finds, evaluations)) = line
            .trim_start()
            .starts_with("global search:")
            .then(|| line.split_once(" ("))
            .flatten()
        {
            counters(evaluations);
            results.push_str(finds);
            results.push('\n');
        } else {
            results.push_str(line);
            results.push('\n');
        }
    }
    (results, work)
}

/// The explorer's work on the 11x13 E1 slice stays within about twice either side of what it
/// took when the counters left the snapshot (363 continuations, 966 predictor steps, 3226
/// Newton iterations at 8.99 per solution, 4000 linearisations, 888 residuals, 15 levels, 6818
/// evaluations of the global search): a change of the search that does far more or far less
/// work is seen here, while the results are the snapshot's.
fn work_within_bounds(work: &[(String, f64)]) {
    let bounds: [(&str, f64, f64); 8] = [
        ("continuations", 180.0, 730.0),
        ("neighbour", 480.0, 1950.0),
        ("Newton", 1600.0, 6500.0),
        ("per", 4.0, 18.0),
        ("linearisations", 2000.0, 8000.0),
        ("residuals", 0.0, 1800.0),
        ("levels", 8.0, 30.0),
        ("evaluations", 3400.0, 13700.0),
    ];
    for (name, lo, hi) in bounds {
        let found: Vec<f64> = work
            .iter()
            .filter(|(n, _)| n == name)
            .map(|(_, v)| *v)
            .collect();
        let [v] = found.as_slice() else {
            panic!("the summary's work counters have no single `{name}`: {work:?}");
        };
        assert!(
            (lo..=hi).contains(v),
            "{name}: {v} outside [{lo}, {hi}] ({work:?})"
        );
    }
}

#[test]
fn summary_snapshot_and_figures() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("e1.png");
    let svg = dir.path().join("e1.svg");
    let csv = dir.path().join("e1.csv");
    let (status, out, err) = slipc(&[
        "domain",
        E1,
        // Wide enough to meet the folds of Fig. 7's tongue.
        "--slice",
        "x=-0.5:0.5,y=-0.3:0.3",
        "--grid",
        "11x13",
        "--figure",
        png.to_str().unwrap(),
        "--figure",
        svg.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(status, 0, "{err}");
    let (results, work) = results_and_work(&out);
    insta::assert_snapshot!("domain_e1_summary", results);
    work_within_bounds(&work);
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    let be = |k: usize| u32::from_be_bytes([bytes[k], bytes[k + 1], bytes[k + 2], bytes[k + 3]]);
    assert_eq!(
        (be(16), be(20)),
        slipc::domain::output::FIGURE,
        "IHDR width and height"
    );
    // A white page compresses to a few kB; a filled map does not.
    assert!(bytes.len() > 10_000, "{} bytes", bytes.len());
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("width=\"860\"") && text.contains("height=\"700\""));
    assert!(text.matches("<rect").count() > 60, "the cells are drawn");
    let table = std::fs::read_to_string(&csv).unwrap();
    assert!(table.lines().count() > 143);
    assert!(table.starts_with(
        "i,j,x [m],y [m],solution,solutions,sheet,one_step_distance,theta0 [rad],phi0 [rad],kc0 [N/m],"
    ));
}

#[test]
fn the_wide_e1_slice_shows_fig7s_two_solutions_at_the_reference() {
    // Coarse, but wide enough for the holes and the dark sheet around the tongue. Without
    // comparing angles modulo whole turns this slice never finished (phi came back + 2 pi).
    let v = json(&[
        "domain",
        E1,
        "--slice",
        "x=-3:3,y=-1.5:1.5",
        "--grid",
        "31x16",
        "--json",
    ]);
    let m = &v["summary"];
    assert!(m["solutions"].as_u64().unwrap() < 2 * 496, "{m}");
    let far = m["max_one_step_distance"].as_f64().unwrap();
    assert!(
        (far - 17.33).abs() < 0.05,
        "Fig. 7's darkest green is 17.33: {far}"
    );
    // The grid point nearest the reference (x = 0, y = -0.1): a bright and a dark solution.
    let p = &points(&v)[7 * 31 + 15];
    let d: Vec<f64> = p["solutions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["one_step_distance"].as_f64().unwrap())
        .collect();
    assert_eq!(p["multiple"], true, "{p}");
    assert!(
        d.iter().any(|&x| x < 0.5) && d.iter().any(|&x| x > 15.0),
        "{d:?}"
    );
}
