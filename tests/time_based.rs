//! The time-based law (Wu & Geyer 2013; docs/terrain.md): the first step's controls tabulated
//! against the touchdown time over a range of ground heights, the check that the time tells
//! the heights apart, the interpolation's error bound; the law run on seeded terrain the
//! controller never sees, every step on target; its survival against amplitude beside
//! fixed-control leg placement (a claims test); a flat profile gives the flat model's bits;
//! and `slipc timelaw`'s statuses and words.

use crate::common;

use std::sync::Mutex;

use common::{lowered, slipc};
use slipc::deadbeat::law;
use slipc::deadbeat::time_based::{self, TimeLawError, TimeRow};
use slipc::model::Apex;
use slipc::sim::Simulator;
use slipc::sim::blind::{self, Controller, Fixed, Retabulated, TimePolicy};
use slipc::sim::terrain::{Draw, RandomTerrain};

#[test]
fn the_time_based_table_inverts_the_touchdown_time_and_bounds_its_error() {
    let map = lowered("e1");
    let x0 = map.reference_apexes[0];
    // From 5 cm down to 1 cm up (the sprinter's foot is 2.4 cm above the ground at apex).
    let grounds: Vec<f64> = (0..=12).map(|k| -0.05 + 0.005 * k as f64).collect();
    let table = time_based::tabulate(&map, &x0, &grounds).unwrap();
    assert_eq!(table.rows.len(), grounds.len());
    // A lower ground is met later.
    assert!(
        table
            .rows
            .windows(2)
            .all(|w| w[1].touchdown_time < w[0].touchdown_time)
    );
    // Each row's time gives back its own controls.
    for r in &table.rows {
        let c = table.controls_at(r.touchdown_time).unwrap();
        for (a, b) in c.iter().zip(&r.controls) {
            assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{a} vs {b}");
        }
    }
    // Between the rows: the law solved at a height between two of them, against the policy
    // at the time that height touches down; within the table's own bound.
    let h = -0.0225;
    let on = map.on_ground(&[h]).unwrap();
    let sol = law::solve(&on, &x0, &law::config(&on)).unwrap();
    let rec = on
        .slip
        .records_on(on.chart, &x0, &sol.chart_controls[..1], &[h])
        .unwrap();
    let policy = table.controls_at(rec[0].touchdown.t).unwrap();
    assert!(table.error_bound.len() == 4);
    for (c, (p, s)) in policy.iter().zip(&sol.chart_controls[0]).enumerate() {
        assert!(
            (p - s).abs() <= table.error_bound[c].max(1e-9),
            "control {c}: policy {p} against the law {s}, bound {}",
            table.error_bound[c]
        );
    }
    // The angle moves with the ground, and the bound is small against the angle's range.
    let theta: Vec<f64> = table.rows.iter().map(|r| r.controls[0]).collect();
    let range = theta.iter().cloned().fold(f64::MIN, f64::max)
        - theta.iter().cloned().fold(f64::MAX, f64::min);
    assert!(
        range > 0.01 && table.error_bound[0] < 0.01 * range,
        "{range} {:?}",
        table.error_bound
    );
    // Outside the table's times there is no policy.
    assert!(
        table
            .controls_at(table.rows[0].touchdown_time + 1e-3)
            .is_none()
    );
}

#[test]
fn a_table_needs_heights_the_law_can_reach() {
    let map = lowered("e1");
    let x0 = map.reference_apexes[0];
    assert!(matches!(
        time_based::tabulate(&map, &x0, &[0.0]),
        Err(TimeLawError::Heights { got: 1 })
    ));
    let e = time_based::tabulate(&map, &x0, &[0.0, 0.1]).unwrap_err();
    assert!(
        matches!(e, TimeLawError::Law { ground, .. } if ground == 0.1),
        "{e}"
    );
    assert!(
        e.to_string().contains("higher than the leg can meet it"),
        "{e}"
    );
}

