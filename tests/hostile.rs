//! Hostile input (issue 11): specs that are valid but hostile in their numbers, odd arguments,
//! damaged checkpoints and files in the way. Every command must answer in bounded time with
//! exit 0, 1 or 2, never panic, never print NaN or infinity (text or JSON), never silently
//! rewrite what the user wrote, and never overwrite its own inputs.
//!
//! The corpus holds every reproducer of the issue; the generator puts hostile numbers (0,
//! ±1e±308, 0/0, square roots of negatives, huge and tiny turns) into every number of valid
//! specs and runs check, gait, compile, solve, simulate and a 3×3 domain on each. 300 cases by
//! default; `SLIPC_HOSTILE_CASES=N` for a long run:
//!
//! ```text
//! SLIPC_HOSTILE_CASES=100000 cargo test --release --test all hostile::
//! ```

use std::ffi::OsStr;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use proptest::prelude::*;
use serde_json::Value;
use wait_timeout::ChildExt;

/// A command that takes longer than this has hung (the longest honest one here takes < 1 s).
const LIMIT: Duration = Duration::from_secs(20);

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

#[derive(Debug)]
struct Outcome {
    status: i32,
    stdout: String,
    stderr: String,
    args: String,
}

/// Run the binary with a deadline: a command still running at `LIMIT` is killed and the test
/// fails naming it.
fn run_os(args: &[&OsStr]) -> Outcome {
    let shown = args
        .iter()
        .map(|a| a.to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join(" ");
    let mut child = Command::new(env!("CARGO_BIN_EXE_slipc"))
        .args(args)
        .current_dir(ROOT)
        .env("NO_COLOR", "1")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the slipc binary runs");
    // Drain the pipes on their own threads so a large output cannot block the child.
    let mut out = child.stdout.take().expect("piped");
    let mut err = child.stderr.take().expect("piped");
    let t_out = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = out.read_to_end(&mut s);
        s
    });
    let t_err = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = err.read_to_end(&mut s);
        s
    });
    let start = Instant::now();
    let status = match child.wait_timeout(LIMIT).expect("wait") {
        Some(s) => s,
        None => {
            let _ = child.kill();
            let _ = child.wait();
            panic!("`slipc {shown}` did not answer within {LIMIT:?}");
        }
    };
    let elapsed = start.elapsed();
    let stdout = String::from_utf8_lossy(&t_out.join().unwrap_or_default()).into_owned();
    let stderr = String::from_utf8_lossy(&t_err.join().unwrap_or_default()).into_owned();
    assert!(elapsed < LIMIT, "`slipc {shown}` took {elapsed:?}");
    Outcome {
        // A signal (no code) is reported as -1 and fails the contract below.
        status: status.code().unwrap_or(-1),
        stdout,
        stderr,
        args: shown,
    }
}

fn run(args: &[&str]) -> Outcome {
    let os: Vec<&OsStr> = args.iter().map(OsStr::new).collect();
    run_os(&os)
}

/// `NaN`, `inf`, `-inf`, `infinity` as words (not "infinite", "information").
fn non_finite_word(text: &str) -> Option<String> {
    let words = text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'));
    words
        .map(str::to_ascii_lowercase)
        .find(|w| w == "nan" || w == "inf" || w == "infinity")
}

/// Keys whose value may be null in a report (absent things, not numbers).
const NULLABLE: [&str; 17] = [
    // A solution on no named sheet (docs/domain.md, "Sheets").
    "sheet",
    "blame",
    "centre",
    "turn",
    "maneuver",
    "disturbance",
    "failure",
    "boundary",
    "boundary_detail",
    "line",
    "column",
    "hint",
    "least_horizon",
    "rank",
    "reason",
    "stop",
    "detail",
];

/// A null where a number belongs (serde_json writes NaN and infinities as null).
fn null_number(v: &Value, path: &str) -> Option<String> {
    match v {
        Value::Array(a) => a.iter().enumerate().find_map(|(k, x)| match x {
            Value::Null => Some(format!("{path}[{k}]")),
            x => null_number(x, &format!("{path}[{k}]")),
        }),
        Value::Object(o) => o.iter().find_map(|(k, x)| match x {
            Value::Null if !NULLABLE.contains(&k.as_str()) => Some(format!("{path}.{k}")),
            x => null_number(x, &format!("{path}.{k}")),
        }),
        _ => None,
    }
}

/// The contract of README.md: exit 0/1/2, no panic, no NaN or infinity in any output; in JSON
/// mode one document with `"schema": 1` and no null in place of a number.
fn contract(o: &Outcome) {
    assert!(
        (0..=2).contains(&o.status),
        "`slipc {}` exited {}:\n{}{}",
        o.args,
        o.status,
        o.stdout,
        o.stderr
    );
    assert!(
        !o.stderr.contains("panicked"),
        "`slipc {}` panicked:\n{}",
        o.args,
        o.stderr
    );
    for text in [&o.stdout, &o.stderr] {
        if let Some(w) = non_finite_word(text) {
            panic!("`slipc {}` printed `{w}`:\n{text}", o.args);
        }
    }
    if o.args.contains("--json") {
        let doc: Value = serde_json::from_str(&o.stdout).unwrap_or_else(|e| {
            panic!(
                "`slipc {}`: not one JSON document ({e}):\n{}",
                o.args, o.stdout
            )
        });
        assert_eq!(doc["schema"], 1, "`slipc {}`", o.args);
        if let Some(p) = null_number(&doc, "") {
            panic!("`slipc {}`: null number at {p}:\n{}", o.args, o.stdout);
        }
    }
}

/// A failure located in the spec: exit 2, the JSON error has a code, a line and a column.
fn located(o: &Outcome) -> Value {
    contract(o);
    assert_eq!(o.status, 2, "`slipc {}`:\n{}{}", o.args, o.stdout, o.stderr);
    let doc: Value = serde_json::from_str(&o.stdout).expect("JSON failure document");
    let e = &doc["error"];
    assert!(
        e["line"].as_u64().is_some() && e["column"].as_u64().is_some(),
        "`slipc {}`: not located: {e}",
        o.args
    );
    e.clone()
}

fn spec_text(name: &str) -> String {
    std::fs::read_to_string(Path::new(ROOT).join("specs").join(name)).expect("spec")
}

/// `e1.slip` with its synergies replaced.
fn e1_with(synergies: &str) -> String {
    let e1 = spec_text("e1.slip");
    let old = "        kc[0] = kc[1] = kd[1] = k*\n";
    assert!(e1.contains(old));
    e1.replace(old, synergies)
}

/// `e1.slip` with its criteria replaced by a block.
fn e1_criteria(block: &str) -> String {
    let e1 = spec_text("e1.slip");
    assert!(e1.contains("correct = trajectory"));
    e1.replace(
        "correct = trajectory",
        &format!("correct {{\n{block}\n    }}"),
    )
}

/// Replace the value of the first field `name = …` (to the end of its line).
fn with_field(src: &str, name: &str, value: &str) -> String {
    let key = format!("{name} = ");
    let at = src.find(&key).expect("field") + key.len();
    let end = src[at..].find('\n').map_or(src.len(), |k| at + k);
    format!("{}{value}{}", &src[..at], &src[end..])
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write spec");
    p.to_string_lossy().into_owned()
}

/// Every command on one spec: check, gait, compile, solve, simulate, a 3×3 domain, in JSON
/// and (check, solve) in text.
fn every_command(spec: &str) -> Vec<Outcome> {
    let cmds: [&[&str]; 8] = [
        &["check", spec, "--json"],
        &["check", spec],
        &["gait", spec, "--json"],
        &["compile", spec, "--json"],
        &["solve", spec, "--perturb", "y=0.01,xd=-0.01", "--json"],
        &["solve", spec, "--perturb", "z=0.01"],
        &[
            "simulate",
            spec,
            "--perturb",
            "y=0.01",
            "--steps",
            "2",
            "--json",
        ],
        &[
            "domain",
            spec,
            "--grid",
            "3x3",
            "--slice",
            "x=-0.01:0.01,y=-0.01:0.01",
            "--json",
        ],
    ];
    cmds.iter()
        .map(|c| {
            let o = run(c);
            contract(&o);
            o
        })
        .collect()
}

/// A spec error is an error of every command that reads the problem (`gait` reads only the
/// gaits: an error in a problem is not its business, an error in a gait is).
fn spec_error_everywhere(outcomes: &[Outcome], in_gait: bool, what: &str) {
    for o in outcomes {
        if o.args.starts_with("gait ") && !in_gait {
            continue;
        }
        assert_eq!(
            o.status, 2,
            "{what}: `slipc {}`:\n{}{}",
            o.args, o.stdout, o.stderr
        );
    }
}

// ---------------------------------------------------------------------------------------------
// 1. Endless loops on a non-finite reference Jacobian: located errors naming the expression.

#[test]
fn non_finite_at_the_reference_is_a_located_error_naming_the_expression() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "div0.slip",
            e1_with("        kc[0] = kc[1] = kd[1] = k* / 0\n"),
            "`k* / 0` is infinite",
        ),
        (
            "undefined.slip",
            e1_with(
                "        kc[0] = kc[1] = kd[1] = k*\n        theta[0] = phi[0] / (phi[0] - phi[0])\n",
            )
            .replace("kc[0] = kc[1] = kd[1] = k*\n        theta", "kc[0] = kc[1] = k*\n        theta"),
            "`phi[0] / (phi[0] - phi[0])` is undefined",
        ),
        (
            "pole.slip",
            e1_with("        kc[1] = kd[1] = k*\n        1 / (kc[0] - k*) = 0\n"),
            "`1 / (kc[0] - k*)` is infinite",
        ),
        (
            "overflow.slip",
            e1_with("        kc[1] = kd[1] = k*\n        1e308 * kc[0] = 1e308 * k*\n"),
            "`1e308 * kc[0]` is infinite",
        ),
        (
            "hypot.slip",
            e1_criteria("        x\n        xd\n        hypot(y, yd * 1 s)\n        yd\n        z"),
            "`hypot(y, yd * 1)` has an undefined (0/0 or alike) derivative with respect to y",
        ),
        (
            "atan2.slip",
            e1_criteria("        x\n        xd\n        atan2(y, yd * 1 s)\n        yd\n        z"),
            "`atan2(y, yd * 1)` has an undefined (0/0 or alike) derivative with respect to y",
        ),
    ];
    for (name, text, says) in &cases {
        let p = write(dir.path(), name, text);
        let outcomes = every_command(&p);
        spec_error_everywhere(&outcomes, false, name);
        for o in outcomes.iter().filter(|o| !o.args.starts_with("gait ")) {
            let all = format!("{}{}", o.stdout, o.stderr);
            assert!(
                all.contains(says),
                "{name}: `slipc {}` does not say {says}:\n{all}",
                o.args
            );
        }
        let e = located(&run(&["check", &p, "--json"]));
        assert_eq!(e["code"], "E0702", "{name}: {e}");
    }
}

