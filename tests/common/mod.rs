//! Helpers the integration tests share: running the built binary, and rounding JSON numbers
//! so snapshots hold across machines.

#![allow(dead_code)]

pub mod doc;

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
