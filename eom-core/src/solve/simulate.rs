//! Running a scenario: integrate the coupled system and sample the result document.

use crate::document::integrator::Method;
use crate::document::problems::InvalidDocument;
use crate::document::scenario::{Formulation, Scenario};
use crate::eom::slosh::Analogy;
use crate::eom::slosh::{self, TermSource};
use crate::model::control::sampled::RcsTotals;
use crate::model::dynamics::{Dynamics, Plant, initial_state, invariants, lateral};
use crate::model::integrated::Integrated;
use crate::model::system::System;
use crate::solve::integrate::{Budget, Sampling, SolveError, Stats, solve};
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;

/// The result document of docs/model.md, with the extra outputs this project adds.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimulationResult {
    /// The scenario's name, if it had one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Sample times `k · output_interval`, rounded to 12 decimals (s).
    pub t: Vec<f64>,
    /// Position of O, N (m).
    pub position: Vec<[f64; 3]>,
    /// Velocity of O, N (m/s).
    pub velocity: Vec<[f64; 3]>,
    /// Attitude `[w, x, y, z]`, body → inertial, unit and continuous in time.
    pub attitude: Vec<[f64; 4]>,
    /// Angular velocity, B (rad/s).
    pub rates: Vec<[f64; 3]>,
    /// One track per slosh mode, in scenario order.
    pub slosh: Vec<SloshTrack>,
    /// Kinetic energy about the system CG plus spring energy (J).
    #[serde(default)]
    pub energy: Vec<f64>,
    /// Angular momentum about the system CG, N (N·m·s).
    #[serde(default)]
    pub angular_momentum: Vec<[f64; 3]>,
    /// Linear momentum, N (N·s).
    #[serde(default)]
    pub linear_momentum: Vec<[f64; 3]>,
    /// Power of the slosh dampers, ≤ 0 (W).
    #[serde(default)]
    pub damping_power: Vec<f64>,
    /// With `control.gimbal`: the gimbal angles `[δ_pitch, δ_yaw]` (rad) per sample.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub gimbal: Vec<[f64; 2]>,
    /// With `control`: the attitude error `θ` (B, rad) per sample.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub attitude_error: Vec<[f64; 3]>,
    /// With `tanks`: each tank's liquid and modes per sample (docs/tanks.md).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tanks: Vec<TankTrack>,
    /// Peaks, drift and cost of the run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub summary: Option<Summary>,
    /// What the answer should say about a valid document that is probably not what was meant
    /// (every answer kind has `notes`; see [`crate::model::system::System::notes`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

/// The samples of one slosh mode.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SloshTrack {
    /// The mode's name: `slosh j` for the scenario's `slosh` entry `j`, `TANK mode n`
    /// for a tank's mode `n` (from 1).
    #[serde(default)]
    pub label: String,
    /// `(y, z)` relative to B (m): MSD offset from `position`, pendulum bob minus hinge.
    pub displacement: Vec<[f64; 2]>,
    /// `(ẏ, ż)` (m/s).
    pub velocity: Vec<[f64; 2]>,
    /// Force of the slosh mass on the vehicle, B (N).
    #[serde(default)]
    pub force: Vec<[f64; 3]>,
    /// Moment of the slosh mass on the vehicle about O, B (N·m).
    #[serde(default)]
    pub moment: Vec<[f64; 3]>,
    /// Where the force acts on the vehicle, B (m): an MSD's mass (`moment = point × force`), a
    /// pendulum's hinge (`moment = point × force` plus the hinge damper's couple).
    #[serde(default)]
    pub point: Vec<[f64; 3]>,
}

/// The samples of one tank.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TankTrack {
    /// The tank's name.
    pub name: String,
    /// Liquid mass (kg).
    pub liquid_mass: Vec<f64>,
    /// Liquid depth (m; 0 once dry).
    pub height: Vec<f64>,
    /// Per mode: its mass and frequency.
    pub modes: Vec<TankModeTrack>,
}

