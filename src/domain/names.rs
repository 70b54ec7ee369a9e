//! The naming of sheets once a map is explored (the last stage of `explore`): a solution's
//! sheet is the reference solution it continues to along the straight path back to the
//! reference (star-shaped: the path from any point of that path on is the rest of it), so it
//! is the sheet of the solution it continues to at the grid neighbour best aligned with that
//! path, one step nearer the reference. Nodes are named shell by shell outwards (shells half a
//! spacing wide; the best aligned of the eight neighbours is at least 0.67 spacings nearer
//! beyond two spacings, so always in an earlier shell). The neighbour's solution is the one the
//! tangent predicts (within half the predicted change, and unambiguous: the next is twice as
//! far); where there is none, where it is ambiguous, where the second-best aligned neighbour
//! names another sheet, where the grid points along the path back do not hold the sheet, where
//! the path back crosses another stripe, and within [`NEAR_REFERENCE`] spacings of the
//! reference, the node's own path back is followed ([`Slice::sheet`]): at the edges of sheets,
//! where a neighbour's answer could be another sheet's.
//!
//! Owns the decision per node and the schedule of the paths back. A decision reads only nodes
//! and grid points of earlier shells, so the names are those of deciding shell after shell;
//! the paths back (the costly part: the law's own continuation over the whole way back) run on
//! worker threads as soon as a decision asks for one, and a later decision waits only for the
//! paths whose answers it reads. The names do not depend on the thread count or the schedule.
//! It must not know the SLIP (the slice does) and does no IO.

use std::collections::{BTreeMap, VecDeque};
use std::sync::{Condvar, Mutex, MutexGuard, PoisonError};

use nalgebra::DVector;

use super::Slice;
use super::explore::{Ctx, State, distance};

/// Below this distance from the reference (in grid spacings) every solution's sheet is
/// named by its own path back ([`Slice::sheet`]).
const NEAR_REFERENCE: f64 = 2.0;

/// What a node's decision needs that is not known yet: these nodes' names (undecided, or their
/// paths back running), first the one it waits on.
struct Blocked(Vec<usize>);

/// A node's name, or its own path back to follow.
enum Decision {
    Named(Option<usize>),
    Follow,
}

/// The paths back asked for and their answers, shared with the workers.
struct Paths {
    /// Nodes whose path back is still to start, and whether no more will come.
    queue: Mutex<(VecDeque<usize>, bool)>,
    queued: Condvar,
    /// Answers not yet taken by the deciding thread.
    answers: Mutex<Vec<(usize, Option<usize>)>>,
    answered: Condvar,
    /// The first panic of a path back, raised again once the workers are joined.
    panic: Mutex<Option<Box<dyn std::any::Any + Send>>>,
}

/// Closes the paths when dropped, so that the workers end however the deciding thread leaves.
struct Close<'a>(&'a Paths);

impl Drop for Close<'_> {
    fn drop(&mut self) {
        self.0.close();
    }
}

/// A lock's data even where another thread panicked holding it: every critical section here
/// is one push, pop or take, so the data is whole either way (and a path's panic is raised
/// again once the workers are joined).
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

impl Paths {
    fn push(&self, k: usize) {
        lock(&self.queue).0.push_back(k);
        self.queued.notify_one();
    }
    fn close(&self) {
        lock(&self.queue).1 = true;
        self.queued.notify_all();
    }
    fn pop(&self) -> Option<usize> {
        lock(&self.queue).0.pop_front()
    }
    /// The next path for a worker, waiting while none is queued; `None` once closed and empty.
    fn next(&self) -> Option<usize> {
        let mut q = lock(&self.queue);
        loop {
            if let Some(k) = q.0.pop_front() {
                return Some(k);
            }
            if q.1 {
                return None;
            }
            q = self.queued.wait(q).unwrap_or_else(PoisonError::into_inner);
        }
    }
    fn answer(&self, k: usize, sheet: Option<usize>) {
        lock(&self.answers).push((k, sheet));
        self.answered.notify_all();
    }
    /// The answers so far, waiting for one while there are none.
    fn take(&self) -> Vec<(usize, Option<usize>)> {
        let mut a = lock(&self.answers);
        while a.is_empty() {
            a = self
                .answered
                .wait(a)
                .unwrap_or_else(PoisonError::into_inner);
        }
        std::mem::take(&mut *a)
    }
}

/// The naming's state: the names so far, per sheet which grid points hold a solution on it,
/// which nodes are settled (named, their paths back answered), per grid point the nodes there
/// not yet settled, the decisions waiting on a node, and the decisions ready to be taken.
struct Names {
    sheet: Vec<Option<usize>>,
    holding: BTreeMap<usize, Vec<bool>>,
    settled: Vec<bool>,
    unsettled_at: BTreeMap<usize, Vec<usize>>,
    waiting: BTreeMap<usize, Vec<usize>>,
    ready: VecDeque<usize>,
}

impl Names {
    /// Grid point `point` holds a solution on sheet `sh` (of `points` grid points).
    fn hold(&mut self, sh: usize, point: usize, points: usize) {
        self.holding
            .entry(sh)
            .or_insert_with(|| vec![false; points])[point] = true;
    }

