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

/// A damping ratio `ζ = ζ₀ + α A^p` that grows with the mode's amplitude `A`
/// ([`crate::document::damping`]): `p = 1` for a slosh entry's law, `p = ½` for a tank's ring
/// baffles (Miles: `ζ ∝ (η/R)^{1/2}`, [`crate::model::tank::damping::miles`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AmplitudeLaw {
    /// `ζ₀`.
    pub ratio: f64,
    /// `α` (1/m, or 1/√m for `p = ½`).
    pub slope: f64,
    /// What `A` is.
    pub kind: LawKind,
    /// The power `p` of the amplitude.
    pub power: LawPower,
}

/// The power of the amplitude in a damping law.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LawPower {
    /// `ζ₀ + α A`.
    #[default]
    Linear,
    /// `ζ₀ + α √A` (ring baffles).
    SquareRoot,
}

impl LawPower {
    /// The exponent `p`.
    pub fn exponent(self) -> f64 {
        match self {
            LawPower::Linear => 1.0,
            LawPower::SquareRoot => 0.5,
        }
    }

    /// The first harmonic of the instantaneous law `A = |δ|` on a planar cycle `δ = A sin ωt`:
    /// its equivalent ratio is `ζ₀ + c_p α A^p` with `c_p = ∫|sin|^p cos² / ∫cos²` over a
    /// period, `2B((p+1)/2, 3/2)/π`: `4/(3π)` for `p = 1`, `2B(3/4, 3/2)/π` for `p = ½`.
    pub fn describing_factor(self) -> f64 {
        match self {
            LawPower::Linear => 4.0 / (3.0 * std::f64::consts::PI),
            // 2 Γ(3/4) Γ(3/2) / (π Γ(9/4)).
            LawPower::SquareRoot => 0.610_207_810_801_450_7,
        }
    }
}

impl AmplitudeLaw {
    /// The law `ζ₀ + α A` of a slosh entry.
    pub fn linear(ratio: f64, slope: f64, kind: LawKind) -> Self {
        AmplitudeLaw {
            ratio,
            slope,
            kind,
            power: LawPower::Linear,
        }
    }

    /// The amplitude `A*` at which the law's equivalent ratio on a cycle reaches `required`,
    /// `None` when it never does (no growth) or needs none (`ζ₀ ≥ required`): `((ζ_req − ζ₀)/α)^{1/p}`
    /// for the amplitude law, `((ζ_req − ζ₀)/(c_p α))^{1/p}` for the instantaneous one
    /// ([`LawPower::describing_factor`]).
    pub fn limit_cycle(&self, required: f64) -> Option<f64> {
        let x = (required - self.ratio) / self.slope;
        let x = match (self.kind, self.power) {
            (LawKind::Amplitude, _) => x,
            // 1/c₁ = 3π/4, written so.
            (LawKind::Instantaneous, LawPower::Linear) => 0.75 * std::f64::consts::PI * x,
            (LawKind::Instantaneous, power) => x / power.describing_factor(),
        };
        let a = match self.power {
            LawPower::Linear => x,
            LawPower::SquareRoot => x * x,
        };
        (self.slope > 0.0 && x > 0.0 && x.is_finite()).then_some(a)
    }

    /// What the law adds to an MSD's coefficient at its linear part `2 m ω ζ₀`, for a mode of
    /// `mass` and stiffness `k` (`ω² = k/m` now) whose lateral displacement and velocity have
    /// the squared norms `d2` and `v2`: `2 m ω α A^p`, with `ω A = √(ω²|δ|² + |δ̇|²)` for the
    /// amplitude law (finite where `ω` is 0) and `|δ|` for the instantaneous one. Written without
    /// a division, with `I = k|δ|² + m|δ̇|²` (amplitude) or `k|δ|²` (instantaneous):
    /// `2α √(m I)` for `p = 1`, `2α √(m √(k I))` for `p = ½` — one square root or two.
    #[inline(always)]
    pub fn msd_growth<T: RealField + Copy>(&self, mass: T, k: T, d2: T, v2: T) -> T {
        let inner = match self.kind {
            LawKind::Amplitude => k * d2 + mass * v2,
            LawKind::Instantaneous => k * d2,
        };
        let root = match self.power {
            LawPower::Linear => (mass * inner).sqrt(),
            LawPower::SquareRoot => (mass * (k * inner).sqrt()).sqrt(),
        };
        convert::<f64, T>(2.0 * self.slope) * root
    }

