//! `slipc fit`: synergies and criteria fitted to observed maneuvers (docs/fitting.md), the
//! comparison of candidate specs, and synthetic observations. Thin: the library's
//! `fit` module computes, this prints.

use std::fmt::Write as _;
use std::io::Write;
use std::path::{Path, PathBuf};

use clap::Args;

use super::output::{Failure, num, pretty};
use crate::commands::fit::{self as cmd, FitProblem, SynthRequest};
use crate::commands::spec as load;
use crate::fit::FitReport;
use crate::fit::report::Comparison;

#[derive(Debug, Args)]
pub struct FitArgs {
    /// The spec file: a problem with a `fit { … }` block.
    pub spec: PathBuf,
    /// The observations (CSV, docs/fitting.md); `-` for standard input. Not with
    /// `--synthesize`.
    pub data: Option<PathBuf>,
    /// Standard deviations of the observed columns: a CSV file with their names in its
    /// header and one row of values (SI, radians).
    #[arg(long, value_name = "FILE")]
    pub sigma: Option<PathBuf>,
    #[command(flatten)]
    pub set: super::args::SetArg,
    #[command(flatten)]
    pub problem: super::args::ProblemArg,
    /// Number of starts: the declared one, then deterministic others inside the bounds.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=7))]
    pub starts: u32,
    /// Bound on the Levenberg–Marquardt iterations of each start.
    #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub max_iterations: u32,
    /// Also fit these specs to the same data and rank all by AIC and BIC.
    #[arg(long, num_args = 1.., value_name = "SPEC")]
    pub compare: Vec<PathBuf>,
    /// Write N synthetic maneuvers from the spec's law (CSV on standard output, or
    /// `--out`) instead of fitting.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=100000))]
    pub synthesize: Option<u32>,
    /// With --synthesize: the true parameter values, `a=0.3,b=-1` (SI; default: the starts).
    #[arg(long, allow_hyphen_values = true, default_value = "")]
    pub truth: String,
    /// With --synthesize: the observed columns, `theta0,kc0,z1` (default: every control).
    #[arg(long, default_value = "")]
    pub observe: String,
    /// With --synthesize: observation noise per kind of quantity, `theta=0.001,kc=100,z=0.002`
    /// (SI, radians; kinds theta, phi, kc, kd, x, xd, y, yd, z, or a declared model's
    /// controls and coordinates; default none).
    #[arg(long, default_value = "")]
    pub noise: String,
    /// With --synthesize: spread of the initial apexes around the reference, standard
    /// deviations `xd=0.05,y=0.03` (m, m/s; default xd=0.05,y=0.03,yd=0.05,z=0.01; on a
    /// declared model its section coordinates, the default on those of these names).
    #[arg(long)]
    pub spread: Option<String>,
    /// With --synthesize: the seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// With --synthesize: write the CSV here instead of standard output.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub json: super::args::JsonArg,
}

struct Fitted {
    loaded: load::Loaded,
    map: FitProblem,
}

fn prepare(spec: &Path, a: &FitArgs) -> Result<Fitted, Failure> {
    let l = load::load(spec, &a.set.set, crate::diag::use_color() && !a.json.json)?;
    let map = cmd::prepare(&l, a.problem.problem.as_deref())?;
    Ok(Fitted { loaded: l, map })
}

