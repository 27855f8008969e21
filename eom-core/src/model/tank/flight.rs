//! Tanks in a scenario (docs/tanks.md "Tanks in a scenario"): each tank's modes are slosh modes of the
//! full model whose parameters follow the fill and the axial acceleration, and the propellant the
//! engine burns drains the tanks.
//!
//! # What the equations carry, and what they leave out
//!
//! At every evaluation, at time `t`, the burnt propellant `M(t) = ∫₀ᵗ ṁ` (exact: the flow is a
//! piecewise-linear profile, or the thrust profile over `isp g₀`) leaves tank `i` its volume
//! `V_i = V_i(0) − s_i M(t)/ρ_i`; the tank's table (below) gives its modes' `λ_n`, masses and
//! heights and its fixed part, and the nominal axial acceleration `a = F(t)/m(t)` (thrust over the
//! current total mass) sets each MSD's stiffness `m_n λ_n a` and the damping (a pendulum's length
//! `1/λ_n` is geometric; its frequency follows `a` by itself). The rigid body is the dry vehicle
//! plus every tank's fixed liquid (mass `m_0` at `z_0` on the tank axis, with the transverse
//! inertia `I_0` and none about the axis: an inviscid liquid does not spin with its tank), so the
//! total mass is `m_dry + Σ ρ_i V_i` exactly.
//!
//! The equations are those of docs/model.md at the current masses: the engine's exhaust leaves with
//! the thrust, which already holds its momentum flux. Left out, as in the quasi-steady practice
//! of the slosh literature: the rates of the parameters (the relative velocity of a slosh mass
//! whose neutral point moves as the tank drains, `ż_n` ≈ mm/s; `ṁ_n`), the migration of the
//! rigid body's centre of mass and the rate of its inertia (`ċ`, `J̇ ω`), and the jet-damping
//! moment `−ṁ (r_e − c) × (ω × (r_e − c))` of the exhaust: for the bundled lander (7.6 kg/s at
//! ~2 m from the CG, 15 000 kg m²) its time constant is ~500 s against a 30–40 s burn.
//!
//! # The table
//!
//! The volumes a run visits are known before it starts (the flow is given), so each tank's table
//! spans just them, from the end of the run (or the dry level) to the start, in fill height: a
//! few tank solves and not-a-knot cubic splines through them, split where the wall changes curve
//! and graded towards a dome's apex ([`super::table`], which says where the nodes go and what
//! they hold). A run without flow has one node.

use super::geometry::VolumeCurve;
use super::geometry::Wall;
use super::solver::{Solver, discretisation_for};
use super::table::FillTable;
use crate::document::problems::Problems;
use crate::document::problems::bounds;
use crate::document::profile::Profile;
use crate::document::tank::{MAX_TANKS, TankAnalogy, TankEntry};
use crate::eom::slosh::Analogy;
use crate::model::mode::{AmplitudeLaw, LawKind, LawPower, MassProperties, Mode};
use nalgebra::{Matrix3, Vector3};

/// Standard gravity for `isp` (m/s²).
pub const G0: f64 = 9.80665;

/// Below this fraction of its volume a tank is dry: its modes are dropped, the rest of its liquid
/// rides with the rigid body.
pub(crate) const DRY_FRACTION: f64 = 0.01;

