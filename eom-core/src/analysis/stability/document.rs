//! The stability document (docs/stability.md): a scenario with a gimbal law, the time to freeze
//! it at, the loop to break, the frequency grid, and optionally time slices through the burn.

use crate::document::parse::parse_document;
use crate::document::problems::{InvalidDocument, Problems};
use crate::document::scenario::Scenario;
use crate::model::system::System;
use crate::model::validate::NotBuilt;
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;

/// Most frequencies in one request.
pub const MAX_FREQUENCIES: usize = 20_000;

/// Most time slices in one request.
pub const MAX_SLICES: usize = 200;

/// The lowest and highest frequency a grid may reach (rad/s).
pub const FREQUENCY_RANGE: [f64; 2] = [1e-6, 1e6];

/// The stability document.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StabilityDocument {
    /// The scenario (docs/model.md), with `control.gimbal` (docs/campaigns.md).
    pub scenario: Scenario,
    /// The time to freeze the scenario at (s, default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<f64>,
    /// The gimbal command the loop is broken at (default `pitch`).
    #[serde(default, rename = "loop", skip_serializing_if = "Option::is_none")]
    pub channel: Option<Channel>,
    /// The frequency grid (default 0.01 to 100 rad/s, 600 points, log-spaced).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frequencies: Option<FrequencyGrid>,
    /// Time slices through the burn: the margins and slosh peaks at `points` times from 0 to
    /// the scenario's end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub times: Option<Slices>,
}

/// The gimbal command a loop is broken at.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Channel {
    /// `δ_p`, closing on `θ_y`.
    #[default]
    Pitch,
    /// `δ_y`, closing on `θ_z`.
    Yaw,
}

impl Channel {
    /// The other channel, closed while this one is broken.
    pub fn other(self) -> Channel {
        match self {
            Channel::Pitch => Channel::Yaw,
            Channel::Yaw => Channel::Pitch,
        }
    }

    /// The body axis its attitude error and rate are about (1: `y`, 2: `z`).
    pub fn axis(self) -> usize {
        match self {
            Channel::Pitch => 1,
            Channel::Yaw => 2,
        }
    }

    /// Its gimbal command's index among the inputs.
    pub fn input(self) -> usize {
        match self {
            Channel::Pitch => 0,
            Channel::Yaw => 1,
        }
    }

    /// The name in documents.
    pub fn name(self) -> &'static str {
        match self {
            Channel::Pitch => "pitch",
            Channel::Yaw => "yaw",
        }
    }
}

/// A log-spaced frequency grid (rad/s).
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrequencyGrid {
    /// Lowest frequency (rad/s, > 0).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub from: f64,
    /// Highest frequency (rad/s, above `from`).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub to: f64,
    /// Number of frequencies (≥ 2).
    #[serde(deserialize_with = "crate::document::parse::whole")]
    #[cfg_attr(feature = "openapi", schema(minimum = 2))]
    pub points: usize,
}

impl Default for FrequencyGrid {
    fn default() -> Self {
        FrequencyGrid {
            from: 0.01,
            to: 100.0,
            points: 600,
        }
    }
}

impl FrequencyGrid {
    /// The frequencies, log-spaced from `from` to `to`.
    pub fn frequencies(&self) -> Vec<f64> {
        let (a, b) = (self.from.ln(), self.to.ln());
        let n = self.points;
        (0..n)
            .map(|i| {
                if i + 1 == n {
                    self.to
                } else {
                    (a + (b - a) * i as f64 / (n - 1) as f64).exp()
                }
            })
            .collect()
    }
}

/// Time slices through the burn.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Slices {
    /// Number of times, evenly spaced from 0 to the scenario's end (≥ 2).
    #[serde(deserialize_with = "crate::document::parse::whole")]
    #[cfg_attr(feature = "openapi", schema(minimum = 2))]
    pub points: usize,
}

/// A count of points at `pointer`: from 2 to `most`.
fn points(p: &mut Problems, pointer: &str, n: usize, most: usize) {
    if n < 2 {
        p.push(pointer, format!("must be at least 2, found {n}"));
    } else if n > most {
        p.push(pointer, format!("must be at most {most}, found {n}"));
    }
}

