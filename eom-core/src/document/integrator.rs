//! The `integrator` section of a document and the settings it resolves to: which method, its
//! tolerances or step, and the step budget. Plain data: the integrators that read it are in
//! [`crate::solve::integrate`].

use crate::document::problems::Problems;
use serde::{Deserialize, Serialize};

/// The `integrator` section.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegratorOptions {
    /// `dop853`, `dopri5`, `vern6` or `rk4`; absent: `vern6` under a controller sampled at
    /// 40 Hz or faster, `dop853` otherwise ([`Method::default_for`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub method: Option<Method>,
    /// Relative tolerance of the adaptive methods.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rtol: Option<f64>,
    /// Absolute tolerance of the adaptive methods.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub atol: Option<f64>,
    /// Step of RK4 (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step: Option<f64>,
    /// Step budget: more steps than this is an error.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::document::parse::whole_opt"
    )]
    pub max_steps: Option<u64>,
}

/// Integration method.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Dormand–Prince 8(5,3), dense output of order 7 (the default, see [`Method::default_for`]).
    #[default]
    Dop853,
    /// Dormand–Prince 5(4), dense output of order 4.
    Dopri5,
    /// Verner's efficient 6(5) pair, dense output of order 5: eight evaluations a step where
    /// DOP853 takes twelve, the better choice when steps are capped short (a sampled controller).
    Vern6,
    /// Classical fourth-order Runge–Kutta at a fixed step.
    Rk4,
}

impl Method {
    /// The method's name in documents.
    pub fn name(self) -> &'static str {
        match self {
            Method::Dop853 => "dop853",
            Method::Dopri5 => "dopri5",
            Method::Vern6 => "vern6",
            Method::Rk4 => "rk4",
        }
    }

    /// The method of a run whose document names none: [`Method::Vern6`] under a controller
    /// sampled every [`SHORT_SAMPLE_PERIOD`] or less, [`Method::Dop853`] otherwise.
    ///
    /// No step crosses a sample instant, so a fast controller caps every step below what
    /// DOP853 would take at its tolerance (about 77 ms on the three-tank lander), and its
    /// twelve evaluations a step then buy accuracy below the tolerance. Verner's pair takes
    /// eight, and at the same tolerance is the more accurate of the two on the sampled runs
    /// measured (docs/scenarios.md, "Cost of the stops").
    pub fn default_for(sample_period: Option<f64>) -> Method {
        match sample_period {
            Some(period) if period <= SHORT_SAMPLE_PERIOD => Method::Vern6,
            _ => Method::Dop853,
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The longest sample period (s) for which [`Method::default_for`] picks Verner's pair: 40 Hz.
/// On the three-tank lander the two methods cost the same near 33 Hz; below that rate the
/// stops no longer bind DOP853's steps.
pub const SHORT_SAMPLE_PERIOD: f64 = 0.025;

/// Default tolerance of DOP853: meets the references to 1e-6 with margin.
pub(crate) const DEFAULT_TOLERANCE_DOP853: f64 = 1e-10;
/// Default tolerance of DP5(4): tighter, since it is only fifth order.
pub(crate) const DEFAULT_TOLERANCE_DOPRI5: f64 = 1e-11;
/// Default tolerance of Verner 6(5): its error estimate is the fifth-order solution's, so at
/// the same tolerance it lands closer to the truth than DOP853 does.
pub(crate) const DEFAULT_TOLERANCE_VERN6: f64 = 1e-10;
/// Default RK4 step (s).
pub(crate) const DEFAULT_RK4_STEP: f64 = 1e-3;
/// Default step budget.
pub(crate) const DEFAULT_MAX_STEPS: u64 = 5_000_000;

/// Resolved integration settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Method.
    pub method: Method,
    /// Relative tolerance (adaptive methods).
    pub rtol: f64,
    /// Absolute tolerance (adaptive methods).
    pub atol: f64,
    /// Fixed step (RK4) (s).
    pub step: f64,
    /// Step budget.
    pub max_steps: u64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings::for_method(Method::Dop853)
    }
}

impl Settings {
    /// The defaults of one method.
    pub fn for_method(method: Method) -> Settings {
        let tol = match method {
            Method::Dopri5 => DEFAULT_TOLERANCE_DOPRI5,
            Method::Vern6 => DEFAULT_TOLERANCE_VERN6,
            Method::Dop853 | Method::Rk4 => DEFAULT_TOLERANCE_DOP853,
        };
        Settings {
            method,
            rtol: tol,
            atol: tol,
            step: DEFAULT_RK4_STEP,
            max_steps: DEFAULT_MAX_STEPS,
        }
    }

    /// Resolves an `integrator` section, reporting bad fields under `prefix`; `default` is the
    /// method when the section names none ([`Method::default_for`]).
    pub fn from_options(
        options: Option<&IntegratorOptions>,
        default: Method,
        prefix: &str,
        p: &mut Problems,
    ) -> Settings {
        let Some(o) = options else {
            return Settings::for_method(default);
        };
        let mut s = Settings::for_method(o.method.unwrap_or(default));
        if let Some(rtol) = o.rtol {
            if rtol.is_finite() && (1e-14..=1e-1).contains(&rtol) {
                s.rtol = rtol;
            } else {
                p.push(format!("{prefix}/rtol"), "must be between 1e-14 and 0.1");
            }
        }
        if let Some(atol) = o.atol {
            if atol.is_finite() && (1e-16..=1.0).contains(&atol) {
                s.atol = atol;
            } else {
                p.push(format!("{prefix}/atol"), "must be between 1e-16 and 1");
            }
        }
        if let Some(step) = o.step {
            if step.is_finite() && (1e-6..=1.0).contains(&step) {
                s.step = step;
            } else {
                p.push(format!("{prefix}/step"), "must be between 1e-6 s and 1 s");
            }
        }
        if let Some(max) = o.max_steps {
            if max > 0 {
                s.max_steps = max;
            } else {
                p.push(format!("{prefix}/max_steps"), "must be at least 1");
            }
        }
        s
    }
}
