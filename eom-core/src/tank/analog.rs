//! The mechanical analog of one fill in physical units (TANKS.md's answer): the solver's modes at
//! a density and an axial acceleration.

use super::solver::FillModes;
use serde::{Deserialize, Serialize};

/// One slosh mode of the analog.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct AnalogMode {
    /// Natural frequency `ω_n` at the acceleration (rad/s).
    pub frequency: f64,
    /// Slosh mass `m_n` (kg).
    pub mass: f64,
    /// Height `z_n` of the spring–mass (and of the pendulum bob at rest) above the datum (m).
    pub spring_height: f64,
    /// Pendulum length `L_n = a/ω_n²` (m).
    pub pendulum_length: f64,
    /// Hinge height `z_n + L_n` (m).
    pub hinge_height: f64,
    /// Spring stiffness `m_n ω_n²` (N/m).
    pub stiffness: f64,
    /// Damping ratio ζ (when the document gives damping).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping_ratio: Option<f64>,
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
    /// The analog of `modes` for a liquid of `density` (kg/m³) at the axial acceleration
    /// `acceleration` (m/s²), in a tank of volume `tank_volume` (m³).
    pub fn new(modes: &FillModes, density: f64, acceleration: f64, tank_volume: f64) -> Self {
        let liquid_mass = density * modes.volume;
        let mut out_modes = Vec::with_capacity(modes.lambda.len());
        let (mut slosh, mut moment, mut second) = (0.0, 0.0, 0.0);
        for ((&lambda, &volume), &z) in modes
            .lambda
            .iter()
            .zip(&modes.mass)
            .zip(&modes.spring_height)
        {
            let mass = density * volume;
            let omega2 = lambda * acceleration;
            slosh += mass;
            moment += mass * z;
            second += mass * z * z;
            out_modes.push(AnalogMode {
                frequency: omega2.sqrt(),
                mass,
                spring_height: z,
                pendulum_length: 1.0 / lambda,
                hinge_height: z + 1.0 / lambda,
                stiffness: mass * omega2,
                damping_ratio: None,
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