#[test]
fn heights_the_touchdown_time_cannot_tell_apart_are_refused_with_both_heights() {
    let apex = lowered("time_based").reference_apexes[0];
    let row = |ground: f64, touchdown_time: f64| TimeRow {
        ground,
        touchdown_time,
        controls: vec![0.4, 0.0, 2e4, 2e4],
        apex,
    };
    let e = time_based::table(
        apex,
        vec![row(-0.01, 0.14), row(0.0, 0.13), row(0.01, 0.13)],
    )
    .unwrap_err();
    assert!(
        matches!(e, TimeLawError::Ambiguous { lower, higher, .. } if lower == 0.0 && higher == 0.01),
        "{e}"
    );
    let words = e.to_string();
    assert!(
        words.contains("grounds at 0 m and 0.01 m") && words.contains("cannot tell them apart"),
        "{words}"
    );
}

/// The table of the tests' runs: 5 cm down to 6 cm up by 1 cm (the law folds near 7 cm up:
/// at 6 cm the foot meets the ground 46 ms after apex).
fn grounds() -> Vec<f64> {
    (0..=11).map(|k| -0.05 + 0.01 * k as f64).collect()
}

/// A controller that logs every input it is given, to show what a controller can know: its
/// apex at each plan and the times since apex its policy is asked about. Neither is a height.
struct Logged<'a, C> {
    inner: &'a C,
    apexes: Mutex<Vec<Apex<f64>>>,
}

impl<C: Controller> Controller for Logged<'_, C> {
    fn plan(&self, step: usize, apex: &Apex<f64>) -> Result<Box<dyn TimePolicy + '_>, String> {
        self.apexes.lock().unwrap().push(*apex);
        self.inner.plan(step, apex)
    }
    fn aim(&self, step: usize, apex: &Apex<f64>, ground: f64) -> blind::Aim {
        self.inner.aim(step, apex, ground)
    }
}

#[test]
fn on_100_seeded_terrains_every_step_meets_its_target_and_the_controller_never_reads_a_height() {
    let map = lowered("time_based");
    let x0 = map.reference_apexes[0];
    let table = time_based::tabulate(&map, &x0, &grounds()).unwrap();
    let steps = 10;
    let sim = Simulator::new(&map, steps).unwrap();
    // The tolerance each step is held to: the table's a-posteriori miss of one step.
    let tolerance = blind::miss_bound(&sim, &table).unwrap();
    assert!(tolerance > 0.0 && tolerance < 1e-2, "{tolerance}");
    let each = Retabulated {
        plans: &sim,
        grounds: grounds(),
        reachable: false,
    };
    let mut worst = 0.0f64;
    for seed in 0..100 {
        // Within the table's heights: every step's ground from -5 cm to 5 cm.
        let terrain = RandomTerrain {
            draw: Draw::Uniform { amplitude: 0.05 },
            seed,
        }
        .heights(steps);
        let logged = Logged {
            inner: &each,
            apexes: Mutex::new(Vec::new()),
        };
        let run = sim.run_blind(&logged, &terrain, steps, tolerance);
        assert!(run.completed, "seed {seed}: {:?}", run.fell);
        assert_eq!(run.met, steps, "seed {seed}");
        for s in &run.steps {
            assert!(s.in_law && s.met, "seed {seed} step {}: {s:?}", s.step);
            worst = worst.max(s.criteria_distance.unwrap());
            // The world put the foot on the true ground at touchdown.
            let leg = map
                .chart
                .leg(&s.controls[..4], map.slip.params.leg())
                .unwrap();
            let foot = s.record.touchdown.pos[2] - leg.reach;
            assert!(
                (foot - s.ground).abs() < 1e-9,
                "{foot} against {}",
                s.ground
            );
        }
        // The controller was given the apexes the run reached, in order, and nothing else:
        // made again from those apexes alone, with no terrain, its policy holds the same
        // controls at every step's touchdown time, so nothing else reached it.
        let apexes = logged.apexes.into_inner().unwrap();
        assert_eq!(apexes.len(), steps);
        for (k, (a, s)) in apexes.iter().zip(&run.steps).enumerate() {
            let again = each.plan(k, a).unwrap();
            assert_eq!(again.controls_at(s.touchdown_time), s.controls);
        }
        // Against an independent truth on the first terrain: the law solved directly at each
        // step's apex on its true ground (which the controller never had) gives the controls
        // the leg held, to the table's interpolation bound.
        if seed == 0 {
            for (a, s) in apexes.iter().zip(&run.steps) {
                let on = map.on_ground(&[s.ground]).unwrap();
                let sol = law::solve(&on, a, &law::config(&on)).unwrap();
                for (c, (held, law)) in s.controls.iter().zip(&sol.chart_controls[0]).enumerate() {
                    assert!(
                        (held - law).abs() <= table.error_bound[c].max(1e-9),
                        "step {} control {c}: held {held}, the law {law}",
                        s.step
                    );
                }
            }
        }
    }
    // The full table misses far less than the half-density table's bound.
    assert!(worst < 0.5 * tolerance, "{worst} against {tolerance}");
}

