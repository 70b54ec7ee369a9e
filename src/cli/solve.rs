//! `slipc solve`: the deadbeat controls for a perturbation of the reference apex (§2.5).

use std::io::Write;

use clap::Args;

use super::args::{JsonArg, ProblemArg, SpecArgs};
use super::output::{Failure, pretty};
use crate::commands::solve_all::{AllRequest, solve_all};
use crate::commands::{self, spec as load};
use crate::deadbeat::law::{Perturbation, Solution, SolveDocument};
use crate::model::Apex;

#[derive(Debug, Args)]
pub struct SolveArgs {
    #[command(flatten)]
    pub spec: SpecArgs,
    /// Deltas from the reference apex, e.g. `y=0.05,xd=-0.03` or `y=5cm` (m, m/s unless a
    /// unit is given).
    #[arg(long, allow_hyphen_values = true, default_value = "")]
    pub perturb: String,
    #[command(flatten)]
    pub problem: ProblemArg,
    #[command(flatten)]
    pub json: JsonArg,
    /// List every distinct solution found at this apex (deflated Newton from the straight
    /// path's answer, the reference controls and seeded starts; docs/cli.md), not only the
    /// straight path's.
    #[arg(long)]
    pub all: bool,
    /// With `--all`: how many seeded starts the search draws (more look further; at most
    /// 10000).
    #[arg(long, requires = "all", value_name = "N")]
    pub starts: Option<usize>,
    #[command(flatten)]
    pub gains: super::gains::GainsArgs,
}

pub fn run(a: &SolveArgs, out: &mut dyn Write, err: &mut dyn Write) -> Result<i32, Failure> {
    let json = a.json.json;
    // The built-in SLIP's apex names are read before the spec (a malformed argument is told
    // first); a declared model's coordinates only once the spec says what they are.
    let slip_perturbation = commands::values::perturbation_on_ground_text("--perturb", &a.perturb);
    commands::files::check(&[a.spec.path()], &a.gains.outputs())?;
    let l = match a.spec.load(json) {
        Ok(l) => l,
        Err(e) => {
            slip_perturbation?;
            return Err(e);
        }
    };
    if let Some(p) = commands::declared::pick(&l, a.problem.problem.as_deref()) {
        return declared(a, &l, p, out, err);
    }
    let (perturbation, ground) = slip_perturbation?;
    let p = load::problem(&l, a.problem.problem.as_deref())?;
    let map = load::lower(&l, p)?;
    if a.all {
        return all(a, &l, &map, &perturbation, ground, out);
    }
    let solved = commands::solve::solve(&l, &map, perturbation, &ground, a.gains.wanted())?;
    super::args::write_files(&solved.files, json, err)?;
    let text = if json {
        pretty(&solved.document) + "\n"
    } else {
        let r = solved.report();
        let mut t = l.echo() + &render(&r, &map.control_names(), map.slip.params.leg());
        if a.gains.gains
            && let Some(g) = &solved.gains
        {
            t += &super::gains::render(g);
        }
        t
    };
    let _ = out.write_all(text.as_bytes());
    Ok(0)
}