/// The mesh of a flight table: two radial degrees coarser than the tank document's, one graded
/// slab under the surface instead of two, and the deep slabs 0.75 R long instead of 0.5 R. A
/// table of one mode also takes three axial degrees fewer and a top slab 0.3 R deep (0.4 R):
/// only the first mode, the slowest to decay with depth, needs resolving under the surface.
///
/// Measured against the cylinder's closed forms at h/R 0.2–4: mode 1 to 3e-10 (one mode) and
/// modes 1–3 to 1e-7 (three; the one-mode mesh would give 1.5e-6 there); the document's mesh:
/// 7e-11 and 9e-8. Against a fine mesh (degrees 18 and 12) on the three-tank benchmark's spheres
/// and capsule across their fills, the one-mode mesh holds `λ₁` to 3e-8 and `m₁` to 6e-8, below
/// the table's interpolation error ([`super::table`]). Near full a sphere's corner singularity
/// rules: `m₁` 1.2e-5 off at 90 % full, 5e-5 at 95 % (the document's mesh, with two graded slabs:
/// 1e-6 and 3e-6).
pub fn table_discretisation(modes: usize) -> super::solver::Discretisation {
    let fine = discretisation_for(modes);
    let (axial_degree, surface_depth) = if modes == 1 {
        (fine.axial_degree - 3, 0.3)
    } else {
        (fine.axial_degree - 2, fine.surface_depth)
    };
    super::solver::Discretisation {
        radial_degree: fine.radial_degree - 2,
        axial_degree,
        surface_depth,
        surface_slabs: 1,
        slab: 0.75,
        ..fine
    }
}

/// What every tank of a run shares, held once by the system: the propellant burnt against
/// time, and the rigid body the tanks' liquid is added to.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Drain {
    /// The burnt mass against time.
    pub burnt: Burnt,
    /// The dry vehicle as a [`RigidSum`].
    pub dry_sum: RigidSum,
    /// The dry vehicle's mass plus the fixed `slosh` entries'.
    pub base_mass: f64,
}

/// The engine's propellant consumption.
#[derive(Clone, Debug, PartialEq)]
pub enum Flow {
    /// None: the tanks keep their liquid.
    None,
    /// `ṁ(t)` (kg/s).
    Rate(Profile<f64>),
    /// `ṁ = F(t)/(isp g₀)`, `isp` in s.
    Isp(f64),
}

/// `M(t) = ∫₀ᵗ ṁ` of a [`Flow`], with its integral at every knot kept, so that a lookup is one
/// binary search and one quadratic (it runs at every evaluation).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Burnt {
    /// Knot times from 0 (the flow held before the first knot and after the last).
    t: Vec<f64>,
    /// The rate at each knot (kg/s).
    rate: Vec<f64>,
    /// `M` at each knot (kg).
    total: Vec<f64>,
}

impl Burnt {
    /// The burnt mass of `flow` with the thrust `thrust`.
    pub fn new(flow: &Flow, thrust: &Profile<f64>) -> Self {
        let (profile, scale) = match flow {
            Flow::None => return Burnt::default(),
            Flow::Rate(rate) => (rate, 1.0),
            Flow::Isp(isp) => (thrust, 1.0 / (isp * G0)),
        };
        let mut t = vec![0.0];
        t.extend(profile.knots().iter().copied().filter(|&k| k > 0.0));
        let rate: Vec<f64> = t.iter().map(|&k| scale * profile.at(k)).collect();
        let mut total = vec![0.0];
        for i in 1..t.len() {
            total.push(total[i - 1] + 0.5 * (rate[i - 1] + rate[i]) * (t[i] - t[i - 1]));
        }
        Burnt { t, rate, total }
    }

    /// `M(t)` (kg), `t ≥ 0`.
    #[inline]
    pub fn at(&self, t: f64) -> f64 {
        self.segment(t).map_or(0.0, |(i, dt, slope)| {
            self.total[i] + dt * (self.rate[i] + 0.5 * slope * dt)
        })
    }

    /// `ṁ(t)` (kg/s), `t ≥ 0`.
    pub fn rate(&self, t: f64) -> f64 {
        self.segment(t)
            .map_or(0.0, |(i, dt, slope)| self.rate[i] + slope * dt)
    }