    /// Node `k` is named `s`: its waiters are ready to decide again.
    fn settle(
        &mut self,
        nodes: &[super::explore::Node],
        g: &super::Grid,
        k: usize,
        s: Option<usize>,
    ) {
        let n = &nodes[k];
        let point = n.j * g.nx + n.i;
        self.sheet[k] = s;
        self.settled[k] = true;
        if let Some(list) = self.unsettled_at.get_mut(&point) {
            list.retain(|&m| m != k);
        }
        if let Some(s) = s {
            self.hold(s, point, g.nx * g.ny);
        }
        if let Some(w) = self.waiting.remove(&k) {
            self.ready.extend(w);
        }
    }
}

/// Name every node's sheet that its creation did not (see the module's doc).
pub(super) fn name_sheets<S: Slice>(
    ctx: &Ctx<S>,
    state: &mut State,
    at: &BTreeMap<(usize, usize), Vec<usize>>,
) {
    let g = ctx.grid;
    let [sa, sb] = g.spacing();
    // The reference's place in grid index units (the slice value 0).
    let origin = [
        if sa > 0.0 { -g.axes[0].from / sa } else { 0.0 },
        if sb > 0.0 { -g.axes[1].from / sb } else { 0.0 },
    ];
    let radius = |i: usize, j: usize| (i as f64 - origin[0]).hypot(j as f64 - origin[1]);
    let shell = |i: usize, j: usize| (radius(i, j) / 0.5).floor() as u64;
    let nodes = &state.nodes;
    let mut order: Vec<usize> = (0..nodes.len())
        .filter(|&k| nodes[k].sheet.is_none())
        .collect();
    order.sort_by_key(|&k| (shell(nodes[k].i, nodes[k].j), k));
    let mut names = Names {
        sheet: nodes.iter().map(|n| n.sheet).collect(),
        holding: BTreeMap::new(),
        settled: nodes.iter().map(|n| n.sheet.is_some()).collect(),
        unsettled_at: BTreeMap::new(),
        waiting: BTreeMap::new(),
        ready: order.iter().copied().collect(),
    };
    for (k, n) in nodes.iter().enumerate() {
        let point = n.j * g.nx + n.i;
        match n.sheet {
            Some(sh) => names.hold(sh, point, g.nx * g.ny),
            None => names.unsettled_at.entry(point).or_default().push(k),
        }
    }
    let follow = |k: usize| -> Option<usize> {
        let n = &nodes[k];
        ctx.slice
            .sheet(ctx.value(n.i, n.j), &DVector::from_column_slice(&n.u))
    };
    // The decision of node `k` from the names of earlier shells, or the nodes it reads whose
    // names are not settled yet.
    let decide = |k: usize, names: &Names| -> Result<Decision, Blocked> {
        let n = &nodes[k];
        let sh = shell(n.i, n.j);
        let r = radius(n.i, n.j);
        if r < NEAR_REFERENCE {
            return Ok(Decision::Follow);
        }
        // The eight neighbours by alignment with the path back, nearer shells only.
        let back = [(origin[0] - n.i as f64) / r, (origin[1] - n.j as f64) / r];
        let mut around: Vec<(f64, (usize, usize))> = Vec::new();
        for di in -1i64..=1 {
            for dj in -1i64..=1 {
                if (di, dj) == (0, 0) {
                    continue;
                }
                let Some(q) = g.neighbour(n.i, n.j, di, dj) else {
                    continue;
                };
                // Within the stripe: a shard has no other (and names as a whole run does).
                if shell(q.0, q.1) >= sh || g.stripe_of(q.1) != n.stripe {
                    continue;
                }
                let cos = (di as f64 * back[0] + dj as f64 * back[1])
                    / ((di * di + dj * dj) as f64).sqrt();
                around.push((cos, q));
            }
        }
        around.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        // The solution at `q` the tangent predicts, if one is unambiguous.
        let matched = |q: (usize, usize)| -> Option<usize> {
            let [va, vb] = ctx.value(n.i, n.j);
            let [wa, wb] = ctx.value(q.0, q.1);
            let du: Vec<f64> = n.tangent[0]
                .iter()
                .zip(&n.tangent[1])
                .map(|(x, y)| x * (wa - va) + y * (wb - vb))
                .collect();
            let predicted: Vec<f64> = n.u.iter().zip(&du).map(|(u, d)| u + d).collect();
            let reach = 0.5 * du.iter().map(|d| d * d).sum::<f64>().sqrt() + 1e-6;
            let mut near: Vec<(f64, usize)> = at
                .get(&q)?
                .iter()
                .map(|&m| (distance(&nodes[m].u, &predicted, &ctx.periods), m))
                .collect();
            near.sort_by(|a, b| a.0.total_cmp(&b.0));
            let first = near.first().filter(|f| f.0 <= reach)?;
            if near.get(1).is_some_and(|s| s.0 < 2.0 * first.0) {
                return None;
            }
            Some(first.1)
        };
        // The neighbours within 45° of the path back (the best always is), in order of
        // alignment: the first that has the predicted solution names the sheet, unless
        // another of them names another.
        let matches: Vec<usize> = around
            .iter()
            .take_while(|(cos, _)| *cos > 0.7)
            .filter_map(|&(_, q)| matched(q))
            .collect();
        let waits: Vec<usize> = matches
            .iter()
            .copied()
            .filter(|&m| !names.settled[m])
            .collect();
        if !waits.is_empty() {
            return Err(Blocked(waits));
        }
        let answers: Vec<Option<usize>> = matches.iter().map(|&m| names.sheet[m]).collect();
        let Some((first, rest)) = answers.split_first() else {
            return Ok(Decision::Follow);
        };
        if !rest.iter().all(|a| a == first) {
            return Ok(Decision::Follow);
        }
        let Some(k) = *first else {
            return Ok(Decision::Named(None));
        };
        // The sheet's domain is star-shaped about the reference: the grid points along the
        // straight path back, from 1.5 spacings on (earlier shells) to within NEAR_REFERENCE of
        // it, must hold it too, or the neighbour's answer came around a hole (its shadow) and
        // the node's own path back decides. Points outside the grid are not known; a point of
        // another stripe is not known either, and fails the check, so that the node's own path
        // decides (a shard then names as the whole run does: passing it let a neighbour's
        // answer from around a hole through, on Fig. 7's slice at 201×201 with 4 stripes at 549
        // points). A point whose solutions are not all settled may yet hold it.
        let points = names.holding.get(&k);
        let mut unknown = Vec::new();
        let mut t = 1.5;
        while t < r - NEAR_REFERENCE {
            let (a, b) = (
                (n.i as f64 + back[0] * t).round(),
                (n.j as f64 + back[1] * t).round(),
            );
            if a >= 0.0 && b >= 0.0 && (a as usize) < g.nx && (b as usize) < g.ny {
                let (a, b) = (a as usize, b as usize);
                let point = b * g.nx + a;
                if g.stripe_of(b) != g.stripe_of(n.j) {
                    return Ok(Decision::Follow);
                }
                if !points.is_some_and(|p| p[point]) {
                    match names.unsettled_at.get(&point) {
                        Some(list) if !list.is_empty() => unknown.extend(list),
                        _ => return Ok(Decision::Follow),
                    }
                }
            }
            t += 0.5;
        }
        if unknown.is_empty() {
            Ok(Decision::Named(Some(k)))
        } else {
            Err(Blocked(unknown))
        }
    };

    let threads = rayon::current_num_threads().max(1);
    let paths = Paths {
        queue: Mutex::new((VecDeque::new(), false)),
        queued: Condvar::new(),
        answers: Mutex::new(Vec::new()),
        answered: Condvar::new(),
        panic: Mutex::new(None),
    };
    let mut followed = 0u64;
    std::thread::scope(|scope| {
        // The workers end once the paths are closed, also when this thread unwinds.
        let _close = Close(&paths);
        for _ in 0..threads {
            scope.spawn(|| {
                while let Some(k) = paths.next() {
                    // A panic in a path back is a bug: answered (so no wait hangs on it) and
                    // raised again once the scope ends.
                    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| follow(k))) {
                        Ok(s) => paths.answer(k, s),
                        Err(payload) => {
                            lock(&paths.panic).get_or_insert(payload);
                            paths.answer(k, None);
                        }
                    }
                }
            });
        }
        // A dataflow over the decisions: a node is decided once every node it reads is
        // settled, else it waits on the first that is not; a settled node wakes its waiters.
        let mut running = 0usize;
        loop {
            while let Some(k) = names.ready.pop_front() {
                match decide(k, &names) {
                    Ok(Decision::Named(s)) => names.settle(nodes, g, k, s),
                    Ok(Decision::Follow) => {
                        followed += 1;
                        running += 1;
                        paths.push(k);
                    }
                    Err(Blocked(need)) => names.waiting.entry(need[0]).or_default().push(k),
                }
            }
            if running == 0 {
                // Waits point inwards (a node reads only earlier shells), so none is left
                // waiting once nothing runs; were one left, its own path back names it.
                debug_assert!(
                    names.waiting.is_empty(),
                    "left waiting: {:?}",
                    names.waiting
                );
                for k in std::mem::take(&mut names.waiting).into_values().flatten() {
                    followed += 1;
                    names.sheet[k] = follow(k);
                }
                break;
            }
            // Nothing to decide until a path back answers: run a queued path here rather than
            // wait for a worker to reach it, else wait for an answer.
            if let Some(k) = paths.pop() {
                paths.answer(k, follow(k));
            }
            for (k, s) in paths.take() {
                running -= 1;
                names.settle(nodes, g, k, s);
            }
        }
    });
    if let Some(payload) = paths
        .panic
        .into_inner()
        .unwrap_or_else(PoisonError::into_inner)
    {
        std::panic::resume_unwind(payload);
    }
    for (n, s) in state.nodes.iter_mut().zip(names.sheet) {
        n.sheet = s;
    }
    state.stats.sheets_followed += followed;
}
