eom_macros::eom! {
    /// A mode with three coordinates: its block cannot be inverted in closed form.
    pub mod bad;
    terms {
        /// Coriolis.
        coriolis "2 ω × ρ̇",
    }
    variants {
        /// All.
        full = all;
    }
    vehicle {
        known omega: vec3, m0: scalar;
        unknown a_o: vec3, omega_dot: vec3;
        equation translation = m0 * a_o;
        equation rotation = omega_dot;
    }
    mode {
        known m: scalar, r: vec3;
        coordinates x, y, z;
        analogy point { let position = r + vec3(x, y, z); }
        let a = a_o + coriolis(2 * omega.cross(dt(position))) + dt(dt(position));
        equation translation += m * a;
        equation rotation += m * position.cross(a);
        equation generalized = jacobian(position).transpose() * (m * a);
    }
}

fn main() {}