pub fn run(a: &FitArgs, out: &mut dyn Write, _err: &mut dyn Write) -> Result<i32, Failure> {
    // `--out` onto any input (the spec under any alias or hard link, the data, a sigma file,
    // a compared spec) is refused before anything is read or computed.
    if let Some(o) = &a.out {
        let mut inputs: Vec<&Path> = vec![&a.spec];
        inputs.extend(a.data.as_deref());
        inputs.extend(a.sigma.as_deref());
        inputs.extend(a.compare.iter().map(PathBuf::as_path));
        crate::commands::files::check(&inputs, &[("--out", o)])?;
    }
    let f = prepare(&a.spec, a)?;
    if let Some(n) = a.synthesize {
        let request = SynthRequest {
            count: n as usize,
            truth: cmd::pairs("--truth", &a.truth)?,
            observe: a
                .observe
                .split(',')
                .map(str::trim)
                .filter(|q| !q.is_empty())
                .map(String::from)
                .collect(),
            noise: cmd::pairs("--noise", &a.noise)?,
            spread: a
                .spread
                .as_deref()
                .map(|s| cmd::pairs("--spread", s))
                .transpose()?,
            seed: a.seed,
        };
        let csv = f.map.synthesize_csv(&f.loaded, &request)?;
        match &a.out {
            Some(p) => crate::commands::files::write_one(p, csv.as_bytes())?,
            None => {
                let _ = write!(out, "{csv}");
            }
        }
        return Ok(0);
    }
    let data_path = a.data.as_ref().ok_or_else(|| {
        Failure::argument("give the observations: `slipc fit SPEC DATA` (or --synthesize N)")
    })?;
    let (dname, dtext) = cmd::read_text(data_path)?;
    let sigma = a.sigma.as_deref().map(cmd::read_text).transpose()?;
    let opts = cmd::options(a.starts as usize, a.max_iterations as usize)?;
    let data = (
        dname.as_str(),
        dtext.as_str(),
        sigma.as_ref().map(|(n, t)| (n.as_str(), t.as_str())),
    );
    let report = f.map.fit(&f.loaded, data, &opts)?;
    if a.compare.is_empty() {
        let text = if a.json.json {
            pretty(&f.loaded.document(&report))
        } else {
            format!("{}{}", f.loaded.echo(), render(&report))
        };
        let _ = writeln!(out, "{}", text.trim_end());
        return Ok(0);
    }
    let mut fits = vec![(f.loaded.path.clone(), report)];
    for spec in &a.compare {
        let g = prepare(spec, a)?;
        let r = g.map.fit(&g.loaded, data, &opts)?;
        fits.push((g.loaded.path.clone(), r));
    }
    let c = cmd::comparison(fits);
    let text = if a.json.json {
        pretty(&f.loaded.document(&c))
    } else {
        render_comparison(&c)
    };
    let _ = writeln!(out, "{}", text.trim_end());
    Ok(0)
}

fn opt(v: Option<f64>) -> String {
    v.map_or("-".into(), num)
}