#[test]
fn one_table_at_the_reference_apex_carries_each_miss_into_the_next_step() {
    // The leg's controls a function of the time since apex alone, never of the apex: a
    // step's small miss is a speed the law does not see, and it grows step by step (the
    // reason `timelaw` tabulates at every apex by default; docs/terrain.md).
    let map = lowered("time_based");
    let x0 = map.reference_apexes[0];
    let table = time_based::tabulate(&map, &x0, &grounds()).unwrap();
    let sim = Simulator::new(&map, 20).unwrap();
    let terrain = RandomTerrain {
        draw: Draw::Uniform { amplitude: 0.01 },
        seed: 0,
    }
    .heights(20);
    let run = sim.run_blind(&table.law(), &terrain, 20, 1e-3);
    assert!(run.completed);
    let d: Vec<f64> = run
        .steps
        .iter()
        .map(|s| s.criteria_distance.unwrap())
        .collect();
    assert!(d[19] > 20.0 * d[0], "{d:?}");
}

#[test]
fn the_time_based_law_survives_larger_amplitudes_than_leg_placement_on_the_same_terrains() {
    // Issue 31 item 4's claim on specs/time_based.slip: 20 seeded terrains of 40 steps per
    // amplitude, the same for both policies; `slipc timelaw specs/time_based.slip
    // --ground=-6cm:6cm:1cm --survival 4cm,5cm,6cm --seeds 20 --steps 40` prints these rows.
    let map = lowered("time_based");
    // The command's heights and tolerance, so the rows are the ones docs/terrain.md prints.
    let heights = slipc::commands::timelaw::GroundRange {
        from: -0.06,
        to: 0.06,
        step: 0.01,
    }
    .heights();
    let steps = 40;
    let sim = Simulator::new(&map, steps).unwrap();
    let table = time_based::tabulate(&map, &map.reference_apexes[0], &heights).unwrap();
    let tolerance = blind::miss_bound(&sim, &table).unwrap();
    let each = Retabulated {
        plans: &sim,
        grounds: heights,
        reachable: false,
    };
    let fixed = Fixed(map.reference_controls[0].clone());
    let rows = blind::survival(
        &sim,
        &each,
        &fixed,
        &[0.04, 0.05, 0.06],
        20,
        steps,
        tolerance,
    );
    // The time-based law takes every step of every run; within 5 cm every step is on target
    // (at 6 cm some steps meet grounds near the fold, where the table's bound is larger).
    for r in &rows {
        assert_eq!(r.time_based, 20, "{r:?}");
    }
    assert!(
        rows[..2].iter().all(|r| r.time_based_on_target == 20),
        "{rows:?}"
    );
    // Leg placement survives 4 cm but falls on some terrains of 5 and 6 cm.
    assert_eq!(rows[0].leg_placement, 20, "{:?}", rows[0]);
    assert!(
        rows[1].leg_placement < 20 && rows[2].leg_placement < 20,
        "{rows:?}"
    );
    // docs/terrain.md prints these rows (`slipc timelaw … --survival …`).
    let doc = std::fs::read_to_string("docs/terrain.md").unwrap();
    for r in &rows {
        let line = format!(
            "  {:>9}   {:>19} ({:>3})                      {:>10}",
            format!("{:.1} cm", r.amplitude * 100.0),
            r.time_based,
            r.time_based_on_target,
            r.leg_placement
        );
        assert!(doc.contains(&line), "docs/terrain.md lacks `{line}`");
    }
}

