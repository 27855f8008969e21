//! One slosh mode as the model reads it (SI units, body frame), and the rigid body's mass
//! properties.

pub use crate::document::damping::LawKind;
use crate::document::scenario::AnalogyMap;
use crate::eom::slosh::Analogy;
use nalgebra::{Matrix3, RealField, Vector3, convert};

/// One slosh mode in SI units, body frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mode {
    /// MSD or pendulum.
    pub analogy: Analogy,
    /// `m` (kg).
    pub mass: f64,
    /// `k` (N/m); 0 for a pendulum. With a frequency parameter, the value at the time the
    /// system was last brought to ([`crate::model::System::tanks_at`]).
    pub stiffness: f64,
    /// An MSD's `λ` (1/m) when its stiffness follows the nominal axial acceleration,
    /// `k = m λ k3(t)`; `None`: the stiffness is fixed (or the mode is a tank's, whose tables
    /// carry it).
    pub frequency_parameter: Option<f64>,
    /// `c`: N·s/m for the MSD, the hinge's N·m·s/rad for a pendulum.
    pub damping: f64,
    /// MSD: `r`; pendulum: the hinge `h` (m, B).
    pub anchor: Vector3<f64>,
    /// Pendulum rod length `L` (m); 0 for an MSD.
    pub length: f64,
    /// Initial `(y, z)`.
    pub displacement: [f64; 2],
    /// Initial `(ẏ, ż)`.
    pub velocity: [f64; 2],
    /// A pendulum's initial rod direction (unit, B) when its chart must be centred on it: the rod
    /// starts beyond [`crate::model::dynamics::RECENTRE_AT`] or its direction was given. `None`: the
    /// identity chart, with `displacement` as its coordinates.
    pub rod: Option<Vector3<f64>>,
    /// A damping ratio that grows with the mode's amplitude; `None`: `damping` is the whole
    /// coefficient. With a law, `damping` is its linear part `2 m ω ζ₀` (ω at the start, as a
    /// constant ratio's coefficient is), what a linear analysis of the mode uses, and the law
    /// adds its growth with the amplitude ([`AmplitudeLaw::msd_growth`],
    /// [`AmplitudeLaw::pendulum_growth`]).
    pub law: Option<AmplitudeLaw>,
}

/// A damping ratio `ζ = ζ₀ + α A` that grows with the mode's amplitude `A`
/// ([`crate::document::damping`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AmplitudeLaw {
    /// `ζ₀`.
    pub ratio: f64,
    /// `α` (1/m).
    pub slope: f64,
    /// What `A` is.
    pub kind: LawKind,
}

impl AmplitudeLaw {
    /// What the law adds to an MSD's coefficient at its linear part `2 m ω ζ₀`, for a mode of
    /// `mass` and stiffness `k` (`ω² = k/m` now) whose lateral displacement and velocity have
    /// the squared norms `d2` and `v2`: `2 m α √(ω²|δ|² + |δ̇|²)` for the amplitude law (finite
    /// where `ω` is 0), `2 m ω α |δ|` for the instantaneous one. Written without a division,
    /// `2α √(m (k|δ|² + m|δ̇|²))` and `2α √(m k |δ|²)`: one square root is the whole cost.
    #[inline(always)]
    pub fn msd_growth<T: RealField + Copy>(&self, mass: T, k: T, d2: T, v2: T) -> T {
        let inner = match self.kind {
            LawKind::Amplitude => k * d2 + mass * v2,
            LawKind::Instantaneous => k * d2,
        };
        convert::<f64, T>(2.0 * self.slope) * (mass * inner).sqrt()
    }

    /// The same for a pendulum's hinge coefficient (the MSD's times `L²`), for a rod of
    /// `length` under the proper acceleration `k3` (`ω² = k3/L`): `2 m α L √(L (k3|δ|² + L|δ̇|²))`
    /// and `2 m α L √(L k3 |δ|²)`.
    #[inline(always)]
    pub fn pendulum_growth<T: RealField + Copy>(
        &self,
        mass: T,
        k3: T,
        length: T,
        d2: T,
        v2: T,
    ) -> T {
        let inner = match self.kind {
            LawKind::Amplitude => k3 * d2 + length * v2,
            LawKind::Instantaneous => k3 * d2,
        };
        convert::<f64, T>(2.0 * self.slope) * mass * length * (length * inner).sqrt()
    }
}

