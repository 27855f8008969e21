//! One slosh mode as the model reads it (SI units, body frame), and the rigid body's mass
//! properties.

use crate::document::scenario::AnalogyMap;
use crate::eom::slosh::Analogy;
use nalgebra::{Matrix3, Vector3};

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