#[test]
fn tiny_turns_are_refused_at_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let circle = spec_text("circle.slip");
    for turn in ["1e-310 rad", "1e-320 deg", "0.5e-4 rad"] {
        let p = write(dir.path(), "turn.slip", &with_field(&circle, "turn", turn));
        let e = located(&run(&["gait", &p, "--json"]));
        assert_eq!(e["code"], "E0401", "{turn}: {e}");
        spec_error_everywhere(&every_command(&p), true, turn);
    }
    // The smallest allowed turn still gives a finite centre.
    let p = write(
        dir.path(),
        "turn.slip",
        &with_field(&circle, "turn", "1e-4 rad"),
    );
    contract(&run(&["gait", &p, "--json"]));
}

#[test]
fn a_slice_beyond_the_limits_is_refused_at_once() {
    let o = run(&[
        "domain",
        "specs/e1.slip",
        "--grid",
        "5x5",
        "--slice",
        "x=-1e308:1e308,y=-0.1:0.1",
        "--figure",
        "/nonexistent/a.png",
    ]);
    contract(&o);
    assert_eq!(o.status, 2);
    assert!(o.stderr.contains("±100"), "{}", o.stderr);
    let o = run(&["domain", "specs/e1.slip", "--grid", "100000x100000"]);
    contract(&o);
    assert_eq!(o.status, 2);
    assert!(o.stderr.contains("4000000"), "{}", o.stderr);
}

// ---------------------------------------------------------------------------------------------
// 2. Panics.

#[test]
fn arguments_that_are_not_utf8_exit_2_with_a_message() {
    use std::os::unix::ffi::OsStrExt;
    let bad = OsStr::from_bytes(b"e1\xff.slip");
    let spec = OsStr::new("specs/e1.slip");
    let cases: [Vec<&OsStr>; 4] = [
        vec![OsStr::new("check"), bad],
        vec![OsStr::new("check"), spec, OsStr::new("--problem"), bad],
        vec![OsStr::new("solve"), spec, OsStr::new("--perturb"), bad],
        vec![OsStr::new("check"), spec, OsStr::new("--json"), bad],
    ];
    for args in &cases {
        let o = run_os(args);
        assert_eq!(o.status, 2, "{}:\n{}{}", o.args, o.stdout, o.stderr);
        assert!(!o.stderr.contains("panicked"));
        assert!(
            format!("{}{}", o.stdout, o.stderr).contains("not valid UTF-8"),
            "{}: {}{}",
            o.args,
            o.stdout,
            o.stderr
        );
    }
}

#[test]
fn a_spring_law_with_a_non_finite_derivative_is_refused_by_check() {
    let dir = tempfile::tempdir().unwrap();
    let v = spec_text("vertical_s1.slip");
    for law in [
        "k * leg * sqrt(((leg - r) / leg)^2)",
        "k * (leg - r) * sqrt((leg - r) / leg)",
    ] {
        let p = write(
            dir.path(),
            "law.slip",
            &v.replace(
                "gravity = 1 m/s^2",
                &format!("gravity = 1 m/s^2\n    spring = {law}"),
            ),
        );
        assert!(
            std::fs::read_to_string(&p).unwrap().contains(law),
            "the spec names its law"
        );
        let e = located(&run(&["check", &p, "--json"]));
        assert_eq!(e["code"], "E0505", "{law}: {e}");
        assert!(e["message"].as_str().unwrap().contains("derivative"), "{e}");
        let o = run(&[
            "map",
            &p,
            "--apex",
            "0,0,0,0,1.3",
            "--controls",
            "0,0,15,15",
            "--json",
        ]);
        contract(&o);
        assert_eq!(o.status, 2, "{}", o.stdout);
        spec_error_everywhere(&every_command(&p), true, law);
    }
}

// ---------------------------------------------------------------------------------------------
// 3. Synergies are never rewritten through the reference.

#[test]
fn a_synergy_that_does_not_hold_at_the_reference_is_a_located_error() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "kd1.slip",
            e1_with("        kc[0] = kc[1] = k*\n        kd[1] = 30000\n"),
            "18773.0",
            "`kd[1] = kd*`",
        ),
        (
            "vertical.slip",
            spec_text("vertical_s1.slip").replace("kd[0] = 15", "kd[0] = 20"),
            "left side is 15 and its right side 20",
            "`kd[0] = kd*`",
        ),
        (
            "theta.slip",
            spec_text("g.slip").replace("theta[1] = theta*", "theta[1] = 3"),
            "right side 3 there",
            "`theta[1] = theta*`",
        ),
    ];
    for (name, text, value, form) in &cases {
        let p = write(dir.path(), name, text);
        let e = located(&run(&["solve", &p, "--perturb", "y=0.01", "--json"]));
        assert_eq!(e["code"], "E0703", "{name}: {e}");
        let m = e["message"].as_str().unwrap();
        assert!(
            m.contains("does not hold at the reference") && m.contains(value),
            "{name}: {m}"
        );
        let hint = e["detail"]["diagnostics"][0]["hint"]
            .as_str()
            .unwrap_or_default();
        assert!(hint.contains(form), "{name}: {e}");
        spec_error_everywhere(&every_command(&p), false, name);
    }
    // A synergy that holds at the reference, nonlinear and without a reference value, is fine.
    let o = run(&["check", "specs/vertical_s3.slip"]);
    assert_eq!(o.status, 0, "{}", o.stderr);
}

// ---------------------------------------------------------------------------------------------
// 4. Checkpoints with integrity.

const SLICE: &str = "x=-0.03:0.03,y=-0.03:0.03";

fn domain_args<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec!["domain", "specs/e1.slip", "--slice", SLICE, "--grid", "7x7"];
    a.extend_from_slice(extra);
    a
}

/// A partial checkpoint (stopped by the test hook) and the uninterrupted run's document.
fn partial_checkpoint(dir: &Path) -> (PathBuf, Vec<u8>, String) {
    let full = run(&domain_args(&["--json"]));
    assert_eq!(full.status, 0, "{}", full.stderr);
    let cp = dir.join("partial.state");
    let cps = cp.to_string_lossy().into_owned();
    let o = run(&domain_args(&["--checkpoint", &cps, "--stop-after", "12"]));
    assert_eq!(o.status, 3, "{}{}", o.stdout, o.stderr);
    let bytes = std::fs::read(&cp).unwrap();
    (cp, bytes, full.stdout)
}

fn resume(cp: &Path) -> Outcome {
    let cps = cp.to_string_lossy().into_owned();
    run(&domain_args(&["--checkpoint", &cps, "--resume", "--json"]))
}

/// Rewrite a state file's checksum to match its (edited) content, as a forger would.
fn forge(v: &mut Value) -> Vec<u8> {
    v["checksum"] = Value::String(String::new());
    let body = serde_json::to_vec(&*v).unwrap();
    v["checksum"] = Value::String(format!("crc32:{:08x}", crc32fast::hash(&body)));
    serde_json::to_vec(&*v).unwrap()
}

#[test]
fn damaged_checkpoints_are_refused_never_resumed_into_another_map() {
    let dir = tempfile::tempdir().unwrap();
    let (cp, bytes, full) = partial_checkpoint(dir.path());
    // Untouched, it resumes into the uninterrupted map.
    let o = resume(&cp);
    assert_eq!(o.status, 0, "{}", o.stderr);
    assert_eq!(o.stdout, full);
    // 45 single-byte flips spread over the file: each is refused, or (never seen, but allowed)
    // resumes into exactly the uninterrupted map.
    let mut refused = 0;
    for k in 0..45 {
        let at = (k * 7919 + 13) % bytes.len();
        let mut b = bytes.clone();
        b[at] ^= 0x04;
        std::fs::write(&cp, &b).unwrap();
        let o = resume(&cp);
        contract(&o);
        if o.status == 0 {
            assert_eq!(o.stdout, full, "flip at byte {at} resumed into another map");
        } else {
            assert_eq!(o.status, 2, "flip at byte {at}: {}{}", o.stdout, o.stderr);
            refused += 1;
        }
    }
    assert!(refused >= 40, "only {refused} of 45 flips refused");
    // One node's first control set to 3.0 without fixing the checksum.
    let mut v: Value = serde_json::from_slice(&bytes).unwrap();
    v["nodes"][0]["controls"][0] = Value::from(3f64.to_bits());
    std::fs::write(&cp, serde_json::to_vec(&v).unwrap()).unwrap();
    let o = resume(&cp);
    contract(&o);
    assert_eq!(o.status, 2);
    let all = format!("{}{}", o.stdout, o.stderr);
    assert!(all.contains("checksum"), "{all}");
}