#[test]
fn a_flat_profile_gives_the_flat_models_bits() {
    let map = lowered("time_based");
    let x0 = map.reference_apexes[0];
    let sim = Simulator::new(&map, 5).unwrap();
    // Leg placement on a flat profile is the model's own steps of the reference controls.
    let fixed = Fixed(map.reference_controls[0].clone());
    let run = sim.run_blind(&fixed, &[0.0; 5], 5, 1e-9);
    let cs = vec![map.reference_controls[0].clone(); 5];
    let records = map.slip.records_in(map.chart, &x0, &cs).unwrap();
    for (s, r) in run.steps.iter().zip(&records) {
        assert_eq!(s.apex, r.apex);
        assert_eq!(s.record.touchdown, r.touchdown);
    }
    // The time-based law on it holds the flat row's controls, the reference's.
    let table = time_based::tabulate(&map, &x0, &grounds()).unwrap();
    let flat = table.rows.iter().find(|r| r.ground == 0.0).unwrap();
    let run = sim.run_blind(&table.law(), &[0.0; 5], 5, 1e-9);
    assert!(run.completed && run.met == 5, "{run:?}");
    for s in &run.steps {
        for (a, b) in s.controls.iter().zip(&flat.controls) {
            assert!((a - b).abs() <= 1e-9 * b.abs().max(1.0), "{a} vs {b}");
        }
    }
}

#[test]
fn timelaw_says_where_the_law_exists_and_refuses_bad_requests_in_words() {
    let (status, out, err) = slipc(&["timelaw", "specs/time_based.slip", "--ground=-2cm:10cm:2cm"]);
    assert_eq!(status, 1, "{out}{err}");
    assert!(
        out.contains("the law exists on: -2.0 cm to 6.0 cm"),
        "{out}"
    );
    assert!(
        out.contains("no law at 8.0 cm") && out.contains("fold"),
        "{out}"
    );
    let (status, _, err) = slipc(&["timelaw", "specs/time_based.slip", "--ground=6cm:-2cm:1cm"]);
    assert_eq!(status, 2);
    assert!(
        err.contains("FROM (0.06 m) must be below TO (-0.02 m)"),
        "{err}"
    );
    let (status, _, err) = slipc(&["timelaw", "specs/time_based.slip", "--ground=-2cm:2cm"]);
    assert_eq!(status, 2);
    assert!(err.contains("expected FROM:TO:STEP"), "{err}");
    let (status, _, err) = slipc(&["timelaw", "specs/time_based.slip", "--ground=-2cm:2kg:1cm"]);
    assert_eq!(status, 2);
    assert!(err.contains("TO `2kg`"), "{err}");
    let (status, _, err) = slipc(&[
        "timelaw",
        "specs/e1.slip",
        "--ground=-2cm:0:1cm",
        "--terrain",
        "random:uniform:1cm",
        "--table-at",
        "reference",
    ]);
    assert_eq!(status, 2);
    assert!(
        err.contains("one table held every step") && err.contains("a law of 2 steps"),
        "{err}"
    );
    let (status, out, err) = slipc(&[
        "timelaw",
        "specs/time_based.slip",
        "--ground=-5cm:6cm:1cm",
        "--terrain",
        "random:uniform:5cm:seed=7",
        "--steps",
        "8",
        "--json",
    ]);
    assert_eq!(status, 0, "{err}");
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(doc["run"]["time_based"]["met"], 8);
    assert_eq!(doc["run"]["time_based"]["completed"], true);
}

