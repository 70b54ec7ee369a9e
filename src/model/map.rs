//! The N-step return map `r_N` (eqs. 10–11) and its exact Jacobians.
//!
//! Owns composition: `r_N` is `r_1` applied step by step, and its Jacobians are the chain
//! rule over per-step Jacobians `A_j = d x_{j+1} / d x_j` (5×5) and
//! `B_j = d x_{j+1} / d u_j` (5×4, and one more column per extra actuation control), each
//! computed in one pass of dual numbers through the generic step: six directions in the angle
//! chart, seven in the foot chart, twelve with an actuation (the `x` and `y` columns follow
//! from translation invariance, and in the angle chart without actuation the `phi` column from
//! rotation invariance). It must not know about criteria, synergies or solvers.
//!
//! Each step has a ground height (docs/terrain.md), given per step to the `_on` methods in the
//! caller's scalar (past the profile's end its last height, [`ground_at`]); the other methods
//! are the flat ground's. By vertical translation invariance a step on a ground at `h` has the
//! flat step's Jacobians at the lowered apex, and `d x_{j+1} / d h_j = e_z - A_j e_z` exactly.

use nalgebra::{DMatrix, SMatrix};
use num_dual::{DualNum, DualSVec64};

use super::Params;
use super::actuation::{Actuation, MAX_EXTRA};
use super::error::{DomainError, Leave};
use super::spring::SpringLaw;
use super::stance::Accuracy;
use super::state::{Apex, Chart, Controls};
use super::step::{Step, StepRecord, on_ground, record_on, step, step_in, step_on};

/// The most steps a problem's `r_N` composes (its longest horizon: the checker refuses a longer
/// one), and so the most steps per solution a domain map's files may record.
pub const MAX_HORIZON: usize = 200;

/// `d x_{j+1} / d x_j`.
pub type ApexJacobian = SMatrix<f64, 5, 5>;
/// `d x_{j+1} / d u_j` (5 × the step's controls: the chart's four, then the actuation's).
pub type ControlJacobian = DMatrix<f64>;

/// The model a map is evaluated with: parameters, spring law, integrator accuracy, and the
/// leg's actuation beyond the paper's four controls. The methods that take [`Controls`] are
/// the paper's step; the `_in` methods take each step's chart controls followed by the
/// actuation's extra controls.
#[derive(Debug, Clone)]
pub struct Slip<L> {
    pub params: Params,
    pub law: L,
    pub accuracy: Accuracy,
    pub actuation: Actuation,
}

/// `r_1` with its Jacobian.
#[derive(Debug, Clone, PartialEq)]
pub struct StepJacobian {
    pub apex: Apex<f64>,
    pub d_apex: ApexJacobian,
    pub d_controls: ControlJacobian,
}

/// `r_N` with its Jacobian and the record of every step.
#[derive(Debug, Clone, PartialEq)]
pub struct ReturnJacobian {
    /// `x_0, x_1, …, x_N`.
    pub apexes: Vec<Apex<f64>>,
    /// `d x_N / d x_0` (5×5).
    pub d_apex: ApexJacobian,
    /// `d x_N / d (u_0, …, u_{N-1})` (5×mN for m controls per step, columns step by step).
    pub d_controls: DMatrix<f64>,
    /// `d x_N / d (h_0, …, h_{N-1})` (5×N): the ground height of every step.
    pub d_ground: DMatrix<f64>,
}

/// The ground height of step `j` of a profile: past its end the ground stays at its last
/// height (a step up or down is kept, not a hole), and an empty profile is the reference's
/// flat ground at 0.
pub fn ground_at<D: DualNum<Primitive = f64> + Copy>(ground: &[D], j: usize) -> D {
    ground
        .get(j)
        .or(ground.last())
        .copied()
        .unwrap_or_else(D::zero)
}

/// The heights of steps `0..named.len()` from those named (`None`: not named): a step not
/// named keeps the height of the step before it, the first ones before any height the
/// reference's flat ground at 0 (a perturbation's `ground[j]`, a slice's ground axes).
pub fn held(named: Vec<Option<f64>>) -> Vec<f64> {
    let mut last = 0.0;
    named
        .into_iter()
        .map(|h| {
            last = h.unwrap_or(last);
            last
        })
        .collect()
}