#[test]
fn inconsistent_checkpoints_are_refused_even_with_a_matching_checksum() {
    let dir = tempfile::tempdir().unwrap();
    let (cp, bytes, _) = partial_checkpoint(dir.path());
    let base: Value = serde_json::from_slice(&bytes).unwrap();
    assert!(
        !base["frontier"].as_array().unwrap().is_empty(),
        "a partial state"
    );
    type Edit = (&'static str, fn(&mut Value), &'static str);
    let edits: [Edit; 7] = [
        (
            "duplicated node",
            |v| {
                let n = v["nodes"][0].clone();
                v["nodes"].as_array_mut().unwrap().insert(1, n);
                // Keep the frontier pointing at the newest nodes.
                let f: Vec<Value> = v["frontier"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|k| Value::from(k.as_u64().unwrap() + 1))
                    .collect();
                v["frontier"] = Value::Array(f);
            },
            "twice",
        ),
        (
            "emptied frontier",
            |v| v["frontier"] = Value::Array(Vec::new()),
            "emptied frontier",
        ),
        (
            "short controls",
            |v| {
                v["nodes"][0]["controls"].as_array_mut().unwrap().pop();
            },
            "controls",
        ),
        (
            "done on a partial state",
            |v| v["done"] = Value::Bool(true),
            "finished",
        ),
        (
            "failure direction out of range",
            |v| {
                let f = serde_json::json!({
                    "direction": 7, "boundary": "fold", "detail": "x", "reached": 0u64
                });
                v["nodes"][0]["failures"] = Value::Array(vec![f]);
            },
            "direction 7",
        ),
        (
            "node outside the grid",
            |v| v["nodes"][0]["i"] = Value::from(99),
            "outside the grid",
        ),
        (
            "non-finite unknown",
            |v| v["nodes"][0]["u"][0] = Value::from(f64::NAN.to_bits()),
            "non-finite",
        ),
    ];
    for (what, edit, says) in edits {
        let mut v = base.clone();
        edit(&mut v);
        std::fs::write(&cp, forge(&mut v)).unwrap();
        let o = resume(&cp);
        contract(&o);
        assert_eq!(o.status, 2, "{what}: {}{}", o.stdout, o.stderr);
        assert!(o.stdout.contains(says), "{what}: {}", o.stdout);
    }
    // A checkpoint of another map (another grid) is refused with exit 2.
    std::fs::write(&cp, &bytes).unwrap();
    let cps = cp.to_string_lossy().into_owned();
    let o = run(&[
        "domain",
        "specs/e1.slip",
        "--slice",
        SLICE,
        "--grid",
        "5x5",
        "--checkpoint",
        &cps,
        "--resume",
    ]);
    contract(&o);
    assert_eq!(o.status, 2, "{}", o.stderr);
    assert!(o.stderr.contains("another map"), "{}", o.stderr);
}

// ---------------------------------------------------------------------------------------------
// 5. Unbounded resources.

#[test]
fn nested_lets_are_bounded_by_the_expansion_limit() {
    let dir = tempfile::tempdir().unwrap();
    let lets: Vec<String> = std::iter::once("    let a0 = x".to_string())
        .chain((1..=30).map(|i| format!("    let a{i} = a{} + a{}", i - 1, i - 1)))
        .collect();
    let e1 = spec_text("e1.slip").replace(
        "    correct = trajectory",
        &format!(
            "{}\n    correct {{\n        a30\n        xd\n        y\n        yd\n        z\n    }}",
            lets.join("\n")
        ),
    );
    assert!(e1.len() < 2000);
    let p = write(dir.path(), "lets.slip", &e1);
    let t = Instant::now();
    let e = located(&run(&["check", &p, "--json"]));
    assert_eq!(e["code"], "E0106", "{e}");
    assert!(e["message"].as_str().unwrap().contains("10000"), "{e}");
    assert!(t.elapsed() < Duration::from_secs(2));
}

#[test]
fn runs_and_steps_beyond_the_limits_are_refused() {
    for args in [
        vec![
            "simulate",
            "specs/e1.slip",
            "--noise",
            "0.005",
            "--runs",
            "100000000",
        ],
        vec![
            "simulate",
            "specs/e1.slip",
            "--noise",
            "0.005",
            "--runs",
            "100000",
            "--steps",
            "1000",
        ],
        vec!["simulate", "specs/e1.slip", "--steps", "1000000"],
        vec!["solve", "specs/e1.slip", "--perturb", "y=1e308"],
        vec!["simulate", "specs/e1.slip", "--disturb", "1:y=1e300"],
    ] {
        let o = run(&args);
        contract(&o);
        assert_eq!(o.status, 2, "{}: {}", o.args, o.stderr);
        assert!(
            o.stderr.contains("limit") || o.stderr.contains("from 1 to"),
            "{}",
            o.stderr
        );
    }
}

/// `horizon × free controls` is limited to 200 unknowns, horizons to 200 steps; at the limit a
/// full problem is checked in well under 10 s and its rank is full.
#[test]
fn horizons_up_to_the_limit_answer_quickly_and_beyond_it_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let spec = |h: usize| {
        let mut syn = vec!["        kc[0] = kc[1] = kd[1] = k*".to_string()];
        for j in 2..h {
            for (c, r) in [
                ("theta", "theta*"),
                ("phi", "phi*"),
                ("kc", "k*"),
                ("kd", "k*"),
            ] {
                syn.push(format!("        {c}[{j}] = {r}"));
            }
        }
        e1_with(&(syn.join("\n") + "\n")).replace("horizon = 2", &format!("horizon = {h}"))
    };
    let p = write(dir.path(), "h50.slip", &spec(50));
    let t = Instant::now();
    let o = run(&["check", &p, "--json"]);
    contract(&o);
    assert!(t.elapsed() < Duration::from_secs(10), "{:?}", t.elapsed());
    assert_eq!(o.status, 0, "{}", o.stdout);
    let doc: Value = serde_json::from_str(&o.stdout).unwrap();
    assert_eq!(doc["rank"], 200);
    for (h, code) in [(51, "E0406"), (201, "E0403"), (1000, "E0403")] {
        let p = write(dir.path(), "big.slip", &spec(h));
        let e = located(&run(&["check", &p, "--json"]));
        assert_eq!(e["code"], code, "horizon {h}: {e}");
    }
    // A long blame is cut: names listed up to 8, then how many.
    let p = write(
        dir.path(),
        "blame.slip",
        &spec(20).replace(
            "        kc[0] = kc[1] = kd[1] = k*\n",
            "        kc[1] = kd[1] = k*\n        kc[0] = kc[0]\n",
        ),
    );
    let o = run(&["check", &p]);
    contract(&o);
    assert_eq!(o.status, 1, "{}{}", o.stdout, o.stderr);
    assert!(o.stdout.len() < 20_000, "{} bytes", o.stdout.len());
}

// ---------------------------------------------------------------------------------------------
// 6. No NaN or infinity in any output: the gait of a huge contact speed (model NaN: issue 10).

#[test]
fn a_gait_beyond_the_physical_range_is_refused_at_the_field() {
    let dir = tempfile::tempdir().unwrap();
    // Before the physical range, this reached the model and came back as "leg collapse: leg
    // length fell to NaN m" (a NaN in stance; issue 10 types those in the model).
    for (field, value) in [
        ("contact_speed", "1e300 m/s"),
        ("contact_time", "1e-300 s"),
        ("flight_time", "1e12 s"),
    ] {
        let e1 = with_field(&spec_text("e1.slip"), field, value);
        let p = write(dir.path(), "fast.slip", &e1);
        let e = located(&run(&["gait", &p, "--json"]));
        assert_eq!(e["code"], "E0401", "{field}: {e}");
        spec_error_everywhere(&every_command(&p), true, field);
    }
}

/// A NaN in the model's integration (reported by the model as a leg collapse "to NaN m" until
/// issue 10 types it) reaches the user as `domain.non_finite`, without the NaN.
#[test]
fn a_nan_in_the_integration_is_reported_without_the_nan() {
    let o = run(&[
        "map",
        "--apex",
        "0,1e308,0,0,1",
        "--controls",
        "0.3,0,20000,20000",
        "--json",
    ]);
    contract(&o);
    assert_eq!(o.status, 1);
    let doc: Value = serde_json::from_str(&o.stdout).unwrap();
    let code = doc["error"]["code"].as_str().unwrap();
    assert!(
        code == "domain.non_finite" || !o.stdout.contains("null"),
        "{}",
        o.stdout
    );
    let o = run(&[
        "map",
        "--apex",
        "0,1e308,0,0,1",
        "--controls",
        "0.3,0,20000,20000",
    ]);
    contract(&o);
    assert_eq!(o.status, 1);
    // An infinite parameter is named in words.
    let o = run(&[
        "map",
        "--apex",
        "0,5,0,0,1",
        "--controls",
        "0.3,0,1e309,20000",
        "--json",
    ]);
    contract(&o);
    assert!((1..=2).contains(&o.status), "{}", o.stdout);
}

// ---------------------------------------------------------------------------------------------
// 7. Files.

#[cfg(unix)]
#[test]
fn writes_go_through_symlinks_and_keep_the_mode() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("target.csv");
    std::fs::write(&target, "old").unwrap();
    std::fs::set_permissions(&target, std::fs::Permissions::from_mode(0o640)).unwrap();
    let link = dir.path().join("link.csv");
    std::os::unix::fs::symlink("target.csv", &link).unwrap();
    let ls = link.to_string_lossy().into_owned();
    let o = run(&[
        "simulate",
        "specs/e1.slip",
        "--perturb",
        "y=0.01",
        "--steps",
        "1",
        "--csv",
        &ls,
    ]);
    assert_eq!(o.status, 0, "{}", o.stderr);
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    let text = std::fs::read_to_string(&target).unwrap();
    assert!(text.starts_with("step"), "{text}");
    let mode = std::fs::metadata(&target).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o640);
    // No temporary file is left behind.
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
}

/// An output that cannot be written is exit 1 for every command, with the path in the message.
#[test]
fn an_unwritable_output_exits_1() {
    for args in [
        vec![
            "simulate",
            "specs/e1.slip",
            "--steps",
            "1",
            "--csv",
            "/nonexistent/run.csv",
        ],
        vec![
            "simulate",
            "specs/e1.slip",
            "--steps",
            "1",
            "--figure",
            "/nonexistent/run.png",
        ],
        vec![
            "domain",
            "specs/e1.slip",
            "--grid",
            "3x3",
            "--csv",
            "/nonexistent/d.csv",
        ],
    ] {
        let o = run(&args);
        contract(&o);
        assert_eq!(o.status, 1, "{}: {}", o.args, o.stderr);
        assert!(o.stderr.contains("/nonexistent/"), "{}", o.stderr);
    }
}