/// `--world-set`: the runs take place in a model the controller does not know. A world equal
/// to the spec gives the spec's runs bit for bit; the measured comparisons of docs/terrain.md
/// ("A world the controller does not know") hold; a bad name says which flag set it.
#[test]
fn a_world_the_controller_does_not_know_is_where_the_runs_take_place() {
    let study = |world: &[&str]| survival_study(world, "apex");
    let rows = survival_rows;
    let spec = study(&[]);
    let mut same = study(&["human.mass=80kg"]);
    assert_eq!(same["world_set"][0]["name"], "human.mass");
    same.as_object_mut().unwrap().remove("world_set");
    assert_eq!(same, spec, "a world equal to the spec is the spec");
    assert_eq!(rows(&spec), [[5, 5, 5], [5, 5, 5]]);
    // 10 % lighter than the controller thinks: the time-based law takes every step of every
    // terrain, on target on none; leg placement (the spec's controls) falls on every one.
    assert_eq!(rows(&study(&["human.mass=72kg"])), [[5, 0, 0], [5, 0, 0]]);
    // 10 % faster (21 % more kinetic energy) with tables at the apex reached: the law brings
    // every step back on target; leg placement falls on most terrains.
    let fast = rows(&study(&["running.speed=5.5m/s"]));
    assert_eq!(fast[0][..2], [5, 5]);
    assert_eq!(fast[1][..2], [5, 5]);
    assert!(fast[0][2] < 5 && fast[1][2] == 0, "{fast:?}");
    // 2.5 % heavier: the apex reached leaves the table's range without a law at its top
    // (a fold), so the controller has no policy; leg placement survives the small terrains.
    let heavy = rows(&study(&["human.mass=82kg"]));
    assert_eq!([heavy[0][0], heavy[1][0]], [0, 0], "{heavy:?}");
    assert_eq!(heavy[0][2], 5);
    let (status, out, _) = slipc(&[
        "timelaw",
        "specs/time_based.slip",
        "--ground=-6cm:6cm:1cm",
        "--terrain",
        "random:uniform:2cm:seed=1",
        "--steps",
        "3",
        "--world-set",
        "human.mass=82kg",
        "--json",
    ]);
    assert_eq!(status, 1);
    let d: serde_json::Value = serde_json::from_str(&out).unwrap();
    let fell = &d["run"]["time_based"]["fell"];
    assert_eq!(fell["code"], "no_policy", "{fell}");
    assert!(
        fell["message"].as_str().unwrap().contains("folds"),
        "{fell}"
    );
    // Refusals, in words.
    let (status, _, err) = slipc(&[
        "timelaw",
        "specs/time_based.slip",
        "--ground=-6cm:6cm:1cm",
        "--survival",
        "2cm",
        "--world-set",
        "human.mas=72kg",
    ]);
    assert_eq!(status, 2);
    assert!(err.contains("set by --world-set human.mas=72kg"), "{err}");
    let (status, _, err) = slipc(&[
        "timelaw",
        "specs/time_based.slip",
        "--ground=-6cm:6cm:1cm",
        "--world-set",
        "human.mass=72kg",
    ]);
    assert_eq!(status, 2);
    assert!(
        err.contains("ask for a run (--terrain) or a survival study"),
        "{err}"
    );
}

/// The survival study of `specs/time_based.slip` over ±6 cm (2 and 6 cm, 5 terrains of 10
/// steps each) with tables made as `table_at` says, in the world `world` (`--world-set`).
fn survival_study(world: &[&str], table_at: &str) -> serde_json::Value {
    let mut args = vec![
        "timelaw",
        "specs/time_based.slip",
        "--ground=-6cm:6cm:1cm",
        "--survival",
        "2cm,6cm",
        "--seeds",
        "5",
        "--steps",
        "10",
        "--table-at",
        table_at,
        "--json",
    ];
    for w in world {
        args.extend(["--world-set", w]);
    }
    let (status, out, err) = slipc(&args);
    assert_eq!(status, 0, "{err}");
    serde_json::from_str(&out).unwrap()
}

/// Per amplitude: time-based runs surviving, of them on target, leg placement surviving.
fn survival_rows(d: &serde_json::Value) -> Vec<[u64; 3]> {
    d["survival"]["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            ["time_based", "time_based_on_target", "leg_placement"].map(|k| r[k].as_u64().unwrap())
        })
        .collect()
}

/// A controller that tabulates, at every apex reached, only the heights its law reaches
/// (`--table-at reachable`): where the law exists over the whole range it is the full
/// table's controller, step for step; 2.5 % heavier than it thinks, the apex reached loses the
/// law at the top of the range, and the controller keeps a policy over the rest, so every
/// run survives the terrains that leave the full-range controller without one.
#[test]
fn a_table_of_the_heights_the_law_reaches_keeps_a_policy() {
    let study = survival_study;
    let rows = survival_rows;
    let (all, reach) = (study(&[], "apex"), study(&[], "reachable"));
    assert_eq!(reach["survival"]["table_at"], "reachable");
    assert_eq!(rows(&all), rows(&reach));
    let heavy = study(&["human.mass=82kg"], "reachable");
    assert_eq!(rows(&heavy)[0][0], 5, "{:?}", rows(&heavy));
    assert_eq!(rows(&heavy)[1][0], 5, "{:?}", rows(&heavy));
    assert_eq!(rows(&study(&["human.mass=82kg"], "apex"))[0][0], 0);

    // The table itself: at an apex from which the law folds at the top of the range, the
    // rows of the heights below the fold, each the law's row at that height.
    let map = lowered("time_based");
    let x = map.reference_apexes[0];
    let low = Apex { z: x.z - 0.02, ..x };
    let heights: Vec<f64> = (-6..=6).map(|k| f64::from(k) * 0.01).collect();
    let scanned = time_based::scan(&map, &low, &heights).unwrap();
    let failing: Vec<f64> = scanned
        .iter()
        .filter(|(_, r)| r.is_err())
        .map(|(h, _)| *h)
        .collect();
    assert!(
        !failing.is_empty(),
        "the law reaches every height from the lower apex"
    );
    assert!(time_based::tabulate(&map, &low, &heights).is_err());
    let t = time_based::tabulate_reachable(&map, &low, &heights).unwrap();
    let kept: Vec<f64> = t.rows.iter().map(|r| r.ground).collect();
    assert!(
        kept.len() >= 2 && kept.iter().all(|h| !failing.contains(h)),
        "{kept:?}"
    );
    let consecutive = heights
        .windows(kept.len())
        .any(|w| w.iter().zip(&kept).all(|(a, b)| a == b));
    assert!(consecutive, "{kept:?} is not a run of {heights:?}");
    for r in &t.rows {
        let (_, row) = scanned.iter().find(|(h, _)| *h == r.ground).unwrap();
        assert_eq!(row.as_ref().unwrap(), r);
    }
}