/// `solve --all`: every solution found, exit 0 when there is one, else the straight path's
/// failure (exit 1).
fn all(
    a: &SolveArgs,
    l: &load::Loaded,
    map: &crate::lower::TargetMap,
    perturbation: &Perturbation,
    ground: Vec<f64>,
    out: &mut dyn Write,
) -> Result<i32, Failure> {
    let request = AllRequest {
        perturbation: *perturbation,
        ground,
        starts: a.starts,
    };
    let r = solve_all(map, &request)?;
    let found = &r.all;
    let text = if a.json.json {
        pretty(&l.document(&r)) + "\n"
    } else {
        use std::fmt::Write as _;
        let names = map.control_names();
        let n = found.solutions.len();
        let mut s = l.echo() + &header(&r.problem, &r.perturbation) + &ground_line(&r.ground);
        let _ = writeln!(
            s,
            "  {n} distinct solution{} found at this apex: Newton from the straight path's answer, the reference apex's {} other solutions continued here and the reference controls, then deflated Newton from {} seeded starts ({} evaluations; search region: {})",
            if n == 1 { "" } else { "s" },
            found.search.reference,
            found.search.starts,
            found.search.stats.evaluations,
            found.search.region,
        );
        if found.search.stats.exhausted {
            let _ = writeln!(
                s,
                "  the search stopped at its budget: more solutions may exist"
            );
        }
        if let Some(e) = &r.straight_error {
            let _ = writeln!(s, "  the straight path failed: {}", e.message);
        }
        for (k, f) in found.solutions.iter().enumerate() {
            let _ = writeln!(
                s,
                "\nsolution {} of {n}{}: {}; {}, found from {}",
                k + 1,
                if f.straight {
                    " (the one `slipc solve` returns)"
                } else {
                    ""
                },
                match f.sheet {
                    Some(1) => "sheet 1 (the reference's own: its straight path back ends at the reference controls)".to_string(),
                    Some(k) => format!("sheet {k} (its straight path back ends at the reference apex's solution {k})"),
                    None => "on no named sheet (its straight path back to the reference apex folds or leaves the model's domain)".to_string(),
                },
                match f.parity {
                    1 => "sheet parity +1 (det df/dU has its sign at the reference)",
                    -1 =>
                        "sheet parity -1 (det df/dU has the opposite sign: an odd number of points where df/dU is singular, folds or a branch passing through one, lie between it and the reference)",
                    _ => "df/dU singular here (on a fold)",
                },
                f.found_by
            );
            s += &body(&f.solution, &names);
        }
        s
    };
    let _ = out.write_all(text.as_bytes());
    Ok(0)
}

/// `solve` on a problem of a declared model: the straight path's solution, in the model's
/// own coordinates and controls.
fn declared(
    a: &SolveArgs,
    l: &load::Loaded,
    p: &crate::check::spec::DeclaredProblem,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> Result<i32, Failure> {
    let map = commands::declared::lower(l, p)?;
    let (delta, ground) =
        commands::declared::perturbation_on_ground_text(&map, "--perturb", &a.perturb)?;
    if a.all {
        let map = commands::declared::on_ground(&map, "--perturb", &ground)?;
        return declared_all(a, l, &map, &delta, out);
    }
    let solved = commands::declared::solve(l, &map, delta, &ground, a.gains.wanted())?;
    super::args::write_files(&solved.files, a.json.json, err)?;
    let text = if a.json.json {
        pretty(&solved.document) + "\n"
    } else {
        let mut t = l.echo() + &render_declared(&map, &solved);
        if a.gains.gains
            && let Some(g) = &solved.gains
        {
            t += &super::gains::render_declared(g);
        }
        t
    };
    let _ = out.write_all(text.as_bytes());
    Ok(0)
}

/// The text of a declared problem's solution.
fn render_declared(
    map: &crate::lower::declared::DeclaredMap,
    solved: &commands::declared::DeclaredSolved,
) -> String {
    let mut s = declared_header(&solved.map, &solved.perturbation);
    s += &declared_body(map, &solved.solution);
    s += "branch: continued along the straight path from the reference (`--all` lists every solution found at this section)\n";
    s
}

/// The first lines of a declared problem's answer: the problem, its model, the perturbation.
fn declared_header(map: &crate::lower::declared::DeclaredMap, perturbation: &[f64]) -> String {
    use std::fmt::Write as _;
    let m = map.model();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "problem {} (declared model {}): deadbeat controls for the perturbation",
        map.problem.name, m.name
    );
    let d: Vec<String> = m
        .coord_names()
        .iter()
        .zip(perturbation)
        .filter(|(_, v)| **v != 0.0)
        .map(|(n, v)| format!("{n} {v:+}"))
        .collect();
    let _ = writeln!(
        s,
        "  perturbation: {}",
        if d.is_empty() {
            "none".to_string()
        } else {
            d.join(", ")
        }
    );
    if map.ground().iter().any(|&h| h != 0.0) {
        s += &ground_line(map.ground());
    }
    s
}

