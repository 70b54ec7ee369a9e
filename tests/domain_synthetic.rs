//! The domain explorer on an analytic slice with known answers, without the SLIP:
//! `F(a, b, u) = u³ - 3u - (a + b/2)` has three branches; the middle one (through the reference
//! `u = 0`) folds where `a + b/2 = ±2`, the lower (`u < -1`) exists for `a + b/2 < 2`, the upper
//! (`u > 1`) for `a + b/2 > -2`; the map's domain ends at `a = -2.7` for every branch.

use std::collections::BTreeMap;

use nalgebra::{DMatrix, DVector, dvector};
use slipc::domain::output::report;
use slipc::domain::{
    Axis, Boundary, ExploreConfig, Grid, Halt, Identity, Record, Slice, State, explore, merge,
    shard_stripes, state_from_bytes, state_to_bytes,
};
use slipc::solve::{Linearised, ParametrisedMap};

#[derive(Debug, Clone, thiserror::Error)]
#[error("outside: a = {0}")]
struct Outside(f64);

struct Cubic;

impl ParametrisedMap for Cubic {
    type Error = Outside;
    fn unknowns(&self) -> usize {
        1
    }
    fn residual(&self, p: &DVector<f64>, u: &DVector<f64>) -> Result<DVector<f64>, Outside> {
        if p[0] < -2.7 {
            return Err(Outside(p[0]));
        }
        Ok(dvector![u[0].powi(3) - 3.0 * u[0] - (p[0] + 0.5 * p[1])])
    }
    fn linearise(&self, p: &DVector<f64>, u: &DVector<f64>) -> Result<Linearised, Outside> {
        Ok(Linearised {
            f: self.residual(p, u)?,
            f_u: DMatrix::from_element(1, 1, 3.0 * u[0] * u[0] - 3.0),
            f_p: DMatrix::from_row_slice(1, 2, &[-1.0, -0.5]),
        })
    }
}

/// A slice of a one-unknown map on its two parameters, from the reference `u = 0` at `(0, 0)`.
struct On<M>(M);

impl<M: ParametrisedMap<Error = Outside> + Sync> Slice for On<M> {
    type Map = M;
    fn map(&self) -> &M {
        &self.0
    }
    fn parameters(&self, v: [f64; 2]) -> DVector<f64> {
        dvector![v[0], v[1]]
    }
    fn reference(&self) -> (DVector<f64>, DVector<f64>) {
        (dvector![0.0, 0.0], dvector![0.0])
    }
    fn record(&self, _v: [f64; 2], u: &DVector<f64>) -> Result<Record, (Boundary, String)> {
        Ok(Record {
            controls: vec![u[0]],
            one_step_distance: u[0].abs(),
        })
    }
    fn classify(&self, e: &Outside) -> (Boundary, String) {
        (Boundary::Domain, e.to_string())
    }
}

fn grid(stripes: usize) -> Grid {
    let axis = |name: &str, index, from, to| Axis {
        name: name.into(),
        index,
        from,
        to,
    };
    // a_i = -2.96 + 0.1 i: no grid point on a fold or on the domain's end.
    Grid::new(
        [axis("a", 0, -2.96, 3.04), axis("b", 1, -1.0, 1.0)],
        61,
        5,
        stripes,
    )
    .unwrap() // a valid literal grid
}

fn identity() -> Identity {
    Identity {
        fingerprint: "cubic".into(),
        problem: "cubic".into(),
        control_names: vec!["u".into()],
        steps: 1,
        axis_units: Vec::new(),
        control_units: Vec::new(),
    }
}

fn run(state: &mut State, cfg: &ExploreConfig, threads: usize) -> Result<(), Halt> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap(); // a fixed small pool always builds
    pool.install(|| explore(&On(Cubic), state, cfg, &mut |_| Ok(())))
}

fn full(stripes: usize, threads: usize) -> State {
    let mut s = State::new(grid(stripes), (0..stripes).collect());
    assert!(run(&mut s, &ExploreConfig::default(), threads).is_ok());
    s
}

fn json(s: &State) -> String {
    serde_json::to_string(&report(&identity(), s)).unwrap()
}

#[test]
fn three_branches_folds_and_the_domain_end_land_where_they_must() {
    let s = full(1, 2);
    let g = &s.grid;
    let mut by_point: BTreeMap<(usize, usize), Vec<f64>> = BTreeMap::new();
    for n in &s.nodes {
        by_point.entry((n.i, n.j)).or_default().push(n.u[0]);
        // Every solution meets Newton's tolerance, those tested on their residual alone too.
        let [a, b] = s.grid.value(n.i, n.j);
        let u = n.u[0];
        let f = u.powi(3) - 3.0 * u - (a + 0.5 * b);
        assert!(f.abs() <= 1e-10, "residual {f:e} at a={a}, b={b}, u={u}");
    }
    // Newton predicted convergence and tested answers on their residual alone.
    assert!(s.stats.residuals > 0, "{:?}", s.stats);
    for j in 0..g.ny {
        for i in 0..g.nx {
            let [a, b] = g.value(i, j);
            let c = a + 0.5 * b;
            let us = by_point.get(&(i, j)).cloned().unwrap_or_default();
            let has = |lo: f64, hi: f64| us.iter().filter(|u| lo < **u && **u < hi).count();
            let inside = a >= -2.7;
            let want_mid = inside && c.abs() < 2.0;
            let want_low = inside && c < 2.0;
            let want_up = inside && c > -2.0;
            assert_eq!(
                has(-1.0, 1.0),
                want_mid as usize,
                "middle at a={a}, b={b}: {us:?}"
            );
            assert_eq!(
                has(-10.0, -1.0),
                want_low as usize,
                "lower at a={a}, b={b}: {us:?}"
            );
            assert_eq!(
                has(1.0, 10.0),
                want_up as usize,
                "upper at a={a}, b={b}: {us:?}"
            );
        }
    }
    // The middle branch's fold in +a lies at a = 2 - b/2, to the continuation's resolution.
    for n in &s.nodes {
        for f in &n.failures {
            let [a, b] = g.value(n.i, n.j);
            if f.direction == Some(0) && n.u[0].abs() < 1.0 {
                assert_eq!(f.boundary, Boundary::Fold);
                let at = a + f.reached * g.spacing()[0];
                assert!(
                    (at - (2.0 - 0.5 * b)).abs() < 0.1 / 32.0,
                    "fold at {at}, b={b}"
                );
            }
            if f.direction == Some(1) && n.i == 3 {
                assert_eq!(f.boundary, Boundary::Domain, "{f:?}");
            }
        }
    }
    let r = report(&identity(), &s);
    for p in &r.points {
        if p.i == 3 {
            assert_eq!(p.boundary, Some("domain"), "{p:?}");
        }
        if p.i < 3 {
            assert!(p.solutions.is_empty());
        }
    }
    assert!(r.summary.multiple > 0);
}

