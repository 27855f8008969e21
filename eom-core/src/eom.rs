//! # The equations of motion, written once
//!
//! One rigid vehicle (mass `m0`, centre of mass `c0` from the body origin O, inertia `J0` about
//! its own centre of mass) carries N slosh modes, each a point mass `m` at `ρ(q)` in the body frame
//! B with two generalized coordinates `q = (y, z)`. Everything is in B components; the unknown
//! accelerations are the inertial acceleration of O, `a_O`, the angular acceleration `ω̇` and each
//! mode's `q̈`. The inertial acceleration of a slosh mass is a sum of named terms:
//!
//! ```text
//! a_j = a_c0 + ω̇×(ρ−c0) + ω×(ω×(ρ−c0)) + 2ω×ρ̇ + ρ̈,   ρ̇ = J q̇,  ρ̈ = J q̈ + J̇ q̇,  J = ∂ρ/∂q
//!              euler       centrifugal      coriolis  relative
//! ```
//!
//! with `a_c0 = a_O + ω̇×c0 + ω×(ω×c0)` the acceleration of the vehicle's own centre of mass: the
//! rotating-frame terms are measured from `c0` (the slides' `r_si` and `a_b`), not from the body
//! origin O, so that a model with one of them switched off, like the full one, does not depend on
//! where O is put.
//!
//! and the equations (Kane / virtual power, moments about O, gravity `g` rotated into B) are
//!
//! ```text
//! translation:  m0 (a_c0 − g) + Σ m_j (a_j − g)                       = F
//! rotation:     J0 ω̇ + ω×J0ω + m0 c0×(a_c0 − g) + Σ m_j ρ_j×(a_j − g) = r_T×F + τ
//! mode j:       J_jᵀ [ m_j (a_j − g) − F_spring − F_damping ]          = 0
//! ```
//!
//! Internal loads (spring, damper, the tank's axial reaction,
//! rod tension) appear only in the mode equations: the `m_j a_j` terms of the vehicle equations
//! already carry them, and the constraint forces drop out of `Jᵀ(…)` because they do no virtual work.
//!
//! The mass position is written `ρ = r + δ`: `r` is the mode's neutral point (the MSD's `position`;
//! `h − L x_b` for a pendulum) and `δ` its displacement from it. That split is what lets the
//! *displaced arm* and the *offset moment* (the "k3" effect, `m δ × (a_c0 − g)`) be switched off on
//! their own. The offset moment is the MSD's: a pendulum's `m δ × (a_c0 − g)` is its rod's lateral
//! force acting at the hinge (with the neutral arm, `h − L x_b`, it makes the moment of the rod
//! force about O), so each analogy names its lever `k3_lever` and only the MSD's is switched.
//!
//! **Where a switched-off term acts.** Euler, centrifugal and Coriolis are switched off in the
//! slosh equations only, the vehicle equations whole (the launch-vehicle practice, and docs/model.md):
//! the slosh no longer feels the term, the vehicle still carries the slosh masses' full rigid-body
//! inertia. Their parts in the vehicle equations are second switches, `euler_reaction`,
//! `centrifugal_reaction` and `coriolis_reaction`: both off removes the term from every
//! equation. The generator gates one tagged piece per equation (`in [...]` in `terms`), so the
//! physics is still written once. The vehicle's moments are about O, but every slosh piece of the
//! rotation rows is `c0 ×` (its translation piece) plus its moment about `c0`, so the solution —
//! of the full model and of every reduced one — is the same wherever O is.
//!
//! Every term is defined precisely on [`slosh::Term`]; all on is the full model of docs/model.md.