#[cfg(unix)]
#[test]
fn fmt_writes_through_a_symlink_and_keeps_the_mode() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("real.slip");
    std::fs::write(
        &target,
        spec_text("e1.slip").replace("horizon = 2", "horizon=2"),
    )
    .unwrap();
    std::fs::set_permissions(&target, std::fs::Permissions::from_mode(0o640)).unwrap();
    let link = dir.path().join("link.slip");
    std::os::unix::fs::symlink("real.slip", &link).unwrap();
    let o = run(&["fmt", &link.to_string_lossy()]);
    assert_eq!(o.status, 0, "{}", o.stderr);
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(
        std::fs::read_to_string(&target)
            .unwrap()
            .contains("horizon = 2")
    );
    let mode = std::fs::metadata(&target).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o640);
}

#[test]
fn outputs_never_overwrite_inputs_or_each_other() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "e1.slip", &spec_text("e1.slip"));
    let before = std::fs::read(&spec).unwrap();
    let d = |n: &str| dir.path().join(n).to_string_lossy().into_owned();
    let (s1, s2, m) = (d("s1.state"), d("s2.state"), d("m.state"));
    // An output that is a symlink to the spec.
    let fig = d("fig.png");
    #[cfg(unix)]
    std::os::unix::fs::symlink(&spec, &fig).unwrap();
    let cases: Vec<Vec<&str>> = vec![
        vec!["simulate", &spec, "--steps", "1", "--csv", &spec],
        vec!["simulate", &spec, "--steps", "1", "--figure", &fig],
        vec!["domain", &spec, "--grid", "3x3", "--checkpoint", &spec],
        vec!["domain", &spec, "--grid", "3x3", "--csv", &spec],
        vec![
            "domain", &spec, "--grid", "3x3", "--figure", &s1, "--csv", &s1,
        ],
        vec![
            "domain",
            &spec,
            "--grid",
            "3x3",
            "--checkpoint",
            &s1,
            "--csv",
            &s1,
        ],
    ];
    for args in &cases {
        let o = run(args);
        contract(&o);
        assert_eq!(o.status, 2, "{}: {}", o.args, o.stderr);
        assert!(
            o.stderr.contains("overwrite") || o.stderr.contains("same file"),
            "{}",
            o.stderr
        );
        assert_eq!(
            std::fs::read(&spec).unwrap(),
            before,
            "{} changed the spec",
            o.args
        );
    }
    // Merge: no output onto a shard.
    let grid = ["--grid", "3x5", "--stripes", "2", "--slice", SLICE];
    for (k, f) in [("1/2", &s1), ("2/2", &s2)] {
        let mut a = vec!["domain", spec.as_str()];
        a.extend(grid);
        a.extend(["--shard", k, "--checkpoint", f.as_str()]);
        assert_eq!(run(&a).status, 0);
    }
    let shard = std::fs::read(&s1).unwrap();
    for out in [
        vec!["domain", "merge", &s1, &s2, "--out", &m, "--csv", &s1],
        vec!["domain", "merge", &s1, &s2, "--out", &s2],
        vec!["domain", "merge", &s1, &s2, "--out", &m, "--csv", &m],
    ] {
        let o = run(&out);
        contract(&o);
        assert_eq!(o.status, 2, "{}: {}", o.args, o.stderr);
    }
    assert_eq!(std::fs::read(&s1).unwrap(), shard);
    let o = run(&["domain", "merge", &s1, &s2, "--out", &m, "--json"]);
    contract(&o);
    assert_eq!(o.status, 0, "{}", o.stderr);
}

// ---------------------------------------------------------------------------------------------
// 8. Exit codes as docs/cli.md says.

#[test]
fn an_impossible_gait_is_a_located_spec_error() {
    let dir = tempfile::tempdir().unwrap();
    let v = with_field(&spec_text("vertical_s1.slip"), "apex_height", "0.5 m");
    let p = write(dir.path(), "low.slip", &v);
    let e = located(&run(&["check", &p, "--json"]));
    assert_eq!(e["code"], "E0701", "{e}");
    let e = located(&run(&["gait", &p, "--json"]));
    assert_eq!(e["code"], "E0701", "{e}");
    spec_error_everywhere(&every_command(&p), true, "apex_height = 0.5 m");
}

#[test]
fn a_finished_shard_outside_the_domain_exits_0_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let s = dir.path().join("far.state").to_string_lossy().into_owned();
    let args = [
        "domain",
        "specs/e1.slip",
        "--slice",
        // Apexes below the ground: no solution anywhere (the global search finds none either).
        "z=-0.9:-0.8,yd=-0.01:0.01",
        "--grid",
        "3x9",
        "--stripes",
        "2",
        "--shard",
        "2/2",
        "--checkpoint",
        &s,
    ];
    let o = run(&args);
    contract(&o);
    assert_eq!(o.status, 0, "{}{}", o.stdout, o.stderr);
    assert!(o.stderr.contains("finished"), "{}", o.stderr);
}

// ---------------------------------------------------------------------------------------------
// 9. Failures named for what they are.

#[test]
fn failures_are_named_for_what_they_are() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(
        dir.path(),
        "self.slip",
        &e1_with("        kc[1] = kd[1] = k*\n        kc[0] = kc[0]\n"),
    );
    let o = run(&["check", &p]);
    contract(&o);
    assert_eq!(o.status, 1);
    assert!(
        !o.stdout.contains("(none)") && !o.stdout.contains("×0 block"),
        "{}",
        o.stdout
    );
    assert!(
        o.stdout.contains("does not depend on any unknown"),
        "{}",
        o.stdout
    );
    let o = run(&["solve", &p, "--perturb", "y=0.01"]);
    contract(&o);
    assert_eq!(o.status, 1);
    assert!(o.stderr.contains("singular at the start"), "{}", o.stderr);
    for o in every_command(&p) {
        assert!(
            o.status == 1 || o.status == 0,
            "`slipc {}`: {}",
            o.args,
            o.status
        );
    }
}

// ---------------------------------------------------------------------------------------------
// The generator: valid specs with hostile numbers in every field and expression.