/// One solution of a declared problem: its controls and sections by step, its residual and
/// its one-step distance.
fn declared_body(
    map: &crate::lower::declared::DeclaredMap,
    solution: &crate::deadbeat::declared::DeclaredSolution,
) -> String {
    use std::fmt::Write as _;
    let m = map.model();
    let mut s = String::new();
    let states = m.n_cont + m.n_disc;
    let heads = |names: Vec<&str>, var: &dyn Fn(usize) -> usize| -> Vec<String> {
        names
            .iter()
            .enumerate()
            .map(|(i, n)| match m.vars[var(i)].unit.as_str() {
                "" => n.to_string(),
                unit => format!("{n} [{unit}]"),
            })
            .collect()
    };
    s += &table(
        "step",
        &heads(m.control_names(), &|i| states + i),
        &solution.controls,
    );
    s += &table(
        "section",
        &heads(m.coord_names(), &|k| m.coords[k]),
        &solution.sections,
    );
    let _ = writeln!(
        s,
        "\nresidual max |f - f*| = {:.3e} (re-checked at a finer integrator accuracy); scaled {:.3e}",
        solution.residual, solution.scaled_residual
    );
    let _ = writeln!(
        s,
        "distance from one-step correction ||x_1 - x*_1|| = {:.6e}",
        solution.one_step_distance
    );
    s
}

/// `solve --all` on a declared problem: every solution found at the section, exit 0 when
/// there is one, else the straight path's failure (exit 1).
fn declared_all(
    a: &SolveArgs,
    l: &load::Loaded,
    map: &crate::lower::declared::DeclaredMap,
    delta: &[f64],
    out: &mut dyn Write,
) -> Result<i32, Failure> {
    use std::fmt::Write as _;
    let r = commands::declared::solve_all(l, map, delta, a.starts)?;
    let text = if a.json.json {
        pretty(&r.document) + "\n"
    } else {
        let found = &r.all;
        let n = found.solutions.len();
        let mut s = l.echo() + &declared_header(map, delta);
        let _ = writeln!(
            s,
            "  {n} distinct solution{} found at this section: the straight path's, the reference section's {} other solutions continued here, then deflated Newton from {} seeded starts ({} evaluations; search region: {})",
            if n == 1 { "" } else { "s" },
            found.search.reference,
            found.search.starts,
            found.search.stats.evaluations,
            found.search.region,
        );
        if found.search.stats.exhausted {
            let _ = writeln!(
                s,
                "  the search stopped at its budget: more solutions may exist"
            );
        }
        if let Some(e) = &found.straight_failure {
            let _ = writeln!(
                s,
                "  the straight path failed: {}",
                Failure::law(e, None).message
            );
        }
        for (k, f) in found.solutions.iter().enumerate() {
            let _ = writeln!(
                s,
                "\nsolution {} of {n}{}: {}, found from {}",
                k + 1,
                if f.straight {
                    " (the one `slipc solve` returns)"
                } else {
                    ""
                },
                match f.sheet {
                    Some(1) => "sheet 1 (the reference's own: its straight path back ends at the reference controls)".to_string(),
                    Some(k) => format!("sheet {k} (its straight path back ends at the reference section's solution {k})"),
                    None => "on no named sheet (its straight path back to the reference section folds or leaves the model's domain)".to_string(),
                },
                f.found_by
            );
            s += &declared_body(map, &f.solution);
        }
        s
    };
    let _ = out.write_all(text.as_bytes());
    Ok(0)
}

/// A table of rows of numbers under named columns, the rows numbered from 0.
fn table(label: &str, heads: &[String], rows: &[Vec<f64>]) -> String {
    use std::fmt::Write as _;
    let mut s = format!("\n{label:>7}");
    for h in heads {
        let _ = write!(s, " {h:>16}");
    }
    let _ = writeln!(s);
    for (j, row) in rows.iter().enumerate() {
        let _ = write!(s, "{j:>7}");
        for v in row {
            let _ = write!(s, " {v:>16.9}");
        }
        let _ = writeln!(s);
    }
    s
}

fn render(r: &SolveDocument, names: &[&str], _leg: f64) -> String {
    let mut s = header(r.problem, &r.perturbation);
    s += &ground_line(r.ground);
    s += &body(r.solution, names);
    s += "branch: continued along the straight path from the reference (`--all` lists every solution reached at this apex)\n";
    s
}

/// The ground heights of the horizon's steps, where the perturbation gives any.
fn ground_line(ground: &[f64]) -> String {
    if ground.is_empty() {
        return String::new();
    }
    let h: Vec<String> = ground
        .iter()
        .enumerate()
        .map(|(j, h)| format!("ground[{j}] {h:+}"))
        .collect();
    format!("  ground heights (m): {}\n", h.join(", "))
}

