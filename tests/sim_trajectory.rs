//! `simulate --trajectory-csv` and `--json --trajectory`: the dense samples of a run, checked
//! against conservation of energy within each phase, the spring law's closed form, the
//! flight parabola and the run's own apexes.

use crate::common;

use common::slipc;
use serde_json::Value;

const MASS: f64 = 72.7;
const LEG: f64 = 0.97;
const G: f64 = 9.81;

/// One row of the trajectory CSV, by column name (the header carries the units).
#[derive(Debug, serde::Deserialize)]
struct Row {
    step: usize,
    #[serde(rename = "time [s]")]
    time: f64,
    phase: String,
    #[serde(rename = "x [m]")]
    x: f64,
    #[serde(rename = "y [m]")]
    y: f64,
    #[serde(rename = "z [m]")]
    z: f64,
    #[serde(rename = "xd [m/s]")]
    xd: f64,
    #[serde(rename = "yd [m/s]")]
    yd: f64,
    #[serde(rename = "zd [m/s]")]
    zd: f64,
    #[serde(rename = "foot_x [m]")]
    foot_x: Option<f64>,
    #[serde(rename = "foot_y [m]")]
    foot_y: Option<f64>,
    #[serde(rename = "leg_length [m]")]
    leg_length: Option<f64>,
    #[serde(rename = "leg_force [N]")]
    leg_force: f64,
}

/// An energy-changing perturbation, so that `kd[0]` differs from `kc[0]` and a sample given
/// the wrong phase's stiffness would break the energy balance by tens of joules.
fn run() -> (Vec<Row>, Value) {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("traj.csv");
    let name = file.to_str().unwrap();
    let (status, out, err) = slipc(&[
        "simulate",
        "specs/e1.slip",
        "--perturb",
        "xd=-0.03,y=0.03",
        "--steps",
        "3",
        "--trajectory-csv",
        name,
        "--json",
        "--trajectory",
    ]);
    assert_eq!(status, 0, "{err}");
    let doc: Value = serde_json::from_str(&out).unwrap();
    let text = std::fs::read_to_string(&file).unwrap();
    assert!(text.starts_with(
        "step,time [s],phase,x [m],y [m],z [m],xd [m/s],yd [m/s],zd [m/s],foot_x [m],foot_y [m],leg_length [m],leg_force [N]\n"
    ));
    let rows: Vec<Row> = csv::Reader::from_reader(text.as_bytes())
        .deserialize()
        .collect::<Result<_, _>>()
        .unwrap();
    (rows, doc)
}

