//! Integrity of the state file (checkpoints and shard results): a CRC-32 of its canonical
//! content, and the validation of everything a resumed or merged run relies on (structure,
//! ranges, counts), so that a damaged or edited file is refused with a message instead of
//! resuming into a different map or panicking later.
//!
//! Owns the checksum and the validation rules only; the file's layout is `mod.rs`'s and the
//! exploration's invariants are `explore`'s (this module states them, it must not change them).

use std::collections::BTreeSet;

use super::explore::DIRECTIONS;
use super::{DomainError, Failure, Identity, Seed, State, StateFile};

/// The most sheets a law has: the reference apex's search reports at most 32 roots besides
/// the reference controls (`solve::deflation`), with room to spare.
const MAX_SHEET: usize = 64;

/// The prefix of the checksum field's value.
const CRC: &str = "crc32:";

fn state_error(m: impl Into<String>) -> DomainError {
    DomainError::State(m.into())
}

/// The checksum of a state file's content: the CRC-32 of its JSON with an empty checksum.
fn checksum(file: &mut StateFile) -> String {
    let kept = std::mem::take(&mut file.checksum);
    // Serializing plain structs of numbers and strings cannot fail.
    let bytes = serde_json::to_vec(&*file).unwrap_or_default();
    file.checksum = kept;
    format!("{CRC}{:08x}", crc32fast::hash(&bytes))
}

/// Set the file's checksum.
pub(super) fn seal(file: &mut StateFile) {
    file.checksum = checksum(file);
}

/// Refuse a file whose content does not match its checksum.
pub(super) fn verify(file: &mut StateFile) -> Result<(), DomainError> {
    if !file.checksum.starts_with(CRC) {
        return Err(state_error(format!(
            "no checksum (found `{}`): the file is damaged or was written by another program",
            file.checksum
        )));
    }
    let expected = checksum(file);
    if expected != file.checksum {
        return Err(state_error(format!(
            "the content does not match its checksum ({} stored, {expected} computed): the file is damaged or was edited; run the map again without --resume",
            file.checksum
        )));
    }
    Ok(())
}

fn failure_ok(f: &Failure, what: &str) -> Result<(), DomainError> {
    if let Some(d) = f.direction
        && d >= DIRECTIONS.len()
    {
        return Err(state_error(format!(
            "{what}: failure direction {d} is out of range (0 to {})",
            DIRECTIONS.len() - 1
        )));
    }
    if !(0.0..=1.0).contains(&f.reached) {
        return Err(state_error(format!(
            "{what}: failure reached {} of the way, not within [0, 1]",
            f.reached
        )));
    }
    Ok(())
}