fn cases() -> u32 {
    std::env::var("SLIPC_HOSTILE_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(300)
}

/// The base specs: every kind of field and expression (spring laws, lets, criteria with gait
/// constants, nonlinear synergies, maneuvers, solver settings).
fn bases() -> Vec<String> {
    let mut v: Vec<String> = [
        "e1.slip",
        "circle.slip",
        "vertical_s3.slip",
        "lane_change_in_place.slip",
        "alternating.slip",
        "compass.slip",
        "lane_change.slip",
    ]
    .iter()
    .map(|n| spec_text(n))
    .collect();
    v.push(
        "let k_soft = 0.9
model hopper {
    mass = 72.7 kg
    leg = 0.97 m
    gravity = 9.81 m/s^2
    spring = k * (leg - r) * (1 + 0.5 * (leg - r) / leg)
}

gait running = neutral hopper {
    theta = 20 deg
    k = 20 kN/m
    speed = 5 m/s
}

problem p {
    gait = running
    horizon = 2
    let lateral = y + 0.25 s * yd
    correct {
        xd
        lateral
        yd
        height: z - 1 m
        forward: x * 1
    }
    synergies {
        kc[0] = kc[1] = kd[1] = k* * k_soft / 0.9
    }
    solver {
        tolerance = 1e-9
        max_iterations = 30
        min_increment = 1e-5
        initial_increment = 0.5
    }
}
"
        .to_string(),
    );
    v
}

/// Byte ranges of the number literals of `src` outside comments.
fn literals(src: &str) -> Vec<std::ops::Range<usize>> {
    let b = src.as_bytes();
    let mut out = Vec::new();
    let mut k = 0;
    let mut comment = false;
    while k < b.len() {
        let c = b[k];
        if c == b'#' {
            comment = true;
        } else if c == b'\n' {
            comment = false;
        }
        // Not a digit of a name (`a0`), a step index (`kd[1]`) or a unit power (`s^2`,
        // `s^-2`): those are not numbers of the problem.
        let prev = |d: usize| (k >= d).then(|| b[k - d]);
        let name = prev(1)
            .is_some_and(|p| p.is_ascii_alphanumeric() || p == b'_' || p == b'[' || p == b'.');
        let power = |at: usize| {
            prev(at) == Some(b'^') && prev(at + 1).is_some_and(|p| p.is_ascii_alphabetic())
        };
        let unit_power = power(1) || (prev(1) == Some(b'-') && power(2));
        let prev_ok = !name && !unit_power;
        if !comment && c.is_ascii_digit() && prev_ok {
            let start = k;
            while k < b.len() && (b[k].is_ascii_digit() || b[k] == b'.') {
                k += 1;
            }
            if k < b.len() && (b[k] == b'e' || b[k] == b'E') {
                k += 1;
                if k < b.len() && (b[k] == b'-' || b[k] == b'+') {
                    k += 1;
                }
                while k < b.len() && b[k].is_ascii_digit() {
                    k += 1;
                }
            }
            out.push(start..k);
        } else {
            k += 1;
        }
    }
    out
}

/// Hostile forms of a number literal `n`: replacements and factors that keep the syntax (a
/// unit written after the literal stays where it is, so dimensions still check).
const HOSTILE: [&str; 16] = [
    "0",
    "1e308",
    "1e-308",
    "1e-320",
    "(-1e308)",
    "(-1e-308)",
    "(0 / 0)",
    "sqrt(-1)",
    "(1 / 0)",
    "(n * 1e308)",
    "(n * 1e-308)",
    "(n * 1e300)",
    "(-n)",
    "(n * 360)",
    "(n * 1e-9)",
    "(n + 1e-12)",
];

fn hostile(src: &str, literal: usize, form: usize) -> Option<String> {
    let lits = literals(src);
    if lits.is_empty() {
        return None;
    }
    let r = lits[literal % lits.len()].clone();
    let n = &src[r.clone()];
    let template = HOSTILE[form % HOSTILE.len()];
    let (before, rest) = (&src[..r.start], &src[r.end..]);
    // A unit written after the literal (`0.97 m`) stays on it: an expression form becomes a
    // factor after the unit (`0.97 m * (0 / 0)`), so dimensions still check.
    let unit_follows =
        rest.starts_with(' ') && rest[1..].starts_with(|c: char| c.is_ascii_alphabetic());
    let is_expression = template.starts_with('(') || template.starts_with("sqrt");
    if is_expression && unit_follows {
        let len = rest[1..]
            .find(|c: char| c.is_whitespace() || c == ')' || c == ',')
            .unwrap_or(rest.len() - 1);
        let (unit, after) = rest.split_at(1 + len);
        let factor = template.replace('n', "1");
        return Some(format!("{before}{n}{unit} * {factor}{after}"));
    }
    Some(format!("{before}{}{rest}", template.replace('n', n)))
}

/// One generated case: every command keeps the contract, and a spec error is an error for
/// every command that reads the problem. `Err` names the command that broke the second rule.
fn hostile_case(base: usize, literal: usize, form: usize) -> Result<(), String> {
    let bases = bases();
    let src = &bases[base % bases.len()];
    let Some(text) = hostile(src, literal, form) else {
        return Ok(());
    };
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "hostile.slip", &text);
    let outcomes = every_command(&p);
    if outcomes[0].status == 2 {
        for o in outcomes.iter().filter(|o| !o.args.starts_with("gait ")) {
            if o.status != 2 {
                return Err(format!("`slipc {}` exited {} on\n{text}", o.args, o.status));
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: cases(),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn valid_specs_with_hostile_numbers_keep_the_contract(
        base in 0usize..8,
        literal in 0usize..400,
        form in 0usize..HOSTILE.len(),
    ) {
        let r = hostile_case(base, literal, form);
        prop_assert!(r.is_ok(), "{}", r.err().unwrap_or_default());
    }
}

/// Cases the generator found, kept: (base, literal, form).
#[test]
fn generated_cases_that_once_failed() {
    // A subnormal derivative (1e-320 in a criterion) made an infinite row scale, and condition
    // 3 printed "non-finite entry (inf)". A `min_increment` of 1e-313 let the continuation
    // creep towards a fold until its 10,000-step cap (22 s): an increment of one rounding
    // unit of `s` rounded back up to it.
    const FOUND: &[(usize, usize, usize)] = &[(7, 138, 3), (7, 304, 10)];
    for &(base, literal, form) in FOUND {
        hostile_case(base, literal, form).unwrap();
    }
}

#[test]
fn the_generator_reaches_every_literal_and_keeps_specs_parseable() {
    for src in bases() {
        let n = literals(&src).len();
        assert!(n >= 5, "{src}");
        for k in 0..n {
            for f in 0..HOSTILE.len() {
                let t = hostile(&src, k, f).unwrap();
                assert_ne!(t, src);
                // The text still parses: hostile numbers, not syntax errors.
                let parsed = slipc::syntax::parse(&t);
                assert!(
                    parsed.is_ok(),
                    "literal {k} form {f} is a syntax error:\n{t}"
                );
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Issue 28, the third round: fit data, Python, the language server, files, signals.

/// Run with `stdin` fed from `input` (on its own thread, so a command that stops reading early
/// does not block the test).
fn run_stdin(args: &[&str], input: Vec<u8>) -> Outcome {
    let shown = args.join(" ");
    let mut child = Command::new(env!("CARGO_BIN_EXE_slipc"))
        .args(args)
        .current_dir(ROOT)
        .env("NO_COLOR", "1")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the slipc binary runs");
    let mut sin = child.stdin.take().expect("piped");
    let t_in = std::thread::spawn(move || {
        use std::io::Write;
        let _ = sin.write_all(&input);
    });
    let mut out = child.stdout.take().expect("piped");
    let mut err = child.stderr.take().expect("piped");
    let t_out = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = out.read_to_end(&mut s);
        s
    });
    let t_err = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = err.read_to_end(&mut s);
        s
    });
    let status = match child.wait_timeout(LIMIT).expect("wait") {
        Some(s) => s,
        None => {
            let _ = child.kill();
            let _ = child.wait();
            panic!("`slipc {shown}` did not answer within {LIMIT:?}");
        }
    };
    let _ = t_in.join();
    Outcome {
        status: status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&t_out.join().unwrap_or_default()).into_owned(),
        stderr: String::from_utf8_lossy(&t_err.join().unwrap_or_default()).into_owned(),
        args: shown,
    }
}

/// Every output flag of every command refuses an input named by another path: a hard link,
/// `./`, an absolute path (the guard compares device and inode, not names), and `fit
/// --synthesize --out` among them. The spec is untouched.
#[cfg(unix)]
#[test]
fn every_output_flag_refuses_an_input_under_any_name() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n).to_string_lossy().into_owned();
    let e1 = write(dir.path(), "e1.slip", &spec_text("e1.slip"));
    let fit = write(dir.path(), "fit.slip", &spec_text("fit_e1_family.slip"));
    let ss = write(dir.path(), "ss.slip", &spec_text("synergy_search.slip"));
    let link = |spec: &str, name: &str| {
        let l = d(name);
        std::fs::hard_link(spec, &l).unwrap();
        l
    };
    // The same file through `.` and `..` in its path.
    let dotted = |p: &str| {
        let p = Path::new(p);
        let folder = p.parent().unwrap();
        format!(
            "{}/./../{}/{}",
            folder.display(),
            folder.file_name().unwrap().to_string_lossy(),
            p.file_name().unwrap().to_string_lossy()
        )
    };
    let cases: Vec<(Vec<String>, String)> = vec![
        (
            vec![
                "fit".into(),
                fit.clone(),
                "--synthesize".into(),
                "3".into(),
                "--out".into(),
                fit.clone(),
            ],
            fit.clone(),
        ),
        (
            vec![
                "fit".into(),
                fit.clone(),
                "--synthesize".into(),
                "3".into(),
                "--out".into(),
                link(&fit, "fit.csv"),
            ],
            fit.clone(),
        ),
        (
            vec![
                "simulate".into(),
                e1.clone(),
                "--steps".into(),
                "1".into(),
                "--csv".into(),
                link(&e1, "a.csv"),
            ],
            e1.clone(),
        ),
        (
            vec![
                "simulate".into(),
                e1.clone(),
                "--steps".into(),
                "1".into(),
                "--trajectory-csv".into(),
                link(&e1, "b.csv"),
            ],
            e1.clone(),
        ),
        (
            vec![
                "simulate".into(),
                e1.clone(),
                "--steps".into(),
                "1".into(),
                "--figure".into(),
                link(&e1, "c.png"),
            ],
            e1.clone(),
        ),
        (
            vec![
                "check".into(),
                e1.clone(),
                "--gains-csv".into(),
                link(&e1, "d.csv"),
            ],
            e1.clone(),
        ),
        (
            vec![
                "solve".into(),
                e1.clone(),
                "--perturb".into(),
                "y=0.01".into(),
                "--gains-csv".into(),
                link(&e1, "e.csv"),
            ],
            e1.clone(),
        ),
        (
            vec![
                "reach".into(),
                e1.clone(),
                "--csv".into(),
                link(&e1, "f.csv"),
            ],
            e1.clone(),
        ),
        (
            vec![
                "reach".into(),
                e1.clone(),
                "--figure".into(),
                link(&e1, "g.png"),
            ],
            e1.clone(),
        ),
        (
            vec![
                "gait".into(),
                e1.clone(),
                "--sweep".into(),
                "running.contact_speed=7:8:0.5".into(),
                "--csv".into(),
                link(&e1, "h.csv"),
            ],
            e1.clone(),
        ),
        (
            vec![
                "domain".into(),
                e1.clone(),
                "--grid".into(),
                "3x3".into(),
                "--checkpoint".into(),
                link(&e1, "i.state"),
            ],
            e1.clone(),
        ),
        (
            vec![
                "domain".into(),
                e1.clone(),
                "--grid".into(),
                "3x3".into(),
                "--figure".into(),
                link(&e1, "j.png"),
            ],
            e1.clone(),
        ),
        (
            vec![
                "domain".into(),
                e1.clone(),
                "--grid".into(),
                "3x3".into(),
                "--figure".into(),
                link(&e1, "k.svg"),
            ],
            e1.clone(),
        ),
        (
            vec![
                "domain".into(),
                e1.clone(),
                "--grid".into(),
                "3x3".into(),
                "--csv".into(),
                dotted(&e1),
            ],
            e1.clone(),
        ),
        (
            vec![
                "synergies".into(),
                ss.clone(),
                "--out".into(),
                link(&ss, "l.json"),
            ],
            ss.clone(),
        ),
        (
            vec![
                "synergies".into(),
                ss.clone(),
                "--csv".into(),
                link(&ss, "m.csv"),
            ],
            ss.clone(),
        ),
        (
            vec![
                "synergies".into(),
                ss.clone(),
                "--figure".into(),
                link(&ss, "n.png"),
            ],
            ss.clone(),
        ),
        (
            vec![
                "synergies".into(),
                ss.clone(),
                "--figure".into(),
                link(&ss, "o.svg"),
            ],
            ss.clone(),
        ),
    ];
    for (args, spec) in &cases {
        let before = std::fs::read(spec).unwrap();
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = run(&a);
        contract(&o);
        assert_eq!(o.status, 2, "{}: {}", o.args, o.stderr);
        assert!(o.stderr.contains("overwrite"), "{}: {}", o.args, o.stderr);
        assert_eq!(
            std::fs::read(spec).unwrap(),
            before,
            "{} changed the spec",
            o.args
        );
    }
    // The data file of a fit is an input too.
    let data = d("data.csv");
    let o = run(&["fit", &fit, "--synthesize", "3", "--out", &data]);
    assert_eq!(o.status, 0, "{}", o.stderr);
    let o = run(&["fit", &fit, &data, "--synthesize", "3", "--out", &data]);
    assert_eq!(o.status, 2, "{}", o.stderr);
}

