//! The compiled target maps of every spec: snapshots of `slipc compile` (text and JSON, numbers
//! rounded so they hold across machines), the residual at every reference point, and the
//! compiled Jacobians against central differences of the compiled map itself.

use crate::common;
use common::{rounded, slipc};

use std::path::PathBuf;

use nalgebra::DVector;
use serde_json::Value;
use slipc::lower::TargetMap;
use slipc::solve::ParametrisedMap;

fn specs() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/specs"))
        .expect("specs/ exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "slip"))
        .collect();
    v.sort();
    v
}

fn maps(path: &PathBuf) -> Vec<TargetMap> {
    let source = std::fs::read_to_string(path).unwrap();
    let spec = slipc::check::check_source(&source).unwrap();
    spec.problems
        .iter()
        .map(|p| TargetMap::lower(&spec, p).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
        .collect()
}

#[test]
fn every_spec_compiles_to_the_snapshot() {
    for path in specs() {
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        let p = path.to_string_lossy().into_owned();
        let (status, json, _) = slipc(&["compile", &p, "--emit", "json"]);
        assert_eq!(status, 0, "{name}");
        let doc: Value = serde_json::from_str(&json).unwrap();
        assert_eq!(doc["schema"], 1);
        insta::assert_json_snapshot!(format!("compile_{name}_json"), rounded(doc));
        let (status, text, _) = slipc(&["compile", &p]);
        assert_eq!(status, 0, "{name}");
        insta::assert_snapshot!(format!("compile_{name}_text"), text);
    }
}

#[test]
fn the_residual_at_every_reference_point_vanishes() {
    for path in specs() {
        for map in maps(&path) {
            let r = map
                .residual(&map.reference_parameters(), &map.reference_unknowns)
                .unwrap();
            assert!(r.amax() <= 1e-10, "{}: {}", path.display(), r.amax());
        }
    }
}

/// Lowering keeps the reference's linearisation (the row scales' Jacobians in their scales):
/// a solve from the reference starts from it, so it must be the map's own there, bit for bit,
/// and it is withheld once the integrator's accuracy is changed.
#[test]
fn the_kept_reference_linearisation_is_the_maps_own() {
    let bits = |m: &[f64]| m.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    for path in specs() {
        for map in maps(&path) {
            let kept = map.reference_linearisation().expect("kept at lowering");
            let fresh = map
                .linearise(&map.reference_parameters(), &map.reference_unknowns)
                .unwrap();
            let what = path.display();
            assert_eq!(bits(kept.f.as_slice()), bits(fresh.f.as_slice()), "{what}");
            assert_eq!(
                bits(kept.f_u.as_slice()),
                bits(fresh.f_u.as_slice()),
                "{what}"
            );
            assert_eq!(
                bits(kept.f_p.as_slice()),
                bits(fresh.f_p.as_slice()),
                "{what}"
            );
            let mut finer = map.clone();
            finer.slip.accuracy = finer.slip.accuracy.fine();
            assert!(finer.reference_linearisation().is_none(), "{what}");
        }
    }
}

#[test]
fn compiled_jacobians_match_central_differences_of_the_compiled_map() {
    for path in specs() {
        for map in maps(&path) {
            let p0 = map.reference_parameters();
            // Off the reference, so that no symmetry zeroes an entry by accident.
            let mut p = p0.clone();
            p[2] += 0.01;
            p[1] -= 0.01;
            let u = map.reference_unknowns.clone();
            let lin = map.linearise(&p, &u).unwrap();
            let f = |p: &DVector<f64>, u: &DVector<f64>| map.residual(p, u).unwrap();
            let h = 1e-4;
            let check = |exact: f64,
                         plus: DVector<f64>,
                         minus: DVector<f64>,
                         plus2: DVector<f64>,
                         minus2: DVector<f64>,
                         i: usize,
                         what: String| {
                let d1 = (plus[i] - minus[i]) / (2.0 * h);
                let d2 = (plus2[i] - minus2[i]) / h;
                let fd = (4.0 * d2 - d1) / 3.0;
                assert!(
                    (exact - fd).abs() <= 1e-6 * fd.abs().max(1e-2),
                    "{}: {what}: {exact:e} vs {fd:e}",
                    path.display()
                );
            };
            for k in 0..map.dim() {
                let e = |s: f64| {
                    let mut v = u.clone();
                    v[k] += s;
                    f(&p, &v)
                };
                for i in 0..lin.f.len() {
                    check(
                        lin.f_u[(i, k)],
                        e(h),
                        e(-h),
                        e(h / 2.0),
                        e(-h / 2.0),
                        i,
                        format!("dF{i}/dU{k}"),
                    );
                }
            }
            for k in 0..5 {
                let step = if k == 4 { 1e-5 } else { 1.0 };
                let e = |s: f64| {
                    let mut q = p.clone();
                    q[k] += s * step;
                    f(&q, &u)
                };
                for i in 0..lin.f.len() {
                    check(
                        lin.f_p[(i, k)] * step,
                        e(h),
                        e(-h),
                        e(h / 2.0),
                        e(-h / 2.0),
                        i,
                        format!("dF{i}/dx0[{k}]"),
                    );
                }
            }
        }
    }
}
