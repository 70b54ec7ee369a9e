//! Values as the front ends hand them: the CLI's text (`y=5cm,xd=-0.03`) and Python's
//! mappings (`{"y": "5cm", "xd": -0.03}`), read into the library's types with the units the
//! spec language takes (`check::units`) and the limits of [`super::limits`], so both front
//! ends accept and refuse the same values with the same words.
//!
//! Owns the reading of apex deltas (perturbations, disturbances, noise) and of the ground
//! heights a perturbation may give (`ground[j]`, docs/terrain.md) only; what a value means is
//! the stage's.

use crate::deadbeat::law::{APEX_DIMS, Perturbation};
use crate::model::Apex;
use crate::report::Failure;
use crate::sim::Disturbance;
use crate::sim::robust::Noise;

use super::limits;

/// One value: a number in SI units, or text with its unit (`"5cm"`, `"-0.03 m/s"`; bare
/// numbers in text are SI too).
#[derive(Debug, Clone, PartialEq)]
pub enum Quantity {
    Number(f64),
    Text(String),
}

impl From<f64> for Quantity {
    fn from(v: f64) -> Quantity {
        Quantity::Number(v)
    }
}

impl From<&str> for Quantity {
    fn from(v: &str) -> Quantity {
        Quantity::Text(v.to_string())
    }
}

/// The index of apex component `name` (`x, xd, y, yd, z`).
fn component(flag: &str, name: &str) -> Result<usize, Failure> {
    Apex::<f64>::NAMES
        .iter()
        .position(|n| *n == name.trim())
        .ok_or_else(|| {
            let also = if ground_step(name).is_some() {
                " (a ground height `ground[j]` is a perturbation of `solve` and a slice axis of `domain`; a run's ground is `simulate --terrain`)"
            } else {
                ""
            };
            Failure::argument(format!(
                "{flag}: `{}` is not an apex component (x, xd, y, yd, z){also}",
                name.trim()
            ))
        })
}

/// The most steps whose ground heights a perturbation may name (the longest horizon).
const MAX_GROUND_STEPS: usize = crate::model::map::MAX_HORIZON;

/// The step `j` of a ground height's name `ground[j]`, if it is one.
pub fn ground_step(name: &str) -> Option<Result<usize, String>> {
    let inner = name.trim().strip_prefix("ground[")?;
    Some(match inner.strip_suffix(']').map(str::trim) {
        Some(j) => match j.parse::<usize>() {
            Ok(j) if j < MAX_GROUND_STEPS => Ok(j),
            _ => Err(format!(
                "`{}`: the step of a ground height is a number from 0 to {}",
                name.trim(),
                MAX_GROUND_STEPS - 1
            )),
        },
        None => Err(format!(
            "`{}` is not `ground[j]` (the ground height of step j, from 0)",
            name.trim()
        )),
    })
}

/// A ground height in m from `q` (a number, or text with a length unit).
pub(super) fn ground_value(flag: &str, name: &str, q: &Quantity) -> Result<f64, Failure> {
    let v = match q {
        Quantity::Number(v) => *v,
        Quantity::Text(t) => {
            crate::check::units::si_value(t.trim(), crate::check::units::Dim::LENGTH)
                .map_err(|e| Failure::argument(format!("{flag}: {}: {e}", name.trim())))?
        }
    };
    limits::deltas(flag, &[name.trim()], &[v])?;
    Ok(v)
}

/// Apex deltas and ground heights by name (`x, xd, y, yd, z` and `ground[j]`), each a
/// number (SI) or text with its unit: the perturbation and the heights of steps `0..` up to
/// the last one named (a step not named is on the ground of the step before it, the first
/// ones before any height on the reference's flat ground at 0; none when no height is
/// named). A name given twice is refused.
pub fn perturbation_on_ground(
    flag: &str,
    named: &[(String, Quantity)],
) -> Result<(Perturbation, Vec<f64>), Failure> {
    let (apex, ground) = split_ground(flag, named)?;
    Ok((perturbation(flag, &apex)?, ground))
}

/// Values by name without the ground heights, and the heights.
pub type Split = (Vec<(String, Quantity)>, Vec<f64>);