    /// The knot interval of `t`: its index, `t` less its start, and the rate's slope in it (none
    /// after the last knot, where the rate is held). `None` without flow.
    #[inline]
    fn segment(&self, t: f64) -> Option<(usize, f64, f64)> {
        if self.t.is_empty() {
            return None;
        }
        let i = self.t.partition_point(|&k| k <= t).max(1) - 1;
        let slope = if i + 1 < self.t.len() {
            (self.rate[i + 1] - self.rate[i]) / (self.t[i + 1] - self.t[i])
        } else {
            0.0
        };
        Some((i, t - self.t[i], slope))
    }
}

impl Flow {
    /// Propellant burnt since t = 0 (kg), `thrust` the thrust magnitude (exact; at every
    /// evaluation the system uses its [`Burnt`] instead).
    pub fn burnt(&self, t: f64, thrust: &Profile<f64>) -> f64 {
        match self {
            Flow::None => 0.0,
            Flow::Rate(rate) => rate.integral(t),
            Flow::Isp(isp) => thrust.integral(t) / (isp * G0),
        }
    }
}

/// How a tank's damping ratio follows the fill and the acceleration.
#[derive(Clone, Copy, Debug, PartialEq)]
enum DampingLaw {
    /// A fixed ratio.
    Ratio(f64),
    /// A correlation: the table's ratio at `reference` (m/s²) times `(a/reference)^(−exponent)`.
    Correlation { reference: f64, exponent: f64 },
}

/// A validated tank of a [`crate::model::system::System`].
#[derive(Clone, Debug, PartialEq)]
pub struct TankModel {
    /// Its name (`tank-i` when the document gave none).
    pub name: String,
    /// Datum point in B (m).
    pub datum: Vector3<f64>,
    /// Unit axis in B.
    pub axis: Vector3<f64>,
    /// Liquid density (kg/m³).
    pub density: f64,
    /// Liquid volume at t = 0 (m³).
    pub initial_volume: f64,
    /// Tank volume (m³).
    pub tank_volume: f64,
    /// Share of the flow.
    pub share: f64,
    /// MSD or pendulum.
    pub analogy: Analogy,
    /// Number of modes.
    pub modes: usize,
    /// Index of its first mode in the system's modes.
    pub first_mode: usize,
    /// A pendulum hinged at the spring height `z_n` (case (b), `model.analogy`
    /// `pendulum-hinge-aligned`) instead of at `z_n + L_n` (the tank's own, case (a)).
    pub hinge_at_spring: bool,
    /// Height of the liquid's centre of mass at the dry level (where a puddle rides).
    dry_cg: f64,
    damping: DampingLaw,
    /// How the modes' damping grows with their amplitude.
    growth: Growth,
    /// Series against the fill height: `λ_n` (N), `m_n/ρ` (N), `z_n` (N), `η_n/δ_n` (N),
    /// `m_0/ρ`, `m_0 z_0/ρ`, `I_0/ρ`, `ζ` (at the reference acceleration), the free surface's
    /// radius.
    table: FillTable,
    /// The fill height of a volume.
    heights: VolumeCurve,
    /// The volumes inside the table's range where it is split (the wall's joints): the run's
    /// time table breaks where a fill crosses one.
    pub joints: Vec<f64>,
    /// The volumes inside the table's range at a ring baffle's height, where the modes'
    /// damping jumps (a ring above the surface adds nothing): breakpoints too.
    pub rings: Vec<f64>,
}

/// How a tank's modes' damping grows with their amplitude.
#[derive(Clone, Debug, PartialEq)]
enum Growth {
    /// Not at all, or by a law of fixed slope the modes carry ([`Mode::law`]).
    Fixed,
    /// By ring baffles (height above the datum, width): Miles' `κ √A` of
    /// [`super::damping`], `κ` following the fill.
    Baffles {
        /// `(height, width)` of every ring (m).
        rings: Vec<(f64, f64)>,
        /// Coogan's factor on the exponent.
        factor: f64,
    },
}

