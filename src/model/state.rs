//! Apex states and per-step controls (paper §2.1): `x = (x, xd, y, yd, z)` with `zd = 0`,
//! `u = (theta, phi, kc, kd)`.
//!
//! Owns the component order, which every Jacobian and every JSON document follows, the names
//! of the controls ([`Control`], the chart's four and an actuation's extras) and the control
//! charts ([`Chart`], the one chart type: the checker reads `chart = …` into it). Generic over
//! the scalar; it must not know how a step is integrated.

use num_dual::DualNum;
use serde::{Deserialize, Serialize, Serializer};

/// An apex state: position and horizontal velocity of the body at `zd = 0`, and its height.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Apex<D> {
    pub x: D,
    pub xd: D,
    pub y: D,
    pub yd: D,
    pub z: D,
}

/// The controls of one step: touchdown elevation `theta` (from the downward vertical) and
/// azimuth `phi` (from +x) (rad), compression and decompression modulation `kc`, `kd`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Controls<D> {
    pub theta: D,
    pub phi: D,
    pub kc: D,
    pub kd: D,
}

impl<D: Copy> Apex<D> {
    /// Component names in Jacobian order.
    pub const NAMES: [&'static str; 5] = ["x", "xd", "y", "yd", "z"];

    pub fn from_array(a: [D; 5]) -> Self {
        Apex {
            x: a[0],
            xd: a[1],
            y: a[2],
            yd: a[3],
            z: a[4],
        }
    }

    pub fn to_array(&self) -> [D; 5] {
        [self.x, self.xd, self.y, self.yd, self.z]
    }

    pub fn map<E>(&self, f: impl Fn(D) -> E) -> Apex<E> {
        Apex {
            x: f(self.x),
            xd: f(self.xd),
            y: f(self.y),
            yd: f(self.yd),
            z: f(self.z),
        }
    }
}

impl<D: Copy> Controls<D> {
    /// Component names in Jacobian order.
    pub const NAMES: [&'static str; 4] = ["theta", "phi", "kc", "kd"];

    pub fn from_array(a: [D; 4]) -> Self {
        Controls {
            theta: a[0],
            phi: a[1],
            kc: a[2],
            kd: a[3],
        }
    }

    pub fn to_array(&self) -> [D; 4] {
        [self.theta, self.phi, self.kc, self.kd]
    }

    pub fn map<E>(&self, f: impl Fn(D) -> E) -> Controls<E> {
        Controls {
            theta: f(self.theta),
            phi: f(self.phi),
            kc: f(self.kc),
            kd: f(self.kd),
        }
    }
}

impl<D: DualNum<Primitive = f64> + Copy> Apex<D> {
    /// The real part (values without derivatives).
    pub fn re(&self) -> Apex<f64> {
        self.map(|v| v.re())
    }
}

impl<D: DualNum<Primitive = f64> + Copy> Controls<D> {
    /// The real part (values without derivatives).
    pub fn re(&self) -> Controls<f64> {
        self.map(|v| v.re())
    }
}

impl Apex<f64> {
    /// Mechanical energy per unit mass at apex, `g z + (xd² + yd²) / 2`.
    pub fn specific_energy(&self, gravity: f64) -> f64 {
        gravity * self.z + 0.5 * (self.xd * self.xd + self.yd * self.yd)
    }

    /// Euclidean distance in the five apex components (m and m/s mixed, as in Fig. 7).
    pub fn distance(&self, other: &Apex<f64>) -> f64 {
        self.to_array()
            .iter()
            .zip(other.to_array())
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt()
    }
}

/// A control variable of one step. The angle chart uses `theta, phi, kc, kd`; the foot chart
/// uses `fx, fy, kc, kd` with `fx = l sin(theta) cos(phi)`, `fy = l sin(theta) sin(phi)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Control {
    Theta,
    Phi,
    Fx,
    Fy,
    Kc,
    Kd,
    /// The stiffness of the decompression phase after schedule switch `n` (0-based): `k2`,
    /// `k3`, … (`actuation { … }`, paper Appendix B).
    Switch(u8),
    /// The change of the leg's rest length at bottom, `dl` (`actuation { … }`).
    RestLength,
}

impl Control {
    pub const ALL: [Control; 11] = [
        Control::Theta,
        Control::Phi,
        Control::Fx,
        Control::Fy,
        Control::Kc,
        Control::Kd,
        Control::Switch(0),
        Control::Switch(1),
        Control::Switch(2),
        Control::Switch(3),
        Control::RestLength,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Control::Theta => "theta",
            Control::Phi => "phi",
            Control::Fx => "fx",
            Control::Fy => "fy",
            Control::Kc => "kc",
            Control::Kd => "kd",
            Control::Switch(n) => super::actuation::SWITCH_NAMES
                .get(usize::from(n))
                .copied()
                .unwrap_or("k?"),
            Control::RestLength => super::actuation::REST_LENGTH_NAME,
        }
    }

