//! Accuracy where the paper's figures live, at the edges of the laws' domains: G's retarded
//! end (Fig. 9B) and every solution of small E1 and G domain maps, each re-integrated on a
//! grid four times finer and at the tightest tolerance.

use crate::common;

use common::slipc;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde_json::Value;
use slipc::deadbeat::law::{self, Perturbation};
use slipc::lower::TargetMap;
use slipc::model::{Accuracy, Apex, Controls, Linear, Params, Slip};

const E1: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/specs/e1.slip");
const G: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/specs/g.slip");

fn lower(path: &str) -> TargetMap {
    let source = std::fs::read_to_string(path).expect("spec exists");
    let spec = slipc::check::check_source(&source).expect("spec checks");
    TargetMap::lower(&spec, &spec.problems[0]).expect("problem lowers")
}

/// Positions to `tol` per step, speeds to `tol / sqrt(l / g)`.
fn assert_apexes_agree(a: &[Apex<f64>], b: &[Apex<f64>], tol: f64, what: &str) {
    let speed = tol / (0.97f64 / 9.81).sqrt();
    for (n, (p, q)) in a.iter().zip(b).enumerate().skip(1) {
        for (i, (u, v)) in p.to_array().iter().zip(q.to_array()).enumerate() {
            let bound = n as f64 * if i == 1 || i == 3 { speed } else { tol };
            assert!(
                (u - v).abs() <= bound,
                "{what}: apex {n} component {i}: {u} vs {v} (bound {bound:e})"
            );
        }
    }
}