impl TankModel {
    /// Takes the analogy a scenario's `model.analogy` asks of every tank (a compare variant's
    /// MSD, pendulum case (a) or case (b)), over the tank's own.
    fn map_analogy(&mut self, map: crate::document::scenario::AnalogyMap, modes: &mut [Mode]) {
        use crate::document::scenario::AnalogyMap;
        (self.analogy, self.hinge_at_spring) = match map {
            AnalogyMap::Msd => (Analogy::Msd, false),
            AnalogyMap::PendulumMassAligned => (Analogy::Pendulum, false),
            AnalogyMap::PendulumHingeAligned => (Analogy::Pendulum, true),
        };
        for m in modes {
            m.analogy = self.analogy;
        }
    }

    /// Series per node.
    fn series(modes: usize) -> usize {
        4 * modes + 5
    }

    /// The liquid depth at `volume` (exact: the root of the wall's volume cubic), from a guess
    /// when there is one (the depth a moment before).
    pub fn height(&self, volume: f64, guess: Option<f64>) -> f64 {
        self.heights.height_near(volume, guess)
    }

    /// At `volume`: the width in height of the table interval the fill is in, and the free
    /// surface's area (the fill's rate is the outflow over it); `None` when dry or on a
    /// one-node table.
    pub fn table_interval(&self, volume: f64) -> Option<(f64, f64)> {
        if volume < DRY_FRACTION * self.tank_volume {
            return None;
        }
        let h = self.heights.height(volume);
        let width = self.table.interval_width(h)?;
        Some((width, self.heights.area(h)))
    }

    /// The liquid volume at `burnt` kg burnt in all.
    #[inline]
    pub fn volume(&self, burnt: f64) -> f64 {
        (self.initial_volume - self.share * burnt / self.density).max(0.0)
    }

    /// Writes the tank's modes (at `modes[first_mode..]`) and adds its fixed liquid — its mass at
    /// its height on the axis, with its transverse inertia — to `rigid`, for `burnt` kg burnt in
    /// all and the axial acceleration `a`. A dry tank's modes get no mass, and its last liquid
    /// rides in `rigid`.
    pub fn apply(&self, burnt: f64, a: f64, modes: &mut [Mode], rigid: &mut RigidSum) {
        let volume = self.volume(burnt);
        let rho = self.density;
        let dry = volume < DRY_FRACTION * self.tank_volume;
        let targets = &mut modes[self.first_mode..self.first_mode + self.modes];
        if dry {
            for m in targets.iter_mut() {
                m.mass = 0.0;
                m.stiffness = 0.0;
                m.damping = 0.0;
            }
            rigid.add(
                rho * volume,
                self.datum + self.axis * self.dry_cg,
                0.0,
                &self.axis,
            );
            return;
        }
        let n = self.modes;
        let mut v = [0.0; 4 * crate::document::tank::MAX_MODES + 5];
        let h = self.heights.height(volume);
        self.table.eval(h, &mut v);
        let zeta = match self.damping {
            DampingLaw::Ratio(r) => r,
            DampingLaw::Correlation {
                reference,
                exponent,
            } => {
                if a > 0.0 {
                    let x = reference / a;
                    // (a/reference)^(−1/4) by two roots: the cylinder laws' exponent.
                    let factor = if exponent == 0.25 {
                        x.sqrt().sqrt()
                    } else {
                        x.powf(exponent)
                    };
                    v[4 * n + 3] * factor
                } else {
                    0.0
                }
            }
        };
        // Miles' rings, per square root of the wave: the same for every mode.
        let radius = v[4 * n + 4];
        let miles = match &self.growth {
            Growth::Baffles { rings, factor } => {
                let rings = rings.iter().map(|&(z, w)| (h - z, w));
                super::damping::miles(rings, radius, *factor)
            }
            Growth::Fixed => 0.0,
        };
        for (k, m) in targets.iter_mut().enumerate() {
            let (lambda, mass, z) = (v[k], rho * v[n + k], v[2 * n + k]);
            if let (Growth::Baffles { .. }, Some(law)) = (&self.growth, m.law.as_mut()) {
                // ζ = ζ₀ + miles · (η/R)^{1/2}, η = (η/δ) A (ζ₀ is the linear part, `damping`).
                law.slope = miles * (v[3 * n + k] / radius).sqrt();
            }
            let omega = (lambda * a.max(0.0)).sqrt();
            let c = 2.0 * zeta * mass * omega;
            m.mass = mass;
            match self.analogy {
                Analogy::Msd => {
                    m.stiffness = mass * lambda * a.max(0.0);
                    m.damping = c;
                    m.anchor = self.datum + self.axis * z;
                    m.length = 0.0;
                }
                Analogy::Pendulum => {
                    let length = 1.0 / lambda;
                    m.stiffness = 0.0;
                    m.damping = c * length * length;
                    let hinge = if self.hinge_at_spring { z } else { z + length };
                    m.anchor = self.datum + self.axis * hinge;
                    m.length = length;
                }
            }
        }
        let (m0, moment, i0) = (rho * v[4 * n], rho * v[4 * n + 1], rho * v[4 * n + 2]);
        rigid.add(m0, self.datum + self.axis * (moment / m0), i0, &self.axis);
    }
}