/// The ground heights `ground[j]` among `named` (each a length, a step named once), as the
/// heights of steps `0..` up to the last one named (`model::map::held`), and the other
/// names as given.
pub fn split_ground(flag: &str, named: &[(String, Quantity)]) -> Result<Split, Failure> {
    let mut rest = Vec::new();
    let mut ground: Vec<Option<f64>> = Vec::new();
    for (name, q) in named {
        match ground_step(name) {
            Some(j) => {
                let j = j.map_err(|m| Failure::argument(format!("{flag}: {m}")))?;
                if ground.len() <= j {
                    ground.resize(j + 1, None);
                }
                if ground[j].is_some() {
                    return Err(Failure::argument(format!(
                        "{flag}: `ground[{j}]` is given twice: give each component once"
                    )));
                }
                ground[j] = Some(ground_value(flag, name, q)?);
            }
            None => rest.push((name.clone(), q.clone())),
        }
    }
    Ok((rest, crate::model::map::held(ground)))
}

/// The usage failure of a ground height `ground[j]` beyond a horizon of `horizon` steps of
/// problem `problem`.
pub fn beyond_horizon(flag: &str, j: usize, problem: &str, horizon: usize) -> Failure {
    Failure::argument(format!(
        "{flag}: ground[{j}]: the problem `{problem}` has a horizon of {horizon} step{}, ground[0] to ground[{}]",
        if horizon == 1 { "" } else { "s" },
        horizon.saturating_sub(1)
    ))
}

/// [`perturbation_on_ground`] from the CLI's `name=delta,…` text (`ground[0]=-10cm,z=1cm`).
pub fn perturbation_on_ground_text(
    flag: &str,
    text: &str,
) -> Result<(Perturbation, Vec<f64>), Failure> {
    let mut named = Vec::new();
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let Some((name, value)) = part.split_once('=') else {
            return Err(Failure::argument(format!(
                "{flag}: `{part}` is not `name=delta` (names: x, xd, y, yd, z, ground[j])"
            )));
        };
        named.push((
            name.trim().to_string(),
            Quantity::Text(value.trim().to_string()),
        ));
    }
    perturbation_on_ground(flag, &named)
}

/// The SI value of component `i` given as `q`.
fn si(flag: &str, i: usize, q: &Quantity) -> Result<f64, Failure> {
    let name = Apex::<f64>::NAMES[i];
    match q {
        Quantity::Number(v) => Ok(*v),
        Quantity::Text(t) => crate::check::units::si_value(t.trim(), APEX_DIMS[i])
            .map_err(|e| Failure::argument(format!("{flag}: {name}: {e}"))),
    }
}

/// The SI value of apex component `name` given as `q` (a slice bound, a delta), with the
/// component's index.
pub fn component_value(flag: &str, name: &str, q: &Quantity) -> Result<(usize, f64), Failure> {
    let i = component(flag, name)?;
    Ok((i, si(flag, i, q)?))
}

/// Deltas of the reference apex from the CLI's `name=delta,…` text, within the limits.
pub fn perturbation_text(flag: &str, text: &str) -> Result<Perturbation, Failure> {
    let p = Perturbation::parse(text).map_err(|m| Failure::argument(format!("{flag}: {m}")))?;
    limits::deltas(flag, &Apex::<f64>::NAMES, &p.0)?;
    Ok(p)
}

/// Deltas of the reference apex by component name, each a number (SI) or text with its unit;
/// a component named twice is refused, as in the CLI's text.
pub fn perturbation(flag: &str, named: &[(String, Quantity)]) -> Result<Perturbation, Failure> {
    let mut d = [0.0; 5];
    let mut seen = [false; 5];
    for (name, q) in named {
        let i = component(flag, name)?;
        if seen[i] {
            return Err(Failure::argument(format!(
                "{flag}: `{}` is given twice: give each component once",
                Apex::<f64>::NAMES[i]
            )));
        }
        seen[i] = true;
        d[i] = si(flag, i, q)?;
    }
    limits::deltas(flag, &Apex::<f64>::NAMES, &d)?;
    Ok(Perturbation(d))
}

/// A disturbance from the CLI's `STEP:name=delta,…`, within the limits.
pub fn disturbance_text(flag: &str, text: &str) -> Result<Disturbance, Failure> {
    let d = Disturbance::parse(text).map_err(|m| Failure::argument(format!("{flag}: {m}")))?;
    limits::deltas(flag, &Apex::<f64>::NAMES, &d.delta.0)?;
    Ok(d)
}

/// The standard deviations of a robustness study from the CLI's `SIGMA` or
/// `name=sigma,…`, within the limits.
pub fn noise_text(flag: &str, text: &str) -> Result<Noise, Failure> {
    let n = Noise::parse(text).map_err(|m| Failure::argument(format!("{flag}: {m}")))?;
    limits::deltas(flag, &Apex::<f64>::NAMES, &n.0)?;
    Ok(n)
}

