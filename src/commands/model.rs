//! The report of a declared hybrid model (docs/models.md), which `slipc check` prints for
//! every declared model of a spec: its states, controls, phases and events, the section's
//! coordinates, and one step from the declared state at the reference controls (the events
//! with their times, the next section state, how far the declared state is from periodic, and
//! the section map's Jacobians there).
//!
//! Owns the document; it must not render text (`src/cli/check.rs`) nor integrate beyond the
//! one step (`crate::hybrid`).

use serde::Serialize;

use crate::hybrid::{Model, Target, VarKind};
use crate::model::Accuracy;

/// One declared model's report.
#[derive(Debug, Clone, Serialize)]
pub struct ModelReport {
    pub model: String,
    /// `name [unit] (kind)` of every variable, in table order.
    pub states: Vec<NamedVar>,
    pub controls: Vec<NamedVar>,
    pub parameters: Vec<NamedVar>,
    pub phases: Vec<String>,
    pub events: Vec<EventSummary>,
    pub section: String,
    pub coordinates: Vec<String>,
    pub reference_step: ReferenceStep,
}

#[derive(Debug, Clone, Serialize)]
pub struct NamedVar {
    pub name: String,
    pub kind: &'static str,
    pub unit: String,
    pub value: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct EventSummary {
    pub event: String,
    pub from: String,
    pub to: String,
    pub direction: &'static str,
}

/// The step from the declared state at the reference controls.
#[derive(Debug, Clone, Serialize)]
pub struct ReferenceStep {
    /// `(event, time since the step began)` in order.
    pub events: Vec<(String, f64)>,
    pub duration: f64,
    /// The section coordinates before and after the step.
    pub start: Vec<f64>,
    pub end: Vec<f64>,
    /// `end - start` per coordinate: a periodic gait has it zero but in the positions it
    /// advances along.
    pub change: Vec<f64>,
    /// `d x_1 / d x_0` and `d x_1 / d u_0` rows, in coordinate order.
    pub d_coords: Vec<Vec<f64>>,
    pub d_controls: Vec<Vec<f64>>,
}

fn kind(k: VarKind) -> &'static str {
    match k {
        VarKind::Position => "position",
        VarKind::Velocity => "velocity",
        VarKind::State => "state",
        VarKind::Discrete => "discrete",
        VarKind::Control => "control",
    }
}

/// The report of `m`. The checker has already taken this step, so it cannot fail here but
/// for a change of the accuracy; a failure is the model's typed exit.
pub fn report(m: &Model) -> Result<ModelReport, crate::model::Leave> {
    let acc = Accuracy::default();
    let start = m.reference_coords();
    let (end, record) = m.step_recorded(&start, &m.controls, &acc, &mut |_, _, _| {})?;
    let jac = m
        .jacobian(&start, &m.controls, &acc)
        .ok_or(crate::model::Leave::DerivativesNotFinite)??;
    let rows = |a: &nalgebra::DMatrix<f64>| -> Vec<Vec<f64>> {
        (0..a.nrows())
            .map(|r| (0..a.ncols()).map(|c| a[(r, c)]).collect())
            .collect()
    };
    let ns = m.n_cont + m.n_disc;
    let var = |i: usize, value: f64| NamedVar {
        name: m.vars[i].name.clone(),
        kind: kind(m.vars[i].kind),
        unit: m.vars[i].unit.clone(),
        value,
    };
    let phase = |p: usize| m.phases[p].name.clone();
    let section = m
        .events
        .iter()
        .find(|e| e.to == Target::Section)
        .map_or(String::new(), |e| e.name.clone());
    Ok(ModelReport {
        model: m.name.clone(),
        states: (0..ns).map(|i| var(i, m.reference[i])).collect(),
        controls: (0..m.n_ctrl).map(|k| var(ns + k, m.controls[k])).collect(),
        parameters: m
            .params
            .iter()
            .map(|(n, v, u)| NamedVar {
                name: n.clone(),
                kind: "parameter",
                unit: u.clone(),
                value: *v,
            })
            .collect(),
        phases: m.phases.iter().map(|p| p.name.clone()).collect(),
        events: m
            .events
            .iter()
            .map(|e| EventSummary {
                event: e.name.clone(),
                from: phase(e.from),
                to: match e.to {
                    Target::Phase(p) => phase(p),
                    Target::Section => format!("the section (then {})", phase(m.start)),
                },
                direction: e.direction.name(),
            })
            .collect(),
        section,
        coordinates: m.coord_names().iter().map(|s| s.to_string()).collect(),
        reference_step: ReferenceStep {
            events: record
                .events
                .iter()
                .map(|e| (e.event.clone(), e.time))
                .collect(),
            duration: record.duration,
            change: start.iter().zip(&end).map(|(a, b)| b - a).collect(),
            start,
            end,
            d_coords: rows(&jac.d_coords),
            d_controls: rows(&jac.d_controls),
        },
    })
}