/// A spec beyond 1 MiB is `E0107` within seconds from a file, from standard input (100 MB of
/// `2+0+0+…`: pest never sees it) and from the library; a long line is never echoed whole.
#[test]
fn a_spec_beyond_the_size_limit_is_refused_within_seconds() {
    let mut big = b"horizon = 2".to_vec();
    while big.len() < 100_000_000 {
        big.extend_from_slice(b"+0+0+0+0+0+0+0+0+0+0");
    }
    let t = Instant::now();
    let o = run_stdin(&["check", "-", "--json"], big.clone());
    contract(&o);
    assert_eq!(o.status, 2, "{}", o.stderr);
    let v: Value = serde_json::from_str(&o.stdout).unwrap();
    assert_eq!(v["error"]["code"], "E0107", "{v}");
    assert!(t.elapsed() < Duration::from_secs(5), "{:?}", t.elapsed());
    let o = run_stdin(&["check", "-"], big);
    assert_eq!(o.status, 2);
    assert!(o.stderr.len() < 2000, "{} bytes of stderr", o.stderr.len());
    // The library refuses the text before parsing it.
    let text = format!("horizon = 2{}", "+0".repeat(600_000));
    let e = slipc::syntax::parse(&text).unwrap_err();
    assert_eq!(e.0[0].code.to_string(), "E0107");
    // A one-line spec of 20 MB, and a 0.9 MB one under the limit, print a short excerpt.
    let dir = tempfile::tempdir().unwrap();
    for n in [20_000_000, 900_000] {
        let src = spec_text("e1.slip").replacen(
            "horizon = 2",
            &format!("horizon = 2{}", "+0".repeat(n / 2)),
            1,
        );
        let p = write(dir.path(), "long.slip", &src);
        let t = Instant::now();
        let o = run(&["check", &p]);
        contract(&o);
        assert_eq!(o.status, 2, "{}", o.stderr);
        assert!(
            o.stderr.len() < 2000,
            "{} bytes of stderr for a line of {n}",
            o.stderr.len()
        );
        assert!(t.elapsed() < Duration::from_secs(5), "{:?}", t.elapsed());
    }
}

/// A byte order mark before the first item is skipped, not `E0101`.
#[test]
fn a_byte_order_mark_at_the_start_is_accepted() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(
        dir.path(),
        "bom.slip",
        &format!("\u{feff}{}", spec_text("e1.slip")),
    );
    let o = run(&["check", &p, "--json"]);
    contract(&o);
    assert_eq!(o.status, 0, "{}", o.stdout);
    let o = run(&["fmt", "--check", &p]);
    contract(&o);
    assert!(o.status <= 1, "{}", o.stderr);
}

/// `map` over thousands of steps whose chained Jacobian overflows is a typed failure at the
/// step where it stops being finite (`domain.non_finite`), never NaN or null in the output.
#[test]
fn a_long_map_whose_derivatives_overflow_is_a_typed_failure() {
    let mut args = vec!["map", "--apex", "0,8.2215,0,0,0.8854", "--json"];
    for _ in 0..5000 {
        args.extend(["--controls", "0.4923,0.0,18773,18773"]);
    }
    let o = run(&args);
    contract(&o);
    assert_eq!(o.status, 1, "{}", o.stderr);
    let v: Value = serde_json::from_str(&o.stdout).unwrap();
    assert_eq!(v["error"]["code"], "domain.non_finite", "{v}");
    assert!(v["error"]["detail"]["step"].as_u64().is_some(), "{v}");
}

/// Synthesized observations of the E1 family, as CSV lines (header first).
fn fit_data(dir: &Path) -> (String, Vec<String>) {
    let fit = write(dir, "fit.slip", &spec_text("fit_e1_family.slip"));
    let o = run(&["fit", &fit, "--synthesize", "4"]);
    assert_eq!(o.status, 0, "{}", o.stderr);
    (fit, o.stdout.lines().map(str::to_string).collect())
}

/// Observations and weights beyond what the sums can hold (1e308, a sigma of 1e-320) are
/// located data errors, never an infinite chi-square.
#[test]
fn fit_data_beyond_the_limits_is_a_located_data_error() {
    let dir = tempfile::tempdir().unwrap();
    let (fit, lines) = fit_data(dir.path());
    let mut rows = lines.clone();
    let mut f: Vec<String> = rows[1].split(',').map(str::to_string).collect();
    f[5] = "1e308".into();
    rows[1] = f.join(",");
    let p = write(dir.path(), "d.csv", &(rows.join("\n") + "\n"));
    let o = run(&["fit", &fit, &p, "--json"]);
    contract(&o);
    assert_eq!(o.status, 2);
    let v: Value = serde_json::from_str(&o.stdout).unwrap();
    assert_eq!(v["error"]["code"], "data");
    assert_eq!(
        (v["error"]["line"].as_u64(), v["error"]["column"].as_u64()),
        (Some(2), Some(6)),
        "{v}"
    );
    let good = write(dir.path(), "good.csv", &(lines.join("\n") + "\n"));
    let col = lines[0].split(',').nth(5).unwrap().to_string();
    let s = write(dir.path(), "s.csv", &format!("{col}\n1e-320\n"));
    let o = run(&["fit", &fit, &good, "--sigma", &s, "--json"]);
    contract(&o);
    assert_eq!(o.status, 2);
    let v: Value = serde_json::from_str(&o.stdout).unwrap();
    assert_eq!(v["error"]["code"], "data", "{v}");
    assert_eq!(v["error"]["line"], 2, "{v}");
}

/// Weights are never reinterpreted: a sigma file beside `sigma_` columns, or with a column
/// twice, is refused like a data file with a column twice.
#[test]
fn weights_are_never_silently_reinterpreted() {
    let dir = tempfile::tempdir().unwrap();
    let (fit, lines) = fit_data(dir.path());
    let col = lines[0].split(',').nth(5).unwrap().to_string();
    let good = write(dir.path(), "good.csv", &(lines.join("\n") + "\n"));
    let twice = write(dir.path(), "twice.csv", &format!("{col},{col}\n0.1,0.2\n"));
    let o = run(&["fit", &fit, &good, "--sigma", &twice, "--json"]);
    contract(&o);
    assert_eq!(o.status, 2);
    assert!(o.stdout.contains("given twice"), "{}", o.stdout);
    // Data with a sigma_ column and a sigma file.
    let mut with: Vec<String> = lines.clone();
    with[0] = format!("{},sigma_{col}", with[0]);
    for r in with.iter_mut().skip(1) {
        r.push_str(",0.01");
    }
    let ws = write(dir.path(), "ws.csv", &(with.join("\n") + "\n"));
    let one = write(dir.path(), "one.csv", &format!("{col}\n0.1\n"));
    let o = run(&["fit", &fit, &ws, "--sigma", &one, "--json"]);
    contract(&o);
    assert_eq!(o.status, 2);
    let v: Value = serde_json::from_str(&o.stdout).unwrap();
    assert_eq!(v["error"]["code"], "data", "{v}");
    assert!(
        v["error"]["message"]
            .as_str()
            .unwrap()
            .contains("one place"),
        "{v}"
    );
}

/// A number that underflows is refused like one that overflows; an empty slice range with
/// several points on it is refused like a decreasing one.
#[test]
fn underflowing_numbers_and_empty_ranges_are_refused() {
    for args in [
        vec!["solve", "specs/e1.slip", "--perturb", "y=1e-400"],
        vec!["solve", "specs/e1.slip", "--perturb", "y=1e400"],
        vec!["solve", "specs/e1.slip", "--perturb", "y=4e-320"],
        vec![
            "domain",
            "specs/e1.slip",
            "--slice",
            "x=0:0,y=-0.01:0.01",
            "--grid",
            "3x3",
        ],
        vec![
            "domain",
            "specs/e1.slip",
            "--slice",
            "x=4:-4,y=-0.01:0.01",
            "--grid",
            "3x3",
        ],
    ] {
        let o = run(&args);
        contract(&o);
        assert_eq!(o.status, 2, "{}: {}", o.args, o.stderr);
    }
    // Zero is zero, and an empty range under one grid point is that point.
    let o = run(&["solve", "specs/e1.slip", "--perturb", "y=0e-400"]);
    assert_eq!(o.status, 0, "{}", o.stderr);
    let o = run(&[
        "domain",
        "specs/e1.slip",
        "--slice",
        "x=-0.01:0.01,y=0:0",
        "--grid",
        "3x1",
    ]);
    assert_eq!(o.status, 0, "{}", o.stderr);
}

/// `--set` paths that are not paths, and entries that are not there, are usage errors about
/// the `--set`, never spliced into the user's text.
#[test]
fn set_paths_that_are_not_paths_are_usage_errors() {
    for set in [
        "running..contact_speed=7",
        ".running.contact_speed=7",
        "running.contact_speed.=7",
        "e1.synergies.kc[0]=kd[0]",
        "e1.synergies.kc[0] + 1=kd[0]",
        "e1.solver.max iterations=3",
        "run-ning.contact_speed=7",
    ] {
        let o = run(&["check", "specs/e1.slip", "--set", set, "--json"]);
        contract(&o);
        assert_eq!(o.status, 2, "{set}: {}", o.stdout);
        let v: Value = serde_json::from_str(&o.stdout).unwrap();
        assert_eq!(v["error"]["code"], "usage", "{set}: {v}");
        assert!(
            v["error"]["message"].as_str().unwrap().contains("--set"),
            "{v}"
        );
    }
    // An entry written on its left side is replaced, not appended.
    let dir = tempfile::tempdir().unwrap();
    let src = spec_text("e1.slip").replace(
        "kc[0] = kc[1] = kd[1] = k*",
        "kc[0] = k*\n        kc[1] = k*\n        kd[1] = k*",
    );
    let p = write(dir.path(), "e1.slip", &src);
    let o = run(&["check", &p, "--set", "e1.synergies.kc[0]=kd[0]", "--json"]);
    contract(&o);
    assert!(o.status <= 2, "{}", o.stdout);
    assert!(
        !o.stdout.contains("E0202"),
        "the entry was appended: {}",
        o.stdout
    );
}

