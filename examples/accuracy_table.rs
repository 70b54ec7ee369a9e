//! The accuracy table of `docs/theory.md`: one step's error estimate against its true error
//! (the difference from the tightest setting, 1e-13 m on a grid four times finer) at points
//! near and far from the sprinter reference.
//!
//! ```sh
//! cargo run --release --example accuracy_table
//! ```

use slipc::model::{Accuracy, Apex, Controls, Linear, Params, Slip};

fn main() {
    let deg = std::f64::consts::PI / 180.0;
    let x = Apex {
        x: 0.0,
        xd: 8.22,
        y: 0.0,
        yd: 0.0,
        z: 0.886,
    };
    let u = Controls {
        theta: 27.34 * deg,
        phi: 0.0,
        kc: 18770.0,
        kd: 18770.0,
    };
    let lateral = (
        Apex {
            x: 0.1,
            xd: 7.9,
            y: -0.05,
            yd: 0.3,
            z: 0.9,
        },
        Controls {
            theta: 26.0 * deg,
            phi: 4.0 * deg,
            kc: 18000.0,
            kd: 19500.0,
        },
    );
    // G's law at x = -4.9 (Fig. 9B): the leg compresses to 1.1% of its length.
    let collapse = (
        Apex {
            x: -4.9,
            xd: 8.2215297685,
            y: 0.0,
            yd: 0.0,
            z: 0.8860227091,
        },
        Controls {
            theta: 1.1469947150169262,
            phi: 0.0,
            kc: 6587.743609459976,
            kd: 6587.743609460241,
        },
    );
    let short = (
        collapse.0,
        Controls {
            theta: 63.7 * deg,
            kc: 6600.0,
            kd: 6600.0,
            ..collapse.1
        },
    );
    let wide = (
        x,
        Controls {
            theta: 45.0 * deg,
            kc: 9000.0,
            kd: 30000.0,
            ..u
        },
    );
    let points = [
        ("sprinter reference", 1e-8, (x, u)),
        ("sprinter reference", 1e-10, (x, u)),
        ("lateral point", 1e-10, lateral),
        ("theta 63.7 deg, kc 6600", 1e-10, short),
        ("G at x = -4.9", 1e-8, collapse),
        ("G at x = -4.9", 1e-10, collapse),
        ("theta 45 deg, kc 9000, kd 30000", 1e-10, wide),
    ];
    let params = Params::SPRINTER;
    let time = (params.leg() / params.gravity()).sqrt();
    let tight = Slip::new(params, Linear).with_accuracy(Accuracy::tightest());
    println!(
        "point | tolerance | estimate | position error | speed error x sqrt(l/g) | leg at bottom / l"
    );
    for (name, tolerance, (x, u)) in points {
        let Ok(accuracy) = Accuracy::new(tolerance) else {
            continue;
        };
        let slip = Slip::new(params, Linear).with_accuracy(accuracy);
        match (slip.step(&x, &u), tight.step(&x, &u)) {
            (Ok(a), Ok(b)) => {
                let max = |v: &[f64]| v.iter().fold(0.0f64, |m, d| m.max(d.abs()));
                let position = max(&[
                    a.apex.x - b.apex.x,
                    a.apex.y - b.apex.y,
                    a.apex.z - b.apex.z,
                ]);
                let speed = max(&[a.apex.xd - b.apex.xd, a.apex.yd - b.apex.yd]) * time;
                let foot = [
                    a.bottom.pos[0] - a.foot[0],
                    a.bottom.pos[1] - a.foot[1],
                    a.bottom.pos[2],
                ];
                let leg = foot.iter().map(|c| c * c).sum::<f64>().sqrt() / params.leg();
                println!(
                    "{name} | {tolerance:.0e} | {:.1e} | {position:.1e} | {speed:.1e} | {leg:.3}",
                    a.error
                );
            }
            (a, b) => println!("{name} | {tolerance:.0e} | {:?} | {:?}", a.err(), b.err()),
        }
    }
}
