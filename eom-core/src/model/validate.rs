//! From a document to the model: a [`Scenario`] checked field by field, every problem named by
//! its JSON pointer, and only a fully valid one made a [`System`] — its modes resolved from the
//! analogies and the tanks, its term set from the variant and the switches, its tank and time
//! tables built.

use crate::document::integrator::{Method, Settings};
use crate::document::problems::InvalidDocument;
use crate::document::profile::Profile;
use crate::eom::slosh::{Analogy, Term, TermSet, VARIANTS};
use crate::model::mode::MassProperties;
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

use crate::document::damping::ModeDamping;
use crate::document::problems::bounds::*;
use crate::document::problems::{FieldError, Problems};
use crate::document::scenario::*;
use crate::model::mode::{AmplitudeLaw, Mode};
use crate::model::system::System;

impl crate::document::parse::Checked for Scenario {
    fn problems(&self) -> Vec<FieldError> {
        self.validate().err().map(|e| e.errors).unwrap_or_default()
    }
}

/// Why a scenario gave no [`System`].
#[derive(Debug, thiserror::Error)]
pub enum NotBuilt {
    /// The document is not valid: every problem, named.
    #[error("{0}")]
    Invalid(#[from] InvalidDocument),
    /// The caller's cancellation flag was raised while the tanks' tables were built.
    #[error("cancelled while the tanks' tables were built")]
    Cancelled,
}

impl NotBuilt {
    /// The invalid document of a validation run without a cancellation flag (which cannot be
    /// cancelled): what the flagless `validate` of each document returns.
    pub fn without_flag<T>(result: Result<T, NotBuilt>) -> Result<T, InvalidDocument> {
        result.map_err(|e| match e {
            NotBuilt::Invalid(e) => e,
            NotBuilt::Cancelled => unreachable!("no flag to raise, no cancellation"),
        })
    }
}

/// Records every problem of a profile; true when it has none (then [`Profile::at`] is defined).
/// Most knots of one profile table (a campaign clones its scenario into every run in flight).
pub const MAX_KNOTS: usize = 100_000;

fn check_profile<V: Copy>(
    p: &mut Problems,
    pointer: &str,
    profile: &Profile<V>,
    flatten: impl Fn(&V) -> Vec<f64>,
    non_negative: bool,
) -> bool {
    let before = p.0.len();
    let check_value = |p: &mut Problems, at: String, v: &V| {
        let values = flatten(v);
        if !values.iter().all(|x| x.is_finite()) {
            p.push(at, "must be finite");
        } else if non_negative && values.iter().any(|&x| x < 0.0) {
            p.push(at, "must be ≥ 0");
        }
    };
    match profile {
        Profile::Constant(v) => check_value(p, pointer.to_string(), v),
        Profile::Table(table) => {
            if table.t.is_empty() {
                p.push(format!("{pointer}/t"), "needs at least one knot");
            }
            if table.t.len() > MAX_KNOTS {
                p.push(
                    format!("{pointer}/t"),
                    format!("has {} knots, more than {MAX_KNOTS}", table.t.len()),
                );
                return false;
            }
            if table.t.len() != table.value.len() {
                p.push(
                    format!("{pointer}/value"),
                    format!(
                        "has {} values for {} knots",
                        table.value.len(),
                        table.t.len()
                    ),
                );
            }
            for (i, &t) in table.t.iter().enumerate() {
                if !t.is_finite() {
                    p.push(format!("{pointer}/t/{i}"), "must be finite");
                } else if i > 0 && t <= table.t[i - 1] {
                    p.push(
                        format!("{pointer}/t/{i}"),
                        "knot times must be strictly increasing",
                    );
                }
            }
            for (i, v) in table.value.iter().enumerate() {
                check_value(p, format!("{pointer}/value/{i}"), v);
            }
        }
    }
    p.0.len() == before
}

/// Resolves a `model` section into a term set: the variant's, then the switches. Errors name the
/// field under `prefix` (e.g. `/model`).
pub fn resolve_terms(
    model: Option<&ModelOptions>,
    prefix: &str,
    p: &mut Problems,
) -> (TermSet, &'static str) {
    let Some(model) = model else {
        return (TermSet::ALL, "full");
    };
    let mut terms = TermSet::ALL;
    let mut variant = "full";
    if let Some(name) = &model.variant {
        match VARIANTS.iter().find(|v| v.name == name) {
            Some(v) => {
                terms = TermSet::from_bits(v.bits);
                variant = v.name;
            }
            None => p.push(
                format!("{prefix}/variant"),
                format!(
                    "unknown variant `{name}`; the variants are: {}",
                    VARIANTS
                        .iter()
                        .map(|v| v.name)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ),
        }
    }
    for (name, &on) in &model.terms {
        match Term::from_name(name) {
            Some(term) => {
                terms = if on {
                    terms.with(term)
                } else {
                    terms.without(term)
                }
            }
            None => p.push(
                format!("{prefix}/terms/{name}"),
                format!(
                    "unknown term `{name}`; the terms are: {}",
                    Term::ALL
                        .iter()
                        .map(|t| t.name())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ),
        }
    }
    if !terms.contains(Term::Relative) {
        p.push(
            format!("{prefix}/terms/relative"),
            "the relative acceleration ρ̈ carries the slosh mass's own inertia; without it the mode equations are singular",
        );
    }
    (terms, variant)
}

/// A pendulum's initial rod direction when its chart must be centred on it (see [`Mode::rod`]),
/// or `None` for the identity chart; problems reported under `base/initial`.
fn initial_rod(
    p: &mut Problems,
    base: &str,
    length: f64,
    displacement: [f64; 2],
    velocity: [f64; 2],
    direction: Option<[f64; 3]>,
) -> Option<Vector3<f64>> {
    let at = |f: &str| format!("{base}/initial/{f}");
    let r = displacement[0].hypot(displacement[1]);
    let rod = match direction {
        None if r > length * (1.0 + 1e-12) => {
            p.push(
                at("displacement"),
                format!("lateral displacement {r} m is longer than the rod ({length} m); give `direction` for a rod above its hinge"),
            );
            return None;
        }
        None if r <= crate::model::dynamics::RECENTRE_AT * length => return None,
        None => {
            let axial = (length * length - r * r).max(0.0).sqrt();
            Vector3::new(-axial, displacement[0], displacement[1]) / length
        }
        Some(d) => {
            if !p.finite(&at("direction"), &d) {
                return None;
            }
            let v = Vector3::from(d);
            if v.norm() < 1e-12 {
                p.push(at("direction"), "must be a non-zero vector");
                return None;
            }
            let n = v.normalize();
            let lateral = [n.y * length, n.z * length];
            if r > 0.0
                && (lateral[0] - displacement[0]).hypot(lateral[1] - displacement[1])
                    > 1e-9 * length
            {
                p.push(
                    at("displacement"),
                    format!("disagrees with `direction`, whose lateral offset is [{}, {}] m: leave it out", lateral[0], lateral[1]),
                );
                return None;
            }
            n
        }
    };
    let speed = velocity[0].hypot(velocity[1]);
    if rod.x.abs() <= 1e-9 && (rod.y * velocity[0] + rod.z * velocity[1]).abs() > 1e-9 * speed {
        p.push(
            at("velocity"),
            "with the rod horizontal the lateral rate must be along the swing (perpendicular to the rod)",
        );
    }
    Some(rod)
}

fn check_inertia(p: &mut Problems, pointer: &str, j: &[[f64; 3]; 3]) -> bool {
    if !p.bounded(pointer, &j.concat(), INERTIA, "kg·m²") {
        return false;
    }
    let m = Matrix3::from_fn(|r, c| j[r][c]);
    let scale = m.abs().max().max(f64::MIN_POSITIVE);
    if (m - m.transpose()).abs().max() > 1e-9 * scale {
        p.push(pointer, "must be symmetric");
        return false;
    }
    let eig = m.symmetric_eigen().eigenvalues;
    if eig.iter().any(|&e| e <= 0.0) || m.cholesky().is_none() {
        p.push(
            pointer,
            format!(
                "must be positive-definite; principal moments {:.6e}, {:.6e}, {:.6e}",
                eig[0], eig[1], eig[2]
            ),
        );
        return false;
    }
    let (a, b, c) = (eig[0], eig[1], eig[2]);
    let tol = 1e-9 * scale;
    if a + b < c - tol || a + c < b - tol || b + c < a - tol {
        p.push(pointer, format!("is not physically realisable: principal moments {a:.6e}, {b:.6e}, {c:.6e} break the triangle inequality"));
        return false;
    }
    true
}

impl Scenario {
    /// The nominal axial acceleration used by the pendulum mappings of analogy-neutral modes:
    /// `model.axial_acceleration`, else thrust at t = 0 over the total mass (`thrust_ok`: the
    /// thrust profile passed validation). `None` (with a problem recorded) when a pendulum
    /// mapping needs it and it is not positive.
    fn nominal_axial_acceleration(
        &self,
        at: &dyn Fn(&str) -> String,
        thrust_ok: bool,
        p: &mut Problems,
    ) -> Option<f64> {
        let model = self.model.as_ref();
        let needed = matches!(
            model.and_then(|m| m.analogy),
            Some(AnalogyMap::PendulumMassAligned | AnalogyMap::PendulumHingeAligned)
        ) && self
            .slosh
            .iter()
            .any(|m| matches!(m, SloshMode::Mode { .. }));
        if let Some(a) = model.and_then(|m| m.axial_acceleration) {
            return p.positive(&at("/model/axial_acceleration"), a).then_some(a);
        }
        // An MSD's frequency parameter (given, or an analogy-neutral mode mapped to an MSD)
        // is its stiffness at this acceleration: wanted, but not needed (no thrust at t = 0:
        // a mapped MSD keeps `k = m ω²`, a given one starts without a spring).
        let wanted = self.slosh.iter().any(|m| {
            matches!(m, SloshMode::Mode { .. })
                || matches!(
                    m,
                    SloshMode::Msd {
                        frequency_parameter: Some(_),
                        ..
                    }
                )
        });
        if !needed && !wanted {
            return None;
        }
        let total: f64 = self.vehicle.mass
            + self
                .slosh
                .iter()
                .map(|m| match m {
                    SloshMode::Msd { mass, .. }
                    | SloshMode::Pendulum { mass, .. }
                    | SloshMode::Mode { mass, .. } => *mass,
                })
                .sum::<f64>();
        let thrust = self
            .thrust
            .as_ref()
            .map(|t| {
                if thrust_ok {
                    t.magnitude.at(0.0)
                } else {
                    f64::NAN
                }
            })
            .unwrap_or(0.0);
        let a = thrust / total;
        if a.is_finite() && a > 0.0 {
            Some(a)
        } else if !needed {
            None
        } else {
            p.push(
                at("/model/analogy"),
                format!("a pendulum mapping needs a positive nominal axial acceleration; thrust at t = 0 over the total mass is {a} m/s²: give /model/axial_acceleration"),
            );
            None
        }
    }

    /// Validates the scenario and builds its [`System`]; every problem is reported.
    pub fn validate(&self) -> Result<System, InvalidDocument> {
        self.validate_at("")
    }

    /// As [`Scenario::validate`], with every pointer under `prefix` (e.g. `/scenario`).
    pub fn validate_at(&self, prefix: &str) -> Result<System, InvalidDocument> {
        NotBuilt::without_flag(self.validate_until(prefix, None))
    }

    /// As [`Scenario::validate_at`], stopping when `cancel` is raised (checked before each
    /// tank's table: the costly part of a scenario with tanks) — what a service that has given
    /// up on a request calls, so that its worker is free again within milliseconds.
    pub fn validate_until(
        &self,
        prefix: &str,
        cancel: Option<&std::sync::atomic::AtomicBool>,
    ) -> Result<System, NotBuilt> {
        let mut p = Problems::default();
        let at = |s: &str| format!("{prefix}{s}");
        p.finite(&at("/gravity"), &self.gravity);
        p.positive_within(
            &at("/vehicle/mass"),
            self.vehicle.mass,
            MASS.0,
            MASS.1,
            "kg",
        );
        p.bounded(&at("/vehicle/cg"), &self.vehicle.cg, LENGTH, "m");
        check_inertia(&mut p, &at("/vehicle/inertia"), &self.vehicle.inertia);

        let mut direction = Vector3::x();
        let mut thrust_ok = true;
        if let Some(thrust) = &self.thrust {
            p.bounded(&at("/thrust/point"), &thrust.point, LENGTH, "m");
            let d = Vector3::from(thrust.direction);
            if p.finite(&at("/thrust/direction"), &thrust.direction) {
                if d.norm() > 1e-12 {
                    direction = d.normalize();
                } else {
                    p.push(at("/thrust/direction"), "must be a non-zero vector");
                }
            }
            thrust_ok = check_profile(
                &mut p,
                &at("/thrust/magnitude"),
                &thrust.magnitude,
                |v| vec![*v],
                true,
            );
        }
        if let Some(torque) = &self.torque {
            check_profile(&mut p, &at("/torque"), torque, |v| v.to_vec(), false);
        }
        if self.slosh.len() > MAX_MODES {
            p.push(
                at("/slosh"),
                format!("at most {MAX_MODES} modes, found {}", self.slosh.len()),
            );
        }
        let mapping = self
            .model
            .as_ref()
            .and_then(|m| m.analogy)
            .unwrap_or_default();
        if self.model.as_ref().is_some_and(|m| m.analogy.is_some())
            && self.tanks.is_empty()
            && !self
                .slosh
                .iter()
                .any(|m| matches!(m, SloshMode::Mode { .. }))
        {
            p.push(
                at("/model/analogy"),
                "maps analogy-neutral `mode` entries, and the scenario has none: its msd and pendulum entries are analogies already (leave `analogy` out, or write the tanks as `mode` entries)",
            );
        }
        let nominal = self.nominal_axial_acceleration(&at, thrust_ok, &mut p);
        // `model.nonlinear_damping: false`: every law at its linear part.
        let laws = self
            .model
            .as_ref()
            .and_then(|m| m.nonlinear_damping)
            .unwrap_or(true);
        let mut modes = Vec::new();
        for (i, mode) in self.slosh.iter().enumerate() {
            let base = at(&format!("/slosh/{i}"));
            let (analogy, mass, anchor, stiffness, (damping, law), length, initial, lambda) =
                match mode {
                    SloshMode::Msd {
                        mass,
                        position,
                        stiffness,
                        frequency_parameter,
                        damping,
                        initial,
                    } => {
                        p.bounded(&format!("{base}/position"), position, LENGTH, "m");
                        let k = match (stiffness, frequency_parameter) {
                            (Some(k), None) => {
                                let at = format!("{base}/stiffness");
                                if p.non_negative(&at, *k) {
                                    p.bounded(&at, &[*k], STIFFNESS, "N/m");
                                }
                                *k
                            }
                            (None, Some(lambda)) => {
                                p.positive(&format!("{base}/frequency_parameter"), *lambda);
                                // At t = 0; the run follows the acceleration from there.
                                *lambda * *mass * nominal.unwrap_or(0.0)
                            }
                            (Some(_), Some(_)) => {
                                p.push(
                                format!("{base}/frequency_parameter"),
                                "give `stiffness` (N/m, fixed) or `frequency_parameter` (1/m, following the acceleration), not both",
                            );
                                0.0
                            }
                            (None, None) => {
                                p.push(
                                    format!("{base}/stiffness"),
                                    "is required (N/m; or give `frequency_parameter` in 1/m)",
                                );
                                0.0
                            }
                        };
                        let lambda = stiffness
                            .is_none()
                            .then_some(*frequency_parameter)
                            .flatten();
                        let omega = if *mass > 0.0 { (k / mass).sqrt() } else { 0.0 };
                        let at = format!("{base}/damping");
                        (
                            Analogy::Msd,
                            *mass,
                            *position,
                            k,
                            explicit_damping(&mut p, &at, damping, *mass, omega, 1.0, laws),
                            0.0,
                            initial,
                            lambda,
                        )
                    }
                    SloshMode::Pendulum {
                        mass,
                        hinge,
                        length,
                        damping,
                        initial,
                    } => {
                        p.bounded(&format!("{base}/hinge"), hinge, LENGTH, "m");
                        p.positive_within(&format!("{base}/length"), *length, 0.0, LENGTH, "m");
                        let omega = (nominal.unwrap_or(0.0).max(0.0) / length).sqrt();
                        let omega = if omega.is_finite() { omega } else { 0.0 };
                        let at = format!("{base}/damping");
                        let scale = length * length;
                        (
                            Analogy::Pendulum,
                            *mass,
                            *hinge,
                            0.0,
                            explicit_damping(&mut p, &at, damping, *mass, omega, scale, laws),
                            *length,
                            initial,
                            None,
                        )
                    }
                    SloshMode::Mode {
                        mass,
                        frequency,
                        damping_ratio,
                        position,
                        initial,
                    } => {
                        p.bounded(&format!("{base}/position"), position, LENGTH, "m");
                        let w_ok = p.positive_within(
                            &format!("{base}/frequency"),
                            *frequency,
                            0.0,
                            FREQUENCY,
                            "rad/s",
                        );
                        let (ratio, law) = ratio_and_law(
                            &mut p,
                            &format!("{base}/damping_ratio"),
                            damping_ratio,
                            laws,
                        );
                        // A pendulum mapping without a nominal acceleration has its problem
                        // recorded already; any positive stand-in keeps the rest checkable.
                        let a = nominal.filter(|_| w_ok).unwrap_or(*frequency * *frequency);
                        let mut m =
                            Mode::mapped(mapping, *mass, *frequency, ratio, (*position).into(), a);
                        if nominal.is_none() {
                            // No acceleration to refer the frequency to: a fixed stiffness.
                            m.frequency_parameter = None;
                        }
                        (
                            m.analogy,
                            m.mass,
                            m.anchor.into(),
                            m.stiffness,
                            (m.damping, law),
                            m.length,
                            initial,
                            m.frequency_parameter,
                        )
                    }
                };
            p.positive_within(&format!("{base}/mass"), mass, MASS.0, MASS.1, "kg");
            let (displacement, velocity, direction) = initial
                .as_ref()
                .map(|i| (i.displacement, i.velocity, i.direction))
                .unwrap_or(([0.0; 2], [0.0; 2], None));
            let d_ok = p.bounded(
                &format!("{base}/initial/displacement"),
                &displacement,
                LENGTH,
                "m",
            );
            let v_ok = p.bounded(&format!("{base}/initial/velocity"), &velocity, SPEED, "m/s");
            let mut rod = None;
            if analogy != Analogy::Pendulum {
                if direction.is_some() {
                    p.push(
                        format!("{base}/initial/direction"),
                        "only a pendulum has a rod direction",
                    );
                }
            } else if d_ok && v_ok && length.is_finite() && length > 0.0 {
                rod = initial_rod(&mut p, &base, length, displacement, velocity, direction);
            }
            modes.push(Mode {
                analogy,
                mass,
                stiffness,
                damping,
                anchor: Vector3::from(anchor),
                length,
                frequency_parameter: lambda,
                displacement,
                velocity,
                rod,
                law,
            });
        }

        let flow = self.flow(&at, thrust_ok, &mut p);
        let thrust_profile = self
            .thrust
            .as_ref()
            .map(|t| t.magnitude.clone())
            .unwrap_or(Profile::Constant(0.0));
        let burnt_at_end = if self.duration.is_finite() && self.duration > 0.0 {
            flow.burnt(self.duration.min(MAX_DURATION), &thrust_profile)
        } else {
            0.0
        };
        let tank_mass: f64 = self
            .tanks
            .iter()
            .map(|t| t.liquid_mass)
            .filter(|m| m.is_finite())
            .sum();
        let reference = {
            let total = self.vehicle.mass + tank_mass + modes.iter().map(|m| m.mass).sum::<f64>();
            // An invalid profile (named above) is never evaluated: a table may lack its values.
            let a = if thrust_ok {
                thrust_profile.at(0.0) / total
            } else {
                0.0
            };
            if a.is_finite() { a } else { 0.0 }
        };
        let first_tank_mode = modes.len();
        let tank_analogy = self.model.as_ref().and_then(|m| m.analogy);
        let run = crate::model::tank::flight::TankRun {
            analogy: tank_analogy,
            flow: &flow,
            burnt_at_end,
            nominal_acceleration: reference,
            first_mode: first_tank_mode,
            laws,
            cancel,
        };
        let tanks = crate::model::tank::flight::build_tanks(&self.tanks, &run, &at, &mut p)
            .map_err(|_| NotBuilt::Cancelled)?;
        if modes.len() + tanks.iter().map(|(_, m)| m.len()).sum::<usize>() > MAX_MODES {
            p.push(
                at("/tanks"),
                format!("the slosh entries and the tanks' modes are more than {MAX_MODES}"),
            );
        }
        if !self.tanks.is_empty()
            && self.model.as_ref().and_then(|m| m.formulation) == Some(Formulation::Integrated)
        {
            p.push(
                at("/model/formulation"),
                "the integrated formulation with tanks is not built yet: its lumped body would need the draining mass too",
            );
        }
        if let Some(m) = self.model.as_ref()
            && m.lump.is_some()
            && m.formulation != Some(Formulation::Integrated)
        {
            p.push(
                at("/model/lump"),
                "applies to the integrated formulation only (`\"formulation\": \"integrated\"`)",
            );
        }
        let mut tank_models = Vec::with_capacity(tanks.len());
        for (model, tank_modes) in tanks {
            modes.extend(tank_modes);
            tank_models.push(model);
        }

        p.bounded(
            &at("/initial/position"),
            &self.initial.position,
            POSITION,
            "m",
        );
        p.bounded(
            &at("/initial/velocity"),
            &self.initial.velocity,
            SPEED,
            "m/s",
        );
        p.bounded(&at("/initial/rates"), &self.initial.rates, RATE, "rad/s");
        let mut attitude = UnitQuaternion::identity();
        if p.finite(&at("/initial/attitude"), &self.initial.attitude) {
            let [w, x, y, z] = self.initial.attitude;
            let q = Quaternion::new(w, x, y, z);
            if q.norm() <= 1e-12 {
                p.push(at("/initial/attitude"), "must be a non-zero quaternion");
            } else if (q.norm() - 1.0).abs() > ATTITUDE_NORM_TOLERANCE {
                p.push(
                    at("/initial/attitude"),
                    format!(
                        "must be a unit quaternion: its norm is {}, and only within {ATTITUDE_NORM_TOLERANCE} of 1 is it normalised",
                        q.norm()
                    ),
                );
            } else {
                attitude = UnitQuaternion::from_quaternion(q);
            }
        }
        let duration_ok = p.positive(&at("/duration"), self.duration);
        let interval_ok = p.positive(&at("/output_interval"), self.output_interval);
        if duration_ok && self.duration > MAX_DURATION {
            p.push(at("/duration"), format!("must be at most {MAX_DURATION} s"));
        }
        if duration_ok && interval_ok {
            if self.output_interval > self.duration {
                p.push(at("/output_interval"), "must not exceed the duration");
            } else if (self.duration / self.output_interval) > MAX_SAMPLES as f64 {
                p.push(
                    at("/output_interval"),
                    format!("gives more than {MAX_SAMPLES} samples over the duration"),
                );
            }
        }
        let initial_attitude = attitude.quaternion();
        let control = self.control.as_ref().and_then(|c| {
            crate::model::control::Control::from_section(
                c,
                [
                    initial_attitude.w,
                    initial_attitude.i,
                    initial_attitude.j,
                    initial_attitude.k,
                ],
                self.duration,
                &at,
                &mut p,
            )
        });
        if control.as_ref().is_some_and(|c| c.gimbal.is_some())
            && (direction - Vector3::x()).norm() > 1e-12
        {
            p.push(
                at("/thrust/direction"),
                "with control.gimbal the thrust axis is x_b, [1, 0, 0]: the gimbal turns the engine from it",
            );
        }
        let (terms, variant) = resolve_terms(self.model.as_ref(), &at("/model"), &mut p);
        let settings = Settings::from_options(
            self.integrator.as_ref(),
            Method::default_for(control.as_ref().and_then(|c| c.period)),
            &at("/integrator"),
            &mut p,
        );
        if settings.method == Method::Rk4
            && interval_ok
            && self.integrator.as_ref().and_then(|i| i.step).is_some()
            && settings.step > self.output_interval
        {
            p.push(
                at("/integrator/step"),
                format!(
                    "must not exceed the output interval ({} s): RK4 steps land on every sample, so a longer step would silently become the interval",
                    self.output_interval
                ),
            );
        }
        p.into_result()?;

        let thrust = self.thrust.as_ref();
        let dry = MassProperties {
            mass: self.vehicle.mass,
            cg: Vector3::from(self.vehicle.cg),
            inertia: Matrix3::from_fn(|r, c| self.vehicle.inertia[r][c]),
        };
        let burnt = crate::model::tank::flight::Burnt::new(
            &flow,
            &thrust.map_or(Profile::Constant(0.0), |t| t.magnitude.clone()),
        );
        let drain = crate::model::tank::flight::Drain {
            burnt,
            dry_sum: crate::model::tank::flight::RigidSum::of(&dry),
            base_mass: dry.mass + modes[..first_tank_mode].iter().map(|m| m.mass).sum::<f64>(),
        };
        let mut system = System {
            gravity: Vector3::from(self.gravity),
            mass: self.vehicle.mass,
            cg: Vector3::from(self.vehicle.cg),
            inertia: Matrix3::from_fn(|r, c| self.vehicle.inertia[r][c]),
            thrust_point: Vector3::from(thrust.map(|t| t.point).unwrap_or([0.0; 3])),
            thrust_direction: direction,
            thrust: thrust
                .map(|t| t.magnitude.clone())
                .unwrap_or(Profile::Constant(0.0)),
            torque: self.torque.clone().unwrap_or(Profile::Constant([0.0; 3])),
            modes,
            position: Vector3::from(self.initial.position),
            velocity: Vector3::from(self.initial.velocity),
            attitude,
            rates: Vector3::from(self.initial.rates),
            duration: self.duration,
            output_interval: self.output_interval,
            terms,
            variant,
            formulation: self
                .model
                .as_ref()
                .and_then(|m| m.formulation)
                .unwrap_or_default(),
            lump: self.model.as_ref().and_then(|m| m.lump).unwrap_or_default(),
            settings,
            control,
            tanks: tank_models,
            drain,
            flow,
            dry,
            tank_times: None,
        };
        if !system.tanks.is_empty() {
            let mut live = system.clone();
            system.tanks_at(0.0, &mut live);
            system.modes = live.modes;
            system.mass = live.mass;
            system.cg = live.cg;
            system.inertia = live.inertia;
            system.tank_times = system.time_table().map(std::sync::Arc::new);
        }
        Ok(system)
    }

    /// The engine's flow: `thrust.mass_flow`, or `thrust.isp`, checked.
    fn flow(
        &self,
        at: &dyn Fn(&str) -> String,
        thrust_ok: bool,
        p: &mut Problems,
    ) -> crate::model::tank::flight::Flow {
        use crate::model::tank::flight::Flow;
        let Some(thrust) = &self.thrust else {
            return Flow::None;
        };
        let flow = match (&thrust.mass_flow, thrust.isp) {
            (Some(_), Some(_)) => {
                p.push(at("/thrust/isp"), "give either mass_flow or isp, not both");
                Flow::None
            }
            (Some(rate), None) => {
                if check_profile(p, &at("/thrust/mass_flow"), rate, |v| vec![*v], true) {
                    Flow::Rate(rate.clone())
                } else {
                    Flow::None
                }
            }
            (None, Some(isp)) => {
                if p.positive(&at("/thrust/isp"), isp) && thrust_ok {
                    Flow::Isp(isp)
                } else {
                    Flow::None
                }
            }
            (None, None) => Flow::None,
        };
        if !matches!(flow, Flow::None) && self.tanks.is_empty() {
            let field = if thrust.isp.is_some() {
                "/thrust/isp"
            } else {
                "/thrust/mass_flow"
            };
            p.push(
                at(field),
                "drains the tanks, and the scenario has none: give `tanks`, or leave it out",
            );
        }
        flow
    }
}

/// A damping field's ratio and law: a constant ratio (checked ≥ 0 at `at`), or a law's `ζ₀` and,
/// when its slope is positive and `laws` keeps them, the law (its fields checked at `at/ratio`
/// and `at/slope`). A law of slope 0 is its constant ratio exactly.
fn ratio_and_law(
    p: &mut Problems,
    at: &str,
    damping: &ModeDamping,
    laws: bool,
) -> (f64, Option<AmplitudeLaw>) {
    match damping {
        ModeDamping::Constant(ratio) => {
            p.non_negative(at, *ratio);
            (*ratio, None)
        }
        ModeDamping::Law(l) => {
            let ratio_ok = p.non_negative(&format!("{at}/ratio"), l.ratio);
            let slope_ok = p.non_negative(&format!("{at}/slope"), l.slope);
            let law = (ratio_ok && slope_ok && l.slope > 0.0 && laws)
                .then_some(AmplitudeLaw::linear(l.ratio, l.slope, l.law));
            (l.ratio, law)
        }
    }
}

/// An explicit MSD's or pendulum's damping: its constant coefficient (checked ≥ 0 at `at`), or
/// its law with the coefficient of the law's linear part, `2 ζ₀ m ω · scale` (`ω` the mode's
/// natural frequency at the start; `scale` 1 for an MSD, `L²` for a pendulum's hinge).
fn explicit_damping(
    p: &mut Problems,
    at: &str,
    damping: &ModeDamping,
    mass: f64,
    omega: f64,
    scale: f64,
    laws: bool,
) -> (f64, Option<AmplitudeLaw>) {
    match damping {
        ModeDamping::Constant(c) => {
            p.non_negative(at, *c);
            (*c, None)
        }
        ModeDamping::Law(_) => {
            let (ratio, law) = ratio_and_law(p, at, damping, laws);
            (2.0 * ratio * mass * omega * scale, law)
        }
    }
}
