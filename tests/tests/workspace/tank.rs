//! The tank solver (eom_core::model::tank) against what is known exactly: the closed forms of the
//! flat-bottom cylinder (docs/literature.md §1.1 and its worked example §1.2), the sphere's hinges at
//! its centre, its half-full and shallow-fill frequencies, the static tilt of the free surface (the
//! sum rule), and the equalities between shapes that describe the same wall.

use eom_core::document::tank::{Shape, TankDocument};
use eom_core::model::tank::geometry::Wall;
use eom_core::model::tank::solver::{Discretisation, FillModes, Solver};
use std::f64::consts::PI;

fn solver(shape: Shape) -> Solver {
    Solver::new(Wall::of(&shape), Discretisation::default())
}

/// The worked example of docs/literature.md §1.2 through the document, in physical units.
#[test]
fn the_worked_cylinder_example_through_the_document() {
    let doc = TankDocument::from_json(
        r#"{"shape": {"kind": "cylinder", "radius": 1.0, "height": 3.0},
            "density": 1000.0, "acceleration": 1.625, "modes": 1,
            "fills": {"height": [1.5]}}"#,
    )
    .unwrap();
    let answer = doc.run(None).unwrap();
    let fill = &answer.fills[0];
    let m_f = 1000.0 * PI * 1.5;
    let mode = &fill.modes[0];
    let close = |got: f64, want: f64| (got / want - 1.0).abs() < 2e-6;
    assert!(close(fill.liquid_mass, m_f));
    assert!(close(mode.frequency, 1.722_827), "{}", mode.frequency);
    assert!(close(mode.mass / m_f, 0.300_597), "{}", mode.mass / m_f);
    assert!(close(mode.pendulum_length, 0.547_482));
    assert!(close(mode.hinge_height.unwrap(), 1.090_326));
    assert!(close(mode.spring_height.unwrap(), 0.75 - 0.207_156));
    assert!(close(fill.fixed.mass / m_f, 0.699_403));
    assert!(close(fill.fixed.height, 0.839_034), "{}", fill.fixed.height);
    assert!(close(fill.volume_fraction, 0.5));
    // Frequencies scale as √a; masses and heights do not depend on a.
    let mut fast = doc.clone();
    fast.acceleration = 9.80665;
    let fast = fast.run(None).unwrap();
    assert!(close(fast.fills[0].modes[0].frequency, 4.232_289));
    assert_eq!(fast.fills[0].modes[0].mass, mode.mass);
}

#[test]
fn every_hinge_of_a_sphere_is_at_its_centre() {
    let r = 0.9;
    let s = solver(Shape::Sphere { radius: r });
    for k in 1..40 {
        let h = 2.0 * r * k as f64 / 40.0;
        let got = s.solve(h, 3).unwrap();
        for n in 0..3 {
            let hinge = got.spring_height[n] + 1.0 / got.lambda[n];
            assert!(
                (hinge - r).abs() <= 1e-6 * r,
                "h/R {}: mode {} hinged {:e} R from the centre",
                h / r,
                n + 1,
                (hinge - r) / r
            );
        }
    }
}

#[test]
fn half_full_sphere_and_the_shallow_limit() {
    let s = solver(Shape::Sphere { radius: 1.0 });
    // McIver / Budiansky: λ₁R = 1.5602 at half full.
    let half = s.solve(1.0, 1).unwrap().lambda[0];
    assert!((half - 1.5602).abs() < 5e-5, "λ₁R at half full {half}");
    // As the fill goes to zero the liquid is a thin puddle on a curved bottom: λ₁R → 1, from above.
    let mut last = f64::INFINITY;
    for h in [0.2, 0.05, 0.01, 0.002] {
        let lambda = s.solve(h, 1).unwrap().lambda[0];
        assert!(lambda > 1.0 && lambda < last, "λ₁R {lambda} at h/R {h}");
        last = lambda;
    }
    assert!(last - 1.0 < 1e-3, "λ₁R {last} at h/R 0.002");
}

/// Σ m_n/λ_n is the slosh masses' static offset under a unit lateral acceleration: the free
/// surface tilts by a_x/a and the liquid's centre moves by ρ ∫F x² dA / m_F, so the sum is
/// ρ π r_F⁴/4. Summed over every mode of the discrete problem it holds to rounding; the first six
/// leave only the tail.
#[test]
fn the_sum_rule_is_the_static_tilt_of_the_free_surface() {
    for shape in [
        Shape::Sphere { radius: 1.0 },
        Shape::Capsule {
            radius: 0.8,
            cylinder_height: 1.0,
        },
    ] {
        let s = solver(shape.clone());
        let top = Wall::of(&shape).top();
        for f in [0.1, 0.35, 0.5, 0.8, 0.95] {
            let h = f * top;
            let tilt = |m: &FillModes| PI * m.surface_radius.powi(4) / 4.0;
            let sum =
                |m: &FillModes| -> f64 { m.mass.iter().zip(&m.lambda).map(|(m, l)| m / l).sum() };
            let all = s.solve(h, usize::MAX).unwrap();
            assert!(
                (sum(&all) / tilt(&all) - 1.0).abs() < 1e-10,
                "{shape:?} at {f}"
            );
            let six = s.solve(h, 6).unwrap();
            let short = 1.0 - sum(&six) / tilt(&six);
            assert!(
                short > 0.0 && short < 3e-3,
                "{shape:?} at {f}: six modes short by {short}"
            );
        }
    }
}

