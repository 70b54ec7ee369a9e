//! The slow pass: what `slipc check` computes (the gait solved, the three conditions of the
//! implicit function theorem, the least horizon), run on a worker thread so that it never
//! delays the fast pass, and abandoned as soon as the text changes.
//!
//! Owns the worker and the cancellation protocol: every job carries the generation of the
//! text it was made from and a shared counter of the document's newest generation; the
//! worker checks it before each gait and each problem and drops stale work, and the server
//! drops stale results. It must not compute anything itself: every number comes from the
//! same library calls `slipc check` and `slipc gait` make (`lower::solve_gait`,
//! `TargetMap::lower`, `deadbeat::check`).

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::thread::JoinHandle;

use crossbeam_channel::{Receiver, Sender};
use lsp_types::Url;
use slipc::check::Spec;
use slipc::diag::Span;
use slipc::expr::{Control, GaitConst, Reference, Slot};
use slipc::lower::{TargetMap, solve_gait};

/// One document's text, checked, waiting for its slow pass.
pub struct Job {
    pub uri: Url,
    pub generation: u64,
    /// The document's newest generation: the job is stale once it differs.
    pub newest: Arc<AtomicU64>,
    /// The whole spec, or the problems that check on their own (`Analysis::slow_specs`).
    pub specs: Vec<Spec>,
}

impl Job {
    fn stale(&self) -> bool {
        self.newest.load(Ordering::Acquire) != self.generation
    }
}

/// The finished slow pass of one generation of a document.
pub struct Done {
    pub uri: Url,
    pub generation: u64,
    pub report: SlowReport,
}

#[derive(Debug, Clone, Default)]
pub struct SlowReport {
    pub gaits: Vec<GaitResult>,
    pub problems: Vec<ProblemResult>,
}

impl SlowReport {
    pub fn problem(&self, name: &str) -> Option<&ProblemResult> {
        self.problems.iter().find(|p| p.name == name)
    }
    pub fn gait(&self, name: &str) -> Option<&GaitResult> {
        self.gaits.iter().find(|g| g.name == name)
    }
}

/// A gait solved (or not) on its model, as `slipc gait` reports it.
#[derive(Debug, Clone)]
pub struct GaitResult {
    pub name: String,
    /// `theta*, phi*, kc*, kd*` of the first step, apex height and forward speed; or why the
    /// gait cannot be solved.
    pub solved: Result<SolvedGait, String>,
}

#[derive(Debug, Clone, Copy)]
pub struct SolvedGait {
    pub theta: f64,
    pub phi: f64,
    pub kc: f64,
    pub kd: f64,
    pub apex_height: f64,
    pub speed: f64,
}

/// A problem's conditions and reference values.
#[derive(Debug, Clone)]
pub struct ProblemResult {
    pub name: String,
    /// The problem's name in the source.
    pub span: Span,
    pub holds: bool,
    /// One line, for a code lens: "a law exists; smallest margin …" or the failing condition.
    pub summary: String,
    /// Every condition's message and the least horizon.
    pub details: Vec<String>,
    /// Reference values (`theta*`, `k*`, ...) and gait constants (`centre_x`, ...), SI.
    pub constants: Vec<(Slot, f64)>,
}

impl ProblemResult {
    pub fn constant(&self, slot: Slot) -> Option<f64> {
        self.constants
            .iter()
            .find(|(s, _)| *s == slot)
            .map(|(_, v)| *v)
            .filter(|v| v.is_finite())
    }
}

/// Every slot whose value a problem's reference fixes.
pub const CONSTANT_SLOTS: [Slot; 10] = [
    Slot::Reference(Reference::Control(Control::Theta)),
    Slot::Reference(Reference::Control(Control::Phi)),
    Slot::Reference(Reference::Control(Control::Fx)),
    Slot::Reference(Reference::Control(Control::Fy)),
    Slot::Reference(Reference::Control(Control::Kc)),
    Slot::Reference(Reference::Control(Control::Kd)),
    Slot::Reference(Reference::K),
    Slot::Gait(GaitConst::CentreX),
    Slot::Gait(GaitConst::CentreY),
    Slot::Gait(GaitConst::Radius),
];

/// The worker: a thread, its job queue and its results.
pub struct Worker {
    pub jobs: Sender<Job>,
    pub done: Receiver<Done>,
    thread: Option<JoinHandle<()>>,
}