/// A time to freeze a scenario at, at `pointer`: finite, from 0 to the scenario's end.
pub(crate) fn check_time(p: &mut Problems, pointer: &str, t: f64, duration: f64) {
    if !(t.is_finite() && t >= 0.0) {
        p.push(pointer, format!("must be a finite number ≥ 0, found {t}"));
    } else if duration.is_finite() && t > duration {
        p.push(
            pointer,
            format!("is after the scenario's end ({duration} s)"),
        );
    }
}

/// A frequency grid at `at`: its ends in [`FREQUENCY_RANGE`] and in order, its points counted.
pub(crate) fn check_grid(p: &mut Problems, at: &str, g: &FrequencyGrid) {
    let [lo, hi] = FREQUENCY_RANGE;
    for (field, v) in [("from", g.from), ("to", g.to)] {
        if !(v.is_finite() && (lo..=hi).contains(&v)) {
            p.push(
                format!("{at}/{field}"),
                format!("must be from {lo:e} to {hi:e} rad/s, found {v}"),
            );
        }
    }
    if g.from.is_finite() && g.to.is_finite() && g.to <= g.from {
        p.push(
            format!("{at}/to"),
            format!("must be above {at}/from ({}): the range is empty", g.from),
        );
    }
    points(p, &format!("{at}/points"), g.points, MAX_FREQUENCIES);
}

/// What a valid document asks for.
#[derive(Clone, Debug)]
pub struct Request {
    /// The scenario's system.
    pub system: System,
    /// The time (s).
    pub time: f64,
    /// The loop.
    pub channel: Channel,
    /// The frequencies (rad/s).
    pub frequencies: Vec<f64>,
    /// The slice times (s), if asked.
    pub slices: Option<Vec<f64>>,
}

impl crate::document::parse::Checked for StabilityDocument {
    fn problems(&self) -> Vec<crate::document::problems::FieldError> {
        let mut p = Problems::default();
        self.check_fields(&mut p);
        p.0
    }
}

impl StabilityDocument {
    /// Parses a stability document, every problem of its fields named.
    pub fn from_json(json: &str) -> Result<Self, InvalidDocument> {
        parse_document(json)
    }

    /// The checks of the document's own fields (the scenario's are its validation's).
    fn check_fields(&self, p: &mut Problems) {
        if let Some(t) = self.time {
            check_time(p, "/time", t, self.scenario.duration);
        }
        if let Some(g) = self.frequencies {
            check_grid(p, "/frequencies", &g);
        }
        if let Some(s) = self.times {
            points(p, "/times/points", s.points, MAX_SLICES);
        }
        let gimbal = self
            .scenario
            .control
            .as_ref()
            .and_then(|c| c.gimbal.as_ref());
        if gimbal.is_none() {
            p.push(
                "/scenario/control/gimbal",
                "is required: the loop is the gimbal's (docs/campaigns.md)",
            );
        }
    }

    /// Validates the document (the scenario's tanks built, stopping when `cancel` is raised).
    pub fn validate_until(&self, cancel: Option<&AtomicBool>) -> Result<Request, NotBuilt> {
        let mut p = Problems::default();
        self.check_fields(&mut p);
        let system = match self.scenario.validate_until("/scenario", cancel) {
            Ok(s) => Some(s),
            Err(NotBuilt::Invalid(e)) => {
                p.0.extend(e.errors);
                None
            }
            Err(NotBuilt::Cancelled) => return Err(NotBuilt::Cancelled),
        };
        if let Some(s) = &system
            && s.control
                .as_ref()
                .and_then(|c| c.gimbal)
                .is_some_and(|g| g.kp == 0.0 && g.kd == 0.0)
        {
            p.push(
                "/scenario/control/gimbal",
                "has kp = kd = 0: there is no loop to break",
            );
        }
        p.into_result()?;
        let system = system.expect("valid");
        let duration = system.duration;
        Ok(Request {
            system,
            time: self.time.unwrap_or(0.0),
            channel: self.channel.unwrap_or_default(),
            frequencies: self.frequencies.unwrap_or_default().frequencies(),
            slices: self.times.map(|s| {
                (0..s.points)
                    .map(|i| duration * i as f64 / (s.points - 1) as f64)
                    .collect()
            }),
        })
    }

    /// [`StabilityDocument::validate_until`] without a flag.
    pub fn validate(&self) -> Result<Request, InvalidDocument> {
        NotBuilt::without_flag(self.validate_until(None))
    }
}