impl<L: SpringLaw> Slip<L> {
    pub fn new(params: Params, law: L) -> Self {
        Slip {
            params,
            law,
            accuracy: Accuracy::default(),
            actuation: Actuation::default(),
        }
    }

    pub fn with_actuation(mut self, actuation: Actuation) -> Self {
        self.actuation = actuation;
        self
    }

    /// Controls per step in the `_in` methods: the chart's four and the actuation's extra.
    pub fn controls_per_step(&self) -> usize {
        4 + self.actuation.extra()
    }

    pub fn with_accuracy(mut self, accuracy: Accuracy) -> Self {
        self.accuracy = accuracy;
        self
    }

    /// `r_1(x, u)` in any scalar (eq. 7).
    pub fn r1<D: DualNum<Primitive = f64> + Copy>(
        &self,
        x: &Apex<D>,
        u: &Controls<D>,
    ) -> Result<Apex<D>, DomainError> {
        step(&self.params, &self.law, x, u, &self.accuracy, None)
            .map(|s| s.apex)
            .map_err(|leave| DomainError { step: 0, leave })
    }

    /// One step in any scalar with its events (touchdown, bottom, liftoff, apex, foot).
    pub fn step<D: DualNum<Primitive = f64> + Copy>(
        &self,
        x: &Apex<D>,
        u: &Controls<D>,
    ) -> Result<Step<D>, Leave> {
        step(&self.params, &self.law, x, u, &self.accuracy, None)
    }

    /// `x_0, …, x_N` under controls `u_0, …, u_{N-1}` (eqs. 10–11), in any scalar.
    pub fn rn<D: DualNum<Primitive = f64> + Copy>(
        &self,
        x0: &Apex<D>,
        us: &[Controls<D>],
    ) -> Result<Vec<Apex<D>>, DomainError> {
        let cs: Vec<[D; 4]> = us.iter().map(|u| u.to_array()).collect();
        self.rn_with(&Actuation::default(), Chart::Angles, x0, &cs, &[])
    }

    /// The records of every step of `r_N` (events, feet, stance samples).
    pub fn records(
        &self,
        x0: &Apex<f64>,
        us: &[Controls<f64>],
    ) -> Result<Vec<StepRecord>, DomainError> {
        let cs: Vec<[f64; 4]> = us.iter().map(|u| u.to_array()).collect();
        self.records_with(&Actuation::default(), Chart::Angles, x0, &cs, &[])
    }

    /// `r_1` with `A = d x_1 / d x_0` and `B = d x_1 / d u_0`, from one dual pass.
    pub fn r1_jacobian(
        &self,
        x: &Apex<f64>,
        u: &Controls<f64>,
    ) -> Result<StepJacobian, DomainError> {
        self.r1_jacobian_with(&Actuation::default(), Chart::Angles, x, &u.to_array())
    }

    /// [`Slip::r1_jacobian`] with the controls in `chart` followed by the actuation's (`B`
    /// then is `d x_1 / d c_0`).
    pub fn r1_jacobian_in(
        &self,
        chart: Chart,
        x: &Apex<f64>,
        c: &[f64],
    ) -> Result<StepJacobian, DomainError> {
        self.r1_jacobian_with(&self.actuation, chart, x, c)
    }

    fn r1_jacobian_with(
        &self,
        act: &Actuation,
        chart: Chart,
        x: &Apex<f64>,
        c: &[f64],
    ) -> Result<StepJacobian, DomainError> {
        match chart {
            Chart::Angles if act.is_none() => self.r1_jacobian_angles(x, c),
            _ if act.is_none() => self.r1_jacobian_dirs::<7>(act, chart, x, c),
            // Every extra control is one more direction: one size for every schedule.
            _ => self.r1_jacobian_dirs::<{ 7 + MAX_EXTRA }>(act, chart, x, c),
        }
    }