/// The lane change's tables: 6 cm down to 6 cm up by 1 cm.
fn lane_grounds() -> Vec<f64> {
    (0..=12).map(|k| -0.06 + 0.01 * k as f64).collect()
}

/// Leg placement along the lane change: the maneuver's controls on flat ground (the first-step
/// policy there, as `slipc timelaw` makes it).
fn scheduled(sim: &Simulator) -> blind::Scheduled {
    blind::Scheduled::planned(sim).unwrap()
}

#[test]
fn a_time_based_lane_change_holds_the_new_lane_on_ground_it_does_not_see() {
    // Issue 31 item 4 beyond the 2013 paper: the lateral two-step strategy (a 10 cm lane change
    // from apex 2, corrected in two steps with synergies E1) on random ground the controller
    // never reads. At every apex the two-step law is tabulated over the heights against the
    // touchdown time; each step is judged against its plan's next apex for the ground it met.
    let map = lowered("time_based_lane_change");
    assert_eq!(map.horizon, 2);
    let x0 = map.reference_apexes[0];
    let steps = 12;
    let sim = Simulator::new(&map, steps).unwrap();
    let table = time_based::tabulate(&map, &x0, &lane_grounds()).unwrap();
    let tolerance = blind::miss_bound(&sim, &table).unwrap();
    assert!(tolerance > 0.0 && tolerance < 1e-2, "{tolerance}");
    let each = Retabulated {
        plans: &sim,
        grounds: lane_grounds(),
        reachable: false,
    };
    let fixed = scheduled(&sim);
    let lane = 0.1;
    let mut drifted = 0;
    for seed in 0..20 {
        let terrain = RandomTerrain {
            draw: Draw::Uniform { amplitude: 0.04 },
            seed,
        }
        .heights(steps);
        let logged = Logged {
            inner: &each,
            apexes: Mutex::new(Vec::new()),
        };
        let run = sim.run_blind(&logged, &terrain, steps, tolerance);
        assert!(run.completed, "seed {seed}: {:?}", run.fell);
        assert_eq!(run.met, steps, "seed {seed}");
        for s in &run.steps {
            let aim = s.aim_distance.unwrap();
            assert!(s.in_law && s.met && aim <= tolerance, "seed {seed}: {s:?}");
            // From the fourth apex on the runner holds the new lane, whatever the ground.
            if s.step >= 4 {
                assert!(
                    (s.apex.y - lane).abs() < 1e-4 && s.apex.yd.abs() < 1e-4,
                    "seed {seed} step {}: y {} yd {}",
                    s.step,
                    s.apex.y,
                    s.apex.yd
                );
            }
        }
        // The controller was given the apexes reached (and its step), nothing else: made again
        // from those alone, its policy holds the same controls at every touchdown.
        let apexes = logged.apexes.into_inner().unwrap();
        assert_eq!(apexes.len(), steps);
        for (k, (a, s)) in apexes.iter().zip(&run.steps).enumerate() {
            assert_eq!(
                each.plan(k, a).unwrap().controls_at(s.touchdown_time),
                s.controls
            );
        }
        // Against an independent truth on the first terrain: the two-step law solved directly
        // at each apex on its true ground (which the controller never had), retargeted at that
        // step, gives the controls the leg held to that apex's table's interpolation bound.
        if seed == 0 {
            for (k, (a, s)) in apexes.iter().zip(&run.steps).enumerate() {
                let at = sim.map_at(k).unwrap();
                let on = at.on_ground(&[s.ground]).unwrap();
                let sol = law::solve(&on, a, &law::config(&on)).unwrap();
                let bound = time_based::tabulate(at, a, &lane_grounds())
                    .unwrap()
                    .error_bound;
                for (c, (held, law)) in s.controls.iter().zip(&sol.chart_controls[0]).enumerate() {
                    assert!(
                        (held - law).abs() <= bound[c].max(1e-9),
                        "step {} control {c}: held {held}, the law {law}, bound {}",
                        s.step,
                        bound[c]
                    );
                }
            }
        }
        // Leg placement on the same ground (the maneuver's flat-ground controls) drifts out of
        // the lane or falls.
        let open = sim.run_blind(&fixed, &terrain, steps, tolerance);
        let off = open
            .steps
            .last()
            .is_none_or(|s| (s.apex.y - lane).abs() > 0.05);
        drifted += usize::from(!open.completed || off);
    }
    assert!(
        drifted >= 18,
        "leg placement held the lane on {} terrains",
        20 - drifted
    );
}

