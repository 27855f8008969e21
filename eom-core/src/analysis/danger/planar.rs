//! The planar problem of the danger zone: the vehicle and its modes in one plane (pitch or
//! yaw), the PD gains, and the 3-D system the generated model linearises.

use crate::document::integrator::Settings;
use crate::document::profile::Profile;
use crate::document::scenario::AnalogyMap;
use crate::eom::slosh::{self, Analogy};
use crate::model::mode::{MassProperties, Mode};
use crate::model::system::System;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Planar vehicle parameters.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanarVehicle {
    /// Total mass `m_T`, slosh included (kg).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub mass: f64,
    /// Inertia about the composite CG in the plane, slosh masses at their stations (kg·m²).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub inertia: f64,
    /// Gimbal distance aft of the CG `l_g` (m, > 0).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub gimbal_distance: f64,
    /// Axial non-gravitational acceleration `k3` (m/s², > 0).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub axial_acceleration: f64,
    /// Vehicle length (m): when given, every station must lie on the vehicle.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub length: Option<f64>,
    /// Height of the CG above the vehicle's aft end (m; default half the length).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cg_height: Option<f64>,
}

/// One slosh mode of a danger-zone document.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanarMode {
    /// Slosh mass `m_s` (kg).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub mass: f64,
    /// Frequency `ω_s` at `k3` (rad/s).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub frequency: f64,
    /// Station of the spring mass, forward of the composite CG (m).
    pub station: f64,
    /// Linear damping ratio `ζ₀`.
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub damping_ratio: f64,
    /// Damping slope `α` of `ζ(A) = ζ₀ + α A` (1/m), for the limit-cycle prediction.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub damping_slope: Option<f64>,
    /// The power of the amplitude in that law: `A` itself, or `√A` for a tank's ring baffles
    /// (a scenario's; a planar document's law is linear).
    #[serde(skip)]
    pub damping_power: crate::model::mode::LawPower,
}

/// The control plane.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Plane {
    /// Rotation about `y_b`, lateral slosh along `z_b`.
    #[default]
    Pitch,
    /// Rotation about `z_b`, lateral slosh along `y_b`.
    Yaw,
}

/// Validated planar parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Planar {
    /// `m_T` (kg).
    pub mass: f64,
    /// `I` about the composite CG (kg·m²).
    pub inertia: f64,
    /// `l_g` (m).
    pub gimbal_distance: f64,
    /// `k3` (m/s²).
    pub axial_acceleration: f64,
    /// The modes.
    pub modes: Vec<PlanarMode>,
    /// Each mode's name (a scenario's mode labels; `mode j` for planar parameters).
    pub labels: Vec<String>,
    /// The plane.
    pub plane: Plane,
}

/// PD gains, and where they came from.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    /// `K_p`.
    pub kp: f64,
    /// `K_d` (s).
    pub kd: f64,
    /// Where the gains came from.
    pub source: GainsSource,
}

/// Where a danger-zone analysis took its gains from.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GainsSource {
    /// The scenario's `control.gimbal` (the law its runs fly).
    Scenario,
    /// The document's `control.kp` and `control.kd`.
    Document,
    /// Chosen for the document's (or the default) rigid-body bandwidth and damping.
    Bandwidth,
}

impl Planar {
    /// `x_cp = I/(m_T l_g)`.
    pub fn centre_of_percussion(&self) -> f64 {
        self.inertia / (self.mass * self.gimbal_distance)
    }

    /// The k3-extended zone of mode `j`.
    pub fn k3_extended(&self, j: usize) -> [f64; 2] {
        let m = &self.modes[j];
        let w2 = m.frequency * m.frequency;
        [
            -self.axial_acceleration * (self.mass - m.mass) / (self.mass * w2),
            self.centre_of_percussion(),
        ]
    }

    /// The rigid part (every slosh mass removed): its mass `m_r`, its CG station `c0` (so that the
    /// composite CG stays at 0) and its own pitch inertia `I − Σ m l² − m_r c0²`.
    pub fn rigid_part(&self) -> MassProperties {
        let slosh: f64 = self.modes.iter().map(|m| m.mass).sum();
        let m_r = self.mass - slosh;
        let c0 = -self.modes.iter().map(|m| m.mass * m.station).sum::<f64>() / m_r;
        let j = self.inertia
            - self
                .modes
                .iter()
                .map(|m| m.mass * m.station * m.station)
                .sum::<f64>()
            - m_r * c0 * c0;
        MassProperties {
            mass: m_r,
            cg: Vector3::new(c0, 0.0, 0.0),
            inertia: Matrix3::from_diagonal_element(j),
        }
    }

    /// The 3-D system of these parameters: composite CG at O, modes on the thrust axis, no
    /// gravity, thrust `m_T k3` from the gimbal at `(−l_g, 0, 0)`; MSD modes, or their pendulum
    /// equivalents (hinge at `l + L`, `c = 2 ζ m ω L²`).
    pub fn system(&self, analogy: Analogy) -> System {
        let rigid = self.rigid_part();
        let mapping = match analogy {
            Analogy::Msd => AnalogyMap::Msd,
            Analogy::Pendulum => AnalogyMap::PendulumMassAligned,
        };
        let modes = self
            .modes
            .iter()
            .map(|m| {
                Mode::mapped(
                    mapping,
                    m.mass,
                    m.frequency,
                    m.damping_ratio,
                    Vector3::new(m.station, 0.0, 0.0),
                    self.axial_acceleration,
                )
            })
            .collect();
        System {
            gravity: Vector3::zeros(),
            mass: rigid.mass,
            cg: rigid.cg,
            inertia: rigid.inertia,
            thrust_point: Vector3::new(-self.gimbal_distance, 0.0, 0.0),
            thrust_direction: Vector3::x(),
            thrust: Profile::Constant(self.mass * self.axial_acceleration),
            torque: Profile::Constant([0.0; 3]),
            modes,
            position: Vector3::zeros(),
            velocity: Vector3::zeros(),
            attitude: UnitQuaternion::identity(),
            rates: Vector3::zeros(),
            duration: 1.0,
            output_interval: 1.0,
            terms: slosh::TermSet::ALL,
            variant: "full",
            formulation: crate::document::scenario::Formulation::Multibody,
            lump: crate::document::scenario::Lump::Bob,
            settings: Settings::default(),
            control: None,
            tanks: Vec::new(),
            drain: Default::default(),
            flow: crate::model::tank::flight::Flow::None,
            dry: rigid,
            tank_times: None,
        }
    }

    /// With mode `j` moved to `station` (everything else held).
    pub fn with_station(&self, j: usize, station: f64) -> Planar {
        let mut out = self.clone();
        out.modes[j].station = station;
        out
    }

    /// With only mode `j`.
    pub fn alone(&self, j: usize) -> Planar {
        let mut out = self.clone();
        out.modes = vec![self.modes[j]];
        out.labels = self.labels.get(j).cloned().into_iter().collect();
        out
    }

    /// With mode `j`'s damping ratio set.
    pub fn with_damping(&self, j: usize, zeta: f64) -> Planar {
        let mut out = self.clone();
        out.modes[j].damping_ratio = zeta;
        out
    }
}