/// Mass properties being summed: mass, first moment and inertia about O (B).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RigidSum {
    mass: f64,
    moment: Vector3<f64>,
    /// Inertia about O.
    inertia: Matrix3<f64>,
}

impl RigidSum {
    /// A body of `props`.
    pub fn of(props: &MassProperties) -> Self {
        let mut s = RigidSum::default();
        s.add_body(props.mass, props.cg, &props.inertia);
        s
    }

    fn add_body(&mut self, mass: f64, at: Vector3<f64>, inertia: &Matrix3<f64>) {
        self.mass += mass;
        self.moment += at * mass;
        self.inertia +=
            inertia + (Matrix3::identity() * at.norm_squared() - at * at.transpose()) * mass;
    }

    /// Adds a mass at `at` with the transverse inertia `i0` about `axis` (none about it; the
    /// axis is x_b, the only one built).
    #[inline]
    pub fn add(&mut self, mass: f64, at: Vector3<f64>, i0: f64, axis: &Vector3<f64>) {
        debug_assert!((axis - Vector3::x()).norm() < 1e-12);
        if mass > 0.0 {
            let (x, y, z) = (at.x, at.y, at.z);
            self.mass += mass;
            self.moment += at * mass;
            let j = &mut self.inertia;
            j[(0, 0)] += mass * (y * y + z * z);
            j[(1, 1)] += i0 + mass * (x * x + z * z);
            j[(2, 2)] += i0 + mass * (x * x + y * y);
            let (xy, xz, yz) = (-mass * x * y, -mass * x * z, -mass * y * z);
            j[(0, 1)] += xy;
            j[(1, 0)] += xy;
            j[(0, 2)] += xz;
            j[(2, 0)] += xz;
            j[(1, 2)] += yz;
            j[(2, 1)] += yz;
        }
    }

    /// The sum as mass, centre of mass and inertia about it.
    pub fn properties(&self) -> MassProperties {
        let cg = self.moment / self.mass;
        let shift = (Matrix3::identity() * cg.norm_squared() - cg * cg.transpose()) * self.mass;
        MassProperties {
            mass: self.mass,
            cg,
            inertia: self.inertia - shift,
        }
    }
}

