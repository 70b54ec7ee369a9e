//! A fixed number of return-map calls at the sprinter point, for instruction counts that do
//! not depend on how busy the machine is (criterion's times do):
//!
//! ```sh
//! cargo build --release --example return_map_calls
//! valgrind --tool=callgrind --callgrind-out-file=/dev/null \
//!     target/release/examples/return_map_calls jac 200    # value | jac | r2jac
//! ```
//!
//! Divide the collected instructions by the count.

use slipc::model::{Apex, Controls, Linear, Params, Slip};

fn main() {
    let x = Apex {
        x: 0.0,
        xd: 8.22,
        y: 0.0,
        yd: 0.0,
        z: 0.886,
    };
    let u = Controls {
        theta: 27.34f64.to_radians(),
        phi: 0.0,
        kc: 18770.0,
        kd: 18770.0,
    };
    let slip = Slip::new(Params::SPRINTER, Linear);
    let mut args = std::env::args().skip(1);
    let what = args.next().unwrap_or_else(|| "value".into());
    let n: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(1000);
    let mut sum = 0.0;
    for _ in 0..n {
        // Every call succeeds at the sprinter point; a failure would count as nothing.
        sum += match what.as_str() {
            "jac" => slip.r1_jacobian(&x, &u).map_or(0.0, |j| j.d_apex[(0, 1)]),
            "r2jac" => slip
                .rn_jacobian(&x, &[u, u])
                .map_or(0.0, |j| j.d_controls[(0, 0)]),
            _ => slip.r1(&x, &u).map_or(0.0, |a| a.x),
        };
    }
    println!("{sum}");
}