#[test]
fn one_and_two_threads_agree() {
    assert_eq!(json(&full(1, 1)), json(&full(1, 2)));
}

#[test]
fn kill_and_resume_gives_the_same_map() {
    let whole = full(1, 2);
    let mut s = State::new(grid(1), vec![0]);
    let cfg = ExploreConfig {
        stop_after: Some(40),
        ..ExploreConfig::default()
    };
    assert!(matches!(run(&mut s, &cfg, 2), Err(Halt::Stopped)));
    assert!(!s.done && s.nodes.len() >= 40 && s.nodes.len() < whole.nodes.len());
    // Through the file, as after a kill.
    let (id, mut back) = state_from_bytes(&state_to_bytes(&identity(), &s)).unwrap();
    assert_eq!(id, identity());
    assert_eq!(back, s);
    assert!(run(&mut back, &ExploreConfig::default(), 1).is_ok());
    assert_eq!(json(&back), json(&whole));
}

#[test]
fn merged_shards_equal_one_run() {
    let whole = full(3, 2);
    let parts: Vec<(Identity, State)> = (1..=2)
        .map(|i| {
            let mut s = State::new(grid(3), shard_stripes(3, i, 2).unwrap());
            assert!(run(&mut s, &ExploreConfig::default(), 1).is_ok());
            state_from_bytes(&state_to_bytes(&identity(), &s)).unwrap()
        })
        .collect();
    let (_, merged) = merge(parts).unwrap();
    assert_eq!(json(&merged), json(&whole));
    assert!(shard_stripes(3, 1, 4).is_err());
}

/// `F(a, b, u) = e + e³` with `e = u - 3a - a²/2`: the branch `u = 3a + a²/2` is a parabola, on which the
/// quadratic predictor through the solution behind a point is exact and the tangent's is off
/// by the spacing squared.
struct Parabola;

impl ParametrisedMap for Parabola {
    type Error = Outside;
    fn unknowns(&self) -> usize {
        1
    }
    fn residual(&self, p: &DVector<f64>, u: &DVector<f64>) -> Result<DVector<f64>, Outside> {
        let e = u[0] - 3.0 * p[0] - 0.5 * p[0] * p[0];
        Ok(dvector![e + e * e * e])
    }
    fn linearise(&self, p: &DVector<f64>, u: &DVector<f64>) -> Result<Linearised, Outside> {
        let e = u[0] - 3.0 * p[0] - 0.5 * p[0] * p[0];
        let de = 1.0 + 3.0 * e * e;
        Ok(Linearised {
            f: dvector![e + e * e * e],
            f_u: DMatrix::from_element(1, 1, de),
            f_p: DMatrix::from_row_slice(1, 2, &[-(3.0 + p[0]) * de, 0.0]),
        })
    }
}

#[test]
fn the_predictor_through_the_point_behind_is_exact_on_a_parabola() {
    let axis = |name: &str, index, from, to| Axis {
        name: name.into(),
        index,
        from,
        to,
    };
    // 41 points along a: the seed at a = 0, and 19 or 20 steps out each way of which all but
    // the first have a solution behind them.
    let g = Grid::new([axis("a", 0, -2.0, 2.0), axis("b", 1, 0.0, 0.0)], 41, 1, 1).unwrap(); // a valid literal grid
    let mut s = State::new(g, vec![0]);
    assert!(
        explore(
            &On(Parabola),
            &mut s,
            &ExploreConfig::default(),
            &mut |_| Ok(())
        )
        .is_ok()
    );
    assert_eq!(s.nodes.len(), 41);
    for n in &s.nodes {
        let a = s.grid.value(n.i, n.j)[0];
        assert!(
            (n.u[0] - 3.0 * a - 0.5 * a * a).abs() <= 1e-10,
            "u = {} at a = {a}",
            n.u[0]
        );
    }
    // With the tangent alone every step's first residual is about the spacing squared (0.01)
    // and takes Newton iterations; through the point behind only the first step from the
    // seed each way needs any (at most two each).
    assert!(
        s.stats.newton_iterations <= 4,
        "{} Newton iterations: {:?}",
        s.stats.newton_iterations,
        s.stats
    );
}