/// The same from one sigma for every component or sigmas by name (numbers or text with
/// units); every sigma finite and at least 0.
pub fn noise(flag: &str, named: &[(String, Quantity)]) -> Result<Noise, Failure> {
    let sigma = perturbation(flag, named)?.0;
    if let Some((k, s)) = sigma.iter().enumerate().find(|(_, s)| **s < 0.0) {
        return Err(Failure::argument(format!(
            "{flag}: {} = {s}: a standard deviation must be at least 0",
            Apex::<f64>::NAMES[k]
        )));
    }
    Ok(Noise(sigma))
}

/// The same sigma for every component.
pub fn noise_all(flag: &str, sigma: f64) -> Result<Noise, Failure> {
    if !(sigma.is_finite() && sigma >= 0.0) {
        return Err(Failure::argument(format!(
            "{flag}: {sigma}: a standard deviation must be finite and at least 0"
        )));
    }
    limits::deltas(flag, &["every component"], &[sigma])?;
    Ok(Noise([sigma; 5]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn named(v: &[(&str, Quantity)]) -> Vec<(String, Quantity)> {
        v.iter().map(|(n, q)| (n.to_string(), q.clone())).collect()
    }

    #[test]
    fn text_and_mappings_read_the_same_deltas() {
        let t = perturbation_text("--perturb", "y=5cm,xd=-0.03").unwrap();
        let m = perturbation(
            "perturb",
            &named(&[("y", "5cm".into()), ("xd", (-0.03).into())]),
        )
        .unwrap();
        assert_eq!(t, m);
        assert_eq!(m.0[2], 0.05);
        let cms = perturbation("perturb", &named(&[("xd", "-5 cm/s".into())])).unwrap();
        assert!((cms.0[1] + 0.05).abs() < 1e-17, "{:?}", cms.0);
    }

    #[test]
    fn ground_heights_are_read_with_the_apex_deltas() {
        let (p, g) = perturbation_on_ground_text("--perturb", "ground[1]=-10cm, z=1cm").unwrap();
        assert_eq!(p.0[4], 0.01);
        assert_eq!(g, vec![0.0, -0.1]);
        let (_, kept) =
            perturbation_on_ground_text("--perturb", "ground[2]=0,ground[0]=-0.1").unwrap();
        assert_eq!(kept, vec![-0.1, -0.1, 0.0]);
        let (q, h) = perturbation_on_ground(
            "perturb",
            &named(&[("ground[1]", (-0.1).into()), ("z", "1cm".into())]),
        )
        .unwrap();
        assert_eq!((p, g), (q, h));
        let f = perturbation_on_ground_text("--perturb", "ground[0]=1,ground[0]=2").unwrap_err();
        assert!(f.message.contains("twice"), "{}", f.message);
        let f = perturbation_on_ground_text("--perturb", "ground[x]=1").unwrap_err();
        assert!(
            f.message.contains("step of a ground height"),
            "{}",
            f.message
        );
        let f = perturbation_on_ground_text("--perturb", "ground[0]=1 m/s").unwrap_err();
        assert_eq!(f.status, 2);
        let f = perturbation_text("--perturb", "ground[0]=1").unwrap_err();
        assert!(f.message.contains("simulate --terrain"), "{}", f.message);
    }

    #[test]
    fn bad_values_are_refused_in_words() {
        let f = perturbation("perturb", &named(&[("y", f64::NAN.into())])).unwrap_err();
        assert!(f.message.contains("not a finite number"), "{}", f.message);
        let f = perturbation("perturb", &named(&[("q", 1.0.into())])).unwrap_err();
        assert!(f.message.contains("not an apex component"), "{}", f.message);
        let f = perturbation("perturb", &named(&[("y", "5 kg".into())])).unwrap_err();
        assert_eq!(f.status, 2);
        let f =
            perturbation("perturb", &named(&[("y", 1.0.into()), ("y", 2.0.into())])).unwrap_err();
        assert!(f.message.contains("twice"), "{}", f.message);
        let f = noise("noise", &named(&[("y", (-0.1).into())])).unwrap_err();
        assert!(f.message.contains("at least 0"), "{}", f.message);
        assert!(noise_all("noise", f64::INFINITY).is_err());
    }
}