#[test]
fn energy_is_conserved_within_every_phase_and_the_force_is_the_spring_law() {
    let (rows, doc) = run();
    let steps = doc["steps"].as_array().unwrap();
    assert_eq!(rows.iter().map(|r| r.step).max(), Some(3));
    let kc0 = steps[0]["controls"]["kc"].as_f64().unwrap();
    let kd0 = steps[0]["controls"]["kd"].as_f64().unwrap();
    assert!(
        (kd0 - kc0).abs() > 100.0,
        "the test needs kd != kc: {kc0} {kd0}"
    );
    let mut checked = 0;
    for (j, s) in steps.iter().enumerate() {
        let k = |c: &str| s["controls"][c].as_f64().unwrap();
        let step: Vec<&Row> = rows.iter().filter(|r| r.step == j + 1).collect();
        // Descent, compression, decompression, ascent: contiguous runs of one phase.
        let mut segments: Vec<Vec<&Row>> = Vec::new();
        for r in &step {
            match segments.last_mut() {
                Some(seg) if seg[0].phase == r.phase => seg.push(r),
                _ => segments.push(vec![r]),
            }
        }
        let names: Vec<&str> = segments.iter().map(|s| s[0].phase.as_str()).collect();
        assert_eq!(names, ["flight", "compression", "decompression", "flight"]);
        let mut level = Vec::new();
        for seg in &segments {
            let stiffness = match seg[0].phase.as_str() {
                "compression" => k("kc"),
                "decompression" => k("kd"),
                _ => 0.0,
            };
            let energy: Vec<f64> = seg
                .iter()
                .map(|r| {
                    let kinetic = 0.5 * MASS * (r.xd * r.xd + r.yd * r.yd + r.zd * r.zd);
                    let elastic = r
                        .leg_length
                        .map_or(0.0, |l| 0.5 * stiffness * (LEG - l).powi(2));
                    kinetic + MASS * G * r.z + elastic
                })
                .collect();
            assert!(
                energy.len() > 20,
                "{} of step {} is sampled",
                seg[0].phase,
                j + 1
            );
            let (lo, hi) = energy
                .iter()
                .fold((f64::MAX, f64::MIN), |(a, b), e| (a.min(*e), b.max(*e)));
            // The integrator meets 1e-10 m per step; the energy of ~3 kJ then holds to ~1e-7 J.
            assert!(
                hi - lo < 1e-5,
                "step {} {}: energy spread {}",
                j + 1,
                seg[0].phase,
                hi - lo
            );
            level.push(energy[0]);
            checked += 1;
        }
        // The leg is at rest length at touchdown and liftoff, so the energy of flight equals
        // its stance neighbour's; switching kc to kd at bottom adds (kd - kc) (l - r_b)^2 / 2.
        let r_b = segments[1].last().unwrap().leg_length.unwrap();
        assert!((level[1] - level[0]).abs() < 1e-5 && (level[3] - level[2]).abs() < 1e-5);
        let jump = 0.5 * (k("kd") - k("kc")) * (LEG - r_b).powi(2);
        assert!(
            (level[2] - level[1] - jump).abs() < 1e-5,
            "step {}: bottom jump",
            j + 1
        );
        for r in &step {
            match r.phase.as_str() {
                "flight" => {
                    assert!(r.foot_x.is_none() && r.leg_length.is_none() && r.leg_force == 0.0);
                }
                p => {
                    let (fx, fy, len) =
                        (r.foot_x.unwrap(), r.foot_y.unwrap(), r.leg_length.unwrap());
                    let d = ((r.x - fx).powi(2) + (r.y - fy).powi(2) + r.z.powi(2)).sqrt();
                    assert!(
                        (d - len).abs() < 1e-12,
                        "leg length is the foot-body distance"
                    );
                    assert!(len <= LEG + 1e-9, "the leg is never longer than at rest");
                    let kk = if p == "compression" { k("kc") } else { k("kd") };
                    assert!((r.leg_force - kk * (LEG - len)).abs() < 1e-8, "linear law");
                    let foot = s["foot"].as_array().unwrap();
                    assert_eq!(fx, foot[0].as_f64().unwrap());
                }
            }
        }
        // Each step runs from its start apex to its end apex, time ordered.
        assert!(step.windows(2).all(|w| w[0].time <= w[1].time));
        let last = step.last().unwrap();
        let apex = &s["apex"];
        for (v, key) in [(last.x, "x"), (last.y, "y"), (last.z, "z"), (last.xd, "xd")] {
            assert!(
                (v - apex[key].as_f64().unwrap()).abs() < 1e-8,
                "end apex {key}"
            );
        }
        assert!(last.zd.abs() < 1e-9);
        let start = s["start_time"].as_f64().unwrap();
        let dur = s["times"]["apex"].as_f64().unwrap();
        assert!((step[0].time - start).abs() < 1e-12 && (last.time - start - dur).abs() < 1e-12);
        let td = start + s["times"]["touchdown"].as_f64().unwrap();
        let first_stance = step.iter().find(|r| r.phase == "compression").unwrap();
        assert!(
            (first_stance.time - td).abs() < 1e-12,
            "stance opens at touchdown"
        );
        assert!((first_stance.leg_length.unwrap() - LEG).abs() < 1e-9);
    }
    assert_eq!(checked, 12);
}

#[test]
fn flight_samples_lie_on_the_parabola_and_json_repeats_the_csv() {
    let (rows, doc) = run();
    // Finite differences of the positions give the velocities (the parabola is exact).
    for w in rows.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        if a.phase == "flight" && b.phase == "flight" && a.step == b.step && b.time > a.time {
            let dt = b.time - a.time;
            let zd_mid = 0.5 * (a.zd + b.zd);
            assert!(((b.z - a.z) / dt - zd_mid).abs() < 1e-9);
            assert!(((b.x - a.x) / dt - a.xd).abs() < 1e-9);
            assert!(((b.zd - a.zd) / dt + G).abs() < 1e-7);
        }
    }
    let samples = doc["trajectory"].as_array().unwrap();
    assert_eq!(samples.len(), rows.len());
    for (s, r) in samples.iter().zip(&rows) {
        assert_eq!(s["phase"], r.phase.as_str());
        let close = |a: f64, b: f64| (a - b).abs() <= 4.0 * f64::EPSILON * b.abs().max(1.0);
        assert!(close(s["position"][2].as_f64().unwrap(), r.z));
        assert!(close(s["leg_force"].as_f64().unwrap(), r.leg_force));
        assert_eq!(s["foot"].is_null(), r.foot_x.is_none());
    }
}

#[test]
fn trajectory_flags_are_refused_where_they_mean_nothing() {
    let (status, _, err) = slipc(&["simulate", "specs/e1.slip", "--trajectory"]);
    assert_eq!(status, 2);
    assert!(
        err.contains("--trajectory adds the samples to the --json document"),
        "{err}"
    );
    let (status, _, err) = slipc(&[
        "simulate",
        "specs/e1.slip",
        "--noise",
        "0.001",
        "--trajectory-csv",
        "/tmp/never.csv",
    ]);
    assert_eq!(status, 2);
    assert!(err.contains("describe one run"), "{err}");
}