/// What the tanks' tables need to know of the run.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TankRun<'a> {
    /// The scenario's `model.analogy`, which maps every tank when given.
    pub analogy: Option<crate::document::scenario::AnalogyMap>,
    /// The engine's flow.
    pub flow: &'a Flow,
    /// Propellant burnt by the end of the run (kg): where the tables stop.
    pub burnt_at_end: f64,
    /// Axial acceleration at t = 0 (m/s²): the damping correlations' reference.
    pub nominal_acceleration: f64,
    /// Index of the first tank's first mode in the system's modes.
    pub first_mode: usize,
    /// Whether damping laws grow with the amplitude (`model.nonlinear_damping`, default true):
    /// false keeps every tank's linear part.
    pub laws: bool,
    /// Raised when the work is no longer wanted: checked before each tank's table (a table of
    /// a 200-point profile drained from full takes some tens of milliseconds).
    pub cancel: Option<&'a std::sync::atomic::AtomicBool>,
}

/// The tanks' tables were not built: the run's cancellation flag was raised.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Cancelled;

/// Checks the scenario's tanks and builds their models (their modes are appended to `modes`,
/// the first one at `modes.len()`): the flow `flow`, `burnt_at_end` kg burnt by the end of the
/// run. `at` makes pointers.
pub(crate) fn build_tanks(
    entries: &[TankEntry],
    run: &TankRun<'_>,
    at: &dyn Fn(&str) -> String,
    p: &mut Problems,
) -> Result<Vec<(TankModel, Vec<Mode>)>, Cancelled> {
    let TankRun {
        analogy,
        flow,
        burnt_at_end,
        nominal_acceleration,
        first_mode,
        laws,
        cancel,
    } = *run;
    if entries.len() > MAX_TANKS {
        p.push(
            at("/tanks"),
            format!("at most {MAX_TANKS} tanks, found {}", entries.len()),
        );
        return Ok(Vec::new());
    }
    let mut checked = Vec::new();
    let shares: f64 = entries.iter().map(|e| e.outflow).sum();
    if !matches!(flow, Flow::None) && !entries.is_empty() && (shares - 1.0).abs() > 1e-9 {
        p.push(
            at("/tanks"),
            format!("the tanks' outflow shares must sum to 1 when the engine burns propellant, found {shares}"),
        );
    }
    for (i, e) in entries.iter().enumerate() {
        let base = at(&format!("/tanks/{i}"));
        let before = p.0.len();
        let shape_ok = e.shape.check(p, &format!("{base}/shape"));
        p.bounded(
            &format!("{base}/position"),
            &e.position,
            bounds::LENGTH,
            "m",
        );
        if p.finite(&format!("{base}/axis"), &e.axis)
            && (Vector3::from(e.axis).normalize() - Vector3::x()).norm() > 1e-12
        {
            p.push(
                format!("{base}/axis"),
                "only tanks along the thrust axis, [1, 0, 0], are built: the slosh modes are lateral to x_b",
            );
        }
        let rho_ok = p.positive_within(
            &format!("{base}/density"),
            e.density,
            0.0,
            bounds::DENSITY,
            "kg/m³",
        );
        let mass_ok = p.positive_within(
            &format!("{base}/liquid_mass"),
            e.liquid_mass,
            0.0,
            bounds::MASS.1,
            "kg",
        );
        if !(1..=crate::document::tank::MAX_MODES).contains(&e.modes) {
            p.push(
                format!("{base}/modes"),
                format!(
                    "must be 1 to {}, found {}",
                    crate::document::tank::MAX_MODES,
                    e.modes
                ),
            );
        }
        if !(e.outflow.is_finite() && (0.0..=1.0).contains(&e.outflow)) {
            p.push(
                format!("{base}/outflow"),
                format!("must be in [0, 1], found {}", e.outflow),
            );
        }
        if let (Some(d), true) = (&e.damping, shape_ok) {
            d.check(p, &format!("{base}/damping"), &e.shape);
        }
        if shape_ok && rho_ok && mass_ok {
            let wall = Wall::of(&e.shape);
            let tank_volume = wall.moments_below(wall.top()).volume;
            let v0 = e.liquid_mass / e.density;
            if v0 >= tank_volume {
                p.push(
                    format!("{base}/liquid_mass"),
                    format!(
                        "must be less than the tank full, {} kg",
                        tank_volume * e.density
                    ),
                );
            } else if v0 < DRY_FRACTION * tank_volume {
                p.push(
                    format!("{base}/liquid_mass"),
                    format!(
                        "leaves the tank below {} % full, where it counts as dry: give the liquid as part of the vehicle",
                        DRY_FRACTION * 100.0
                    ),
                );
            } else if wall.radius_at(wall.height_of_volume(v0)) <= 0.0 {
                p.push(format!("{base}/liquid_mass"), "leaves no free surface");
            }
        }
        if p.0.len() == before {
            checked.push((i, e));
        }
    }
    if p.0.iter().any(|e| e.pointer.starts_with(&at("/tanks"))) {
        return Ok(Vec::new());
    }
    // The tables are built one tank after the other, on the caller's thread: a second thread
    // for every other tank (tried) no longer pays for its start now that a table costs a few
    // tenths of a millisecond, and a campaign's runs already fill the cores.
    let mut firsts = Vec::with_capacity(checked.len());
    let mut next = first_mode;
    for (_, e) in &checked {
        firsts.push(next);
        next += e.modes;
    }
    let build = |(i, e): &(usize, &TankEntry), first: usize| {
        let mut model = build_one(*i, e, burnt_at_end, nominal_acceleration, first, laws);
        if let (Some(map), Ok((m, modes))) = (analogy, model.as_mut()) {
            m.map_analogy(map, modes);
        }
        (*i, model)
    };
    let mut out = Vec::new();
    for (c, &f) in checked.iter().zip(&firsts) {
        if cancel.is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed)) {
            return Err(Cancelled);
        }
        match build(c, f) {
            (_, Ok(m)) => out.push(m),
            (i, Err(error)) => p.push(at(&format!("/tanks/{i}/shape")), error),
        }
    }
    Ok(out)
}