impl Mode {
    /// The natural frequency `ω` (rad/s) at the proper (axial) acceleration `a` (m/s²): an
    /// MSD's `√(k/m)`, a pendulum's `√(a/L)` (0 with the engine off, `a ≤ 0`); 0 for a mode with
    /// no mass (a dry tank's).
    pub fn natural_frequency(&self, a: f64) -> f64 {
        if self.mass == 0.0 {
            return 0.0;
        }
        match self.analogy {
            Analogy::Msd => (self.stiffness / self.mass).sqrt(),
            Analogy::Pendulum => (a.max(0.0) / self.length).sqrt(),
        }
    }

    /// The mode `map` makes of an analogy-neutral mode of `mass` (kg), `frequency` ω (rad/s), `damping_ratio`
    /// ζ and MSD point `position` (B), at nominal axial acceleration `a` (m/s²), at rest: the
    /// table above.
    pub fn mapped(
        map: AnalogyMap,
        mass: f64,
        frequency: f64,
        damping_ratio: f64,
        position: Vector3<f64>,
        a: f64,
    ) -> Mode {
        let w = frequency;
        let c_msd = 2.0 * damping_ratio * mass * w;
        let (analogy, stiffness, damping, anchor, length) = match map {
            AnalogyMap::Msd => (Analogy::Msd, mass * w * w, c_msd, position, 0.0),
            AnalogyMap::PendulumMassAligned | AnalogyMap::PendulumHingeAligned => {
                let length = a / (w * w);
                let hinge = if map == AnalogyMap::PendulumMassAligned {
                    position + Vector3::x() * length
                } else {
                    position
                };
                (
                    Analogy::Pendulum,
                    0.0,
                    c_msd * length * length,
                    hinge,
                    length,
                )
            }
        };
        Mode {
            analogy,
            mass,
            stiffness,
            damping,
            anchor,
            length,
            // An MSD's frequency follows the proper acceleration as the pendulum's does through
            // its length: `ω² = (ω₀²/a) k3(t)`, `ω₀` at the nominal acceleration `a`.
            frequency_parameter: (analogy == Analogy::Msd && a > 0.0).then(|| w * w / a),
            displacement: [0.0; 2],
            velocity: [0.0; 2],
            rod: None,
            law: None,
        }
    }

    /// The bob's initial velocity relative to B (pendulum with a `rod`): the lateral rate, and
    /// the axial part that keeps the rod's length (zero at the horizontal).
    pub fn initial_rod_velocity(&self) -> Vector3<f64> {
        let n = self.rod.unwrap_or(-Vector3::x());
        let [vy, vz] = self.velocity;
        let vx = if n.x.abs() > 1e-9 {
            -(n.y * vy + n.z * vz) / n.x
        } else {
            0.0
        };
        Vector3::new(vx, vy, vz)
    }

    /// The mass's neutral point in B (the MSD's `position`, a pendulum's `h − L x_b`): the
    /// generated kinematics at `q = 0`.
    pub fn neutral(&self) -> Vector3<f64> {
        let md = crate::eom::slosh::ModeInputs {
            m: self.mass,
            k: self.stiffness,
            c: self.damping,
            anchor: self.anchor,
            length: self.length,
            chart: Matrix3::identity(),
            y: 0.0,
            z: 0.0,
            y_dot: 0.0,
            z_dot: 0.0,
        };
        crate::eom::slosh::kinematics(self.analogy, &md).position
    }
}

/// Mass properties of a body: mass, centre of mass and inertia about it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MassProperties {
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in B (m).
    pub cg: Vector3<f64>,
    /// Inertia about the centre of mass, B axes (kg·m²).
    pub inertia: Matrix3<f64>,
}