    /// The same for a pendulum's hinge coefficient (the MSD's times `L²`), for a rod of
    /// `length` under the proper acceleration `k3` (`ω² = k3/L`): with `I = k3|δ|² + L|δ̇|²`
    /// (amplitude) or `k3|δ|²` (instantaneous), `2 m α L √(L I)` for `p = 1` and
    /// `2 m α L √(L √(k3 I))` for `p = ½`.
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
        let root = match self.power {
            LawPower::Linear => (length * inner).sqrt(),
            LawPower::SquareRoot => (length * (k3 * inner).sqrt()).sqrt(),
        };
        convert::<f64, T>(2.0 * self.slope) * mass * length * root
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn laws() -> impl Iterator<Item = AmplitudeLaw> {
        [LawKind::Amplitude, LawKind::Instantaneous]
            .into_iter()
            .flat_map(|kind| {
                [LawPower::Linear, LawPower::SquareRoot].map(|power| AmplitudeLaw {
                    ratio: 3e-4,
                    slope: 0.07,
                    kind,
                    power,
                })
            })
    }

    /// `A` by its definition (docs/model.md): the envelope `√(|δ|² + |δ̇|²/ω²)` or `|δ|`.
    fn amplitude(law: &AmplitudeLaw, omega: f64, d2: f64, v2: f64) -> f64 {
        match law.kind {
            LawKind::Amplitude => (d2 + v2 / (omega * omega)).sqrt(),
            LawKind::Instantaneous => d2.sqrt(),
        }
    }

    /// The division-free growth is `2 m ω α A^p` (an MSD's) and `L²` times it at a pendulum's
    /// hinge (`ω² = k3/L`), for both kinds and powers.
    #[test]
    fn the_growth_is_two_m_omega_alpha_a_to_the_p() {
        let (m, k, d2, v2): (f64, f64, f64, f64) = (1503.0, 4461.0, 0.031, 0.052);
        let (k3, length): (f64, f64) = (1.625, 0.547);
        for law in laws() {
            let p = law.power.exponent();
            let omega = (k / m).sqrt();
            let want = 2.0 * m * omega * law.slope * amplitude(&law, omega, d2, v2).powf(p);
            let got = law.msd_growth(m, k, d2, v2);
            assert!((got / want - 1.0).abs() < 1e-14, "{law:?}: {got} {want}");
            let omega = (k3 / length).sqrt();
            let want = 2.0
                * m
                * omega
                * law.slope
                * amplitude(&law, omega, d2, v2).powf(p)
                * length
                * length;
            let got = law.pendulum_growth(m, k3, length, d2, v2);
            assert!((got / want - 1.0).abs() < 1e-14, "{law:?}: {got} {want}");
        }
    }

    /// `c_p` is the first harmonic of `|sin|^p` against `cos²` (Simpson's rule over a period; at
    /// `p = ½` its error falls only as `h^{3/2}`, below 1e-9 here).
    #[test]
    fn the_describing_factor_is_the_first_harmonic() {
        for power in [LawPower::Linear, LawPower::SquareRoot] {
            let n = 2_000_000;
            let h = 2.0 * PI / n as f64;
            let f = |t: f64| t.sin().abs().powf(power.exponent()) * t.cos().powi(2);
            let sum: f64 = (0..=n)
                .map(|i| {
                    let w = if i == 0 || i == n {
                        1.0
                    } else if i % 2 == 1 {
                        4.0
                    } else {
                        2.0
                    };
                    w * f(i as f64 * h)
                })
                .sum();
            let c = sum * h / 3.0 / PI;
            assert!(
                (c - power.describing_factor()).abs() < 1e-8,
                "{power:?}: {c}"
            );
        }
    }

    /// The limit cycle puts the equivalent ratio `ζ₀ + c α A^p` at the required one, and there
    /// is none without growth or need.
    #[test]
    fn the_limit_cycle_meets_the_required_ratio() {
        for law in laws() {
            let a = law.limit_cycle(0.01157).unwrap();
            let c = match law.kind {
                LawKind::Amplitude => 1.0,
                LawKind::Instantaneous => law.power.describing_factor(),
            };
            let zeta = law.ratio + c * law.slope * a.powf(law.power.exponent());
            assert!((zeta - 0.01157).abs() < 1e-15, "{law:?}");
            assert_eq!(law.limit_cycle(2e-4), None);
            assert_eq!(
                AmplitudeLaw { slope: 0.0, ..law }.limit_cycle(0.01157),
                None
            );
        }
        let linear = AmplitudeLaw::linear(0.0, 0.1, LawKind::Instantaneous);
        assert!((linear.limit_cycle(0.01).unwrap() - 0.75 * PI * 0.1).abs() < 1e-15);
    }
}