fn build_one(
    index: usize,
    e: &TankEntry,
    burnt_at_end: f64,
    reference: f64,
    first_mode: usize,
    laws: bool,
) -> Result<(TankModel, Vec<Mode>), String> {
    let wall = Wall::of(&e.shape);
    let tank_volume = wall.moments_below(wall.top()).volume;
    let v0 = e.liquid_mass / e.density;
    let dry = DRY_FRACTION * tank_volume;
    let v_end = (v0 - e.outflow * burnt_at_end / e.density).max(dry);
    let heights = wall.volume_curve();
    let (lowest, highest) = if v0 - v_end <= 1e-12 * tank_volume {
        let h = heights.height(v0);
        (h, h)
    } else {
        (heights.height(v_end), heights.height(v0))
    };
    let pieces = super::table::nodes(&wall, lowest, highest);
    let mut nodes: Vec<f64> = pieces.iter().flatten().copied().collect();
    // Neighbouring pieces share the node on their joint: one solve.
    nodes.dedup();
    let solver = Solver::for_fills(wall.clone(), table_discretisation(e.modes), lowest, highest);
    let reference = if reference > 0.0 { reference } else { 1.0 };
    let fills = solver
        .solve_rising(&nodes, e.modes)
        .map_err(|err| err.to_string())?;
    let rows: Result<Vec<Vec<f64>>, String> = fills
        .iter()
        .map(|m| {
            let h = m.height;
            let mut row = Vec::with_capacity(TankModel::series(e.modes));
            row.extend(&m.lambda);
            row.extend(&m.mass);
            row.extend(&m.spring_height);
            row.extend(&m.wave);
            let slosh: f64 = m.mass.iter().sum();
            let moment: f64 = m
                .mass
                .iter()
                .zip(&m.spring_height)
                .map(|(v, z)| v * z)
                .sum();
            let second: f64 = m
                .mass
                .iter()
                .zip(&m.spring_height)
                .map(|(v, z)| v * z * z)
                .sum();
            let v_fixed = m.volume - slosh;
            let moment_fixed = m.volume * m.cg_height - moment;
            let z0 = moment_fixed / v_fixed;
            row.push(v_fixed);
            row.push(moment_fixed);
            row.push(m.lid_inertia - v_fixed * z0 * z0 - second);
            row.push(
                e.damping
                    .as_ref()
                    .map_or(0.0, |d| super::damping::ratio(d, &e.shape, h, reference)),
            );
            row.push(m.surface_radius);
            Ok(row)
        })
        .collect();
    let table = FillTable::new(&pieces, &nodes, &rows?);
    let joints = wall
        .joints_between(lowest, highest)
        .iter()
        .map(|&z| wall.moments_below(z).volume)
        .collect();
    let damping = match &e.damping {
        Some(d) if d.correlation.is_some() => DampingLaw::Correlation {
            reference,
            exponent: super::damping::acceleration_exponent(d, &e.shape),
        },
        Some(d) => DampingLaw::Ratio(d.ratio.unwrap_or(0.0)),
        None => DampingLaw::Ratio(0.0),
    };
    // The growth with the amplitude: a law of fixed slope (the modes carry it), or rings fixed
    // in the tank (`depth` below the surface at t = 0), whose slope the fill sets.
    let h0 = heights.height(v0);
    let (growth, law) = match e.damping.as_ref().filter(|_| laws) {
        Some(d) if d.baffles.is_some() => {
            let rings: Vec<(f64, f64)> = (d.baffles.iter().flatten())
                .map(|r| {
                    (
                        r.height.unwrap_or_else(|| h0 - r.depth.unwrap_or(0.0)),
                        r.width,
                    )
                })
                .collect();
            let law = AmplitudeLaw {
                ratio: 0.0,
                slope: 0.0,
                kind: LawKind::Amplitude,
                power: LawPower::SquareRoot,
            };
            let growth = Growth::Baffles {
                rings,
                factor: d.coogan_factor.unwrap_or(1.0),
            };
            (growth, Some(law))
        }
        Some(d) => {
            let law = d.slope.zip(d.law).filter(|(a, _)| *a > 0.0);
            let law = law.map(|(a, kind)| AmplitudeLaw::linear(d.ratio.unwrap_or(0.0), a, kind));
            (Growth::Fixed, law)
        }
        None => (Growth::Fixed, None),
    };
    // A ring's height is where the fill's damping jumps: a breakpoint of the run.
    let rings = match &growth {
        Growth::Baffles { rings, .. } => rings
            .iter()
            .filter(|(z, _)| *z > lowest && *z < highest)
            .map(|&(z, _)| wall.moments_below(z).volume)
            .collect(),
        Growth::Fixed => Vec::new(),
    };
    let dry_h = heights.height(dry);
    let dry_moments = wall.moments_below(dry_h);
    let model = TankModel {
        name: e.name.clone().unwrap_or_else(|| format!("tank-{index}")),
        datum: Vector3::from(e.position),
        axis: Vector3::x(),
        density: e.density,
        initial_volume: v0,
        tank_volume,
        share: e.outflow,
        analogy: match e.analogy {
            TankAnalogy::Msd => Analogy::Msd,
            TankAnalogy::Pendulum => Analogy::Pendulum,
        },
        modes: e.modes,
        first_mode,
        hinge_at_spring: false,
        dry_cg: dry_moments.z / dry_moments.volume,
        damping,
        growth,
        table,
        heights,
        joints,
        rings,
    };
    let blank = Mode {
        analogy: model.analogy,
        mass: 0.0,
        stiffness: 0.0,
        damping: 0.0,
        anchor: Vector3::zeros(),
        length: 0.0,
        frequency_parameter: None,
        displacement: [0.0; 2],
        velocity: [0.0; 2],
        rod: None,
        law,
    };
    Ok((model, vec![blank; e.modes]))
}
