//! The synergy search's cost (issue 13: the 56 "hold 3 slots" candidates of the sprinter's
//! two-step problem, each with a 41×41 domain map on the Fig. 7 slice, in ≤ 30 s on 2 cores).
//! The full study takes seconds per iteration, too long for criterion's ten samples, so the
//! bench times its parts: every candidate's conditions and Appendix C properties (decided and
//! verified) without maps, and the whole search on a coarse 11×11 grid. The full study is
//! the documented command of docs/synergies.md, timed with `time`.
//!
//! `cargo bench --bench synergies`

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

use slipc::domain::{Axis, Grid};
use slipc::lower::{TargetMap, pick_problem};
use slipc::search::{self, DomainSettings, SearchConfig};

fn base() -> TargetMap {
    let text = include_str!("../specs/synergy_search.slip");
    let spec = slipc::check::check_source(text).expect("specs/synergy_search.slip checks");
    let problem = pick_problem(&spec, None).expect("it has a problem");
    TargetMap::lower(&spec, problem).expect("it lowers")
}

fn fig7(n: usize) -> Grid {
    let axis = |name: &str, index| Axis {
        name: name.into(),
        index,
        from: -4.0,
        to: 4.0,
    };
    Grid::new([axis("x", 0), axis("y", 2)], n, n, 1).expect("a valid grid")
}

fn bench(c: &mut Criterion) {
    let m = search::Base::Slip(Box::new(base()));
    let ks: Vec<usize> = (0..56).collect();
    let mut g = c.benchmark_group("synergies");
    g.sample_size(10);
    let none = SearchConfig {
        domain: None,
        robust: None,
    };
    g.bench_function("56 candidates, conditions and properties", |b| {
        b.iter(|| black_box(search::search(&m, &ks, &none, &|| {}).map(|v| v.len())))
    });
    let coarse = SearchConfig {
        domain: Some(DomainSettings { grid: fig7(11) }),
        robust: None,
    };
    g.bench_function("56 candidates with 11x11 Fig. 7 maps", |b| {
        b.iter(|| black_box(search::search(&m, &ks, &coarse, &|| {}).map(|v| v.len())))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
