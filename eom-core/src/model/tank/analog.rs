//! The mechanical analog of one fill in physical units (docs/tanks.md's answer): the solver's modes at
//! a density and an axial acceleration.

use super::solver::FillModes;
use serde::{Deserialize, Serialize};

/// A mode whose slosh mass is below this fraction of the liquid's does not move the tank's
/// centre of mass laterally (an axisymmetric wave, or a cone's modes 2–3 at ≈ 1e-28 of the
/// liquid): its spring height, the static moment over the mass, is a 0/0 and is not reported.
pub const NEGLIGIBLE_MASS: f64 = 1e-12;

/// One slosh mode of the analog.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct AnalogMode {
    /// Natural frequency `ω_n` at the acceleration (rad/s).
    pub frequency: f64,
    /// Slosh mass `m_n` (kg).
    pub mass: f64,
    /// Height `z_n` of the spring–mass (and of the pendulum bob at rest) above the datum (m);
    /// `null` for a mode with no slosh mass ([`NEGLIGIBLE_MASS`]), whose height is a 0/0.
    pub spring_height: Option<f64>,
    /// Pendulum length `L_n = a/ω_n²` (m).
    pub pendulum_length: f64,
    /// Hinge height `z_n + L_n` (m); `null` with `spring_height`.
    pub hinge_height: Option<f64>,
    /// Spring stiffness `m_n ω_n²` (N/m).
    pub stiffness: f64,
    /// Damping ratio ζ (when the document gives damping): the smooth wall's, or the law's `ζ₀`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping_ratio: Option<f64>,
    /// The wave's height at the wall per lateral displacement of the slosh mass, `η/δ`: what
    /// turns a mode's amplitude into the wave a ring baffle damps.
    pub wave_per_displacement: f64,
    /// With ring baffles, their damping per square root of the wave, `ζ/(η/R)^{1/2}` (Miles,
    /// as slosh_ml reports it; [`super::damping::miles`]): the mode's ratio at amplitude `A` is
    /// `damping_ratio` plus this times `(A·η/δ / R)^{1/2}`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub baffle_damping: Option<f64>,
}

/// The part of the liquid that moves with the tank.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Fixed {
    /// `m_0 = liquid_mass − Σ m_n` (kg).
    pub mass: f64,
    /// Height `z_0` that balances the liquid's static moment (m).
    pub height: f64,
    /// Its pitch/yaw moment of inertia about its own centre, `I_0` (kg m²): what the liquid
    /// adds to the rigid body's inertia, less than the frozen liquid's.
    pub inertia: f64,
}

/// The analog of one fill.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Analog {
    /// Liquid depth at rest (m).
    pub height: f64,
    /// Liquid volume over the tank's volume.
    pub volume_fraction: f64,
    /// Liquid mass (kg).
    pub liquid_mass: f64,
    /// Radius of the free surface (m).
    pub free_surface_radius: f64,
    /// Height of the liquid's centre of mass (m).
    pub cg_height: f64,
    /// The frozen liquid's pitch/yaw inertia about its centre of mass (kg m²), for comparison
    /// with `fixed.inertia`.
    pub frozen_inertia: f64,
    /// The slosh modes, lowest first.
    pub modes: Vec<AnalogMode>,
    /// The fixed part.
    pub fixed: Fixed,
}

impl Analog {
    /// What the answer should say of this fill: the modes with no slosh mass, whose heights are
    /// left out.
    pub fn notes(&self) -> Vec<String> {
        let massless: Vec<String> = (self.modes.iter().enumerate())
            .filter(|(_, m)| m.spring_height.is_none())
            .map(|(n, _)| (n + 1).to_string())
            .collect();
        if massless.is_empty() {
            return Vec::new();
        }
        vec![format!(
            "at {:.4} full, mode(s) {} carry no slosh mass (below {NEGLIGIBLE_MASS:e} of the liquid): their spring and hinge heights are undefined (0/0) and reported as null",
            self.volume_fraction,
            massless.join(", ")
        )]
    }

    /// The analog of `modes` for a liquid of `density` (kg/m³) at the axial acceleration
    /// `acceleration` (m/s²), in a tank of volume `tank_volume` (m³).
    pub fn new(modes: &FillModes, density: f64, acceleration: f64, tank_volume: f64) -> Self {
        let liquid_mass = density * modes.volume;
        let mut out_modes = Vec::with_capacity(modes.lambda.len());
        let (mut slosh, mut moment, mut second) = (0.0, 0.0, 0.0);
        for (((&lambda, &volume), &z), &wave) in modes
            .lambda
            .iter()
            .zip(&modes.mass)
            .zip(&modes.spring_height)
            .zip(&modes.wave)
        {
            let mass = density * volume;
            let omega2 = lambda * acceleration;
            slosh += mass;
            moment += mass * z;
            second += mass * z * z;
            let located = mass > NEGLIGIBLE_MASS * liquid_mass;
            out_modes.push(AnalogMode {
                frequency: omega2.sqrt(),
                mass,
                spring_height: located.then_some(z),
                pendulum_length: 1.0 / lambda,
                hinge_height: located.then_some(z + 1.0 / lambda),
                stiffness: mass * omega2,
                damping_ratio: None,
                wave_per_displacement: wave,
                baffle_damping: None,
            });
        }
        let m0 = liquid_mass - slosh;
        let z0 = (liquid_mass * modes.cg_height - moment) / m0;
        Analog {
            height: modes.height,
            volume_fraction: modes.volume / tank_volume,
            liquid_mass,
            free_surface_radius: modes.surface_radius,
            cg_height: modes.cg_height,
            frozen_inertia: density * modes.frozen_inertia - liquid_mass * modes.cg_height.powi(2),
            modes: out_modes,
            fixed: Fixed {
                mass: m0,
                height: z0,
                inertia: density * modes.lid_inertia - m0 * z0 * z0 - second,
            },
        }
    }
}