#[test]
fn the_g_law_reaches_its_retarded_end_where_the_leg_collapses() {
    let map = lower(G);
    let tightest = {
        let mut m = map.clone();
        m.slip.accuracy = Accuracy::tightest();
        m
    };
    for x in [-4.88, -4.9] {
        let x0 = Perturbation::parse(&format!("x={x}"))
            .unwrap()
            .apply(&map.reference_apexes[0]);
        let s = law::solve(&map, &x0, &law::config(&map)).unwrap_or_else(|e| panic!("x {x}: {e}"));
        // The law's answer is an answer of the exact map: its own apexes agree with the
        // tightest re-integration of its controls, and so does the target it reaches.
        let again = tightest.slip.rn(&x0, &s.controls).expect("re-integrates");
        assert_apexes_agree(&s.apexes, &again, 1e-10, &format!("G at x {x}"));
        let (f, _) = tightest.values(&x0, &s.unknowns).unwrap();
        let miss = (f - map.target()).amax();
        assert!(
            miss <= 2e-10,
            "x {x}: the tightest re-integration misses by {miss:e}"
        );
        // The leg nearly collapses: the body passes within centimetres of the foot.
        let rec = &map.slip.records(&x0, &s.controls).unwrap()[0];
        let b = rec.bottom;
        let r = (b.pos[0] - rec.foot[0])
            .hypot(b.pos[1] - rec.foot[1])
            .hypot(b.pos[2]);
        assert!(r < 0.05 * 0.97, "x {x}: leg length at bottom {r}");
    }
    // Beyond, the law ends, and says why: the leg collapses.
    let x0 = Perturbation::parse("x=-5")
        .unwrap()
        .apply(&map.reference_apexes[0]);
    let e = law::solve(&map, &x0, &law::config(&map)).expect_err("the law ends before x = -5");
    let text = e.to_string();
    assert!(text.contains("leg collapse"), "{text}");
    let (status, _, err) = slipc(&["solve", G, "--perturb", "x=-5"]);
    assert_eq!(status, 1, "{err}");
    assert!(err.contains("leg collapse"), "{err}");
    // The domain map of the sagittal line classifies the same end.
    let (status, out, err) = slipc(&[
        "domain",
        G,
        "--slice",
        "x=-4.95:-3.95,y=0:0",
        "--grid",
        "21x1",
        "--json",
    ]);
    assert_eq!(status, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    let ps = v["points"].as_array().unwrap();
    let inside = |p: &Value| !p["solutions"].as_array().unwrap().is_empty();
    assert!(!inside(&ps[0]), "x = -4.95 lies beyond the end");
    // The map's continuation takes grid-sized steps: it reaches the end to within two of
    // them (0.05 m), and the last point it reaches names the end.
    let last = ps
        .iter()
        .position(inside)
        .expect("the line is in the domain");
    assert!(last <= 2, "the map stops at x = {}", ps[last]["value"][0]);
    assert_eq!(ps[last]["boundary"], "leg_collapse", "{}", ps[last]);
}

/// Every solution of a domain map as `(x0, controls)`.
fn solutions(
    map: &TargetMap,
    spec: &str,
    slice: &str,
    grid: &str,
) -> Vec<(Apex<f64>, Vec<Controls<f64>>, bool)> {
    let (status, out, err) = slipc(&["domain", spec, "--slice", slice, "--grid", grid, "--json"]);
    assert_eq!(status, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    let axes: Vec<usize> = v["axes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| {
            let name = a["name"].as_str().unwrap();
            ["x", "xd", "y", "yd", "z"]
                .iter()
                .position(|n| *n == name)
                .unwrap()
        })
        .collect();
    let mut out = Vec::new();
    for p in v["points"].as_array().unwrap() {
        let sols = p["solutions"].as_array().unwrap();
        for s in sols {
            let mut x0 = map.reference_apexes[0].to_array();
            for (k, &a) in axes.iter().enumerate() {
                x0[a] += p["value"][k].as_f64().unwrap();
            }
            let cs = s["controls"]
                .as_array()
                .unwrap()
                .iter()
                .map(|c| {
                    let f = |k: &str| c[k].as_f64().unwrap();
                    Controls {
                        theta: f("theta"),
                        phi: f("phi"),
                        kc: f("kc"),
                        kd: f("kd"),
                    }
                })
                .collect();
            out.push((Apex::from_array(x0), cs, sols.len() > 1));
        }
    }
    out
}

#[test]
fn random_solutions_of_the_e1_and_g_domains_meet_the_tolerance_on_a_finer_grid() {
    let mut rng = ChaCha8Rng::seed_from_u64(10);
    for (spec, slice, grid) in [
        (E1, "x=-4:4,y=-4:4", "17x17"),
        (G, "x=-5:2,y=-0.2:0.2", "36x9"),
    ] {
        let map = lower(spec);
        let all = solutions(&map, spec, slice, grid);
        // Both sheets where the map has two: every point with two solutions, and a random
        // sample of the others.
        let (mut two, mut one): (Vec<_>, Vec<_>) = all.into_iter().partition(|s| s.2);
        one.shuffle(&mut rng);
        let take = 40;
        let picked: Vec<_> = two.drain(..).chain(one.into_iter().take(take)).collect();
        assert!(picked.len() >= 40, "{spec}: {} solutions", picked.len());
        let reference = map.slip.clone();
        let finer = map
            .slip
            .clone()
            .with_accuracy(map.slip.accuracy.refined(4).unwrap());
        let tightest = map.slip.clone().with_accuracy(Accuracy::tightest());
        let mut worst = 0.0f64;
        for (x0, cs, _) in &picked {
            let a = reference
                .rn(x0, cs)
                .expect("a reported solution integrates");
            for other in [&finer, &tightest] {
                let b = other.rn(x0, cs).expect("and on a finer grid too");
                assert_apexes_agree(&a, &b, 1e-10, spec);
                worst = worst.max(a.last().unwrap().distance(b.last().unwrap()));
            }
        }
        eprintln!(
            "{spec}: {} solutions re-integrated, worst distance {worst:e}",
            picked.len()
        );
    }
}

#[test]
fn the_integrator_tolerance_is_a_length_within_what_the_integrator_can_keep() {
    // `map --tolerance` out of range is a wrong argument, and says the range.
    let (status, _, err) = slipc(&[
        "map",
        "--apex",
        "0,8.22,0,0,0.886",
        "--controls",
        "0.477,0,18773,18773",
        "--tolerance",
        "1e-20",
    ]);
    assert_eq!(status, 2, "{err}");
    assert!(err.contains("1e-13"), "{err}");
    // In a spec: a located error for a value out of range and for a wrong unit (a bare number
    // is SI, as everywhere in the language).
    let source = std::fs::read_to_string(E1).unwrap();
    let with = |setting: &str| {
        let text = source.replace(
            "    synergies {",
            &format!("    integrator {{\n        {setting}\n    }}\n    synergies {{"),
        );
        assert_ne!(text, source, "the spec has a synergies block");
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.slip");
        std::fs::write(&path, text).unwrap();
        slipc(&["check", path.to_str().unwrap()])
    };
    let (status, _, err) = with("tolerance = 1e-20 m");
    assert_eq!(status, 2, "{err}");
    assert!(err.contains("must lie in"), "{err}");
    let (status, _, err) = with("tolerance = 1e-10 s");
    assert_eq!(status, 2, "{err}");
    assert!(err.contains("must be a length"), "{err}");
    let (status, _, err) = with("tolerance = 1e-10");
    assert_eq!(status, 0, "{err}");
    let (status, _, err) = with("tolerance = 1e-8 m");
    assert_eq!(status, 0, "{err}");
}

/// The error control's certificate where it is tightest: a step's summed estimate must exceed
/// twice its true apex error (against the tightest setting) at random points over and beyond the
/// domains of `specs/` (angles 20° to 65°, stiffnesses 6,000 to 40,000 N/m, touchdown to
/// near-collapse legs), at three tolerances. A sharper estimate than the model's, or a
/// coarser first grid than its error allows, fails here before it fails on a figure.
#[test]
fn the_step_error_estimate_bounds_the_true_error_at_random_points() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let params = Params::SPRINTER;
    let lever = (params.leg() / params.gravity()).sqrt();
    let tight = Slip::new(params, Linear).with_accuracy(Accuracy::tightest());
    let deg = std::f64::consts::PI / 180.0;
    let mut uniform = |lo: f64, hi: f64| {
        lo + (hi - lo) * (rand::Rng::next_u64(&mut rng) >> 11) as f64 / (1u64 << 53) as f64
    };
    for tolerance in [1e-8, 1e-9, 1e-10] {
        let slip = Slip::new(params, Linear).with_accuracy(Accuracy::new(tolerance).unwrap());
        let (mut steps, mut least) = (0, f64::INFINITY);
        for _ in 0..2000 {
            let x = Apex {
                x: 0.0,
                xd: uniform(6.0, 10.0),
                y: 0.0,
                yd: uniform(-0.5, 0.5),
                z: uniform(0.8, 1.0),
            };
            let u = Controls {
                theta: uniform(20.0, 65.0) * deg,
                phi: uniform(-10.0, 10.0) * deg,
                kc: uniform(6000.0, 40000.0),
                kd: uniform(6000.0, 40000.0),
            };
            let (Ok(a), Ok(b)) = (slip.step(&x, &u), tight.step(&x, &u)) else {
                continue;
            };
            steps += 1;
            let (p, q) = (a.apex.to_array(), b.apex.to_array());
            let error = (0..5)
                .map(|i| (p[i] - q[i]).abs() * if i == 1 || i == 3 { lever } else { 1.0 })
                .fold(0.0, f64::max);
            // With a margin of two: the least ratio measured is 5 (a stiff decompression,
            // kd 39,000 N/m after kc 16,000).
            assert!(
                2.0 * error <= a.error && a.error <= tolerance,
                "at {x:?} {u:?}, tolerance {tolerance:e}: true error {error:e}, estimate {:e}",
                a.error
            );
            least = least.min(a.error / error.max(f64::MIN_POSITIVE));
        }
        assert!(steps >= 1000, "{steps} of 2000 random steps succeeded");
        eprintln!("tolerance {tolerance:e}: {steps} steps, estimate / error at least {least:.1}");
    }
}