    /// Whether the control exists only with an `actuation { … }` that declares it.
    #[inline]
    pub fn is_actuation(self) -> bool {
        matches!(self, Control::Switch(_) | Control::RestLength)
    }
}

/// A control serializes as the name a spec writes (`"kd"`, `"k2"`, `"dl"`).
impl Serialize for Control {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

/// How the four numbers of a step's controls are read. The stiffnesses are always the last
/// two; the touchdown leg is given either by the paper's angles or by the foot's offset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Chart {
    /// `(theta, phi, kc, kd)`: elevation from the downward vertical and azimuth from +x.
    /// Singular at `theta = 0`, where `phi` has no effect.
    #[default]
    Angles,
    /// `(fx, fy, kc, kd)`: the foot's horizontal offset from the body at touchdown,
    /// `fx = l sin(theta) cos(phi)`, `fy = l sin(theta) sin(phi)`. Regular at `theta = 0`.
    Foot,
}

impl std::fmt::Display for Chart {
    /// The keyword a spec writes (`chart = foot`).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Chart::Angles => "angles",
            Chart::Foot => "foot",
        })
    }
}

/// The touchdown leg: the foot's horizontal offset from the body and the body's height
/// above the ground at touchdown (`l cos(theta)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leg<D> {
    pub fx: D,
    pub fy: D,
    pub reach: D,
}

impl Chart {
    /// Every chart with the keyword a spec writes for it.
    pub const ALL: [(Chart, &'static str); 2] = [(Chart::Angles, "angles"), (Chart::Foot, "foot")];

    /// The chart's four controls, in unknown order.
    pub fn controls(self) -> [Control; 4] {
        match self {
            Chart::Angles => [Control::Theta, Control::Phi, Control::Kc, Control::Kd],
            Chart::Foot => [Control::Fx, Control::Fy, Control::Kc, Control::Kd],
        }
    }

    /// The names of the four controls in this chart.
    pub fn names(self) -> [&'static str; 4] {
        match self {
            Chart::Angles => ["theta", "phi", "kc", "kd"],
            Chart::Foot => ["fx", "fy", "kc", "kd"],
        }
    }

    /// The touchdown leg of controls `c` for leg length `l`.
    pub fn leg<D: DualNum<Primitive = f64> + Copy>(
        self,
        c: &[D],
        l: f64,
    ) -> Result<Leg<D>, super::Leave> {
        match self {
            Chart::Angles => {
                let (st, ct) = c[0].sin_cos();
                let (sp, cp) = c[1].sin_cos();
                Ok(Leg {
                    fx: st * cp * l,
                    fy: st * sp * l,
                    reach: ct * l,
                })
            }
            Chart::Foot => {
                let rho2 = c[0] * c[0] + c[1] * c[1];
                let left = -rho2 + l * l;
                if !(left.re() > 0.0) {
                    return Err(super::Leave::FootOutOfReach {
                        offset: rho2.re().sqrt(),
                        leg: l,
                    });
                }
                Ok(Leg {
                    fx: c[0],
                    fy: c[1],
                    reach: left.sqrt(),
                })
            }
        }
    }

    /// Convert values in this chart (the first four of `c`) to the paper's angles
    /// `(theta, phi, kc, kd)`, in their
    /// normal form: `(theta, phi)` and `(-theta, phi + pi)` (or either plus whole turns) are
    /// the same leg, which is reported with `theta` in `[0, pi]` and `phi` in `(-pi, pi]`
    /// (continuation may wind the angle chart's unknowns anywhere). At `fx = fy = 0` the
    /// azimuth is undefined and reported as 0.
    pub fn to_angles(self, c: &[f64], l: f64) -> [f64; 4] {
        match self {
            Chart::Angles => {
                let mut theta = wrap_angle(c[0]);
                let mut phi = c[1];
                if theta < 0.0 {
                    theta = -theta;
                    phi += std::f64::consts::PI;
                }
                [theta, wrap_angle(phi), c[2], c[3]]
            }
            Chart::Foot => {
                let rho = c[0].hypot(c[1]);
                let theta = (rho / l).min(1.0).asin();
                let phi = if rho > 0.0 { c[1].atan2(c[0]) } else { 0.0 };
                [theta, phi, c[2], c[3]]
            }
        }
    }

    /// Convert the paper's angles to this chart.
    pub fn from_angles(self, u: &Controls<f64>, l: f64) -> [f64; 4] {
        match self {
            Chart::Angles => u.to_array(),
            Chart::Foot => [
                l * u.theta.sin() * u.phi.cos(),
                l * u.theta.sin() * u.phi.sin(),
                u.kc,
                u.kd,
            ],
        }
    }
}

/// An angle in `(-pi, pi]`.
pub fn wrap_angle(v: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let w = v - TAU * (v / TAU).round();
    if w <= -PI { w + TAU } else { w }
}