/// With every mode of the discrete problem, the fixed part of a sphere's liquid sits at the centre
/// and has no inertia about it: the wall pressure acts through the centre, so the liquid exerts no
/// moment there. The liquid's pitch inertia is less than the frozen liquid's (Kelvin).
#[test]
fn a_spheres_liquid_exerts_no_moment_about_its_centre() {
    let r = 1.1;
    let s = solver(Shape::Sphere { radius: r });
    for h in [0.1, 0.6, 1.1, 1.7, 2.0] {
        let modes = s.solve(h, usize::MAX).unwrap();
        let a = eom_core::model::tank::Analog::new(&modes, 1.0, 1.0, 4.0 / 3.0 * PI * r.powi(3));
        let about_centre = a.fixed.inertia + a.fixed.mass * (a.fixed.height - r).powi(2);
        let scale = a.liquid_mass * r * r;
        assert!(
            about_centre.abs() < 1e-10 * scale,
            "h {h}: {about_centre:e}"
        );
        assert!(
            (a.fixed.height - r).abs() < 1e-9 * r,
            "h {h}: z0 {}",
            a.fixed.height
        );
        assert!(modes.lid_inertia < modes.frozen_inertia);
        // With one mode the truncated rest is lumped into the fixed part: still less than frozen.
        let one = eom_core::model::tank::Analog::new(&s.solve(h, 1).unwrap(), 1.0, 1.0, 1.0);
        assert!(
            one.fixed.inertia > 0.0 && one.fixed.inertia < one.frozen_inertia,
            "h {h}"
        );
    }
}

#[test]
fn shapes_that_describe_the_same_wall_give_the_same_modes() {
    // A capsule filled below its cylinder is a sphere of the same radius.
    let capsule = solver(Shape::Capsule {
        radius: 0.7,
        cylinder_height: 1.5,
    });
    let sphere = solver(Shape::Sphere { radius: 0.7 });
    for h in [0.1, 0.4, 0.69] {
        let (a, b) = (capsule.solve(h, 3).unwrap(), sphere.solve(h, 3).unwrap());
        for (x, y) in a
            .lambda
            .iter()
            .chain(&a.mass)
            .chain(&a.spring_height)
            .zip(b.lambda.iter().chain(&b.mass).chain(&b.spring_height))
        {
            assert!((x / y - 1.0).abs() < 1e-12, "h {h}: {x} vs {y}");
        }
    }
    // A profile that describes a cylinder is the cylinder.
    let profile = solver(Shape::Profile {
        points: vec![[0.0, 1.2], [2.0, 1.2], [3.0, 1.2]],
    });
    let cylinder = solver(Shape::Cylinder {
        radius: 1.2,
        height: 3.0,
    });
    for h in [0.3, 1.9, 2.5] {
        let (a, b) = (profile.solve(h, 3).unwrap(), cylinder.solve(h, 3).unwrap());
        for n in 0..3 {
            assert!((a.lambda[n] / b.lambda[n] - 1.0).abs() < 1e-10);
            assert!((a.mass[n] / b.mass[n] - 1.0).abs() < 1e-10);
            assert!((a.spring_height[n] - b.spring_height[n]).abs() < 1e-10);
        }
    }
}

/// A profile through points of a sphere is a polygon inscribed in it: its slosh mass approaches
/// the sphere's at the second order of the chord length.
#[test]
fn a_profile_inscribed_in_a_sphere_converges_to_it() {
    let sphere = solver(Shape::Sphere { radius: 1.0 }).solve(0.7, 1).unwrap();
    let error = |n: usize| {
        let points = (0..=n)
            .map(|k| {
                let g = PI * k as f64 / n as f64;
                [1.0 - g.cos(), g.sin()]
            })
            .collect();
        let got = solver(Shape::Profile { points }).solve(0.7, 1).unwrap();
        (got.mass[0] / sphere.mass[0] - 1.0).abs()
    };
    let (coarse, fine) = (error(50), error(200));
    assert!(fine < 1e-4, "{fine:e}");
    let order = (coarse / fine).log2() / 2.0;
    assert!(
        (1.7..2.4).contains(&order),
        "order {order}: {coarse:e} → {fine:e}"
    );
}

#[test]
fn bad_tank_documents_are_named_at_their_field() {
    let problems = |json: &str| -> Vec<String> {
        TankDocument::from_json(json)
            .unwrap_err()
            .errors
            .into_iter()
            .map(|e| e.pointer)
            .collect()
    };
    assert_eq!(
        problems(
            r#"{"shape": {"kind": "sphere", "radius": -1}, "density": 1000, "acceleration": 1.6, "fills": {"height": [0.5]}}"#
        ),
        ["/shape/radius"]
    );
    assert_eq!(
        problems(
            r#"{"shape": {"kind": "sphere", "radius": 1}, "density": 1000, "acceleration": 1.6, "modes": 9, "fills": {"volume_fraction": [0.5, 1.0]}}"#
        ),
        ["/modes", "/fills/volume_fraction/1"]
    );
    assert_eq!(
        problems(
            r#"{"shape": {"kind": "profile", "points": [[0, 0], [1, 0], [0.5, 1]]}, "density": 1000, "acceleration": 1.6, "fills": {"height": [0.5]}}"#
        ),
        ["/shape/points/1/1", "/shape/points/2/0"]
    );
    assert_eq!(
        problems(
            r#"{"shape": {"kind": "capsule", "radius": 1, "cylinder_height": 1}, "density": 1000, "acceleration": 1.6, "fills": {"height": [0.5]}, "damping": {"correlation": "mikishev", "viscosity": 1e-6}}"#
        ),
        ["/damping/correlation"]
    );
    assert_eq!(
        problems(
            r#"{"shape": {"kind": "cone", "radius": 1}, "density": 1000, "acceleration": 1.6, "fills": {"height": [0.5]}}"#
        ),
        ["/shape/kind"]
    );
    assert_eq!(
        problems(
            r#"{"shape": {"kind": "sphere", "radius": 1}, "density": 1000, "acceleration": 1.6, "fills": {"height": [0.5], "liquid_mass": [3]}}"#
        ),
        ["/fills"]
    );
}