/// The samples of one tank mode.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TankModeTrack {
    /// Slosh mass (kg; 0 once the tank is dry).
    pub mass: Vec<f64>,
    /// Natural frequency at the current fill and nominal axial acceleration (rad/s).
    pub frequency: Vec<f64>,
}

/// Summary of a run.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The model variant the term set started from.
    pub variant: String,
    /// The enabled terms.
    pub terms: Vec<String>,
    /// `multibody` or `integrated`.
    pub formulation: Formulation,
    /// Integration method.
    pub method: Method,
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps.
    pub rejected: u64,
    /// Right-hand-side evaluations.
    pub evaluations: u64,
    /// Largest `|(y, z)|` per mode (m).
    pub peak_displacement: Vec<f64>,
    /// Largest `|ω|` (rad/s).
    pub peak_rate: f64,
    /// Energy at the end minus at the start (J).
    pub energy_change: f64,
    /// With `tanks`: the propellant each tank gave up over the run (kg).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub propellant_used: Vec<f64>,
    /// With `control.rcs`: firings, on-time and impulse per axis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rcs: Option<crate::model::control::sampled::RcsTotals>,
}

/// Why a run failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SimulationError {
    /// The document is not a valid scenario.
    #[error("{0}")]
    Invalid(#[from] InvalidDocument),
    /// The integration stopped.
    #[error("{0}")]
    Solve(#[from] SolveError),
}

/// The bytes a run of `modes` modes and `samples` samples holds while it runs and once done:
/// the sampled states (`13 + 8N` numbers a sample) and the result (`22 + 10N`: time, position,
/// velocity, attitude, rates, energy, momenta, damping power; per mode displacement, velocity,
/// force, moment, point of application). What a service checks against its work budget before any work starts.
pub fn result_bytes(modes: usize, samples: usize) -> u64 {
    let per_sample = (crate::model::dynamics::state_len(modes) + 22 + 13 * modes) as u64;
    per_sample * samples as u64 * 8
}

/// Parses, validates and simulates a scenario JSON document.
pub fn simulate_json(
    json: &str,
    cancel: Option<&AtomicBool>,
) -> Result<SimulationResult, SimulationError> {
    let scenario = Scenario::from_json(json)?;
    let system = scenario.validate()?;
    let mut result = simulate(&system, cancel)?;
    result.name = scenario.name;
    Ok(result)
}

/// Simulates a validated system. The term set runs as a compile-time variant when it is one
/// (its disabled terms compiled out), as a run-time set otherwise; both give identical numbers.
pub fn simulate(
    system: &System,
    cancel: Option<&AtomicBool>,
) -> Result<SimulationResult, SimulationError> {
    let bits = system.terms.bits();
    if bits == slosh::TermSet::ALL.bits() {
        run(system, slosh::Full::default(), cancel)
    } else if bits == <slosh::LaunchVehicle as TermSource>::bits(slosh::LaunchVehicle::default()) {
        run(system, slosh::LaunchVehicle::default(), cancel)
    } else {
        run(system, system.terms, cancel)
    }
}

/// Simulates with an explicit term source, in the system's formulation.
pub fn run<S: TermSource>(
    system: &System,
    terms: S,
    cancel: Option<&AtomicBool>,
) -> Result<SimulationResult, SimulationError> {
    match system.formulation {
        Formulation::Multibody => run_plant(system, &mut Dynamics::new(system, terms), cancel),
        Formulation::Integrated => run_plant(system, &mut Integrated::new(system, terms), cancel),
    }
}

/// Simulates a system with a given right-hand side: the run's samples, then each sample's
/// records (the loads first: they bring the plant's live system to the sample's time), then the
/// summary.
pub(crate) fn run_plant<P: Plant>(
    system: &System,
    dynamics: &mut P,
    cancel: Option<&AtomicBool>,
) -> Result<SimulationResult, SimulationError> {
    let mut out = SimulationResult::empty(system);
    out.notes.extend(dry_notes(system));
    let (stats, times, states) = sampled_run(system, dynamics, cancel)?;
    let dim = initial_state(system).len();
    // With tanks and a plant that keeps no live system: the system at each sample, composed here.
    let mut own: Option<System> = None;
    let mut loads = vec![crate::model::dynamics::SloshLoad::ZERO; system.modes.len()];
    for (t, x) in times.iter().zip(states.chunks_exact(dim)) {
        dynamics
            .slosh_loads(*t, x, &mut loads)
            .map_err(|error| SolveError::Dynamics { t: *t, error })?;
        record(system, &*dynamics, &mut own, *t, x, &loads, &mut out);
    }
    if let Some((signal, t)) = out.first_non_finite() {
        return Err(SolveError::NonFiniteOutput { signal, t }.into());
    }
    out.summary = Some(summary(system, &out, stats, &*dynamics));
    Ok(out)
}

impl SimulationResult {
    /// The first sample at which a recorded number is not finite: its signal's name and the
    /// time. `None` for a result whose every number is finite — what every answer must be.
    pub fn first_non_finite(&self) -> Option<(String, f64)> {
        fn first<const N: usize>(series: &[[f64; N]]) -> Option<usize> {
            series.iter().position(|x| x.iter().any(|v| !v.is_finite()))
        }
        fn first_scalar(series: &[f64]) -> Option<usize> {
            series.iter().position(|v| !v.is_finite())
        }
        let mut found: Vec<(usize, String)> = Vec::new();
        let mut note = |at: Option<usize>, name: &dyn Fn() -> String| {
            if let Some(i) = at {
                found.push((i, name()));
            }
        };
        note(first_scalar(&self.t), &|| "t".into());
        note(first(&self.position), &|| "position".into());
        note(first(&self.velocity), &|| "velocity".into());
        note(first(&self.attitude), &|| "attitude".into());
        note(first(&self.rates), &|| "rates".into());
        note(first_scalar(&self.energy), &|| "energy".into());
        note(first(&self.angular_momentum), &|| "angular_momentum".into());
        note(first(&self.linear_momentum), &|| "linear_momentum".into());
        note(first_scalar(&self.damping_power), &|| {
            "damping_power".into()
        });
        note(first(&self.gimbal), &|| "gimbal".into());
        note(first(&self.attitude_error), &|| "attitude_error".into());
        for (j, s) in self.slosh.iter().enumerate() {
            note(first(&s.displacement), &|| {
                format!("slosh {j} displacement")
            });
            note(first(&s.velocity), &|| format!("slosh {j} velocity"));
            note(first(&s.force), &|| format!("slosh {j} force"));
            note(first(&s.moment), &|| format!("slosh {j} moment"));
            note(first(&s.point), &|| format!("slosh {j} point"));
        }
        for tank in &self.tanks {
            note(first_scalar(&tank.liquid_mass), &|| {
                format!("tank {} liquid_mass", tank.name)
            });
            note(first_scalar(&tank.height), &|| {
                format!("tank {} height", tank.name)
            });
            for (n, m) in tank.modes.iter().enumerate() {
                note(first_scalar(&m.mass), &|| {
                    format!("tank {} mode {n} mass", tank.name)
                });
                note(first_scalar(&m.frequency), &|| {
                    format!("tank {} mode {n} frequency", tank.name)
                });
            }
        }
        let (i, signal) = found.into_iter().min_by_key(|(i, _)| *i)?;
        Some((signal, self.t.get(i).copied().unwrap_or(f64::NAN)))
    }

    /// A result of `system` with no sample yet, every series sized for the run.
    fn empty(system: &System) -> SimulationResult {
        let samples = system.sample_count();
        SimulationResult {
            name: None,
            t: Vec::with_capacity(samples),
            position: Vec::with_capacity(samples),
            velocity: Vec::with_capacity(samples),
            attitude: Vec::with_capacity(samples),
            rates: Vec::with_capacity(samples),
            slosh: system
                .mode_labels()
                .into_iter()
                .map(|label| SloshTrack {
                    label,
                    displacement: Vec::with_capacity(samples),
                    velocity: Vec::with_capacity(samples),
                    force: Vec::with_capacity(samples),
                    moment: Vec::with_capacity(samples),
                    point: Vec::with_capacity(samples),
                })
                .collect(),
            energy: Vec::with_capacity(samples),
            angular_momentum: Vec::with_capacity(samples),
            linear_momentum: Vec::with_capacity(samples),
            damping_power: Vec::with_capacity(samples),
            gimbal: Vec::new(),
            attitude_error: Vec::new(),
            tanks: system
                .tanks
                .iter()
                .map(|k| TankTrack {
                    name: k.name.clone(),
                    liquid_mass: Vec::with_capacity(samples),
                    height: Vec::with_capacity(samples),
                    modes: (0..k.modes)
                        .map(|_| TankModeTrack {
                            mass: Vec::with_capacity(samples),
                            frequency: Vec::with_capacity(samples),
                        })
                        .collect(),
                })
                .collect(),
            summary: None,
            notes: system.notes(),
        }
    }
}

/// The notes of the tanks that run dry during the run.
fn dry_notes(system: &System) -> Vec<String> {
    system
        .dry_times()
        .into_iter()
        .map(|(i, t)| {
            format!(
                "tank {} ({}) ran dry (below {} % of its volume) at t = {t:.3} s: its modes stop there, and its last liquid rides with the vehicle",
                i,
                system.tanks[i].name,
                crate::model::tank::flight::DRY_FRACTION * 100.0
            )
        })
        .collect()
}

/// Integrates the run: its cost, the sample times and the sampled states (one row of the state's
/// length each; the loads need the plant after the solve).
fn sampled_run<P: Plant>(
    system: &System,
    dynamics: &mut P,
    cancel: Option<&AtomicBool>,
) -> Result<(Stats, Vec<f64>, Vec<f64>), SolveError> {
    let samples = system.sample_count();
    let x0 = initial_state(system);
    let mut times: Vec<f64> = Vec::with_capacity(samples);
    let mut states: Vec<f64> = Vec::with_capacity(samples * x0.len());
    let breakpoints = system.stops();
    let budget = Budget {
        max_steps: system.settings.max_steps,
        cancel,
    };
    let grid = Sampling {
        interval: system.output_interval,
        samples,
        breakpoints: &breakpoints,
    };
    let stats = solve(dynamics, &x0, &grid, &system.settings, budget, |_, t, x| {
        times.push(t);
        states.extend_from_slice(x);
    })?;
    Ok((stats, times, states))
}

/// One sample's records at `(t, x)`, the plant's loads then in `loads`: the vehicle, the
/// controller's attitude error and gimbal, the tanks, each mode's displacement, point and load,
/// and the invariants — all of the system as the right-hand side read it at `t`.
fn record<P: Plant>(
    system: &System,
    dynamics: &P,
    own: &mut Option<System>,
    t: f64,
    x: &[f64],
    loads: &[crate::model::dynamics::SloshLoad],
    out: &mut SimulationResult,
) {
    out.t.push((t * 1e12).round() / 1e12);
    out.position.push([x[0], x[1], x[2]]);
    out.velocity.push([x[3], x[4], x[5]]);
    out.attitude.push([x[6], x[7], x[8], x[9]]);
    out.rates.push([x[10], x[11], x[12]]);
    if let Some(control) = &system.control {
        let omega = nalgebra::Vector3::new(x[10], x[11], x[12]);
        out.attitude_error
            .push(control.attitude_error(t, &x[6..10]).into());
        let angles = match dynamics.sampler().and_then(|s| s.at(t)) {
            Some(held) => control.gimbal.is_some().then(|| held.angles(control, t)),
            None => control.gimbal_angles(t, &x[6..10], &omega),
        };
        if let Some(angles) = angles {
            out.gimbal.push(angles);
        }
    }
    // The tanks as the right-hand side reads them.
    let current: &System = match dynamics.live() {
        Some(live) => live,
        None if system.tanks.is_empty() && !system.follows_acceleration() => system,
        None => {
            let live = own.get_or_insert_with(|| system.clone());
            system.tanks_at(t, live);
            live
        }
    };
    if !system.tanks.is_empty() {
        let a = system.nominal_acceleration(t);
        record_tanks(system, current, t, a, &mut out.tanks);
    }
    for (j, (mode, track)) in current.modes.iter().zip(&mut out.slosh).enumerate() {
        let (d, v) = if mode.mass == 0.0 {
            ([0.0; 2], [0.0; 2])
        } else {
            lateral(mode, x, j)
        };
        track.displacement.push(d);
        track.velocity.push(v);
        track.point.push(match mode.analogy {
            Analogy::Msd => (mode.anchor + nalgebra::Vector3::new(0.0, d[0], d[1])).into(),
            Analogy::Pendulum => mode.anchor.into(),
        });
    }
    for (track, load) in out.slosh.iter_mut().zip(loads) {
        track.force.push(load.force.into());
        track.moment.push(load.moment.into());
    }
    let inv = invariants(current, t, x);
    out.energy.push(inv.energy);
    out.angular_momentum.push(inv.angular_momentum.into());
    out.linear_momentum.push(inv.linear_momentum.into());
    out.damping_power.push(inv.damping_power);
}

/// The run's summary from its records and cost.
fn summary<P: Plant>(
    system: &System,
    out: &SimulationResult,
    stats: Stats,
    dynamics: &P,
) -> Summary {
    let peak_rate = out
        .rates
        .iter()
        .map(|r| (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt())
        .fold(0.0, f64::max);
    let peak_displacement = out
        .slosh
        .iter()
        .map(|s| {
            s.displacement
                .iter()
                .map(|d| d[0].hypot(d[1]))
                .fold(0.0, f64::max)
        })
        .collect();
    Summary {
        variant: system.variant.to_string(),
        terms: system.terms.iter().map(|t| t.name().to_string()).collect(),
        formulation: system.formulation,
        method: system.settings.method,
        steps: stats.steps,
        rejected: stats.rejected,
        evaluations: stats.evaluations,
        peak_displacement,
        peak_rate,
        energy_change: out.energy.last().copied().unwrap_or(0.0)
            - out.energy.first().copied().unwrap_or(0.0),
        propellant_used: out
            .tanks
            .iter()
            .map(|k| {
                k.liquid_mass.first().copied().unwrap_or(0.0)
                    - k.liquid_mass.last().copied().unwrap_or(0.0)
            })
            .collect(),
        rcs: system
            .control
            .as_ref()
            .and_then(|c| c.rcs.as_ref())
            .zip(dynamics.sampler())
            .map(|(_, s)| RcsTotals::of(s.history(), out.t.last().copied().unwrap_or(0.0))),
    }
}

/// One sample of every tank: its liquid, depth, and its modes' masses and frequencies (`live`
/// holds the system at `t` as the right-hand side reads it — from the run's time table when it
/// has one, within 1e-6 of the tank tables —, `a` the nominal axial acceleration).
fn record_tanks(system: &System, live: &System, t: f64, a: f64, tracks: &mut [TankTrack]) {
    let burnt = system.burnt_at(t);
    for (tank, track) in system.tanks.iter().zip(tracks) {
        let volume = tank.volume(burnt);
        track.liquid_mass.push(tank.density * volume);
        let modes = &live.modes[tank.first_mode..tank.first_mode + tank.modes];
        let active = modes.iter().any(|m| m.mass > 0.0);
        track.height.push(if active {
            let before = track.height.last().copied().filter(|h| *h > 0.0);
            tank.height(volume, before)
        } else {
            0.0
        });
        for (m, mt) in modes.iter().zip(&mut track.modes) {
            mt.mass.push(m.mass);
            mt.frequency.push(m.natural_frequency(a));
        }
    }
}

/// One CSV column: its name (with its unit) and the value at sample `k`.
type Column<'a> = (String, Box<dyn Fn(usize) -> f64 + 'a>);

/// The columns `{prefix}{axis}_{unit}` of a 3-vector field.
fn vector<'a>(
    cols: &mut Vec<Column<'a>>,
    prefix: &str,
    axes: &[&str],
    unit: &str,
    rows: &'a [[f64; 3]],
) {
    for (i, axis) in axes.iter().enumerate() {
        cols.push((
            format!("{prefix}{axis}_{unit}"),
            Box::new(move |k| rows[k][i]),
        ));
    }
}