#[test]
fn on_flat_ground_the_time_based_lane_change_is_the_planned_maneuver() {
    // With every height 0 the first row of every table is the flat plan's, so the time-based
    // law and leg placement both run the maneuver `simulate` runs on flat ground.
    let map = lowered("time_based_lane_change");
    let steps = 6;
    let sim = Simulator::new(&map, steps).unwrap();
    let flat = scheduled(&sim);
    let each = Retabulated {
        plans: &sim,
        grounds: lane_grounds(),
        reachable: false,
    };
    let run = sim.run_blind(&each, &[0.0; 6], steps, 1e-9);
    let open = sim.run_blind(&flat, &[0.0; 6], steps, 1e-9);
    assert!(run.completed && run.met == steps, "{run:?}");
    assert!(open.completed && open.met == steps, "{open:?}");
    for ((t, o), a) in run.steps.iter().zip(&open.steps).zip(&flat.apexes) {
        assert_eq!(o.apex, *a);
        assert!(
            t.apex.distance(a) < 1e-9,
            "step {}: {:?} vs {a:?}",
            t.step,
            t.apex
        );
    }
    // The lane is reached at apex 2 and held.
    assert!((run.steps[5].apex.y - 0.1).abs() < 1e-9);
}

#[test]
fn the_time_based_lane_change_survives_rough_ground_where_leg_placement_falls() {
    // `slipc timelaw specs/time_based_lane_change.slip --ground=-6cm:6cm:1cm --survival 2cm,4cm
    // --seeds 20 --steps 40`: every terrain run to the end with every step on its plan, while
    // the maneuver's flat-ground controls fall on every one (docs/terrain.md prints the rows).
    let (status, out, err) = slipc(&[
        "timelaw",
        "specs/time_based_lane_change.slip",
        "--ground=-6cm:6cm:1cm",
        "--survival",
        "2cm,4cm",
        "--seeds",
        "20",
        "--steps",
        "40",
        "--json",
    ]);
    assert_eq!(status, 0, "{err}");
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(doc["horizon"], 2);
    assert_eq!(doc["maneuver"], true);
    let rows = doc["survival"]["rows"].as_array().unwrap();
    let doc_md = std::fs::read_to_string("docs/terrain.md").unwrap();
    for r in rows {
        assert_eq!(r["time_based"], 20, "{r}");
        assert_eq!(r["time_based_on_target"], 20, "{r}");
        assert_eq!(r["leg_placement"], 0, "{r}");
        let line = format!(
            "  {:>9}   {:>19} ({:>3})                      {:>10}",
            format!("{:.1} cm", r["amplitude"].as_f64().unwrap() * 100.0),
            r["time_based"].as_u64().unwrap(),
            r["time_based_on_target"].as_u64().unwrap(),
            r["leg_placement"].as_u64().unwrap()
        );
        assert!(doc_md.contains(&line), "docs/terrain.md lacks `{line}`");
    }
}