/// More modes get a finer mesh across (`discretisation_for`): modes 4–6 of the cylinder against
/// the closed forms too.
#[test]
fn higher_modes_of_the_cylinder_with_the_mesh_for_six() {
    const MORE: [f64; 6] = [
        1.841_183_781_340_659,
        5.331_442_773_525_033,
        8.536_316_366_346_285,
        11.706_004_902_592_064,
        14.863_588_633_909_033,
        18.015_527_862_681_804,
    ];
    let s = Solver::new(
        Wall::of(&Shape::Cylinder {
            radius: 1.0,
            height: 5.0,
        }),
        eom_core::model::tank::solver::discretisation_for(6),
    );
    for h in [0.2, 1.0, 4.0] {
        let got = s.solve(h, 6).unwrap();
        for (n, xi) in MORE.iter().enumerate() {
            let t = (xi * h).tanh();
            let mass = PI * 2.0 * t / (xi * (xi * xi - 1.0));
            let z = h - 2.0 / xi * (xi * h / 2.0).tanh();
            let errors = [
                (got.lambda[n] / (xi * t)).sqrt() - 1.0,
                got.mass[n] / mass - 1.0,
                got.spring_height[n] / z - 1.0,
            ];
            assert!(
                errors.iter().all(|e| e.abs() < 1e-6),
                "h {h} mode {}: {errors:?}",
                n + 1
            );
        }
    }
}

