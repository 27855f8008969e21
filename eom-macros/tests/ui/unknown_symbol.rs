eom_macros::eom! {
    /// A model with a mistake.
    pub mod bad;
    terms {
        /// Coriolis.
        coriolis "2 ω × ρ̇",
        /// Euler.
        euler "ω̇ × ρ",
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
        coordinates y, z;
        analogy msd { let position = r + vec3(0, y, z); }
        let a = a_o + euler(omega_dot.cross(position)) + coriolis(2 * omega.cross(dt(position))) + dt(dt(position));
        equation translation += m * a;
        equation rotation += m * position.cross(a);
        equation generalized = jacobian(position).transpose() * (m * a + stiffness * position);
    }
}

fn main() {}