/// A synergy shard carries a checksum: an edited one is refused; a missing input to either
/// merge is exit 2; `--shard --json` prints the shard's document.
#[test]
fn tampered_synergy_shards_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let sh = dir.path().join("s.json").to_string_lossy().into_owned();
    let o = run(&[
        "synergies",
        "specs/synergy_search.slip",
        "--shard",
        "1/1",
        "--out",
        &sh,
        "--json",
    ]);
    // (The search document has nulls of its own, `error` and `robustness`: json_schema.rs checks it.)
    assert_eq!(o.status, 0, "{}", o.stderr);
    let v: Value = serde_json::from_str(&o.stdout).expect("the shard's document");
    assert!(v["candidates"].as_array().is_some_and(|c| !c.is_empty()));
    let o = run(&["synergies", "merge", &sh]);
    assert_eq!(o.status, 0, "{}", o.stderr);
    let text = std::fs::read_to_string(&sh).unwrap();
    assert!(text.contains("\"checksum\": \"crc32:"));
    let edited = text.replacen("kc[0] = kc*", "kc[0] = 42 * kc*", 1);
    assert_ne!(edited, text);
    std::fs::write(&sh, edited).unwrap();
    let o = run(&["synergies", "merge", &sh]);
    contract(&o);
    assert_eq!(o.status, 2, "{}", o.stdout);
    assert!(o.stderr.contains("checksum"), "{}", o.stderr);
    for args in [
        vec!["synergies", "merge", "/nonexistent/s.json"],
        vec![
            "domain",
            "merge",
            "/nonexistent/a.state",
            "--out",
            "/tmp/h28-never.state",
        ],
    ] {
        let o = run(&args);
        contract(&o);
        assert_eq!(o.status, 2, "{}: {}", o.args, o.stderr);
    }
}

/// Figures and checkpoints that cannot be written are exit 1, code `io`, as docs/cli.md says.
#[test]
fn domain_outputs_that_cannot_be_written_exit_1_with_code_io() {
    for flag in [
        ["--figure", "/nonexistent/d.png"],
        ["--figure", "/nonexistent/d.svg"],
        ["--checkpoint", "/nonexistent/d.state"],
        ["--checkpoint", "."],
    ] {
        let o = run(&[
            "domain",
            "specs/e1.slip",
            "--grid",
            "3x3",
            "--slice",
            "x=-0.01:0.01,y=-0.01:0.01",
            flag[0],
            flag[1],
            "--json",
        ]);
        contract(&o);
        assert_eq!(o.status, 1, "{}: {}", o.args, o.stdout);
        let v: Value = serde_json::from_str(&o.stdout).unwrap();
        assert_eq!(v["error"]["code"], "io", "{}: {v}", o.args);
    }
}

/// Threads and fit rows have stated limits, refused past them.
#[test]
fn threads_and_fit_rows_beyond_their_limits_are_refused() {
    for args in [
        vec![
            "domain",
            "specs/e1.slip",
            "--grid",
            "3x3",
            "--threads",
            "3000",
        ],
        vec!["domain", "specs/e1.slip", "--grid", "3x3", "--threads", "0"],
        vec![
            "synergies",
            "specs/synergy_search.slip",
            "--threads",
            "100000",
        ],
    ] {
        let t = Instant::now();
        let o = run(&args);
        contract(&o);
        assert_eq!(o.status, 2, "{}: {}", o.args, o.stderr);
        assert!(o.stderr.contains("256"), "{}", o.stderr);
        assert!(t.elapsed() < Duration::from_secs(2));
    }
    let dir = tempfile::tempdir().unwrap();
    let (fit, lines) = fit_data(dir.path());
    let mut text = lines[0].clone() + "\n";
    for k in 0..100_001 {
        text.push_str(&lines[1 + k % 4]);
        text.push('\n');
    }
    let p = write(dir.path(), "many.csv", &text);
    let o = run(&["fit", &fit, &p, "--json"]);
    contract(&o);
    assert_eq!(o.status, 2);
    assert!(o.stdout.contains("100000"), "{}", o.stdout);
}

/// SIGTERM (Slurm's preemption) or SIGINT while an output is being written removes its
/// temporary file; the signal still ends the process.
#[cfg(unix)]
#[test]
fn a_signal_during_a_write_removes_the_temporary_file() {
    use std::os::unix::process::ExitStatusExt;
    for sig in ["TERM", "INT"] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("run.csv");
        let mut child = Command::new(env!("CARGO_BIN_EXE_slipc"))
            .args(["simulate", "specs/e1.slip", "--steps", "1", "--csv"])
            .arg(&out)
            .current_dir(ROOT)
            .env("SLIPC_TEST_WRITE_PAUSE_MS", "20000")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let temps = || -> Vec<String> {
            std::fs::read_dir(dir.path())
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with(".slipc-write."))
                .collect()
        };
        let t = Instant::now();
        while temps().is_empty() {
            assert!(t.elapsed() < LIMIT, "no temporary file appeared");
            std::thread::sleep(Duration::from_millis(10));
        }
        assert!(
            temps()[0].starts_with(".slipc-write.run.csv."),
            "{:?}",
            temps()
        );
        let killed = Command::new("kill")
            .args([&format!("-{sig}"), &child.id().to_string()])
            .status()
            .unwrap();
        assert!(killed.success());
        let status = child
            .wait_timeout(LIMIT)
            .unwrap()
            .expect("the signal ends it");
        assert!(
            status.signal().is_some() || status.code().is_some_and(|c| c > 128),
            "{status:?}"
        );
        assert!(temps().is_empty(), "SIG{sig} left {:?}", temps());
        assert!(!out.exists());
    }
}

/// The next write of an output sweeps the temporary files an earlier, killed run left for
/// that output (its writer gone, older than this run), and nothing else.
#[cfg(unix)]
#[test]
fn a_write_sweeps_stale_temporary_files_of_its_own_output_only() {
    let dir = tempfile::tempdir().unwrap();
    let old = std::time::SystemTime::now() - Duration::from_secs(3600);
    let make = |name: &str| {
        let p = dir.path().join(name);
        let f = std::fs::File::create(&p).unwrap();
        f.set_modified(old).unwrap();
        p
    };
    // pid 4194304 is beyond Linux's largest pid: no process has it.
    let stale = make(".slipc-write.run.csv.4194304.AbC123");
    let other_output = make(".slipc-write.other.csv.4194304.AbC123");
    let live = make(&format!(
        ".slipc-write.run.csv.{}.AbC123",
        std::process::id()
    ));
    let unrelated = make(".slipc-write.run.csv.notapid.AbC123");
    let out = dir.path().join("run.csv");
    let o = run_os(&[
        OsStr::new("simulate"),
        OsStr::new("specs/e1.slip"),
        OsStr::new("--steps"),
        OsStr::new("1"),
        OsStr::new("--csv"),
        out.as_os_str(),
    ]);
    assert_eq!(o.status, 0, "{}", o.stderr);
    assert!(out.exists());
    assert!(!stale.exists(), "the stale temporary file stayed");
    for kept in [&other_output, &live, &unrelated] {
        assert!(kept.exists(), "{} was removed", kept.display());
    }
}

/// A command's arguments that succeed, and the flag of one of its outputs with its extension.
type Walked<'a> = (Vec<&'a str>, Option<(&'a str, &'a str)>);

