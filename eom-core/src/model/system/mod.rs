//! The [`System`]: a validated scenario in SI units and body-frame components, ready to
//! simulate — the vehicle, its modes, its tanks, its control law and the run.

mod tanks;
pub mod time_table;

use crate::document::integrator::Settings;
use crate::document::profile::Profile;
use crate::document::scenario::{FIXED_STIFFNESS_NOTE, Formulation, Lump, SLOSH_FREQUENCY_NOTE};
use crate::eom::slosh::{Analogy, Term, TermSet};
use crate::model::mode::{MassProperties, Mode};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// A validated scenario, ready to simulate.
#[derive(Clone, Debug, PartialEq)]
pub struct System {
    /// Gravity in N (m/s²).
    pub gravity: Vector3<f64>,
    /// `m0` (kg).
    pub mass: f64,
    /// `c0` (m, B).
    pub cg: Vector3<f64>,
    /// `J0` (kg·m², about c0, B axes).
    pub inertia: Matrix3<f64>,
    /// Gimbal point (m, B).
    pub thrust_point: Vector3<f64>,
    /// Unit thrust direction in B.
    pub thrust_direction: Vector3<f64>,
    /// Thrust magnitude (N).
    pub thrust: Profile<f64>,
    /// Torque in B (N·m).
    pub torque: Profile<[f64; 3]>,
    /// The slosh modes.
    pub modes: Vec<Mode>,
    /// Initial position of O (N).
    pub position: Vector3<f64>,
    /// Initial velocity of O (N).
    pub velocity: Vector3<f64>,
    /// Initial attitude (normalised).
    pub attitude: UnitQuaternion<f64>,
    /// Initial rates (B).
    pub rates: Vector3<f64>,
    /// Simulated time (s).
    pub duration: f64,
    /// Sample spacing (s).
    pub output_interval: f64,
    /// The enabled terms.
    pub terms: TermSet,
    /// The named variant the term set started from.
    pub variant: &'static str,
    /// Multibody (default) or integrated.
    pub formulation: Formulation,
    /// Where the integrated formulation lumps each pendulum's mass.
    pub lump: Lump,
    /// Integration settings.
    pub settings: Settings,
    /// The attitude control law (`None`: open loop).
    pub control: Option<crate::model::control::Control>,
    /// The tanks (their modes are `modes[first_mode..]`; empty: every mode is fixed).
    pub tanks: Vec<crate::model::tank::flight::TankModel>,
    /// What the tanks share: the propellant burnt against time and the rigid body their liquid
    /// is added to (unused without tanks).
    pub drain: crate::model::tank::flight::Drain,
    /// The engine's propellant consumption.
    pub flow: crate::model::tank::flight::Flow,
    /// The vehicle without its tanks' liquid (with tanks, `mass`, `cg` and `inertia` are the
    /// rigid body at t = 0: this plus the fixed liquid).
    pub dry: MassProperties,
    /// With tanks: what the right-hand side reads of them, against time (shared: the live
    /// copies a run makes of the system do not copy it).
    pub tank_times: Option<std::sync::Arc<crate::model::system::time_table::TimeTable>>,
}