    /// The Jacobian in the angle chart from six derivative directions. The step is invariant
    /// under horizontal translations (the `x` and `y` columns are unit vectors) and under
    /// rotations about the vertical: turning the initial apex and the azimuth `phi` by the
    /// same angle about the initial apex turns the final apex. Differentiating
    /// `F(R x, phi + a) = R F(x, phi)` at `a = 0` gives the `phi` column
    /// `dF/dphi = (-(y1 - y), -yd1, x1 - x, xd1, 0) + yd dF/dxd - xd dF/dyd`, from the `xd`
    /// and `yd` columns.
    fn r1_jacobian_angles(&self, x: &Apex<f64>, c: &[f64]) -> Result<StepJacobian, DomainError> {
        type D6 = DualSVec64<6>;
        // Directions: xd, yd, z, theta, kc, kd.
        let dx = Apex {
            x: D6::from_re(x.x),
            xd: D6::from_re(x.xd).derivative(0),
            y: D6::from_re(x.y),
            yd: D6::from_re(x.yd).derivative(1),
            z: D6::from_re(x.z).derivative(2),
        };
        let dc = [
            D6::from_re(c[0]).derivative(3),
            D6::from_re(c[1]),
            D6::from_re(c[2]).derivative(4),
            D6::from_re(c[3]).derivative(5),
        ];
        let out = step_in(
            &self.params,
            &self.law,
            Chart::Angles,
            &Actuation::default(),
            &dx,
            &dc,
            &self.accuracy,
            None,
        )
        .map_err(|leave| DomainError { step: 0, leave })?
        .apex;
        let apex = out.re();
        let (d_apex, mut d_controls) = unpack(&out, 4, &[(0, 3), (2, 4), (3, 5)]);
        // The turn of the final apex about the initial one: no cancellation in x1 - x0.
        let turned = [-(apex.y - x.y), -apex.yd, apex.x - x.x, apex.xd, 0.0];
        for (row, t) in turned.iter().enumerate() {
            d_controls[(row, 1)] = t + x.yd * d_apex[(row, 1)] - x.xd * d_apex[(row, 3)];
        }
        Ok(StepJacobian {
            apex,
            d_apex,
            d_controls,
        })
    }

    /// The Jacobian from `N` derivative directions: xd, yd, z and every control of the step
    /// (`N` at least `3 +` their number; spare directions stay zero), the `x` and `y` columns
    /// following from translation invariance.
    fn r1_jacobian_dirs<const N: usize>(
        &self,
        act: &Actuation,
        chart: Chart,
        x: &Apex<f64>,
        c: &[f64],
    ) -> Result<StepJacobian, DomainError> {
        type D<const N: usize> = DualSVec64<N>;
        let m = c.len();
        if 3 + m > N {
            return Err(DomainError {
                step: 0,
                leave: Leave::InvalidParameter(super::InvalidParameter {
                    name: "controls",
                    value: m as f64,
                    expected: "at most four controls and the actuation's extra ones",
                }),
            });
        }
        let dx = Apex {
            x: D::<N>::from_re(x.x),
            xd: D::<N>::from_re(x.xd).derivative(0),
            y: D::<N>::from_re(x.y),
            yd: D::<N>::from_re(x.yd).derivative(1),
            z: D::<N>::from_re(x.z).derivative(2),
        };
        let dc: Vec<D<N>> = (0..m)
            .map(|i| D::<N>::from_re(c[i]).derivative(3 + i))
            .collect();
        let out = step_in(
            &self.params,
            &self.law,
            chart,
            act,
            &dx,
            &dc,
            &self.accuracy,
            None,
        )
        .map_err(|leave| DomainError { step: 0, leave })?
        .apex;
        let columns: Vec<(usize, usize)> = (0..m).map(|i| (i, 3 + i)).collect();
        let (d_apex, d_controls) = unpack(&out, m, &columns);
        Ok(StepJacobian {
            apex: out.re(),
            d_apex,
            d_controls,
        })
    }

    /// `x_0, …, x_N` with each step's controls in `chart`, then the actuation's.
    pub fn rn_in<D: DualNum<Primitive = f64> + Copy, C: AsRef<[D]>>(
        &self,
        chart: Chart,
        x0: &Apex<D>,
        cs: &[C],
    ) -> Result<Vec<Apex<D>>, DomainError> {
        self.rn_with(&self.actuation, chart, x0, cs, &[])
    }

