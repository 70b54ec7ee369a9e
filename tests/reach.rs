//! Appendix A as a computation: from a laterally shifted apex at rest, no control of one step
//! (foot placement, three stiffnesses, the rest-length change) reaches the target at rest,
//! while two steps change lanes exactly.

use crate::common;
use common::lowered;

use slipc::model::Apex;
use slipc::reach::{ReachConfig, reach};

#[test]
fn appendix_a_one_step_never_reaches_the_shifted_apex_at_rest_but_two_steps_do() {
    let map = lowered("lane_change_in_place_actuated");
    assert_eq!(map.slip.controls_per_step(), 6, "fx, fy, kc, kd, k2, dl");
    let x = map.reference_apexes[0];
    let start = Apex { y: x.y + 0.1, ..x };
    let config = ReachConfig {
        samples: 4000,
        seed: 7,
        ..ReachConfig::default()
    };
    let r = reach(&map, &start, &map.reference_apexes[1], &config).unwrap();
    assert!(r.in_domain > 1000, "{} samples in the domain", r.in_domain);
    // The leg only pushes, away from a foot that cannot move: every apex displaced from the
    // start leaves with horizontal speed, growing with the displacement.
    let displaced: Vec<_> = r.reached.iter().filter(|p| p.displacement > 0.02).collect();
    assert!(displaced.len() > 500);
    for p in &displaced {
        assert!(
            p.speed > 0.5 * p.displacement,
            "displaced {:.4} m at {:.4} m/s: {:?}",
            p.displacement,
            p.speed,
            p.controls
        );
    }
    let least = r.least_speed_when_displaced.unwrap();
    assert!(least > 0.05, "{least}");
    // The nearest sample is a hop in place beside the target, never the target.
    let n = r.nearest.as_ref().unwrap();
    assert!(n.distance > 0.09, "{n:?}");
    // The same seed gives the same samples.
    let again = reach(&map, &start, &map.reference_apexes[1], &config).unwrap();
    assert_eq!(r, again);

    // Two steps: the maneuver's law at the reference moves the body 10 cm to the right and
    // brings it to rest there.
    let report = slipc::deadbeat::check(&map);
    assert!(report.holds, "{:?}", report.conditions);
    let s = slipc::deadbeat::solve(&map, &x, &slipc::deadbeat::law::config(&map)).unwrap();
    assert!(s.residual < 1e-9, "{}", s.residual);
    let end = s.apexes[2];
    assert!((end.y - (x.y - 0.1)).abs() < 1e-9, "{end:?}");
    assert!(end.xd.hypot(end.yd) < 1e-9, "{end:?}");
}