/// The flattest wall a profile may have (a cone bottom rising 0.1 % of its length) solves, and
/// is nearly the flat-bottomed cylinder.
/// A flight table's rising fills (each carrying the liquid below its graded layer up from the
/// fill below, on the table's coarser mesh) against each fill solved on its own with the
/// document's mesh: the cylinder's closed forms too, and a fill out of order solved on its own.
#[test]
fn rising_fills_agree_with_fills_solved_on_their_own() {
    use eom_core::model::tank::flight::table_discretisation;
    for (shape, lowest, highest) in [
        (
            r#"{"kind": "cylinder", "radius": 1.0, "height": 5.0}"#,
            0.6,
            3.5,
        ),
        (r#"{"kind": "sphere", "radius": 0.7}"#, 0.55, 0.75),
        (
            r#"{"kind": "capsule", "radius": 0.6, "cylinder_height": 0.6}"#,
            0.5,
            0.95,
        ),
    ] {
        let shape: Shape = serde_json::from_str(shape).unwrap();
        let fine = Solver::new(Wall::of(&shape), Discretisation::default());
        let table = Solver::for_fills(Wall::of(&shape), table_discretisation(1), lowest, highest);
        let heights: Vec<f64> = (0..6)
            .map(|k| lowest + (highest - lowest) * k as f64 / 5.0)
            .collect();
        let rising = table.solve_rising(&heights, 1).unwrap();
        for (h, got) in heights.iter().zip(&rising) {
            let want = fine.solve(*h, 1).unwrap();
            assert_eq!(got.height, *h);
            let rel = |a: f64, b: f64| (a / b - 1.0).abs();
            assert!(
                rel(got.lambda[0], want.lambda[0]) < 1e-7,
                "{shape:?} h {h}: λ"
            );
            assert!(rel(got.mass[0], want.mass[0]) < 1e-7, "{shape:?} h {h}: m");
            assert!(
                (got.spring_height[0] - want.spring_height[0]).abs() < 1e-7,
                "{shape:?} h {h}: z"
            );
            // The lid inertia takes the whole liquid, bottom corners included: the coarser mesh
            // holds it to 2e-7 (a shallow cylinder), within the tables' 1e-6.
            assert!(
                rel(got.lid_inertia, want.lid_inertia) < 1e-6,
                "{shape:?} h {h}: I {} vs {}",
                got.lid_inertia,
                want.lid_inertia
            );
            if matches!(shape, Shape::Cylinder { .. }) {
                let (lambda, mass, _) = eom_core::model::tank::cylinder::cylinder_mode(1.0, *h, 0);
                assert!(
                    rel(got.lambda[0], lambda) < 1e-9,
                    "h {h}: λ₁ {} vs {lambda}",
                    got.lambda[0]
                );
                assert!(
                    rel(got.mass[0], mass) < 1e-9,
                    "h {h}: m₁ {} vs {mass}",
                    got.mass[0]
                );
            }
        }
        // Out of order: the highest again, then the lowest — each solved on its own mesh.
        let back = table.solve_rising(&[highest, lowest], 1).unwrap();
        assert_eq!(back[1], table.solve(lowest, 1).unwrap());
    }
}

#[test]
fn the_flattest_allowed_bottom_is_nearly_flat() {
    let cone = solver(Shape::Profile {
        points: vec![[0.0, 0.0], [0.0011, 1.0], [2.0, 1.0]],
    });
    let flat = solver(Shape::Cylinder {
        radius: 1.0,
        height: 2.0,
    });
    // (A shallow fill's frequency follows its mean depth, which the cone lowers by ~0.0007 m.)
    for h in [0.05, 0.3, 1.0] {
        let (a, b) = (cone.solve(h, 3).unwrap(), flat.solve(h, 3).unwrap());
        for n in 0..3 {
            let d = (a.lambda[n] / b.lambda[n] - 1.0).abs();
            assert!(d < 0.02, "h {h} mode {n}: {d}");
            assert!(a.mass[n].is_finite() && a.spring_height[n].is_finite());
        }
    }
}

mod flight {
    use eom_core::document::scenario::Scenario;
    use eom_core::model::tank::geometry::Wall;
    use eom_core::solve::simulate::simulate;

    /// A lander with two spheres and a capsule, braking with a pitch manoeuvre.
    fn scenario(flow: &str) -> String {
        format!(
            r#"{{
  "gravity": [0, 0, -1.625],
  "vehicle": {{"mass": 9000, "cg": [0.2, 0.0, 0.0], "inertia": [[14000, 0, 200], [0, 17000, 0], [200, 0, 16000]]}},
  "thrust": {{"point": [-2.0, 0, 0], "magnitude": {{"t": [0, 10, 10.5, 20], "value": [26000, 26000, 18000, 18000]}}{flow}}},
  "torque": {{"t": [0, 2, 2.1, 3.9, 4.0, 6, 6.1, 7.9, 8], "value": [[0,0,0],[0,0,0],[0,2500,0],[0,2500,0],[0,0,0],[0,0,0],[0,-2500,0],[0,-2500,0],[0,0,0]]}},
  "tanks": [
    {{"name": "fuel-1", "shape": {{"kind": "sphere", "radius": 0.7}}, "position": [0.1, 1.0, 0.0], "density": 880, "liquid_mass": 600, "analogy": "msd", "damping": {{"ratio": 0.004}}, "outflow": 0.25}},
    {{"name": "fuel-2", "shape": {{"kind": "sphere", "radius": 0.7}}, "position": [0.1, -1.0, 0.0], "density": 880, "liquid_mass": 600, "analogy": "pendulum", "damping": {{"correlation": "mikishev", "viscosity": 4e-7}}, "outflow": 0.25}},
    {{"name": "ox", "shape": {{"kind": "capsule", "radius": 0.6, "cylinder_height": 0.6}}, "position": [0.0, 0.0, 1.1], "density": 1140, "liquid_mass": 1300, "modes": 2, "analogy": "pendulum", "damping": {{"ratio": 0.002}}, "outflow": 0.5}}
  ],
  "initial": {{"position": [0, 0, 1500], "velocity": [20, 0, -25], "attitude": [0.7071067811865476, 0, -0.7071067811865476, 0], "rates": [0, 0.02, 0.01]}},
  "duration": 20.0, "output_interval": 0.05
}}"#
        )
    }

    /// With no flow and constant thrust nothing changes: the run equals the same system written
    /// with fixed modes (the tank solver's at t = 0) and the fixed liquid in the rigid body.
    #[test]
    fn without_flow_a_tank_scenario_is_its_fixed_equivalent() {
        let json = scenario("").replace(
            r#"{"t": [0, 10, 10.5, 20], "value": [26000, 26000, 18000, 18000]}"#,
            "22000",
        );
        let system = Scenario::from_json(&json).unwrap().validate().unwrap();
        let fixed = system.frozen_at(0.0);
        assert!(fixed.tanks.is_empty() && fixed.modes.len() == 4);
        let (a, b) = (
            simulate(&system, None).unwrap(),
            simulate(&fixed, None).unwrap(),
        );
        let mut worst: f64 = 0.0;
        for k in 0..a.t.len() {
            for (x, y) in a.rates[k].iter().zip(&b.rates[k]) {
                worst = worst.max((x - y).abs());
            }
            for (ta, tb) in a.slosh.iter().zip(&b.slosh) {
                for (x, y) in ta.displacement[k].iter().zip(&tb.displacement[k]) {
                    worst = worst.max((x - y).abs());
                }
            }
        }
        assert!(worst < 1e-10, "{worst:e}");
        // The parameters stayed put.
        for track in &a.tanks {
            assert!(track.liquid_mass.iter().all(|&m| m == track.liquid_mass[0]));
        }
    }

    /// The fixed equivalent is what the tank solver says of each tank, composed by hand here: the
    /// rigid body is the dry vehicle plus every tank's fixed liquid.
    #[test]
    fn the_rigid_body_is_the_dry_vehicle_plus_the_fixed_liquid() {
        let system = Scenario::from_json(&scenario(""))
            .unwrap()
            .validate()
            .unwrap();
        let total_liquid = 600.0 + 600.0 + 1300.0;
        assert!((system.total_mass() - (9000.0 + total_liquid)).abs() < 1e-9);
        // The half-full sphere's analog through the tank document.
        let doc = eom_core::document::tank::TankDocument::from_json(
            r#"{"shape": {"kind": "sphere", "radius": 0.7}, "density": 880, "acceleration": 1.0, "modes": 1, "fills": {"liquid_mass": [600]}}"#,
        )
        .unwrap();
        let fill = &doc.run(None).unwrap().fills[0];
        // The flight table's mesh is two degrees coarser than the document's
        // (`table_discretisation`): the two agree to its error.
        let mode = &system.modes[0];
        assert!((mode.mass / fill.modes[0].mass - 1.0).abs() < 1e-7);
        assert!((mode.anchor.x - (0.1 + fill.modes[0].spring_height.unwrap())).abs() < 1e-7);
        let pendulum = &system.modes[1];
        assert!((pendulum.length - fill.modes[0].pendulum_length).abs() < 1e-7);
        assert!((pendulum.anchor.x - (0.1 + fill.modes[0].hinge_height.unwrap())).abs() < 1e-7);
    }

    /// The flow's rate (which spaces the time table's nodes) is the thrust over `isp g₀`, and the
    /// derivative of the burnt mass, inside the knot intervals and after the last knot.
    #[test]
    fn the_burnt_mass_and_its_rate_agree() {
        let system = Scenario::from_json(&scenario(r#", "isp": 310"#))
            .unwrap()
            .validate()
            .unwrap();
        let burnt = &system.drain.burnt;
        for t in [0.3, 5.0, 10.2, 10.4, 15.0, 19.7, 25.0] {
            let rate = burnt.rate(t);
            let want = system.thrust.at(t) / (310.0 * eom_core::model::tank::flight::G0);
            assert!((rate / want - 1.0).abs() < 1e-12, "t {t}: {rate} vs {want}");
            let h = 1e-4;
            let slope = (burnt.at(t + h) - burnt.at(t - h)) / (2.0 * h);
            assert!(
                (slope / rate - 1.0).abs() < 1e-8,
                "t {t}: {slope} vs {rate}"
            );
        }
    }

    /// With the engine burning (isp), the total mass follows the integral of the flow exactly,
    /// each tank gives up its share, and the frequencies follow fill and acceleration.
    #[test]
    fn the_tanks_drain_by_their_shares_and_mass_is_conserved() {
        let system = Scenario::from_json(&scenario(r#", "isp": 310"#))
            .unwrap()
            .validate()
            .unwrap();
        let result = simulate(&system, None).unwrap();
        let g0 = 9.80665;
        let burnt = |t: f64| {
            // ∫F dt of the thrust profile, by hand.
            let f = if t <= 10.0 {
                26000.0 * t
            } else if t <= 10.5 {
                260000.0 + (t - 10.0) * (26000.0 - 4000.0 * (t - 10.0) / 0.5)
            } else {
                260000.0 + 0.5 * (26000.0 + 18000.0) * 0.5 + 18000.0 * (t - 10.5)
            };
            f / (310.0 * g0)
        };
        let initial = 2500.0;
        for (k, &t) in result.t.iter().enumerate() {
            let liquid: f64 = result.tanks.iter().map(|tank| tank.liquid_mass[k]).sum();
            let expected = initial - burnt(t);
            assert!(
                (liquid - expected).abs() <= 1e-9 * initial,
                "t {t}: {liquid} vs {expected}"
            );
            let ox = result.tanks[2].liquid_mass[k];
            let f1 = result.tanks[0].liquid_mass[k];
            assert!(((1300.0 - ox) - 2.0 * (600.0 - f1)).abs() < 1e-9 * initial);
        }
        let used = &result.summary.as_ref().unwrap().propellant_used;
        assert!((used.iter().sum::<f64>() - burnt(20.0)).abs() < 1e-9 * initial);
        // The frequencies are the tank solver's at the fill and acceleration of the moment
        // (between the table's nodes: the spline's error), for the MSD and the pendulum.
        for k in [0, 137, 263, 400] {
            let t = result.t[k];
            let total = 9000.0 + initial - burnt(t);
            let thrust = if t <= 10.0 {
                26000.0
            } else if t <= 10.5 {
                26000.0 - 16000.0 * (t - 10.0)
            } else {
                18000.0
            };
            for (tank, radius) in [(0, 0.7), (1, 0.7)] {
                let liquid = result.tanks[tank].liquid_mass[k];
                let doc = eom_core::document::tank::TankDocument::from_json(&format!(
                    r#"{{"shape": {{"kind": "sphere", "radius": {radius}}}, "density": 880, "acceleration": {}, "fills": {{"liquid_mass": [{liquid}]}}}}"#,
                    thrust / total
                ))
                .unwrap();
                let want = doc.run(None).unwrap().fills[0].modes[0].frequency;
                let got = result.tanks[tank].modes[0].frequency[k];
                assert!(
                    (got / want - 1.0).abs() < 1e-6,
                    "tank {tank} at t {t}: {got} vs {want}"
                );
            }
        }
    }

    /// Between its nodes a flight table holds the tank solver's frequencies and masses to 1e-6
    /// (docs/tanks.md's accuracy): the three-tank benchmark's two spheres and capsule, every 0.5 s of
    /// the 40 s run, against the tank document solved at each instant's fill (its finer mesh
    /// included). With nodes 5 % of a tank's volume apart the capsule's frequency missed by
    /// 5.5e-6 and its mass by 1e-5.
    #[test]
    fn a_flight_table_holds_the_solver_between_its_nodes() {
        let json = include_str!("../../../eom-core/benches/three-tanks-geometry.json");
        let doc: serde_json::Value = serde_json::from_str(json).unwrap();
        let system = Scenario::from_json(json).unwrap().validate().unwrap();
        let result = simulate(&system, None).unwrap();
        let every: Vec<usize> = (0..result.t.len()).step_by(25).collect();
        for (i, track) in result.tanks.iter().enumerate() {
            let tank = &doc["tanks"][i];
            let masses: Vec<f64> = every.iter().map(|&k| track.liquid_mass[k]).collect();
            let solved = eom_core::document::tank::TankDocument::from_json(
                &serde_json::json!({
                    "shape": tank["shape"], "density": tank["density"], "acceleration": 1.0,
                    "fills": {"liquid_mass": masses}
                })
                .to_string(),
            )
            .unwrap()
            .run(None)
            .unwrap();
            let (mut frequency, mut mass) = (0.0_f64, 0.0_f64);
            for (fill, &k) in solved.fills.iter().zip(&every) {
                // ω = √(λ a): at a = 1 the document's ω² is λ.
                let a = system.nominal_acceleration(result.t[k]);
                let lambda = track.modes[0].frequency[k].powi(2) / a;
                let want = fill.modes[0].frequency.powi(2);
                frequency = frequency.max(0.5 * (lambda / want - 1.0).abs());
                mass = mass.max((track.modes[0].mass[k] / fill.modes[0].mass - 1.0).abs());
            }
            eprintln!("{}: frequency {frequency:.1e}, mass {mass:.1e}", track.name);
            assert!(
                frequency < 1e-6 && mass < 1e-6,
                "{}: frequency {frequency:e}, mass {mass:e}",
                track.name
            );
        }
    }

    /// A sphere drained from 92 % to 4 % full and a capsule from 85 % to 12 % in 40 s.
    fn deep_drain() -> &'static str {
        r#"{
  "gravity": [0, 0, -1.625],
  "vehicle": {"mass": 9000, "cg": [0.2, 0.0, 0.0], "inertia": [[14000, 0, 200], [0, 17000, 0], [200, 0, 16000]]},
  "thrust": {"point": [-2.0, 0, 0], "magnitude": 60000, "mass_flow": 60.75},
  "tanks": [
    {"name": "sphere", "shape": {"kind": "sphere", "radius": 0.7}, "position": [0.1, 1.0, 0.0], "density": 880, "liquid_mass": 1163, "analogy": "msd", "damping": {"ratio": 0.004}, "outflow": 0.4576},
    {"name": "capsule", "shape": {"kind": "capsule", "radius": 0.6, "cylinder_height": 0.6}, "position": [0.0, 0.0, 1.1], "density": 1140, "liquid_mass": 1535, "analogy": "pendulum", "damping": {"ratio": 0.002}, "outflow": 0.5424}
  ],
  "initial": {"position": [0, 0, 1500], "velocity": [0, 0, -25], "attitude": [0.7071067811865476, 0, -0.7071067811865476, 0], "rates": [0, 0.02, 0.01]},
  "duration": 40.0, "output_interval": 0.1
}"#
    }

    /// A sphere drained from 92 % to 4 % full (towards both apexes) and a capsule from 85 % to
    /// 12 % (across both joints of its wall): between the table's nodes the run's frequencies and
    /// masses stay within 1e-6 of the tank solver's at every recorded fill. The solver here is
    /// the table's own (its mesh and its cut below the lowest fill), so the test holds the
    /// interpolation alone; the two meshes' difference is `rising_fills_agree_…`'s. With the
    /// nodes of before, evenly spaced in volume 2 % of the tank apart, this test failed on the
    /// sphere (its first tank) by 5.9e-5 in frequency and 4.6e-5 in mass.
    #[test]
    fn a_flight_table_holds_a_deep_drain_and_its_walls_joints() {
        use eom_core::document::tank::Shape;
        use eom_core::model::tank::flight::table_discretisation;
        use eom_core::model::tank::solver::Solver;
        let json = deep_drain();
        let doc: serde_json::Value = serde_json::from_str(json).unwrap();
        let system = Scenario::from_json(json).unwrap().validate().unwrap();
        // The capsule's fill crosses both joints of its wall: each crossing is a breakpoint of
        // the run, where the capsule holds the volume below the joint.
        let capsule = &system.tanks[1];
        assert_eq!(capsule.joints.len(), 2);
        let breaks = system.tank_breakpoints();
        for &joint in &capsule.joints {
            let at = breaks
                .iter()
                .find(|&&t| (capsule.volume(system.burnt_at(t)) / joint - 1.0).abs() < 1e-9);
            assert!(at.is_some(), "no breakpoint at the joint volume {joint}");
        }
        let result = simulate(&system, None).unwrap();
        for (i, track) in result.tanks.iter().enumerate() {
            let shape: Shape = serde_json::from_value(doc["tanks"][i]["shape"].clone()).unwrap();
            let density = doc["tanks"][i]["density"].as_f64().unwrap();
            let wall = Wall::of(&shape);
            let full = wall.moments_below(wall.top()).volume;
            let fills: Vec<f64> = track
                .liquid_mass
                .iter()
                .map(|m| m / density / full)
                .collect();
            let (first, last) = (fills[0], *fills.last().unwrap());
            assert!(
                first > 0.8 && last < 0.13,
                "{}: {first} to {last}",
                track.name
            );
            // Every recorded fill, lowest first (the solver's rising fills).
            let mut at: Vec<(f64, usize)> = track
                .liquid_mass
                .iter()
                .enumerate()
                .map(|(k, m)| (wall.height_of_volume(m / density), k))
                .collect();
            at.reverse();
            let heights: Vec<f64> = at.iter().map(|(h, _)| *h).collect();
            let solver = Solver::for_fills(
                wall.clone(),
                table_discretisation(1),
                heights[0],
                *heights.last().unwrap(),
            );
            let solved = solver.solve_rising(&heights, 1).unwrap();
            let (mut frequency, mut mass) = (0.0_f64, 0.0_f64);
            for ((_, k), fill) in at.iter().zip(&solved) {
                let a = system.nominal_acceleration(result.t[*k]);
                let lambda = track.modes[0].frequency[*k].powi(2) / a;
                frequency = frequency.max(0.5 * (lambda / fill.lambda[0] - 1.0).abs());
                let want = density * fill.mass[0];
                mass = mass.max((track.modes[0].mass[*k] / want - 1.0).abs());
            }
            eprintln!("{}: frequency {frequency:.1e}, mass {mass:.1e}", track.name);
            assert!(
                frequency < 1e-6 && mass < 1e-6,
                "{}: frequency {frequency:e}, mass {mass:e}",
                track.name
            );
        }
    }

    /// A tank that runs dry loses its modes with a note, and the run goes on to the end.
    #[test]
    fn a_tank_that_runs_dry_loses_its_modes_and_the_run_goes_on() {
        let json = scenario(r#", "isp": 310"#).replace(
            r#""liquid_mass": 600, "analogy": "msd""#,
            r#""liquid_mass": 40, "analogy": "msd""#,
        );
        let system = Scenario::from_json(&json).unwrap().validate().unwrap();
        let result = simulate(&system, None).unwrap();
        assert_eq!(*result.t.last().unwrap(), 20.0);
        let note = result
            .notes
            .iter()
            .find(|n| n.contains("fuel-1") && n.contains("ran dry"))
            .expect("a note");
        let dry_at: f64 = note
            .split("t = ")
            .nth(1)
            .unwrap()
            .split(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert!(dry_at > 1.0 && dry_at < 20.0, "{note}");
        let fuel = &result.tanks[0];
        for (k, &t) in result.t.iter().enumerate() {
            let mass = fuel.modes[0].mass[k];
            if t > dry_at + 1e-9 {
                assert_eq!(mass, 0.0, "t {t}");
                assert_eq!(result.slosh[0].force[k], [0.0; 3]);
            } else {
                assert!(mass > 0.0, "t {t}");
            }
        }
        let finite = |v: &[[f64; 3]]| v.iter().flatten().all(|x| x.is_finite());
        assert!(finite(&result.rates) && result.slosh.iter().all(|s| finite(&s.force)));
    }

    /// The danger zone of a tank scenario at time t reads the tank at t (its fill and the
    /// acceleration then): the same tank as an MSD or as a pendulum gets the same required
    /// damping, at the start and after the throttle-down.
    #[test]
    fn the_danger_zone_at_t_reads_the_tank_then_whichever_analogy() {
        let base = scenario(r#", "isp": 310"#);
        let required = |analogy: &str, t: f64| -> Vec<f64> {
            let json = base.replace(r#""analogy": "msd""#, &format!(r#""analogy": "{analogy}""#));
            let doc = format!(r#"{{"scenario": {json}, "time": {t}, "plane": "pitch"}}"#);
            let answer = eom_core::analysis::danger::danger_zone_json(&doc, None).unwrap();
            assert!(
                answer.notes.iter().all(|n| !n.contains("fixed stiffness")),
                "{:?}",
                answer.notes
            );
            answer
                .modes
                .iter()
                .map(|m| m.required_damping_ratio.unwrap_or(0.0))
                .collect()
        };
        for t in [0.0, 15.0] {
            let (msd, pendulum) = (required("msd", t), required("pendulum", t));
            assert!(
                (msd[0] / pendulum[0] - 1.0).abs() < 1e-9,
                "t {t}: {msd:?} vs {pendulum:?}"
            );
        }
        // And the tank has changed between the two times.
        assert!((required("msd", 0.0)[0] / required("msd", 15.0)[0] - 1.0).abs() > 1e-3);
    }

    /// `model.analogy` in a compare variant maps every tank: `msd`, pendulum case (a) (hinged at
    /// `z_n + L_n`, the tank's own pendulum) or case (b) (hinged at `z_n`).
    #[test]
    fn compare_maps_the_tanks_analogy_per_variant() {
        let base =
            scenario(r#", "isp": 310"#).replace(r#""analogy": "msd""#, r#""analogy": "pendulum""#);
        let doc = format!(
            r#"{{"scenario": {base}, "variants": [
                {{"label": "own", "baseline": true}},
                {{"label": "a", "model": {{"analogy": "pendulum-mass-aligned"}}}},
                {{"label": "b", "model": {{"analogy": "pendulum-hinge-aligned"}}}},
                {{"label": "msd", "model": {{"analogy": "msd"}}}}],
              "output": {{"results": false}}}}"#
        );
        let doc = eom_core::analysis::compare::CompareDocument::from_json(&doc).unwrap();
        let answer = eom_core::analysis::compare::compare(&doc, None).unwrap();
        let score = |label: &str| {
            answer
                .variants
                .iter()
                .find(|v| v.label == label)
                .unwrap()
                .score
        };
        // Every tank is a pendulum of case (a) already: the same run.
        assert!(score("a") < 1e-12, "{}", score("a"));
        assert!(
            score("b") > 1e-3 && score("msd") > 1e-6,
            "{} {}",
            score("b"),
            score("msd")
        );
    }

    #[test]
    fn bad_tank_scenarios_are_named_at_their_field() {
        let problems = |json: &str| -> Vec<String> {
            let e = match Scenario::from_json(json) {
                Ok(s) => s.validate().unwrap_err(),
                Err(e) => e,
            };
            e.errors.into_iter().map(|e| e.pointer).collect()
        };
        let base = scenario(r#", "isp": 310"#);
        assert_eq!(
            problems(&base.replace(r#""outflow": 0.5"#, r#""outflow": 0.4"#)),
            ["/tanks"]
        );
        assert_eq!(
            problems(&base.replace(
                r#""position": [0.0, 0.0, 1.1],"#,
                r#""position": [0.0, 0.0, 1.1], "axis": [0, 0, 1],"#
            )),
            ["/tanks/2/axis"]
        );
        assert_eq!(
            problems(&base.replace(r#""liquid_mass": 1300"#, r#""liquid_mass": 3000"#)),
            ["/tanks/2/liquid_mass"]
        );
        assert_eq!(
            problems(&base.replace(r#""isp": 310"#, r#""isp": 310, "mass_flow": 8"#)),
            ["/thrust/isp"]
        );
        let no_tanks = base.split(r#""tanks": ["#).next().unwrap().to_string()
            + r#""initial": {"position": [0, 0, 1500], "velocity": [20, 0, -25], "attitude": [1, 0, 0, 0], "rates": [0, 0, 0]}, "duration": 2.0, "output_interval": 0.5}"#;
        assert_eq!(problems(&no_tanks), ["/thrust/isp"]);
        // A thrust table without its values is named, never evaluated (it was: an index out of
        // bounds, found by schemathesis through the danger zone).
        assert_eq!(
            problems(&base.replace(r#""value": [26000, 26000, 18000, 18000]"#, r#""value": []"#)),
            ["/thrust/magnitude/value"]
        );
        assert_eq!(
            problems(&base.replace(
                r#""duration": 20.0"#,
                r#""model": {"formulation": "integrated"}, "duration": 20.0"#
            )),
            ["/model/formulation"]
        );
    }

    /// The danger zone over the burn is the danger zone at each of its times.
    #[test]
    fn the_burn_sweep_is_the_danger_zone_at_each_time() {
        let base = scenario(r#", "isp": 310"#);
        let doc = format!(r#"{{"scenario": {base}, "plane": "pitch", "burn": {{"points": 5}}}}"#);
        let answer = eom_core::analysis::danger::danger_zone_json(&doc, None).unwrap();
        let burn = answer.burn.expect("the burn");
        let times: Vec<f64> = burn.iter().map(|p| p.time).collect();
        assert_eq!(times, [0.0, 5.0, 10.0, 15.0, 20.0]);
        for point in &burn {
            let at = format!(
                r#"{{"scenario": {base}, "plane": "pitch", "time": {}}}"#,
                point.time
            );
            let single = eom_core::analysis::danger::danger_zone_json(&at, None).unwrap();
            assert_eq!(point.axial_acceleration, single.axial_acceleration);
            assert_eq!(point.max_real_part, single.max_real_part);
            for (b, m) in point.modes.iter().zip(&single.modes) {
                assert_eq!(
                    (b.margin, b.required_damping_ratio),
                    (m.margin, m.required_damping_ratio)
                );
            }
        }
        // The throttle-down at 10–10.5 s lowers k3.
        assert!(burn[3].axial_acceleration < burn[2].axial_acceleration);
        let bad = r#"{"vehicle": {"mass": 15000, "inertia": 40000, "gimbal_distance": 2.0, "axial_acceleration": 1.625},
            "modes": [{"mass": 1503, "frequency": 1.722827, "station": 0.5}], "burn": {"points": 5}}"#;
        let e = eom_core::analysis::danger::DangerZoneDocument::from_json(bad)
            .unwrap()
            .validate()
            .unwrap_err();
        assert_eq!(e.errors[0].pointer, "/burn");
    }

    /// What the right-hand side reads (the time table) is the tanks' state at that time, between
    /// its nodes too, to the tank tables' own accuracy: through the 0.5 s throttle ramp, where the
    /// acceleration falls by 30 % (the damping there is the hardest), and through a fast drain
    /// (the deep drain's sphere near its apex).
    #[test]
    fn the_time_table_reads_the_tanks_as_they_are() {
        // Four modes, and ten (the table reads eight at a time: a second chunk).
        let four = scenario(r#", "isp": 310"#);
        let ten = four
            .replace(r#""analogy": "msd""#, r#""modes": 3, "analogy": "msd""#)
            .replace(r#""modes": 2"#, r#""modes": 6"#);
        for (json, modes) in [(four, 4), (ten, 10)] {
            assert_eq!(time_table_reads_the_tanks(&json), modes);
        }
        // A fast drain towards a sphere's apex and across a capsule's joints: the nodes follow
        // the fills through their tables.
        assert_eq!(time_table_reads_the_tanks(deep_drain()), 2);
    }

    /// Checks the time table of `json` against the tanks composed exactly; returns the modes.
    fn time_table_reads_the_tanks(json: &str) -> usize {
        let system = Scenario::from_json(json).unwrap().validate().unwrap();
        let table = system.tank_times.as_ref().expect("a time table");
        let mut worst: f64 = 0.0;
        // The lookup's hint (the last interval) changes where the search starts, never the
        // answer: carried along, stale, or none.
        let mut hint = 0;
        for k in 0..200 {
            let t = 0.0137 + 0.0997 * k as f64;
            let (mut exact, mut read) = (system.clone(), system.clone());
            system.tanks_at(t, &mut exact);
            system.tanks_from_table(table, t, &mut read, &mut hint);
            for stale in [0, 7 * k, usize::MAX] {
                let mut again = system.clone();
                system.tanks_from_table(table, t, &mut again, &mut { stale });
                assert_eq!(again.modes, read.modes, "t {t}, hint {stale}");
                assert_eq!(
                    (again.mass, again.cg, again.inertia),
                    (read.mass, read.cg, read.inertia)
                );
            }
            for (a, b) in exact.modes.iter().zip(&read.modes) {
                for (x, y) in [
                    (a.mass, b.mass),
                    (a.stiffness, b.stiffness),
                    (a.damping, b.damping),
                    (a.length, b.length),
                ] {
                    worst = worst.max((x - y).abs() / x.abs().max(1e-300));
                }
                worst = worst.max((a.anchor - b.anchor).norm());
            }
            worst = worst.max((exact.mass - read.mass).abs() / exact.mass);
            worst = worst.max((exact.cg - read.cg).norm());
            worst = worst.max((exact.inertia - read.inertia).norm() / exact.inertia.norm());
        }
        assert!(worst < 1e-6, "{} modes: {worst:e}", system.modes.len());
        system.modes.len()
    }

    /// A run with very many profile knots would need a time table beyond its cap: it goes
    /// without one (the tanks composed at every evaluation) and runs, its tanks draining.
    #[test]
    fn very_many_knots_go_without_a_time_table() {
        // A thrust with 5000 knots (the torque's would not do: the tanks do not see them).
        let base = scenario(r#", "isp": 310"#);
        let knots = 5000;
        let t: Vec<String> = (0..knots)
            .map(|k| format!("{}", 20.0 * k as f64 / (knots - 1) as f64))
            .collect();
        let v: Vec<&str> = (0..knots)
            .map(|k| if k % 2 == 0 { "26000" } else { "18000" })
            .collect();
        let thrust = format!(
            r#""magnitude": {{"t": [{}], "value": [{}]}}"#,
            t.join(","),
            v.join(",")
        );
        let start = base.find(r#""magnitude""#).unwrap();
        let end = start + base[start..].find(r#"}, "isp""#).unwrap() + 1;
        let json = format!("{}{}{}", &base[..start], thrust, &base[end..]);
        let system = Scenario::from_json(&json).unwrap().validate().unwrap();
        assert!(system.tank_times.is_none());
        let result = simulate(&system, None).unwrap();
        let liquid: f64 = result
            .tanks
            .iter()
            .map(|k| *k.liquid_mass.last().unwrap())
            .sum();
        assert!(
            liquid < 2500.0
                && liquid > 2000.0
                && result.rates.iter().flatten().all(|x| x.is_finite())
        );
    }
}

/// A 45° cone: `φ = x z` is harmonic, has no flux through the wall `r = z`, and meets the free
/// surface condition with `λ = 1/h`, so it is the first lateral mode exactly, and its shape on the
/// surface is the rigid lateral motion's. Every other mode is orthogonal to it there and carries
/// no slosh mass (the solver gives ≈ 1e-28 of the liquid): the spring and hinge heights of those
/// modes, a static moment over that mass, are 0/0, reported as `null` with a note.
#[test]
fn modes_without_slosh_mass_report_no_heights() {
    let doc = TankDocument::from_json(
        r#"{"shape": {"kind": "profile", "points": [[0, 0], [1, 1], [2, 1]]},
            "density": 1000.0, "acceleration": 1.625, "modes": 3, "fills": {"height": [0.6]}}"#,
    )
    .unwrap();
    let answer = doc.run(None).unwrap();
    let fill = &answer.fills[0];
    let first = &fill.modes[0];
    assert!(
        (first.frequency / (1.625_f64 / 0.6).sqrt() - 1.0).abs() < 1e-6,
        "{}",
        first.frequency
    );
    assert!(first.spring_height.is_some_and(f64::is_finite));
    for m in &fill.modes[1..] {
        assert!(m.mass.abs() < 1e-9 * fill.liquid_mass, "{}", m.mass);
        assert_eq!((m.spring_height, m.hinge_height), (None, None), "{m:?}");
    }
    assert!(
        answer.notes.len() == 1 && answer.notes[0].contains("mode(s) 2, 3 carry no slosh mass"),
        "{:?}",
        answer.notes
    );
    let json = serde_json::to_value(&answer).unwrap();
    assert!(json["fills"][0]["modes"][1]["spring_height"].is_null());
}