    /// [`Slip::rn_in`] with step `j` on a ground at height `ground[j]` ([`ground_at`]), in
    /// any scalar: a dual height gives exact derivatives with respect to it.
    pub fn rn_on<D: DualNum<Primitive = f64> + Copy, C: AsRef<[D]>>(
        &self,
        chart: Chart,
        x0: &Apex<D>,
        cs: &[C],
        ground: &[D],
    ) -> Result<Vec<Apex<D>>, DomainError> {
        self.rn_with(&self.actuation, chart, x0, cs, ground)
    }

    fn rn_with<D: DualNum<Primitive = f64> + Copy, C: AsRef<[D]>>(
        &self,
        act: &Actuation,
        chart: Chart,
        x0: &Apex<D>,
        cs: &[C],
        ground: &[D],
    ) -> Result<Vec<Apex<D>>, DomainError> {
        let mut apexes = Vec::with_capacity(cs.len() + 1);
        apexes.push(*x0);
        for (j, c) in cs.iter().enumerate() {
            let x = apexes[j];
            let next = step_on(
                &self.params,
                &self.law,
                chart,
                act,
                &x,
                c.as_ref(),
                ground_at(ground, j),
                &self.accuracy,
                None,
            )
            .map_err(|leave| DomainError { step: j, leave })?;
            apexes.push(next.apex);
        }
        Ok(apexes)
    }

    /// The records of every step with the controls in `chart`, then the actuation's.
    pub fn records_in<C: AsRef<[f64]>>(
        &self,
        chart: Chart,
        x0: &Apex<f64>,
        cs: &[C],
    ) -> Result<Vec<StepRecord>, DomainError> {
        self.records_with(&self.actuation, chart, x0, cs, &[])
    }

    /// [`Slip::records_in`] with step `j` on a ground at height `ground[j]` ([`ground_at`]).
    pub fn records_on<C: AsRef<[f64]>>(
        &self,
        chart: Chart,
        x0: &Apex<f64>,
        cs: &[C],
        ground: &[f64],
    ) -> Result<Vec<StepRecord>, DomainError> {
        self.records_with(&self.actuation, chart, x0, cs, ground)
    }

    fn records_with<C: AsRef<[f64]>>(
        &self,
        act: &Actuation,
        chart: Chart,
        x0: &Apex<f64>,
        cs: &[C],
        ground: &[f64],
    ) -> Result<Vec<StepRecord>, DomainError> {
        let mut out: Vec<StepRecord> = Vec::with_capacity(cs.len());
        let mut x = *x0;
        for (j, c) in cs.iter().enumerate() {
            let r = record_on(
                &self.params,
                &self.law,
                chart,
                act,
                &x,
                c.as_ref(),
                ground_at(ground, j),
                &self.accuracy,
            )
            .map_err(|leave| DomainError { step: j, leave })?;
            x = r.apex;
            out.push(r);
        }
        Ok(out)
    }

    /// `r_N` with its Jacobians with the controls in `chart`, then the actuation's.
    pub fn rn_jacobian_in<C: AsRef<[f64]>>(
        &self,
        chart: Chart,
        x0: &Apex<f64>,
        cs: &[C],
    ) -> Result<ReturnJacobian, DomainError> {
        self.rn_jacobian_with(&self.actuation, chart, x0, cs, &[])
    }

    /// [`Slip::rn_jacobian_in`] with step `j` on a ground at height `ground[j]`
    /// ([`ground_at`]), with `d x_N / d h` for the horizon's `N` heights.
    pub fn rn_jacobian_on<C: AsRef<[f64]>>(
        &self,
        chart: Chart,
        x0: &Apex<f64>,
        cs: &[C],
        ground: &[f64],
    ) -> Result<ReturnJacobian, DomainError> {
        self.rn_jacobian_with(&self.actuation, chart, x0, cs, ground)
    }