eom_macros::eom! {
    /// The generated slosh dynamics: one rigid vehicle and one slosh mode (MSD or pendulum).
    ///
    /// The vehicle unknowns are `u̇_v = (a_O, ω̇)` in B; a mode's unknowns are `(ÿ, z̈)`.
    pub mod slosh;

    terms {
        /// Euler acceleration of the slosh mass, ω̇ × (ρ − c₀), in the slosh equations. Off: the slosh no longer feels the vehicle's angular acceleration; the vehicle equations keep it (`euler_reaction`).
        euler "ω̇ × (ρ − c₀)" in [generalized],
        /// Centrifugal acceleration of the slosh mass, ω × (ω × (ρ − c₀)), in the slosh equations. Off: the slosh no longer feels the centrifugal field of the rotation; the vehicle equations keep it (`centrifugal_reaction`).
        centrifugal "ω × (ω × (ρ − c₀))" in [generalized],
        /// Coriolis acceleration of the slosh mass moving relative to the rotating body, 2 ω × ρ̇, in the slosh equations. Off: the slosh no longer feels it; the vehicle equations keep it (`coriolis_reaction`).
        coriolis "2 ω × ρ̇" in [generalized],
        /// Acceleration of the slosh mass relative to the body, ρ̈ = J q̈ + J̇ q̇ (its own inertia; cannot be switched off alone).
        relative "ρ̈ = J q̈ + J̇ q̇",
        /// Gyroscopic moment of the rigid vehicle, ω × J₀ ω. Off: removed from the vehicle's rotation equation.
        gyroscopic "ω × J₀ ω",
        /// Moment of the proper acceleration acting on the displaced MSD mass, m δ × (a_c₀ − g): the "k3" effect, a term of the MSD's rotation equation only. Off: removed from the vehicle's rotation equation for MSD modes. A pendulum carries the effect inherently (its rod's lateral force at the hinge), so switching the term off leaves pendulum modes untouched.
        offset_moment "m δ × (a_c₀ − g)",
        /// Displaced moment arm: ρ − c₀ = (r − c₀) + δ instead of the neutral arm r − c₀ in the rotating-frame terms and in the moment of the relative acceleration. Off: those arms end at the neutral point, in every equation.
        displaced_arm "ρ − c₀ = (r − c₀) + δ",
        /// Slosh reaction on the vehicle: every slosh term in the vehicle's translation and rotation equations. Off: the vehicle ignores its slosh (one-way coupling).
        slosh_reaction "Σ m_j (a_j − g),  Σ m_j ρ_j × (a_j − g)",
        /// Restoring force of the MSD spring, −k δ (the pendulum's restoring force comes from the proper acceleration). Off: removed from the MSD's own equations.
        spring "−k δ",
        /// Viscous damping of the slosh motion: −c ρ̇ (MSD) or −(c/L²) ρ̇ (pendulum hinge, equivalent to −c ω_rel). Off: removed from the slosh equations.
        damping "−c ρ̇,  −(c/L²) ρ̇",
        /// The Euler acceleration of the slosh masses in the vehicle's translation and rotation equations: their part of the rigid-body inertia the vehicle feels. Off with `euler`: the term gone from every equation.
        euler_reaction = euler "m ω̇ × (ρ − c₀) in the vehicle equations" in [translation, rotation],
        /// The centrifugal acceleration of the slosh masses in the vehicle's translation and rotation equations. Off with `centrifugal`: the term gone from every equation.
        centrifugal_reaction = centrifugal "m ω × (ω × (ρ − c₀)) in the vehicle equations" in [translation, rotation],
        /// The Coriolis acceleration of the slosh masses in the vehicle's translation and rotation equations. Off with `coriolis`: the term gone from every equation.
        coriolis_reaction = coriolis "2 m ω × ρ̇ in the vehicle equations" in [translation, rotation],
    }

    variants {
        /// The full nonlinear model of docs/model.md: every term on.
        full = all;
        /// The slides' launch-vehicle simplification: no Coriolis, no centrifugal, no Euler terms in the slosh equations (the vehicle equations whole).
        launch_vehicle = all - [coriolis, centrifugal, euler];
        /// Slosh driven by the vehicle but not acting back on it (one-way coupling).
        one_way = all - [slosh_reaction];
        /// The full model without the offset moment (k3) and the displaced arm: MSD moments taken at the neutral points (a pendulum keeps its rod's force at the hinge).
        neutral_arms = all - [offset_moment, displaced_arm];
    }

    vehicle {
        known omega: vec3, g: vec3, m0: scalar, c0: vec3, j0: mat3,
              thrust: vec3, thrust_point: vec3, torque: vec3;
        unknown a_o: vec3, omega_dot: vec3;

        let a_c0 = a_o + omega_dot.cross(c0) + omega.cross(omega.cross(c0));
        equation translation = m0 * (a_c0 - g) - thrust;
        equation rotation = j0 * omega_dot + gyroscopic(omega.cross(j0 * omega))
            + m0 * c0.cross(a_c0 - g) - thrust_point.cross(thrust) - torque;
    }

    mode {
        known m: scalar, k: scalar, c: scalar, anchor: vec3, length: scalar, chart: mat3 = identity;
        coordinates y, z;

        /// Lateral mass–spring–damper: the mass slides in the tank's lateral plane at `anchor + (0, y, z)`.
        analogy msd {
            let position = anchor + vec3(0, y, z);
            let neutral = anchor;
            let spring_force = -k * (position - neutral);
            let damping_force = -c * dt(position);
            // The lever of the k3 moment: the mass's displacement, switched by `offset_moment`.
            let k3_lever = offset_moment(position - neutral);
        }
        /// Spherical pendulum hanging from the hinge `anchor` (rod length L), on a chart: `(y, z)` are the
        /// bob's offsets across the chart's centre direction `−chart x`, a rotation of B's `−x_b` that
        /// the simulator re-centres on the rod as it swings (`crate::model::dynamics`), so the rod may point anywhere.
        analogy pendulum {
            let position = anchor + chart * vec3(-sqrt(length * length - y * y - z * z), y, z);
            let neutral = anchor - vec3(length, 0, 0);
            let spring_force = vec3(0, 0, 0);
            let damping_force = -(c / (length * length)) * dt(position);
            // The bob's displacement: with the neutral arm it puts the rod's force at the hinge, so it
            // is part of the pendulum itself, not of `offset_moment`.
            let k3_lever = position - neutral;
        }

        let a_c0 = a_o + omega_dot.cross(c0) + omega.cross(omega.cross(c0));
        let delta = position - neutral;
        let arm = (neutral - c0) + displaced_arm(delta);
        let rho_dot = dt(position);
        let a_rel = euler(omega_dot.cross(arm))
            + centrifugal(omega.cross(omega.cross(arm)))
            + coriolis(2 * omega.cross(rho_dot))
            + relative(dt(rho_dot));
        let proper = a_c0 - g;

        equation translation += slosh_reaction(m * (proper + a_rel));
        equation rotation += slosh_reaction(
            m * (neutral.cross(proper + a_rel) + displaced_arm(delta).cross(a_rel))
                + m * k3_lever.cross(proper)
        );
        equation generalized = jacobian(position).transpose()
            * (m * (proper + a_rel) - spring(spring_force) - damping(damping_force));
    }
}
