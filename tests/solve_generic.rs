//! The generic solver on synthetic maps with known answers: a smooth branch, a fold at a known
//! place, and a disconnected branch that the paper's whole-segment first step would land on.

use nalgebra::{DMatrix, DVector, dvector};
use slipc::solve::*;

#[derive(Debug, Clone, thiserror::Error)]
#[error("outside: u = {0}")]
struct Outside(f64);

/// `F(p, u) = u³ - 3u - p`: the middle branch through (0, 0) folds at p = 2 (u = -1); beyond
/// the fold only the outer branch u > 2 exists.
struct Cubic;

impl ParametrisedMap for Cubic {
    type Error = Outside;
    fn unknowns(&self) -> usize {
        1
    }
    fn residual(&self, p: &DVector<f64>, u: &DVector<f64>) -> Result<DVector<f64>, Outside> {
        Ok(dvector![u[0].powi(3) - 3.0 * u[0] - p[0]])
    }
    fn linearise(&self, p: &DVector<f64>, u: &DVector<f64>) -> Result<Linearised, Outside> {
        Ok(Linearised {
            f: self.residual(p, u)?,
            f_u: DMatrix::from_element(1, 1, 3.0 * u[0] * u[0] - 3.0),
            f_p: DMatrix::from_element(1, 1, -1.0),
        })
    }
}

/// A smooth two-dimensional map with a domain wall at `u0 > 5`.
struct Smooth;

impl ParametrisedMap for Smooth {
    type Error = Outside;
    fn unknowns(&self) -> usize {
        2
    }
    fn residual(&self, p: &DVector<f64>, u: &DVector<f64>) -> Result<DVector<f64>, Outside> {
        if u[0] > 5.0 {
            return Err(Outside(u[0]));
        }
        Ok(dvector![
            u[0].powi(3) + u[0] - p[0],
            u[1] - u[0].sin() - p[1]
        ])
    }
    fn linearise(&self, p: &DVector<f64>, u: &DVector<f64>) -> Result<Linearised, Outside> {
        Ok(Linearised {
            f: self.residual(p, u)?,
            f_u: DMatrix::from_row_slice(2, 2, &[3.0 * u[0] * u[0] + 1.0, 0.0, -u[0].cos(), 1.0]),
            f_p: DMatrix::from_row_slice(2, 2, &[-1.0, 0.0, 0.0, -1.0]),
        })
    }
}

#[test]
fn newton_converges_quadratically_on_a_smooth_map() {
    let sol = Newton::default()
        .solve(&Smooth, &dvector![10.0, 1.0], &dvector![2.0, 0.0])
        .unwrap();
    assert!((sol.u[0].powi(3) + sol.u[0] - 10.0).abs() <= 1e-10);
    assert!((sol.u[0] - 2.0).abs() < 1e-14, "u0 = 2 solves u³ + u = 10");
    assert!(sol.iterations <= 6);
}

#[test]
fn continuation_reaches_the_end_of_a_smooth_path() {
    let path = Segment {
        from: dvector![0.0, 0.0],
        to: dvector![10.0, 1.0],
    };
    let c = Continuation::default()
        .run(&Smooth, &path, &dvector![0.0, 0.0])
        .unwrap();
    assert!((c.u[0] - 2.0).abs() < 1e-10);
    assert!((c.u[1] - 1.0 - 2f64.sin()).abs() < 1e-10);
    assert!(c.stats.accepted >= 1);
}

#[test]
fn continuation_reports_a_domain_wall_with_how_far_it_got() {
    // u0³ + u0 = p0 reaches u0 = 5 at p0 = 130: the wall is 130/200 of the way.
    let path = Segment {
        from: dvector![0.0, 0.0],
        to: dvector![200.0, 0.0],
    };
    let e = Continuation::default()
        .run(&Smooth, &path, &dvector![0.0, 0.0])
        .unwrap_err();
    assert!(matches!(e.stop, Stop::Domain { .. }), "{e}");
    assert!((e.reached - 0.65).abs() < 1e-4, "reached {}", e.reached);
    assert!(e.to_string().contains("outside"), "{e}");
}

/// A start whose linearisation the caller has is not evaluated again when it shows the start
/// solved, and the continuation is the same bit for bit; a start it shows unsolved is refined
/// by Newton as without it.
#[test]
fn a_start_known_solved_is_not_evaluated_again() {
    let path = Segment {
        from: dvector![0.0],
        to: dvector![1.0],
    };
    let c = Continuation::default();
    let plain = c.run(&Cubic, &path, &dvector![0.0]).expect("smooth path");
    let start = Cubic.linearise(&dvector![0.0], &dvector![0.0]).unwrap();
    let known = c
        .run_from(&Cubic, &path, &dvector![0.0], Some(&start))
        .expect("smooth path");
    assert_eq!(plain.u[0].to_bits(), known.u[0].to_bits());
    assert_eq!(known.stats.evaluations + 1, plain.stats.evaluations);
    // Off the branch: the start is refined first, as `run` does.
    let off = Cubic.linearise(&dvector![0.0], &dvector![0.1]).unwrap();
    let refined = c
        .run_from(&Cubic, &path, &dvector![0.1], Some(&off))
        .expect("smooth path");
    let again = c.run(&Cubic, &path, &dvector![0.1]).expect("smooth path");
    assert_eq!(refined.u[0].to_bits(), again.u[0].to_bits());
    assert_eq!(refined.stats.evaluations, again.stats.evaluations);
}