/// Everything a resumed run, a merge and the outputs rely on.
pub(super) fn validate(id: &Identity, s: &State) -> Result<(), DomainError> {
    let g = &s.grid;
    if id.control_names.is_empty() || id.control_names.len() > 16 {
        return Err(state_error("the identity names no controls"));
    }
    if id.steps < 1 || id.steps > crate::model::map::MAX_HORIZON {
        return Err(state_error(format!(
            "{} steps per solution is out of range",
            id.steps
        )));
    }
    // The stripes this file computes: sorted, distinct, in range; exactly the seeds' keys.
    if s.stripes.is_empty()
        || s.stripes.windows(2).any(|w| w[0] >= w[1])
        || s.stripes.iter().any(|&k| k >= g.stripes)
    {
        return Err(state_error(format!(
            "the computed stripes {:?} are not distinct stripes of 0 to {}",
            s.stripes,
            g.stripes - 1
        )));
    }
    let keys: Vec<usize> = s.seeds.keys().copied().collect();
    if keys != s.stripes {
        return Err(state_error(format!(
            "seeds for stripes {keys:?}, but the file computes stripes {:?}",
            s.stripes
        )));
    }
    let computed: BTreeSet<usize> = s.stripes.iter().copied().collect();
    // Nodes: inside the grid, in their stripe, of one size, finite.
    let n_u = s.nodes.first().map_or(0, |n| n.u.len());
    let n_c = id.steps * id.control_names.len();
    if s.nodes.len() > g.nx.saturating_mul(g.ny).saturating_mul(64) {
        return Err(state_error(format!(
            "{} solutions on {} points: more than 64 per point",
            s.nodes.len(),
            g.nx * g.ny
        )));
    }
    let mut seen = BTreeSet::new();
    for (k, n) in s.nodes.iter().enumerate() {
        let what = format!("solution {k} at ({}, {})", n.i, n.j);
        if n.i >= g.nx || n.j >= g.ny {
            return Err(state_error(format!("{what} lies outside the grid")));
        }
        if n.stripe != g.stripe_of(n.j) || !computed.contains(&n.stripe) {
            return Err(state_error(format!(
                "{what} is in stripe {}, which is not its row's stripe {} or not computed here",
                n.stripe,
                g.stripe_of(n.j)
            )));
        }
        if n_u == 0
            || n.u.len() != n_u
            || n.tangent.iter().any(|t| t.len() != n_u)
            || n.controls.len() != n_c
        {
            return Err(state_error(format!(
                "{what} has {} unknowns, tangents of {} and {}, and {} controls (expected {n_u}, {n_u}, {n_u} and {n_c})",
                n.u.len(),
                n.tangent[0].len(),
                n.tangent[1].len(),
                n.controls.len()
            )));
        }
        let finite =
            n.u.iter()
                .chain(&n.tangent[0])
                .chain(&n.tangent[1])
                .chain(&n.controls)
                .all(|v| v.is_finite());
        if !(finite && n.sigma_min >= 0.0 && n.sigma_min.is_finite()) {
            return Err(state_error(format!("{what} holds a non-finite number")));
        }
        if let Some(sheet) = n.sheet
            && !(1..=MAX_SHEET).contains(&sheet)
        {
            return Err(state_error(format!(
                "{what} is on sheet {sheet}, not within 1 to {MAX_SHEET}"
            )));
        }
        if !(n.one_step_distance >= 0.0 && n.one_step_distance.is_finite()) {
            return Err(state_error(format!(
                "{what} has a one-step distance of {}",
                n.one_step_distance
            )));
        }
        let mut last = None;
        for f in &n.failures {
            failure_ok(f, &what)?;
            if f.direction.is_none() || f.direction <= last {
                return Err(state_error(format!(
                    "{what}: its failed directions are not distinct directions in order"
                )));
            }
            last = f.direction;
        }
        let key: (usize, usize, Vec<u64>) = (n.i, n.j, n.u.iter().map(|v| v.to_bits()).collect());
        if !seen.insert(key) {
            return Err(state_error(format!("{what} appears twice")));
        }
    }
    // Seeds: in their stripe, a solved one at one of the stripe's solutions.
    let mut pending = false;
    for (&k, sd) in &s.seeds {
        let (i, j) = match sd {
            Seed::Pending => {
                pending = true;
                continue;
            }
            Seed::Solved { i, j } => (*i, *j),
            Seed::Failed { i, j, failure } => {
                failure_ok(failure, &format!("the seed of stripe {k}"))?;
                (*i, *j)
            }
        };
        if i >= g.nx || j >= g.ny || g.stripe_of(j) != k {
            return Err(state_error(format!(
                "the seed of stripe {k} at ({i}, {j}) is not a point of that stripe"
            )));
        }
        if matches!(sd, Seed::Solved { .. }) && !s.nodes.iter().any(|n| (n.i, n.j) == (i, j)) {
            return Err(state_error(format!(
                "the seed of stripe {k} is solved at ({i}, {j}), but no solution is there"
            )));
        }
    }
    // The frontier: the solutions of the last level, which are the newest ones.
    let n = s.nodes.len();
    let suffix = s.frontier.len() <= n
        && s.frontier
            .iter()
            .enumerate()
            .all(|(k, &f)| f == n - s.frontier.len() + k);
    if !suffix {
        return Err(state_error(
            "the frontier is not the newest solutions in order".to_string(),
        ));
    }
    if s.done && (pending || !s.frontier.is_empty()) {
        return Err(state_error(
            "the file says it is finished, but seeds or a frontier are still to be explored",
        ));
    }
    if !s.done && !pending && s.frontier.is_empty() && n > 0 {
        return Err(state_error(
            "the file is not finished, but has nothing left to explore (an emptied frontier)",
        ));
    }
    Ok(())
}