impl Worker {
    pub fn start() -> std::io::Result<Self> {
        let (jobs, job_rx) = crossbeam_channel::unbounded::<Job>();
        let (done_tx, done) = crossbeam_channel::unbounded();
        let thread = std::thread::Builder::new()
            .name("slipc-lsp slow pass".into())
            .spawn(move || {
                // Ends when the server drops its sender.
                while let Ok(job) = job_rx.recv() {
                    if job.stale() {
                        continue;
                    }
                    if let Some(report) = run(&job)
                        && done_tx
                            .send(Done {
                                uri: job.uri,
                                generation: job.generation,
                                report,
                            })
                            .is_err()
                    {
                        return;
                    }
                }
            })?;
        Ok(Worker {
            jobs,
            done,
            thread: Some(thread),
        })
    }

    /// Stop taking jobs and wait for the thread (the caller has marked every job stale, so
    /// it finishes at most the gait or problem in hand).
    pub fn stop(mut self) {
        let (dead, _) = crossbeam_channel::bounded(0);
        self.jobs = dead;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The slow pass of one job; `None` once it went stale.
pub fn run(job: &Job) -> Option<SlowReport> {
    let mut report = SlowReport::default();
    for spec in &job.specs {
        for g in &spec.gaits {
            if report.gait(&g.name).is_some() {
                continue;
            }
            if job.stale() {
                return None;
            }
            let solved = solve_gait(spec, &g.name)
                .map(|(_, gait)| {
                    let u = gait.control(0);
                    SolvedGait {
                        theta: u.theta,
                        phi: u.phi,
                        kc: u.kc,
                        kd: u.kd,
                        apex_height: gait.apex.z,
                        speed: gait.apex.xd.hypot(gait.apex.yd),
                    }
                })
                .map_err(|e| e.to_string());
            report.gaits.push(GaitResult {
                name: g.name.clone(),
                solved,
            });
        }
        for p in &spec.problems {
            if job.stale() {
                return None;
            }
            report.problems.push(problem(spec, p));
        }
    }
    Some(report)
}

fn problem(spec: &Spec, p: &slipc::check::Problem) -> ProblemResult {
    let map = match TargetMap::lower(spec, p) {
        Ok(map) => map,
        Err(e) => {
            return ProblemResult {
                name: p.name.clone(),
                span: p.span.clone(),
                holds: false,
                summary: format!("cannot be checked: {e}"),
                details: vec![e.to_string()],
                constants: Vec::new(),
            };
        }
    };
    let r = slipc::deadbeat::check(&map);
    let constants = CONSTANT_SLOTS
        .iter()
        .map(|&s| (s, map.constant(s)))
        .collect();
    let summary = if r.holds {
        let margin = slipc::deadbeat::conditions::smallest(&r.margins)
            .map(|m| format!("; smallest margin {m}"))
            .unwrap_or_default();
        format!("a deadbeat law exists (conditions 1-3 hold){margin}")
    } else {
        r.conditions
            .iter()
            .find(|c| !c.holds)
            .map_or_else(|| "a condition fails".to_string(), |c| c.message.clone())
    };
    let mut details: Vec<String> = r.conditions.iter().map(|c| c.message.clone()).collect();
    details.push(match r.least_horizon {
        Some(n) => format!(
            "least horizon for these criteria: {n} step{}",
            if n == 1 { "" } else { "s" }
        ),
        None => "least horizon: the criteria are not reachable within 6 steps".to_string(),
    });
    ProblemResult {
        name: p.name.clone(),
        span: p.span.clone(),
        holds: r.holds,
        summary,
        details,
        constants,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn job(generation: u64, newest: u64) -> Job {
        let text =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../specs/e1.slip"))
                .unwrap_or_default();
        Job {
            uri: Url::parse("file:///e1.slip").unwrap_or_else(|_| unreachable!("a valid URI")),
            generation,
            newest: Arc::new(AtomicU64::new(newest)),
            specs: vec![slipc::check::check_source(&text).unwrap_or_else(|d| panic!("{d}"))],
        }
    }

    #[test]
    fn a_stale_job_is_dropped_and_a_current_one_reports_every_gait_and_problem() {
        assert!(run(&job(3, 4)).is_none());
        let r = run(&job(4, 4)).unwrap_or_default();
        assert_eq!((r.gaits.len(), r.problems.len()), (1, 1));
        let p = &r.problems[0];
        assert!(p.holds, "{}", p.summary);
        let k = p.constant(Slot::Reference(Reference::K)).unwrap_or(0.0);
        assert!((k - 18773.0).abs() < 1.0, "{k}");
    }
}
