//! A fixed number of E1 solves for `y + 0.05 m` from the reference (the solve bench's case),
//! for instruction counts that do not depend on how busy the machine is (criterion's times
//! do); also the model's part of it, the target map's linearisation and residual:
//!
//! ```sh
//! cargo build --release --example solve_calls
//! valgrind --tool=callgrind --callgrind-out-file=/dev/null \
//!     target/release/examples/solve_calls solve 50    # solve | linearise | residual
//! ```
//!
//! Subtract a run with count 0 (parsing, lowering and the gait) and divide by the count.

use slipc::deadbeat::law::{self, Perturbation};
use slipc::lower::TargetMap;
use slipc::solve::ParametrisedMap;

fn main() {
    let source = include_str!("../specs/e1.slip");
    let Ok(spec) = slipc::check::check_source(source) else {
        eprintln!("specs/e1.slip does not check");
        std::process::exit(1);
    };
    let Ok(map) = TargetMap::lower(&spec, &spec.problems[0]) else {
        eprintln!("specs/e1.slip does not lower");
        std::process::exit(1);
    };
    let config = law::config(&map);
    let x0 = Perturbation::parse("y=0.05")
        .unwrap_or_default()
        .apply(&map.reference_apexes[0]);
    let p = map.parameters(&x0);
    let u = map.reference_unknowns.clone();
    let mut args = std::env::args().skip(1);
    let what = args.next().unwrap_or_else(|| "solve".into());
    let n: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(50);
    let mut sum = 0.0;
    for _ in 0..n {
        // Every call succeeds here; a failure would count as nothing.
        sum += match what.as_str() {
            "linearise" => map.linearise(&p, &u).map_or(0.0, |l| l.f_u[(0, 0)]),
            "residual" => map.residual(&p, &u).map_or(0.0, |f| f[0]),
            _ => law::solve(&map, &x0, &config).map_or(0.0, |s| s.residual),
        };
    }
    println!("{sum}");
}
