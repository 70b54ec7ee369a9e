//! Why a step leaves the domain of the return map (paper §2.1; implicit function theorem
//! condition 2). Every variant carries the numbers that show why, and every failure of the
//! model is one of these: the model never returns a NaN.
//!
//! Owns the error vocabulary of the model; it must not format for a particular front end
//! beyond `Display`.

use serde::Serialize;
use thiserror::Error;

use super::params::InvalidParameter;

/// The events of a step, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Event {
    Touchdown,
    Bottom,
    Liftoff,
    /// A switch of the decompression stiffness schedule (`actuation`).
    Switch,
    Apex,
}

impl std::fmt::Display for Event {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Event::Touchdown => "touchdown",
            Event::Bottom => "bottom",
            Event::Liftoff => "liftoff",
            Event::Switch => "schedule switch",
            Event::Apex => "apex",
        })
    }
}

/// How a step left the domain.
#[derive(Debug, Clone, PartialEq, Error, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Leave {
    #[error(
        "touchdown unreachable: the leg reaches down to l cos(theta) = {reach:.9} m but the apex is {apex_height:.9} m high, {:.3e} m too low (need apex height > l cos(theta) > 0)", .reach - .apex_height
    )]
    TouchdownUnreachable { apex_height: f64, reach: f64 },

    #[error(
        "the ground of this step at {ground:.6} m is higher than the leg can meet it: at the apex the body is {apex_height:.6} m high and the foot, l cos(theta) = {reach:.6} m below it, would already be {:.3e} m under the ground (touchdown needs apex height - l cos(theta) > ground height)", .ground + .reach - .apex_height
    )]
    GroundOutOfReach {
        /// The ground height of the step (m, from the reference's flat ground at 0).
        ground: f64,
        /// The apex height the step starts from (m, absolute).
        apex_height: f64,
        /// How far below the body the foot is at touchdown, `l cos(theta)` (m).
        reach: f64,
    },

    #[error(
        "the ground of this step at {ground:.6} m is at or above the apex ({apex_height:.6} m high): the body would start the step in the ground"
    )]
    ApexBelowGround { ground: f64, apex_height: f64 },

    #[error(
        "foot out of reach: a horizontal foot offset of {offset:.6} m needs a leg longer than {leg} m"
    )]
    FootOutOfReach { offset: f64, leg: f64 },

    #[error(
        "not compressing at touchdown: the body moves away from the foot (r·v = {radial:.6e} m²/s >= 0)"
    )]
    NotCompressing { radial: f64 },

    #[error("leg collapse: leg length fell to {length:.6e} m at {time:.6} s after touchdown")]
    LegCollapse { length: f64, time: f64 },

    #[error(
        "the body reaches the ground (z = {z:.6e} m) {length:.6} m from the foot, {time:.6} s after touchdown"
    )]
    BodyReachesGround { z: f64, length: f64, time: f64 },

    #[error(
        "no bottom: the leg was still compressing {after:.6} s after touchdown (the spring never stops the body)"
    )]
    NoBottom { after: f64 },

    #[error("no liftoff: {reason} ({after:.6} s after bottom)")]
    NoLiftoff { after: f64, reason: &'static str },

    #[error(
        "liftoff without upward velocity (zd = {vertical_speed:.6e} m/s): the step has no apex"
    )]
    NoApex { vertical_speed: f64 },

    #[error(
        "grazing {event}: the event function's rate {rate:.3e} is too small for a transversal crossing"
    )]
    Grazing { event: Event, rate: f64 },

    #[error(
        "inaccurate {event} phase: the integration error estimate {estimate:.3e} m stays above its budget {tolerance:.3e} m at the finest resolution (loosen the integrator tolerance, or this stance is too extreme to integrate reliably)"
    )]
    Inaccurate {
        event: Event,
        tolerance: f64,
        estimate: f64,
    },

    #[error(
        "the dynamics are not finite before {event}: the spring law gives no finite force near leg length {length:.6e} m ({time:.6} s into the phase)"
    )]
    NonFinite {
        event: Event,
        length: f64,
        time: f64,
    },

    #[error(
        "the derivatives of the map stop being finite at this step: the product of the step Jacobians overflows (this many steps amplify a perturbation beyond the range of floating point)"
    )]
    DerivativesNotFinite,

    #[error(
        "the schedule switch to {control} is never reached: {reason} ({after:.6} s into the phase before it)"
    )]
    SwitchUnreached {
        control: &'static str,
        after: f64,
        reason: &'static str,
    },

    #[error(
        "the schedule switch to {control} comes after liftoff: the leg reached its rest length {after:.6} s into the phase before it, {remaining:.6} s before the switch"
    )]
    SwitchAfterLiftoff {
        control: &'static str,
        after: f64,
        remaining: f64,
    },

    #[error(
        "the schedule switch to {control} comes before the one to {previous}: its event had already passed when the phase of {previous} began"
    )]
    SwitchOutOfOrder {
        control: &'static str,
        previous: &'static str,
    },

    #[error(
        "rest-length change dl = {dl:.6} m leaves no decompression: {reason} (leg length at bottom {bottom:.6} m, new rest length {rest:.6} m)"
    )]
    RestLength {
        dl: f64,
        bottom: f64,
        rest: f64,
        reason: &'static str,
    },

    #[error("{0}")]
    InvalidParameter(InvalidParameter),

    /// An exit of a declared hybrid model (`src/hybrid/`), in its own names (boxed: the
    /// names would make every `Leave` larger).
    #[error("{0}")]
    Declared(Box<DeclaredExit>),
}

