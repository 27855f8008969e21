//! Snapshot of one expansion, so that any change to the generated code shows in review.

use crate::expand::expand;
use quote::quote;

#[test]
fn expansion_of_a_small_model_is_stable() {
    let input = quote! {
        /// Snapshot model.
        pub mod snap;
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
            equation rotation = omega_dot + omega.cross(omega);
        }
        mode {
            known m: scalar, r: vec3;
            coordinates y, z;
            analogy msd { let position = r + vec3(0, y, z); }
            let a = a_o + coriolis(2 * omega.cross(dt(position))) + dt(dt(position));
            equation translation += m * a;
            equation rotation += m * position.cross(a);
            equation generalized = jacobian(position).transpose() * (m * a);
        }
    };
    let first = expand(input.clone()).expect("model expands");
    let second = expand(input).expect("model expands");
    assert_eq!(
        first.to_string(),
        second.to_string(),
        "expansion is deterministic"
    );
    let file: syn::File = syn::parse2(first).expect("expansion parses as a file");
    let pretty = prettyplease::unparse(&file);
    // `omega × omega` folds away: the rotation row of the vehicle is just ω̇.
    assert!(
        !pretty.contains("v_omega_0 * v_omega_1"),
        "a × a must cancel"
    );
    insta::assert_snapshot!(pretty);
}