    fn rn_jacobian_with<C: AsRef<[f64]>>(
        &self,
        act: &Actuation,
        chart: Chart,
        x0: &Apex<f64>,
        cs: &[C],
        ground: &[f64],
    ) -> Result<ReturnJacobian, DomainError> {
        let n = cs.len();
        let m = 4 + act.extra();
        let mut apexes = Vec::with_capacity(n + 1);
        apexes.push(*x0);
        let mut d_apex = ApexJacobian::identity();
        let mut d_controls = DMatrix::<f64>::zeros(5, m * n);
        let mut d_ground = DMatrix::<f64>::zeros(5, n);
        for (j, c) in cs.iter().enumerate() {
            // The step on its ground is the flat step from the lowered apex, raised again.
            let h = ground_at(ground, j);
            let from = apexes[j];
            let lowered = Apex {
                z: from.z - h,
                ..from
            };
            let mut s = self
                .r1_jacobian_with(act, chart, &lowered, c.as_ref())
                .map_err(|e| DomainError {
                    step: j,
                    leave: on_ground(e.leave, h, from.z),
                })?;
            s.apex.z += h;
            // A long chain of step Jacobians can overflow: the first step where a derivative
            // stops being finite is a typed exit, never an inf or NaN handed on.
            let overflow = DomainError {
                step: j,
                leave: Leave::DerivativesNotFinite,
            };
            for k in 0..j {
                let block = s.d_apex * d_controls.view((0, m * k), (5, m));
                if !block.iter().all(|v| v.is_finite()) {
                    return Err(overflow);
                }
                d_controls.view_mut((0, m * k), (5, m)).copy_from(&block);
                let column = s.d_apex * d_ground.column(k);
                if !column.iter().all(|v| v.is_finite()) {
                    return Err(overflow);
                }
                d_ground.set_column(k, &column);
            }
            // Raising the ground of this step raises its apex and lowers the apex it starts
            // from relative to it: `e_z - A_j e_z`.
            let mut own = -s.d_apex.column(4);
            own[4] += 1.0;
            d_ground.set_column(j, &own);
            d_controls
                .view_mut((0, m * j), (5, m))
                .copy_from(&s.d_controls);
            d_apex = s.d_apex * d_apex;
            if !(d_apex.iter().all(|v| v.is_finite())
                && s.d_controls.iter().all(|v| v.is_finite())
                && s.apex.to_array().iter().all(|v| v.is_finite()))
            {
                return Err(overflow);
            }
            apexes.push(s.apex);
        }
        Ok(ReturnJacobian {
            apexes,
            d_apex,
            d_controls,
            d_ground,
        })
    }

    /// `r_N` with its Jacobians by the chain rule over steps:
    /// `d x_N / d x_0 = A_{N-1} ⋯ A_0`, `d x_N / d u_j = A_{N-1} ⋯ A_{j+1} B_j`.
    pub fn rn_jacobian(
        &self,
        x0: &Apex<f64>,
        us: &[Controls<f64>],
    ) -> Result<ReturnJacobian, DomainError> {
        let cs: Vec<[f64; 4]> = us.iter().map(|u| u.to_array()).collect();
        self.rn_jacobian_with(&Actuation::default(), Chart::Angles, x0, &cs, &[])
    }
}

/// The step Jacobians from a dual apex whose directions 0, 1, 2 are `xd`, `yd`, `z` and whose
/// control directions are `(control column, direction)` pairs; the `x` and `y` columns are
/// unit vectors by translation invariance.
fn unpack<const N: usize>(
    out: &Apex<DualSVec64<N>>,
    m: usize,
    controls: &[(usize, usize)],
) -> (ApexJacobian, ControlJacobian) {
    let mut d_apex = ApexJacobian::zeros();
    d_apex[(0, 0)] = 1.0;
    d_apex[(2, 2)] = 1.0;
    let mut d_controls = ControlJacobian::zeros(5, m);
    for (row, v) in out.to_array().iter().enumerate() {
        // A component with no dependence on any input carries no derivative vector.
        if let Some(eps) = &v.eps.0 {
            for (col, k) in [(1, 0), (3, 1), (4, 2)] {
                d_apex[(row, col)] = eps[k];
            }
            for &(col, k) in controls {
                d_controls[(row, col)] = eps[k];
            }
        }
    }
    (d_apex, d_controls)
}
