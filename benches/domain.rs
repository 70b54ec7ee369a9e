//! The domain explorer's cost on small E1 slices (issue 7: the 201×201 E1 map in ≤ 20 s on a
//! 2-core machine): a slice inside the domain (neighbour steps only) and one that meets the
//! folds of Fig. 7's tongue (failures, folds followed around, the second sheet).
//!
//! `cargo bench --bench domain` (the 41×41 Fig. 7 slice is the one issue 10's speed figures
//! quote beside the 201×201 command's wall time).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

use slipc::domain::{Axis, ExploreConfig, Grid, SlipSlice, State, explore};
use slipc::lower::{TargetMap, pick_problem};

fn slice() -> SlipSlice {
    let text = include_str!("../specs/e1.slip");
    let spec = slipc::check::check_source(text).expect("specs/e1.slip checks");
    let problem = pick_problem(&spec, None).expect("e1 has a problem");
    let map = TargetMap::lower(&spec, problem).expect("e1 lowers");
    SlipSlice::new(map, [0, 2]).expect("x and y are apex components")
}

fn grid(x: f64, y: f64, n: usize) -> Grid {
    let axis = |name: &str, index, r: f64| Axis {
        name: name.into(),
        index,
        from: -r,
        to: r,
    };
    Grid::new([axis("x", 0, x), axis("y", 2, y)], n, n, 1).expect("a valid grid")
}

fn bench(c: &mut Criterion) {
    let s = slice();
    let cfg = ExploreConfig::default();
    let mut g = c.benchmark_group("domain");
    g.sample_size(10);
    for (name, x, y, n) in [
        ("e1 21x21 inside", 0.05, 0.05, 21),
        ("e1 21x21 to the folds", 0.5, 0.3, 21),
        // Fig. 7's slice at a fifth of its resolution: 17k linearisations, 30 folds followed.
        ("e1 41x41 Fig. 7 slice", 4.0, 4.0, 41),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut st = State::new(grid(x, y, n), vec![0]);
                let r = explore(&s, &mut st, &cfg, &mut |_| Ok(()));
                black_box((r.is_ok(), st.nodes.len()))
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
