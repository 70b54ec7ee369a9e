//! Helpers the integration tests share: running the built binary, and rounding JSON numbers
//! so snapshots hold across machines.

#![allow(dead_code)]

pub mod doc;
pub mod modules;

use std::process::Command;

use serde_json::Value;

/// Run `slipc` from the crate root with `NO_COLOR`: (status, stdout, stderr).
pub fn slipc(args: &[&str]) -> (i32, String, String) {
    slipc_env(args, &[])
}

/// [`slipc`] with more environment variables.
pub fn slipc_env(args: &[&str], env: &[(&str, &str)]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_slipc"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("NO_COLOR", "1")
        .envs(env.iter().copied())
        .output()
        .expect("the slipc binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Round every float to `digits` significant digits, and anything below `floor` in
/// magnitude to 0 (rounding noise such as residuals at a reference point).
pub fn rounded_to(v: Value, digits: i32, floor: f64) -> Value {
    match v {
        Value::Number(n) if !n.is_i64() && !n.is_u64() => {
            let f = n.as_f64().unwrap_or(0.0);
            if f.abs() < floor {
                serde_json::json!(0.0)
            } else {
                let d = digits - 1 - f.abs().log10().floor() as i32;
                let scale = 10f64.powi(d.clamp(-300, 300));
                serde_json::json!((f * scale).round() / scale)
            }
        }
        Value::Array(a) => Value::Array(
            a.into_iter()
                .map(|x| rounded_to(x, digits, floor))
                .collect(),
        ),
        Value::Object(o) => Value::Object(
            o.into_iter()
                .map(|(k, x)| (k, rounded_to(x, digits, floor)))
                .collect(),
        ),
        other => other,
    }
}

/// Six significant digits, below 1e-9 is zero: the form of the report snapshots.
pub fn rounded(v: Value) -> Value {
    rounded_to(v, 6, 1e-9)
}

/// [`slipc`] with `input` on standard input.
pub fn slipc_stdin(args: &[&str], input: &str) -> (i32, String, String) {
    use std::io::Write;
    let mut child = Command::new(env!("CARGO_BIN_EXE_slipc"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("NO_COLOR", "1")
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the slipc binary runs");
    if let Some(mut stdin) = child.stdin.take() {
        stdin.write_all(input.as_bytes()).expect("stdin written");
    }
    let out = child.wait_with_output().expect("slipc finishes");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Twice Richardson-extrapolated central difference of `f` in direction `i` with step `h`.
pub fn central<const M: usize>(
    f: &dyn Fn(&[f64]) -> [f64; M],
    p: &[f64],
    i: usize,
    h: f64,
) -> [f64; M] {
    let d = |h: f64| -> [f64; M] {
        let (mut a, mut b) = (p.to_vec(), p.to_vec());
        a[i] += h;
        b[i] -= h;
        let (fa, fb) = (f(&a), f(&b));
        std::array::from_fn(|r| (fa[r] - fb[r]) / (2.0 * h))
    };
    // Two Richardson levels: the h^4 term of one level is 1e-7 of the small entries at
    // h = 1e-3 rad, as large as the tolerance asked of them.
    let (d1, d2, d3) = (d(h), d(h / 2.0), d(h / 4.0));
    std::array::from_fn(|r| {
        let (r1, r2) = ((4.0 * d2[r] - d1[r]) / 3.0, (4.0 * d3[r] - d2[r]) / 3.0);
        (16.0 * r2 - r1) / 15.0
    })
}

/// The first problem of `specs/NAME.slip`, checked and lowered.
pub fn lowered(spec: &str) -> slipc::lower::TargetMap {
    let path = format!("{}/specs/{spec}.slip", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let spec = slipc::check::check_source(&text).unwrap_or_else(|e| panic!("{path}: {e:?}"));
    let p = slipc::lower::pick_problem(&spec, None).expect("the spec has a problem");
    slipc::lower::TargetMap::lower(&spec, p).expect("the problem lowers")
}