#[test]
fn the_fold_is_found_where_it_is() {
    // From (p, u) = (0, 0) toward p = 2.5: the branch folds at p = 2, 80% of the way.
    let path = Segment {
        from: dvector![0.0],
        to: dvector![2.5],
    };
    let e = Continuation::default()
        .run(&Cubic, &path, &dvector![0.0])
        .unwrap_err();
    assert!(matches!(e.stop, Stop::Fold { .. }), "{e}");
    assert!((e.reached - 0.8).abs() < 1e-3, "reached {}", e.reached);
    assert!(
        (e.u[0] + 1.0).abs() < 0.05,
        "stopped near the fold point u = -1: {}",
        e.u[0]
    );
    assert!(e.to_string().contains("beyond a fold"));
}

/// `F(p, u) = (u² + p² - 1)(u - 3)`: the lower half circle through (0, -1) folds at p = 1;
/// the line u = 3 is a second branch, not connected to it.
struct CircleAndLine;

impl ParametrisedMap for CircleAndLine {
    type Error = Outside;
    fn unknowns(&self) -> usize {
        1
    }
    fn residual(&self, p: &DVector<f64>, u: &DVector<f64>) -> Result<DVector<f64>, Outside> {
        Ok(dvector![(u[0] * u[0] + p[0] * p[0] - 1.0) * (u[0] - 3.0)])
    }
    fn linearise(&self, p: &DVector<f64>, u: &DVector<f64>) -> Result<Linearised, Outside> {
        let (u, p0) = (u[0], p[0]);
        Ok(Linearised {
            f: dvector![(u * u + p0 * p0 - 1.0) * (u - 3.0)],
            f_u: DMatrix::from_element(1, 1, 2.0 * u * (u - 3.0) + (u * u + p0 * p0 - 1.0)),
            f_p: DMatrix::from_element(1, 1, 2.0 * p0 * (u - 3.0)),
        })
    }
}

#[test]
fn the_guard_refuses_a_branch_not_connected_to_the_start() {
    // The paper's rule tries the whole segment first: Newton at p = 2 from the start's
    // solution converges — onto the line u = 3, not connected to (0, -1).
    let jump = Newton::default()
        .solve(&CircleAndLine, &dvector![2.0], &dvector![-1.0])
        .unwrap();
    assert!(
        (jump.u[0] - 3.0).abs() < 1e-9,
        "Newton alone lands on the other branch: {}",
        jump.u[0]
    );
    // Continuation rejects that corrector and reports the fold at p = 1 instead.
    let path = Segment {
        from: dvector![0.0],
        to: dvector![2.0],
    };
    let e = Continuation::default()
        .run(&CircleAndLine, &path, &dvector![-1.0])
        .unwrap_err();
    assert!(e.stats.guarded >= 1, "{:?}", e.stats);
    assert!(matches!(e.stop, Stop::Fold { .. }), "{e}");
    assert!((e.reached - 0.5).abs() < 1e-3, "reached {}", e.reached);
}

#[test]
fn a_second_branch_is_reached_when_continued_from_it() {
    // The outer branch is a solution branch of its own: continued from (0, sqrt 3) it goes on.
    let path = Segment {
        from: dvector![0.0],
        to: dvector![2.5],
    };
    let c = Continuation::default()
        .run(&Cubic, &path, &dvector![3f64.sqrt()])
        .unwrap();
    assert!((c.u[0].powi(3) - 3.0 * c.u[0] - 2.5).abs() <= 1e-10);
    assert!(c.u[0] > 1.9);
}

#[test]
fn singular_values_come_largest_first() {
    let m = DMatrix::from_row_slice(2, 2, &[0.0, 3.0, 1e-3, 0.0]);
    let s = singular_values(&m).expect("a finite 2x2 matrix decomposes");
    assert_eq!(s.len(), 2);
    assert!((s[0] - 3.0).abs() < 1e-15 && (s[1] - 1e-3).abs() < 1e-15);
    assert!((inverse_condition(&m) - 1e-3 / 3.0).abs() < 1e-15);
}

/// nalgebra's SVD iterates without end on NaN or infinite entries: the crate's one SVD
/// refuses them, naming the entry, and answers at once.
#[test]
fn svd_refuses_non_finite_entries_at_once() {
    use slipc::solve::{SvdError, sigma_min, svd};
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let m = DMatrix::from_row_slice(2, 3, &[1.0, 2.0, 3.0, 4.0, bad, 6.0]);
        let t = std::time::Instant::now();
        match svd(&m, true) {
            Err(SvdError::NonFinite { row, column, .. }) => assert_eq!((row, column), (1, 1)),
            other => panic!("expected a refusal, got {other:?}"),
        }
        assert!(singular_values(&m).is_err());
        // Treated as singular by the solvers' fold tests, never NaN.
        assert_eq!(sigma_min(&m), 0.0);
        assert_eq!(inverse_condition(&m), 0.0);
        assert!(t.elapsed().as_secs_f64() < 0.1);
    }
}

/// The left singular vectors come in the order of the singular values and are orthonormal.
#[test]
fn svd_vectors_follow_the_sorted_values() {
    use slipc::solve::svd;
    let m = DMatrix::from_row_slice(3, 2, &[1e-3, 0.0, 0.0, 3.0, 0.0, 0.0]);
    let d = svd(&m, true).expect("finite");
    assert_eq!(d.singular_values.len(), 2);
    assert!((d.singular_values[0] - 3.0).abs() < 1e-15);
    let u = d.u.expect("asked for");
    // The first left vector is e_2 (the row holding the 3), the second e_1.
    assert!((u[(1, 0)].abs() - 1.0).abs() < 1e-12);
    assert!((u[(0, 1)].abs() - 1.0).abs() < 1e-12);
    let g = u.transpose() * &u;
    assert!((g - DMatrix::<f64>::identity(2, 2)).amax() < 1e-12);
}