fn header(problem: &str, perturbation: &Apex<f64>) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "problem {}: deadbeat controls for the perturbation",
        problem
    );
    let p = perturbation.to_array();
    let d: Vec<String> = Apex::<f64>::NAMES
        .iter()
        .zip(p)
        .filter(|(_, v)| *v != 0.0)
        .map(|(n, v)| format!("{n} {v:+}"))
        .collect();
    let _ = writeln!(
        s,
        "  perturbation: {}",
        if d.is_empty() {
            "none".to_string()
        } else {
            d.join(", ")
        }
    );
    s
}

/// One solution: controls, apexes, residual, distances, work.
fn body(s_: &Solution, names: &[&str]) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\n{:>5} {:>14} {:>14} {:>14} {:>14}",
        "step", "theta [deg]", "phi [deg]", "kc [N/m]", "kd [N/m]"
    );
    for (j, u) in s_.controls.iter().enumerate() {
        let _ = writeln!(
            s,
            "{j:>5} {:>14.6} {:>14.6} {:>14.3} {:>14.3}",
            u.theta.to_degrees(),
            u.phi.to_degrees(),
            u.kc,
            u.kd
        );
    }
    if names.len() > 4 {
        let rows: Vec<(usize, &[f64])> = s_
            .chart_controls
            .iter()
            .enumerate()
            .map(|(j, c)| (j, c.as_slice()))
            .collect();
        s += &actuation_table(&names[4..], &rows);
    }
    if names[0] != "theta" {
        let _ = writeln!(s, "  in the {} chart:", names[..4].join(", "));
        for (j, c) in s_.chart_controls.iter().enumerate() {
            let _ = writeln!(
                s,
                "{j:>5} {:>14.6} {:>14.6} {:>14.3} {:>14.3}",
                c[0], c[1], c[2], c[3]
            );
        }
    }
    let _ = writeln!(
        s,
        "\n{:>5} {:>14} {:>14} {:>14} {:>14} {:>14}",
        "apex", "x", "xd", "y", "yd", "z"
    );
    for (j, a) in s_.apexes.iter().enumerate() {
        let _ = writeln!(
            s,
            "{j:>5} {:>14.9} {:>14.9} {:>14.9} {:>14.9} {:>14.9}",
            clean(a.x),
            clean(a.xd),
            clean(a.y),
            clean(a.yd),
            clean(a.z)
        );
    }
    let _ = writeln!(
        s,
        "\nresidual max |f - f*| = {:.2e} (re-checked at a finer integrator accuracy)",
        s_.residual
    );
    for r in &s_.residuals {
        let _ = writeln!(
            s,
            "  {:<9} {:<40} {:>10.2e}  (the tolerance bounds it by {:.2e})",
            r.kind, r.equation, r.residual, r.bound
        );
    }
    let _ = writeln!(
        s,
        "one-step distance |x_1 - x*_1| = {:.6e} (all five apex components); in the criteria |h(x_1) - h(x*_1)| = {}",
        s_.one_step_distance,
        s_.one_step_criteria_distance
            .map(|d| format!("{d:.6e}"))
            .unwrap_or_else(|| "not finite (a criterion is not finite at x_1)".into())
    );
    let st = &s_.stats;
    let _ = writeln!(
        s,
        "continuation: accepted steps {}, rejected {} ({} by the branch guard), Newton iterations {}",
        st.accepted, st.rejected, st.guarded, st.newton_iterations
    );
    s
}

/// The extra actuation controls of every step (`actuation { … }`), rows of (step, the step's
/// controls): stiffnesses in N/m, the rest-length change in m.
pub(super) fn actuation_table(names: &[&str], steps: &[(usize, &[f64])]) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let head: Vec<String> = names
        .iter()
        .map(|n| {
            format!(
                "{:>14}",
                format!("{n} [{}]", if *n == "dl" { "m" } else { "N/m" })
            )
        })
        .collect();
    let _ = writeln!(
        s,
        "  actuation (Appendix B):\n{:>5} {}",
        "step",
        head.join(" ")
    );
    for (j, c) in steps {
        let cells: Vec<String> = names
            .iter()
            .zip(c.iter().skip(4))
            .map(|(n, v)| {
                if *n == "dl" {
                    format!("{:>14.9}", clean(*v))
                } else {
                    format!("{v:>14.3}")
                }
            })
            .collect();
        let _ = writeln!(s, "{j:>5} {}", cells.join(" "));
    }
    s
}

/// Below the printed precision a value is zero, whatever its sign (no `-0.000000000`).
fn clean(v: f64) -> f64 {
    if v.abs() < 5e-10 { 0.0 } else { v }
}