impl SimulationResult {
    /// The CSV columns: every per-sample field of the result document, each column named with
    /// its unit (`t_s`, `p_rad_per_s`, `slosh0_force_y_n`, …), and the sample's value of it.
    fn columns(&self) -> Vec<Column<'_>> {
        let mut cols: Vec<Column<'_>> = vec![("t_s".into(), Box::new(|k| self.t[k]))];
        vector(&mut cols, "", &["x", "y", "z"], "m", &self.position);
        vector(
            &mut cols,
            "",
            &["vx", "vy", "vz"],
            "m_per_s",
            &self.velocity,
        );
        for (i, n) in ["qw", "qx", "qy", "qz"].iter().enumerate() {
            cols.push((n.to_string(), Box::new(move |k| self.attitude[k][i])));
        }
        vector(&mut cols, "", &["p", "q", "r"], "rad_per_s", &self.rates);
        for (j, s) in self.slosh.iter().enumerate() {
            let prefix = format!("slosh{j}_");
            for (i, c) in ["y", "z"].iter().enumerate() {
                cols.push((
                    format!("{prefix}{c}_m"),
                    Box::new(move |k| s.displacement[k][i]),
                ));
            }
            for (i, c) in ["y_dot", "z_dot"].iter().enumerate() {
                cols.push((
                    format!("{prefix}{c}_m_per_s"),
                    Box::new(move |k| s.velocity[k][i]),
                ));
            }
            if !s.force.is_empty() {
                let axes = ["x", "y", "z"];
                vector(&mut cols, &format!("{prefix}force_"), &axes, "n", &s.force);
                vector(
                    &mut cols,
                    &format!("{prefix}moment_"),
                    &axes,
                    "n_m",
                    &s.moment,
                );
            }
            if !s.point.is_empty() {
                let axes = ["x", "y", "z"];
                vector(&mut cols, &format!("{prefix}point_"), &axes, "m", &s.point);
            }
        }
        if !self.energy.is_empty() {
            let axes = ["x", "y", "z"];
            cols.push(("energy_j".into(), Box::new(|k| self.energy[k])));
            vector(
                &mut cols,
                "angular_momentum_",
                &axes,
                "n_m_s",
                &self.angular_momentum,
            );
            vector(
                &mut cols,
                "linear_momentum_",
                &axes,
                "n_s",
                &self.linear_momentum,
            );
            cols.push((
                "damping_power_w".into(),
                Box::new(|k| self.damping_power[k]),
            ));
        }
        for (i, n) in ["gimbal_pitch_rad", "gimbal_yaw_rad"].iter().enumerate() {
            if !self.gimbal.is_empty() {
                cols.push((n.to_string(), Box::new(move |k| self.gimbal[k][i])));
            }
        }
        if !self.attitude_error.is_empty() {
            let axes = ["x", "y", "z"];
            vector(
                &mut cols,
                "attitude_error_",
                &axes,
                "rad",
                &self.attitude_error,
            );
        }
        cols
    }

    /// The result as CSV: a header row, then one row per sample, with every per-sample field of
    /// the JSON document (the slosh force and moment, energy, momenta and damping power, and with
    /// control the gimbal angles and attitude error), each column named with its unit. Floats are
    /// written shortest-round-trip.
    pub fn to_csv(&self) -> String {
        let columns = self.columns();
        let mut out = columns
            .iter()
            .map(|(name, _)| name.as_str())
            .collect::<Vec<_>>()
            .join(",");
        out.push('\n');
        let mut buffer = ryu::Buffer::new();
        for k in 0..self.t.len() {
            for (i, (_, value)) in columns.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                out.push_str(buffer.format(value(k)));
            }
            out.push('\n');
        }
        out
    }
}