impl System {
    /// The whole vehicle with every slosh mass frozen at its neutral point (parallel-axis sum).
    pub fn composite(&self) -> MassProperties {
        let mass = self.total_mass();
        let mut cg = self.cg * self.mass;
        for m in &self.modes {
            cg += m.neutral() * m.mass;
        }
        cg /= mass;
        let parallel = |m: f64, d: Vector3<f64>| {
            (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * m
        };
        let mut inertia = self.inertia + parallel(self.mass, self.cg - cg);
        for m in &self.modes {
            inertia += parallel(m.mass, m.neutral() - cg);
        }
        MassProperties { mass, cg, inertia }
    }

    /// What a result should say about this valid system: a mode whose natural frequency is
    /// above [`SLOSH_FREQUENCY_NOTE`] is no propellant slosh and sets the integrator's step for
    /// the whole run.
    pub fn notes(&self) -> Vec<String> {
        let a = self.nominal_acceleration(0.0);
        let mut notes = self.untouched_by_terms_off();
        notes.extend(self.fixed_stiffness_note());
        let fast = self
            .modes
            .iter()
            .enumerate()
            .filter_map(|(j, m)| {
                let hz = m.natural_frequency(a) / std::f64::consts::TAU;
                (hz > SLOSH_FREQUENCY_NOTE).then(|| {
                    format!("mode {j}: its natural frequency is {hz:.1} Hz, far above any propellant slosh (≤ {SLOSH_FREQUENCY_NOTE} Hz); it sets the step size of the whole run")
                })
            });
        notes.extend(fast);
        notes
    }

    /// Each mode's name, in the order of [`System::modes`]: `slosh j` for the scenario's `slosh`
    /// entry `j`, `TANK mode n` for mode `n` (from 1) of the tank named TANK.
    pub fn mode_labels(&self) -> Vec<String> {
        let first_tank = self
            .tanks
            .first()
            .map_or(self.modes.len(), |k| k.first_mode);
        let mut labels: Vec<String> = (0..first_tank).map(|j| format!("slosh {j}")).collect();
        for tank in &self.tanks {
            labels.extend((1..=tank.modes).map(|n| format!("{} mode {n}", tank.name)));
        }
        labels.resize_with(self.modes.len(), String::new);
        labels
    }

    /// When the nominal axial acceleration changes by more than [`FIXED_STIFFNESS_NOTE`] over
    /// the run, the `slosh` MSDs of fixed stiffness: their frequency stays `√(k/m)` while a
    /// pendulum's, a tank's and a frequency parameter's follow the acceleration, so the same
    /// mode described two ways differs by bookkeeping, not physics.
    fn fixed_stiffness_note(&self) -> Option<String> {
        let first_tank = self
            .tanks
            .first()
            .map_or(self.modes.len(), |k| k.first_mode);
        let fixed: Vec<String> = (self.modes[..first_tank].iter().enumerate())
            .filter(|(_, m)| m.analogy == Analogy::Msd && m.frequency_parameter.is_none())
            .map(|(j, _)| j.to_string())
            .collect();
        if fixed.is_empty() || !(self.duration.is_finite() && self.duration > 0.0) {
            return None;
        }
        let times = (0..=16).map(|k| self.duration * k as f64 / 16.0).chain(
            self.thrust
                .knots()
                .iter()
                .copied()
                .filter(|&t| t > 0.0 && t < self.duration),
        );
        let (lo, hi) = times
            .map(|t| self.nominal_acceleration(t))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), a| {
                (lo.min(a), hi.max(a))
            });
        (hi.is_finite() && hi > 0.0 && hi > (1.0 + FIXED_STIFFNESS_NOTE) * lo).then(|| {
            format!(
                "the axial acceleration goes from {lo:.4} to {hi:.4} m/s² over the run, but MSD mode(s) {} keep the frequency of their fixed stiffness, while a pendulum's follows the acceleration (by about {:.0} % here); give `frequency_parameter` (1/m) instead of `stiffness` to have it follow",
                fixed.join(", "),
                100.0 * ((hi / lo.max(f64::MIN_POSITIVE)).sqrt() - 1.0)
            )
        })
    }

    /// For each switched-off term that acts on some analogies only (`offset_moment`: MSD modes),
    /// the modes of this run it leaves untouched.
    fn untouched_by_terms_off(&self) -> Vec<String> {
        Term::ALL
            .into_iter()
            .filter(|t| !self.terms.contains(*t) && !t.info().analogies.is_empty())
            .filter_map(|t| {
                let acts_on = t.info().analogies;
                let untouched: Vec<String> = self
                    .modes
                    .iter()
                    .enumerate()
                    .filter(|(_, m)| !acts_on.contains(&m.analogy.name()))
                    .map(|(j, m)| format!("{j} ({})", m.analogy.name()))
                    .collect();
                (!untouched.is_empty()).then(|| {
                    format!(
                        "`{}` is off, but it acts on {} modes only: mode(s) {} are untouched by it{}",
                        t.name(),
                        acts_on.join(" and "),
                        untouched.join(", "),
                        if t == Term::OffsetMoment {
                            " (a pendulum carries the k3 effect in its rod's force at the hinge)"
                        } else {
                            ""
                        }
                    )
                })
            })
            .collect()
    }

    /// Total mass `m0 + Σ m` (kg).
    pub fn total_mass(&self) -> f64 {
        self.mass + self.modes.iter().map(|m| m.mass).sum::<f64>()
    }

    /// Every profile knot strictly inside `(0, duration)`, and the tanks' own breakpoints
    /// ([`System::tank_breakpoints`]), sorted: integration breakpoints.
    pub fn breakpoints(&self) -> Vec<f64> {
        let command = self.control.as_ref().map_or(&[][..], |c| c.command.knots());
        let mut knots: Vec<f64> = self
            .torque
            .knots()
            .iter()
            .chain(command)
            .copied()
            .filter(|&t| t > 0.0 && t < self.duration)
            .chain(self.tank_breakpoints())
            .collect();
        knots.sort_by(f64::total_cmp);
        knots.dedup();
        knots
    }

    /// The sampled controller's instants `k·T` strictly inside `(0, duration)`: stops of the
    /// integrator besides [`System::breakpoints`] (empty for continuous or no control).
    pub fn control_samples(&self) -> Vec<f64> {
        let Some(period) = self.control.as_ref().and_then(|c| c.period) else {
            return Vec::new();
        };
        (1..)
            .map(|k| k as f64 * period)
            .take_while(|&t| t < self.duration - 1e-9 * self.duration.max(1.0))
            .collect()
    }

    /// Every stop of the integrator: the profile knots and the controller's sample instants,
    /// sorted.
    pub fn stops(&self) -> Vec<f64> {
        let mut stops = self.breakpoints();
        stops.extend(self.control_samples());
        stops.sort_by(f64::total_cmp);
        stops.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * a.abs().max(1.0));
        stops
    }

    /// Number of samples in the result: `k · output_interval ≤ duration` (to 1e-9 s).
    pub fn sample_count(&self) -> usize {
        sample_count(self.duration, self.output_interval)
    }
}

/// Number of samples `t_k = k·dt ≤ duration + 1e-9`.
pub fn sample_count(duration: f64, dt: f64) -> usize {
    ((duration + 1e-9) / dt).floor() as usize + 1
}