/// The text report, laid out like lmfit's `fit_report`.
pub fn render(r: &FitReport) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "[[Fit Statistics]]");
    let _ = writeln!(s, "    problem            {}", r.problem);
    let _ = writeln!(
        s,
        "    # observations     {} ({} used, {} outside the law's domain)",
        r.observations,
        r.used,
        r.outside.len()
    );
    let _ = writeln!(
        s,
        "    # data points      {} ({})",
        r.points,
        r.quantities.join(", ")
    );
    let _ = writeln!(s, "    # variables        {}", r.parameters.len());
    let _ = writeln!(s, "    chi-square         {}", num(r.chi_square));
    let _ = writeln!(s, "    reduced chi-square {}", opt(r.reduced_chi_square));
    let _ = writeln!(s, "    Akaike info crit   {}", num(r.aic));
    let _ = writeln!(s, "    Bayesian info crit {}", num(r.bic));
    let _ = writeln!(
        s,
        "    stopped            after {} iterations ({} evaluations over {} starts): {}",
        r.iterations,
        r.evaluations,
        r.starts.len(),
        r.stop_reason
    );
    if !r.sigma_given {
        let _ = writeln!(
            s,
            "    (no standard deviations given: unit weights, errors scaled by the reduced chi-square)"
        );
    }
    let _ = writeln!(s, "[[Variables]]");
    for p in &r.parameters {
        let err = match p.stderr {
            Some(e) if p.value != 0.0 => {
                format!("+/- {} ({:.2}%)", num(e), 100.0 * e / p.value.abs())
            }
            Some(e) => format!("+/- {}", num(e)),
            None => "(unidentifiable: no standard error)".into(),
        };
        let bounds = match (p.lower, p.upper) {
            (Some(l), Some(h)) => format!(", bounds {}..{}", num(l), num(h)),
            _ => String::new(),
        };
        let at = if p.at_bound { " at bound" } else { "" };
        let _ = writeln!(
            s,
            "    {}: {} {err} (init = {}{bounds}){at}",
            p.name,
            num(p.value),
            num(p.start)
        );
    }
    let _ = writeln!(s, "[[Correlations]] (unreported correlations are < 0.100)");
    for c in &r.correlations {
        let _ = writeln!(s, "    C({}, {}) = {:+.4}", c.a, c.b, c.value);
    }
    let _ = writeln!(s, "[[Identifiability]]");
    let sv: Vec<String> = r.singular_values.iter().map(|v| num(*v)).collect();
    let _ = writeln!(
        s,
        "    singular values of the weighted sensitivity matrix (parameter scales {}): {}",
        r.scales
            .iter()
            .map(|v| num(*v))
            .collect::<Vec<_>>()
            .join(", "),
        sv.join(" ")
    );
    if r.unidentifiable.is_empty() {
        let _ = writeln!(s, "    every parameter is identifiable");
    }
    for u in &r.unidentifiable {
        let _ = writeln!(
            s,
            "    unidentifiable: {} (singular value {}): the data do not see this combination",
            u.text,
            num(u.singular_value)
        );
    }
    let _ = writeln!(s, "[[Starts]]");
    for st in &r.starts {
        let v = |x: &[f64]| x.iter().map(|v| num(*v)).collect::<Vec<_>>().join(", ");
        let on = if st.subsample {
            format!(" on a subsample of {}", st.observations)
        } else {
            String::new()
        };
        let Some(end) = st.end.as_deref() else {
            let _ = writeln!(
                s,
                "    from ({}){on}: no law at the start (condition 3 fails at the reference, or every observation leaves its law's domain)",
                v(&st.start)
            );
            continue;
        };
        let _ = writeln!(
            s,
            "    from ({}){on} -> ({}) chi-square {} after {} iterations{}",
            v(&st.start),
            v(end),
            opt(st.chi_square),
            st.iterations,
            if st.outside > 0 {
                format!(", {} left their law's domain", st.outside)
            } else {
                String::new()
            }
        );
    }
    let mut worst: Vec<&crate::fit::report::Residuals> = r.residuals.iter().collect();
    let shown = if worst.len() > 10 {
        worst.sort_by(|a, b| b.chi_square.total_cmp(&a.chi_square));
        worst.truncate(10);
        format!("the 10 largest of {}", r.residuals.len())
    } else {
        "all".into()
    };
    let _ = writeln!(
        s,
        "[[Residuals]] (observed - predicted over sigma; {shown})"
    );
    let _ = writeln!(
        s,
        "    {:>6}  {:>10}  {}",
        "line",
        "chi-square",
        r.quantities.join("  ")
    );
    for x in worst {
        let v: Vec<String> = x.normalized.iter().map(|v| format!("{v:+.3}")).collect();
        let _ = writeln!(
            s,
            "    {:>6}  {:>10}  {}",
            x.line,
            num(x.chi_square),
            v.join("  ")
        );
    }
    if !r.outside.is_empty() {
        let _ = writeln!(s, "[[Outside the law's domain]] (left out of the sums)");
        for o in &r.outside {
            let _ = writeln!(s, "    line {}: {}", o.line, o.reason);
        }
    }
    s
}

fn render_comparison(c: &Comparison) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "candidates ranked by AIC (best first):");
    let _ = writeln!(
        s,
        "    {:<32} {:>4} {:>6} {:>12} {:>12} {:>10} {:>12} {:>10} {:>8}",
        "spec", "k", "n", "chi-square", "AIC", "dAIC", "BIC", "dBIC", "weight"
    );
    for x in &c.candidates {
        let _ = writeln!(
            s,
            "    {:<32} {:>4} {:>6} {:>12} {:>12} {:>10} {:>12} {:>10} {:>8.4}",
            format!("{} ({})", x.spec, x.problem),
            x.parameters,
            x.points,
            num(x.chi_square),
            num(x.aic),
            num(x.delta_aic),
            num(x.bic),
            num(x.delta_bic),
            x.aic_weight
        );
    }
    if !c.same_data {
        let _ = writeln!(
            s,
            "    note: the candidates did not use the same observations (some left a law's domain): AIC and BIC do not compare"
        );
    }
    for f in &c.fits {
        let _ = writeln!(s);
        s.push_str(&render(f));
    }
    s
}