#[test]
fn reach_command_writes_its_figure_and_refuses_bad_arguments() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("reach.png");
    let csv = dir.path().join("reach.csv");
    let spec = "specs/lane_change_in_place_actuated.slip";
    let (code, out, err) = common::slipc(&[
        "reach",
        spec,
        "--perturb",
        "y=0.1",
        "--samples",
        "300",
        "--figure",
        png.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("least horizontal speed"), "{out}");
    assert!(std::fs::metadata(&png).unwrap().len() > 10_000);
    let rows = std::fs::read_to_string(&csv).unwrap();
    assert!(
        rows.starts_with("fx [m],fy [m],kc [N/m],kd [N/m],k2 [N/m],dl [m],x [m]"),
        "{rows}"
    );
    let (code, json, _) = common::slipc(&["reach", spec, "--samples", "50", "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["schema"], 1);
    assert_eq!(v["samples"], 50);
    for bad in [
        vec!["--samples", "0"],
        vec!["--figure", "reach.jpg"],
        vec!["--perturb", "q=1"],
    ] {
        let mut args = vec!["reach", spec];
        args.extend(bad.iter().copied());
        let (code, _, err) = common::slipc(&args);
        assert_eq!(code, 2, "{bad:?}: {err}");
        assert!(!err.is_empty());
    }
}

/// The declared problem `name` of the declared model spec at `path`, lowered.
fn declared_map(path: &str, name: &str) -> slipc::lower::declared::DeclaredMap {
    let text = std::fs::read_to_string(path).expect("spec");
    let spec = slipc::check::check_source(&text).expect("checks");
    let p = spec
        .declared_problem(name)
        .expect("declared problem")
        .clone();
    slipc::lower::declared::DeclaredMap::lower(&spec, &p).expect("lowers")
}

/// `reach` on the paper's SLIP written in the language samples the built-in model's
/// one-step map: every reached section is the built-in's apex at the same controls (another
/// integrator, another event code) to 1e-9 (m, m/s), over the default ranges out to the
/// domain's edges; the samples that leave the domain are the built-in's (but for a few
/// grazing touchdowns both decide within rounding).
#[test]
fn declared_reach_samples_the_builtin_slips_one_step_map() {
    use slipc::model::{Accuracy, Controls, Linear, Params, Slip};
    use slipc::reach::declared;
    let map = declared_map("specs/models/slip3d.slip", "e1");
    let m = map.model();
    assert_eq!(m.coord_names(), ["x", "xd", "y", "yd", "z"]);
    assert_eq!(m.control_names(), ["theta", "phi", "kc", "kd"]);
    let p = |n: &str| m.params.iter().find(|(k, _, _)| k == n).expect("param").1;
    let slip = Slip::new(
        Params::new(p("mass"), p("leg"), p("gravity")).expect("params"),
        Linear,
    )
    .with_accuracy(Accuracy::default());
    let start = {
        let mut x = map.reference_sections[0].clone();
        x[2] += 0.1;
        x
    };
    let ranges = declared::ranges(&map, &[]).unwrap();
    // theta within 60° of its reference, kc and kd from a quarter to four times theirs.
    assert!((ranges[0].to - ranges[0].from - 2.0 * declared::ANGLE_SPAN).abs() < 1e-15);
    assert!(ranges[2].logarithmic && (ranges[2].to / ranges[2].from - 16.0).abs() < 1e-12);
    let config = ReachConfig {
        samples: 1500,
        seed: 3,
        ..ReachConfig::default()
    };
    let r = declared::reach(&map, &start, &map.reference_sections[1], ranges, &config).unwrap();
    assert!(r.in_domain > 200 && r.in_domain < 1500, "{}", r.in_domain);
    let mut worst: f64 = 0.0;
    let mut by_builtin = 0;
    for q in &r.reached {
        let c = Controls::from_array([q.controls[0], q.controls[1], q.controls[2], q.controls[3]]);
        let Ok(apex) = slip.r1(
            &Apex::from_array([start[0], start[1], start[2], start[3], start[4]]),
            &c,
        ) else {
            continue;
        };
        by_builtin += 1;
        let d = apex
            .to_array()
            .iter()
            .zip(&q.section)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        worst = worst.max(d);
        let target = Apex::from_array([
            map.reference_sections[1][0],
            map.reference_sections[1][1],
            map.reference_sections[1][2],
            map.reference_sections[1][3],
            map.reference_sections[1][4],
        ]);
        assert!((apex.distance(&target) - q.distance).abs() < 1e-9);
    }
    assert!(
        worst <= 1e-9,
        "the declared and built-in apexes differ by {worst:e}"
    );
    assert!(
        by_builtin + 5 >= r.in_domain,
        "{} declared samples in the domain, {by_builtin} of them in the built-in's",
        r.in_domain
    );
    // The nearest is the least distance of all, and the spans bound every sample.
    let n = r.nearest.as_ref().unwrap();
    assert!(r.reached.iter().all(|q| q.distance >= n.distance));
    let spans = r.spans.as_ref().unwrap();
    for q in &r.reached {
        for (v, [lo, hi]) in q.section.iter().zip(spans) {
            assert!(lo <= v && v <= hi);
        }
    }
}

/// The target is the gait's next section: the reference controls reach it from the
/// reference section (narrow ranges about them come within their width of it), and no
/// wide sample comes nearer than the nearest of the narrow ones.
#[test]
fn declared_reach_finds_the_walkers_target_at_its_reference_controls() {
    use slipc::reach::declared;
    let map = declared_map("specs/models/walker.slip", "speed");
    let c = &map.model().controls;
    let narrow: Vec<(String, f64, f64)> = ["theta", "phi", "k"]
        .iter()
        .zip(c)
        .map(|(n, v)| {
            let w = 1e-7 * v.abs().max(1.0);
            (n.to_string(), v - w, v + w)
        })
        .collect();
    let x0 = map.reference_sections[0].clone();
    let config = ReachConfig {
        samples: 50,
        seed: 1,
        ..ReachConfig::default()
    };
    let ranges = declared::ranges(&map, &narrow).unwrap();
    assert!(ranges.iter().all(|r| r.given && !r.logarithmic));
    let r = declared::reach(&map, &x0, &map.reference_sections[1], ranges, &config).unwrap();
    assert_eq!(r.in_domain, 50);
    let near = r.nearest.as_ref().unwrap().distance;
    assert!(near < 1e-5, "{near:e}");
    let wide = declared::reach(
        &map,
        &x0,
        &map.reference_sections[1],
        declared::ranges(&map, &[]).unwrap(),
        &ReachConfig {
            samples: 500,
            seed: 1,
            ..ReachConfig::default()
        },
    )
    .unwrap();
    assert!(wide.nearest.as_ref().unwrap().distance > near);
}

/// The CLI: a report the same on one and two threads, a CSV of the reached sections with
/// the document's nearest among its rows, and requests that cannot be drawn refused in
/// words (exit 2) with nothing written.
#[test]
fn declared_reach_on_the_cli() {
    let dir = std::env::temp_dir().join(format!("slipc-reach-declared-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = |t: &str| dir.join(format!("reached-{t}.csv"));
    let mut docs = Vec::new();
    for t in ["1", "2"] {
        let c = csv(t);
        let (status, out, err) = common::slipc_env(
            &[
                "reach",
                "specs/models/walker.slip",
                "--perturb",
                "yd=0.05",
                "--samples",
                "300",
                "--control-range",
                "theta=10deg:30deg",
                "--csv",
                c.to_str().unwrap(),
                "--json",
            ],
            &[("RAYON_NUM_THREADS", t)],
        );
        assert_eq!(status, 0, "{err}");
        docs.push(out);
    }
    assert_eq!(docs[0], docs[1]);
    let a = std::fs::read(csv("1")).unwrap();
    assert_eq!(a, std::fs::read(csv("2")).unwrap());
    let doc: serde_json::Value = serde_json::from_str(&docs[0]).unwrap();
    assert_eq!(doc["ranges"][0]["given"], true);
    assert!((doc["ranges"][0]["from"].as_f64().unwrap() - 10f64.to_radians()).abs() < 1e-15);
    assert!((doc["start"][2].as_f64().unwrap() - 0.05).abs() < 1e-15);
    let text = String::from_utf8(a).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "theta,phi,k [N/m],xd [m/s],y [m],yd [m/s],z [m],zd [m/s],ax [m],ay [m],distance"
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len() as u64, doc["in_domain"].as_u64().unwrap());
    let nearest = doc["nearest"]["distance"].as_f64().unwrap();
    let least = rows.iter().map(|r| r[10]).fold(f64::INFINITY, f64::min);
    assert_eq!(least, nearest);
    assert!(
        rows.iter()
            .all(|r| (10f64.to_radians()..=30f64.to_radians()).contains(&r[0]))
    );

    let fig = dir.join("never.png");
    for (args, says) in [
        (
            vec!["--control-range", "stiffness=1:2"],
            "not a control of model `walker`",
        ),
        (
            vec!["--control-range", "k=2kN/m:1kN/m"],
            "from a lower to a higher value",
        ),
        (
            vec!["--control-range", "k=1kN/m:2kN/m,k=1kN/m:3kN/m"],
            "given twice",
        ),
        (
            vec!["--control-range", "k=1m:2m"],
            "`1m` is a length (m), but a stiffness (N/m) is expected",
        ),
        (vec!["--control-range", "theta"], "is not `name=lo:hi`"),
        (vec!["--axes", "xd,q"], "`q` is not a section coordinate"),
        (vec!["--axes", "xd"], "is not two section coordinates"),
        (vec!["--axes", "xd,xd"], "given twice"),
        (vec!["--samples", "0"], "--samples must be from 1"),
    ] {
        let mut full = vec![
            "reach",
            "specs/models/walker.slip",
            "--figure",
            fig.to_str().unwrap(),
        ];
        full.extend(args.iter().copied());
        let (status, _, err) = common::slipc(&full);
        assert_eq!(status, 2, "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!fig.exists(), "{args:?} wrote the figure");
    }
    // A dimensional control whose reference is zero has no default range.
    let text = std::fs::read_to_string("specs/models/walker.slip")
        .unwrap()
        .replace(
            "control k = 20 kN/m",
            "control k = 20 kN/m\n    control reach = 0 m",
        )
        .replace(
            "set bx = x + leg * sin(theta) * cos(phi)",
            "set bx = x + leg * sin(theta) * cos(phi) + reach",
        );
    let spec = dir.join("walker_reach.slip");
    std::fs::write(&spec, &text).unwrap();
    let (status, _, err) = common::slipc(&["reach", spec.to_str().unwrap(), "--samples", "20"]);
    assert_eq!(status, 2, "{err}");
    assert!(
        err.contains("control `reach` has the reference value 0 m, so no default range"),
        "{err}"
    );
    let (status, out, err) = common::slipc(&[
        "reach",
        spec.to_str().unwrap(),
        "--samples",
        "20",
        "--control-range",
        "reach=-5cm:5cm",
    ]);
    assert_eq!(status, 0, "{err}");
    assert!(
        out.contains("reach    -0.050000 to 0.050000 m, as given"),
        "{out}"
    );
    // The built-in SLIP's ranges are its own.
    let (status, _, err) =
        common::slipc(&["reach", "specs/e1.slip", "--control-range", "theta=0:1"]);
    assert_eq!(status, 2);
    assert!(err.contains("for problems on declared models"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