/// How a step of a declared hybrid model left its domain, in the model's own names.
#[derive(Debug, Clone, PartialEq, Error, Serialize)]
#[serde(tag = "exit", rename_all = "snake_case")]
pub enum DeclaredExit {
    #[error(
        "margin `{margin}` reached {value:.6e} <= 0 in phase `{phase}`, {time:.6} s into the phase"
    )]
    Margin {
        margin: String,
        phase: String,
        value: f64,
        time: f64,
    },

    #[error(
        "no event of phase `{phase}` fired within {after:.6} s (the model's `longest_phase`): {reason}"
    )]
    NoEvent {
        phase: String,
        after: f64,
        reason: &'static str,
    },

    #[error(
        "events `{first}` and `{second}` fire together in phase `{phase}` ({time:.6} s into it): the order of the two is not decided"
    )]
    EventsCoincide {
        phase: String,
        first: String,
        second: String,
        time: f64,
    },

    #[error(
        "grazing `{event}`: its guard's rate {rate:.3e} is too small for a transversal crossing"
    )]
    Grazing { event: String, rate: f64 },

    #[error(
        "the dynamics of phase `{phase}` are not finite {time:.6} s into the phase (state {state})"
    )]
    NonFinite {
        phase: String,
        time: f64,
        state: String,
    },

    #[error(
        "inaccurate phase `{phase}`: the step size fell to {step:.3e} s {time:.6} s into the phase while the error estimate stayed above the tolerance {tolerance:.3e}"
    )]
    Inaccurate {
        phase: String,
        step: f64,
        time: f64,
        tolerance: f64,
    },

    #[error(
        "the step was given {coords} section coordinates and {controls} controls, but the model has {want_coords} and {want_controls}"
    )]
    Dimensions {
        coords: usize,
        controls: usize,
        want_coords: usize,
        want_controls: usize,
    },

    #[error(
        "more than {limit} events in one step without reaching the section (the phases cycle: a reset that never leads to the section)"
    )]
    TooManyEvents { limit: usize },
}

impl DeclaredExit {
    /// The failure class, as [`Leave::code`].
    pub fn code(&self) -> &'static str {
        match self {
            DeclaredExit::Margin { .. } => "margin",
            DeclaredExit::NoEvent { .. } => "no_event",
            DeclaredExit::EventsCoincide { .. } => "event_coincidence",
            DeclaredExit::Grazing { .. } => "grazing",
            DeclaredExit::NonFinite { .. } => "non_finite",
            DeclaredExit::Inaccurate { .. } => "inaccurate",
            DeclaredExit::TooManyEvents { .. } => "too_many_events",
            DeclaredExit::Dimensions { .. } => "dimensions",
        }
    }
}

impl From<DeclaredExit> for Leave {
    fn from(e: DeclaredExit) -> Self {
        Leave::Declared(Box::new(e))
    }
}

impl Leave {
    /// A stable machine-readable name of the failure class.
    pub fn code(&self) -> &'static str {
        match self {
            Leave::TouchdownUnreachable { .. } => "touchdown_unreachable",
            Leave::GroundOutOfReach { .. } => "ground_out_of_reach",
            Leave::ApexBelowGround { .. } => "apex_below_ground",
            Leave::FootOutOfReach { .. } => "foot_out_of_reach",
            Leave::NotCompressing { .. } => "not_compressing",
            Leave::LegCollapse { .. } => "leg_collapse",
            Leave::BodyReachesGround { .. } => "body_reaches_ground",
            Leave::NoBottom { .. } => "no_bottom",
            Leave::NoLiftoff { .. } => "no_liftoff",
            Leave::NoApex { .. } => "no_apex",
            Leave::Grazing { .. } => "grazing",
            Leave::Inaccurate { .. } => "inaccurate",
            Leave::NonFinite { .. } | Leave::DerivativesNotFinite => "non_finite",
            Leave::SwitchUnreached { .. } => "switch_unreached",
            Leave::SwitchAfterLiftoff { .. } => "switch_after_liftoff",
            Leave::SwitchOutOfOrder { .. } => "switch_out_of_order",
            Leave::RestLength { .. } => "rest_length",
            Leave::InvalidParameter(_) => "invalid_parameter",
            Leave::Declared(e) => e.code(),
        }
    }
}

impl From<InvalidParameter> for Leave {
    fn from(e: InvalidParameter) -> Self {
        Leave::InvalidParameter(e)
    }
}

/// A step of a multi-step map left the domain: which step (0-based) and how.
#[derive(Debug, Clone, PartialEq, Error, Serialize)]
#[error("step {step}: {leave}")]
pub struct DomainError {
    pub step: usize,
    pub leave: Leave,
}