/// docs/cli.md's exit-status rules, walked for every command: success 0; an output that
/// cannot be written 1 (code `io`); a missing input file, wrong arguments and an output onto
/// an input 2. The sentences are the doc's, so a rule changed there fails here.
#[test]
fn the_exit_status_table_holds_for_every_command() {
    let doc = std::fs::read_to_string(Path::new(ROOT).join("docs/cli.md")).unwrap();
    for rule in [
        "an output file could not be written",
        "a missing file",
        "an output that would overwrite an input",
        "the spec or\nthe arguments are wrong",
    ] {
        assert!(doc.contains(rule), "docs/cli.md no longer says `{rule}`");
    }
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n).to_string_lossy().into_owned();
    let e1 = write(dir.path(), "e1.slip", &spec_text("e1.slip"));
    let ss = write(dir.path(), "ss.slip", &spec_text("synergy_search.slip"));
    let (fit, lines) = fit_data(dir.path());
    let data = write(dir.path(), "data.csv", &(lines.join("\n") + "\n"));
    let shard = d("shard.json");
    assert_eq!(
        run(&["synergies", &ss, "--shard", "1/1", "--out", &shard]).status,
        0
    );
    let state = d("d.state");
    let slice = "x=-0.01:0.01,y=-0.01:0.01";
    assert_eq!(
        run(&[
            "domain",
            &e1,
            "--grid",
            "3x3",
            "--slice",
            slice,
            "--shard",
            "1/1",
            "--checkpoint",
            &state
        ])
        .status,
        0
    );
    let nowhere = "/nonexistent/out";
    let merged = d("m.state");
    let ctl = [
        "--apex",
        "0,8.2215,0,0,0.8854",
        "--controls",
        "0.4923,0,18773,18773",
    ];
    let sweep = "running.contact_speed=7:8:0.5";
    // (command, arguments that succeed, the flag of an output, if it has one, with its extension)
    let commands: Vec<Walked> = vec![
        (vec!["check", &e1], Some(("--gains-csv", "csv"))),
        (
            vec!["solve", &e1, "--perturb", "y=0.01"],
            Some(("--gains-csv", "csv")),
        ),
        (vec!["compile", &e1], None),
        (vec!["gait", &e1, "--sweep", sweep], Some(("--csv", "csv"))),
        ([vec!["map", &e1], ctl.to_vec()].concat(), None),
        (
            vec!["simulate", &e1, "--steps", "1"],
            Some(("--csv", "csv")),
        ),
        (
            vec!["domain", &e1, "--grid", "3x3", "--slice", slice],
            Some(("--figure", "png")),
        ),
        (
            vec!["domain", "merge", &state, "--out", &merged],
            Some(("--csv", "csv")),
        ),
        (vec!["synergies", &ss], Some(("--csv", "csv"))),
        (vec!["synergies", "merge", &shard], Some(("--csv", "csv"))),
        (vec!["fit", &fit, &data], None),
        (
            vec!["fit", &fit, "--synthesize", "2"],
            Some(("--out", "csv")),
        ),
        (
            vec!["reach", &e1, "--samples", "50"],
            Some(("--csv", "csv")),
        ),
        (vec!["fmt", "--check", &e1], None),
    ];
    for (args, output) in &commands {
        let o = run(args);
        contract(&o);
        assert_eq!(o.status, 0, "{}: {}", o.args, o.stderr);
        // A missing input (the spec, a shard, a state file, the data) is exit 2.
        let k = if args[1] == "merge" || args[0] == "fmt" {
            2
        } else {
            1
        };
        let mut missing = args.clone();
        missing[k] = "/nonexistent/in.slip";
        let o = run(&missing);
        contract(&o);
        assert_eq!(o.status, 2, "{}: {}", o.args, o.stderr);
        // A wrong argument is exit 2.
        let mut wrong = args.clone();
        wrong.push("--no-such-flag");
        let o = run(&wrong);
        contract(&o);
        assert_eq!(o.status, 2, "{}: {}", o.args, o.stderr);
        if let Some((flag, ext)) = output {
            // An output that cannot be written is exit 1, code `io`.
            let target = format!("{nowhere}.{ext}");
            let mut unwritable = args.clone();
            unwritable.extend([*flag, target.as_str(), "--json"]);
            let o = run(&unwritable);
            contract(&o);
            assert_eq!(o.status, 1, "{}: {}", o.args, o.stdout);
            let v: Value = serde_json::from_str(&o.stdout).unwrap();
            assert_eq!(v["error"]["code"], "io", "{}: {v}", o.args);
            // An output onto an input (the command's first file) is exit 2.
            let input = args[k];
            let alias = d(&format!("alias-{}.{ext}", args[0]));
            let _ = std::fs::remove_file(&alias);
            std::fs::hard_link(input, &alias).unwrap();
            let mut onto = args.clone();
            onto.extend([*flag, alias.as_str()]);
            let o = run(&onto);
            contract(&o);
            assert_eq!(o.status, 2, "{}: {}", o.args, o.stderr);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The generator, extended (issue 28): fit data, `--set` paths and shard files. Each draws a
// bounded number of cases (a tenth of `SLIPC_HOSTILE_CASES`, 30 by default) with a seeded
// generator, so a failure names a case that replays.

/// A small deterministic generator (SplitMix64).
struct Draw(u64);

impl Draw {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }

    fn pick<'a, T>(&mut self, xs: &'a [T]) -> &'a T {
        &xs[self.below(xs.len())]
    }
}

fn extended_cases() -> usize {
    (cases() as usize / 10).max(1)
}

/// Hostile fields of a CSV: numbers at and beyond the limits (overflowing to infinity when
/// read), non-numbers, empty. (`nan` and `inf` as written are refused too, tests/fit.rs; the
/// error echoes the field, which the contract's word check would flag.)
const HOSTILE_FIELDS: [&str; 16] = [
    "0",
    "1e308",
    "-1e308",
    "1e-320",
    "1e999",
    "-1e999",
    "0e99999",
    "",
    "abc",
    "1e9",
    "1.0000001e9",
    "  7 ",
    "0x10",
    "1e-400",
    "\"8\"",
    "1,2",
];

/// Observations with hostile fields, columns and weights: every one is a fit, or a located
/// data error (exit 2 with a line and column), never NaN or infinity.
#[test]
fn generated_fit_data_keeps_the_contract() {
    let dir = tempfile::tempdir().unwrap();
    let (fit, lines) = fit_data(dir.path());
    let mut g = Draw(28);
    for case in 0..extended_cases() {
        let mut rows: Vec<Vec<String>> = lines
            .iter()
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect();
        let width = rows[0].len();
        let mut sigma = None;
        match g.below(5) {
            // A hostile value in a row.
            0 | 1 => {
                let r = 1 + g.below(rows.len() - 1);
                let c = g.below(width);
                rows[r][c] = g.pick(&HOSTILE_FIELDS).to_string();
            }
            // A header renamed, duplicated or dropped.
            2 => {
                let c = g.below(width);
                let other = rows[0][g.below(width)].clone();
                let name = g.pick(&["sigma_theta0", "theta9", "z0", "", "x", "sigma_x", "kc0"]);
                rows[0][c] = match g.below(3) {
                    0 => name.to_string(),
                    1 => other,
                    _ => format!("{} ", rows[0][c]),
                };
            }
            // A weight column.
            3 => {
                let c = 5 + g.below(width - 5);
                let name = format!("sigma_{}", rows[0][c]);
                rows[0].push(name);
                for r in rows.iter_mut().skip(1) {
                    r.push(g.pick(&HOSTILE_FIELDS).to_string());
                }
            }
            // A sigma file.
            _ => {
                let c = 5 + g.below(width - 5);
                let name = rows[0][c].clone();
                let value = g.pick(&HOSTILE_FIELDS);
                sigma = Some(write(
                    dir.path(),
                    "sigma.csv",
                    &format!("{name}\n{value}\n"),
                ));
            }
        }
        let text: Vec<String> = rows.iter().map(|r| r.join(",")).collect();
        let p = write(dir.path(), "d.csv", &(text.join("\n") + "\n"));
        let mut args = vec![
            "fit",
            &fit,
            &p,
            "--starts",
            "1",
            "--max-iterations",
            "3",
            "--json",
        ];
        if let Some(s) = &sigma {
            args.extend(["--sigma", s]);
        }
        let o = run(&args);
        contract(&o);
        if o.status == 2 {
            let v: Value = serde_json::from_str(&o.stdout).unwrap();
            if v["error"]["code"] == "data" {
                assert!(
                    v["error"]["line"].as_u64().is_some()
                        && v["error"]["column"].as_u64().is_some(),
                    "case {case}: a data error without its place: {v}\n{}",
                    text.join("\n")
                );
            }
        }
    }
}

/// `--set` with hostile paths and values: a usage error about the `--set`, or the spec's own
/// located diagnostic, or a report; never a panic or a silently appended equation.
#[test]
fn generated_set_paths_keep_the_contract() {
    let parts = [
        "e1",
        "running",
        "sprinter",
        "",
        "synergies",
        "kc[0]",
        "integrator",
        "solver",
        "horizon",
        "x y",
        "é",
        "1a",
        "tolerance",
        "max_iterations",
        "kc[0] = kc[1]",
        "mass",
        "_",
        "e1.",
    ];
    let values = [
        "7", "1e400", "1e-400", "kd[0]", "{", "#", "a;b", "7.5m/s", "-", "1 +", "k*",
    ];
    let mut g = Draw(2828);
    for case in 0..extended_cases() {
        let n = 1 + g.below(3);
        let name: Vec<&str> = (0..n).map(|_| *g.pick(&parts)).collect();
        let set = format!("{}={}", name.join("."), g.pick(&values));
        let o = run(&["check", "specs/e1.slip", "--set", &set, "--json"]);
        contract(&o);
        if o.status == 2 {
            let v: Value = serde_json::from_str(&o.stdout).unwrap();
            let code = v["error"]["code"].as_str().unwrap_or_default();
            assert!(
                code == "usage" || (code.starts_with('E') && v["error"]["line"].is_u64()),
                "case {case} `--set {set}`: {v}"
            );
            if code == "usage" {
                assert!(
                    v["error"]["message"].as_str().unwrap().contains("--set"),
                    "{v}"
                );
            }
        }
    }
}

/// A shard file damaged anywhere (a byte changed, cut short, a number edited) is refused
/// (exit 2) or, where the damage left the JSON's content as it was (whitespace), merges to the
/// same report.
#[test]
fn generated_shard_damage_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let sh = dir.path().join("s.json").to_string_lossy().into_owned();
    let o = run(&[
        "synergies",
        "specs/synergy_search.slip",
        "--shard",
        "1/1",
        "--out",
        &sh,
    ]);
    assert_eq!(o.status, 0, "{}", o.stderr);
    let good = std::fs::read(&sh).unwrap();
    let whole = run(&["synergies", "merge", &sh, "--json"]);
    assert_eq!(whole.status, 0);
    let damaged = dir.path().join("d.json").to_string_lossy().into_owned();
    let mut g = Draw(282828);
    for case in 0..extended_cases() {
        let mut b = good.clone();
        match g.below(3) {
            0 => {
                let at = g.below(b.len());
                b[at] = *g.pick(b"0123456789\"{}[],: xe-");
            }
            1 => b.truncate(g.below(b.len())),
            _ => {
                // A digit changed, as an editor would.
                let digits: Vec<usize> = (0..b.len()).filter(|&i| b[i].is_ascii_digit()).collect();
                let at = *g.pick(&digits);
                b[at] = if b[at] == b'9' { b'1' } else { b[at] + 1 };
            }
        }
        std::fs::write(&damaged, &b).unwrap();
        let o = run(&["synergies", "merge", &damaged, "--json"]);
        if o.status == 0 {
            assert_eq!(
                o.stdout, whole.stdout,
                "case {case}: a damaged shard merged to another report"
            );
        } else {
            assert_eq!(o.status, 2, "case {case}: {}", o.stdout);
            let v: Value = serde_json::from_str(&o.stdout).unwrap();
            assert!(v["error"]["code"].is_string(), "{v}");
        }
    }
}
