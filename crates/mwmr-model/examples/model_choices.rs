//! Prints the measurements behind the choices recorded in `docs/paper-map.md` ("§2.1 Model"):
//! what each reading of the uncertainty bounds does, and how the two Euler variants of the
//! prediction model compare with the RK4 plant.
//!
//! `cargo run --release -p mwmr-model --example model_choices`

use mwmr_model::nalgebra::Matrix4;
use mwmr_model::{
    Integrator, Plant, PlantSettings, Pose, RobotModel, RobotParams, State, Torque,
    UncertaintyMode, UncertaintySettings, WheelSpeeds,
};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

fn settings(mode: UncertaintyMode) -> PlantSettings {
    PlantSettings {
        uncertainty: UncertaintySettings {
            mode,
            ..UncertaintySettings::default()
        },
        ..PlantSettings::default()
    }
}

fn mean_max(v: &[f64]) -> (f64, f64) {
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    (mean, v.iter().cloned().fold(0.0, f64::max))
}

fn main() -> Result<(), mwmr_model::ModelError> {
    let model = RobotModel::new(RobotParams::default())?;
    let seeds = 0..500u64;

    println!("## Uncertainty readings ({} seeds)", seeds.end);
    println!(
        "reading   | ‖ΔJ‖/‖J⁺‖ mean (max) | ‖ΔM‖/‖M_n‖ | ‖ΔH‖/‖H_n‖ | |ΔF|/f | H+ΔH indefinite"
    );
    for mode in [UncertaintyMode::Relative, UncertaintyMode::Absolute] {
        let (mut j, mut m, mut h, mut f, mut indefinite) = (vec![], vec![], vec![], vec![], 0);
        for seed in seeds.clone() {
            let p = Plant::new(model.clone(), &settings(mode), seed)?;
            j.push(p.delta_kinematics().norm() / model.jacobian_pinv().norm());
            m.push(p.delta_mass().norm() / model.mass_matrix().norm());
            h.push(p.delta_viscous().norm() / model.viscous_matrix().norm());
            f.push(p.delta_friction().amax() / model.friction_force());
            if (model.viscous_matrix() + p.delta_viscous())
                .symmetric_eigenvalues()
                .min()
                < 0.0
            {
                indefinite += 1;
            }
        }
        let fmt = |v: &[f64]| {
            let (a, b) = mean_max(v);
            format!("{a:.3} ({b:.3})")
        };
        println!(
            "{mode:?} | {} | {} | {} | {} | {indefinite}/{}",
            fmt(&j),
            fmt(&m),
            fmt(&h),
            fmt(&f),
            seeds.end
        );
    }
    // how often a literal ΔM draw (symmetric, |entries| < 0.1) leaves M_n + ΔM definite
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let trials = 100_000;
    let mut definite = 0;
    for _ in 0..trials {
        let mut d = Matrix4::zeros();
        for i in 0..4 {
            for k in i..4 {
                let v = rng.random_range(-0.1..0.1);
                d[(i, k)] = v;
                d[(k, i)] = v;
            }
        }
        if (model.mass_matrix() + d).cholesky().is_some() {
            definite += 1;
        }
    }
    println!("literal ΔM: M_n + ΔM positive definite in {definite} of {trials} draws");

    // Open loop: 1 s of equal torques (straight along x) from rest, plant vs nominal.
    println!("\n## Open loop, 1 s of u = (1,1,1,1) N·m from rest: plant − nominal at t = 1 s");
    let nominal = Plant::new(model.clone(), &settings(UncertaintyMode::None), 0)?;
    let run = |p: &Plant, u: Torque| {
        let mut s = State::default();
        for k in 0..40 {
            s = p.step(&s, &u, k as f64 * 0.025);
        }
        s
    };
    let u = Torque::repeat(1.0);
    let reference = run(&nominal, u);
    println!(
        "nominal: x = {:.3} m, y = {:.3} m, θ = {:.4} rad",
        reference.pose.x, reference.pose.y, reference.pose.z
    );
    for (mode, disturbance) in [
        (UncertaintyMode::Relative, 0.0),
        (UncertaintyMode::Relative, 0.5),
        (UncertaintyMode::Absolute, 0.0),
        (UncertaintyMode::Absolute, 0.5),
    ] {
        let (mut dist, mut head) = (vec![], vec![]);
        let mut st = settings(mode);
        st.uncertainty.disturbance_bound = disturbance;
        for seed in seeds.clone() {
            let p = Plant::new(model.clone(), &st, seed)?;
            let s = run(&p, u);
            dist.push((s.pose.xy() - reference.pose.xy()).norm());
            head.push((s.pose.z - reference.pose.z).abs());
        }
        let (dm, dx) = mean_max(&dist);
        let (hm, hx) = mean_max(&head);
        let finite = dist.iter().filter(|d| d.is_finite()).count();
        println!(
            "{mode:?}, |u_d| < {disturbance}: position error mean {dm:.3e} m (max {dx:.3e}), heading error mean {hm:.3e} rad (max {hx:.3e}); finite in {finite}/{}",
            seeds.end
        );
    }
    // the disturbance alone, from rest with zero torque
    let mut drift = vec![];
    for seed in seeds.clone() {
        let p = Plant::new(model.clone(), &settings(UncertaintyMode::Relative), seed)?;
        drift.push(run(&p, Torque::zeros()).pose.xy().norm());
    }
    let (a, b) = mean_max(&drift);
    println!(
        "Relative, zero torque (disturbance only): drift after 1 s mean {a:.3} m (max {b:.3})"
    );

    println!("\n## Prediction model vs nominal RK4 plant (10 sub-steps)");
    let plant = nominal;
    let s0 = State::new(Pose::zeros(), WheelSpeeds::zeros());
    let u = Torque::repeat(2.0);
    let exact = plant.step(&s0, &u, 0.0);
    for integrator in [Integrator::ExplicitEuler, Integrator::SemiImplicitEuler] {
        let one = model.predict(&s0, &u, integrator);
        let two = model.predict(&one, &u, integrator);
        println!(
            "{integrator:?}: x after 1 step {:.3e} m (plant {:.3e}), after 2 steps {:.3e} m (plant {:.3e})",
            one.pose.x,
            exact.pose.x,
            two.pose.x,
            plant.step(&exact, &u, 0.025).pose.x
        );
    }
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
    let trials = 2000;
    for integrator in [Integrator::ExplicitEuler, Integrator::SemiImplicitEuler] {
        let mut rng_local = rng.clone();
        let (mut pos, mut head) = (vec![], vec![]);
        for _ in 0..trials {
            let body = mwmr_model::nalgebra::Vector3::new(
                rng_local.random_range(-1.0..1.0),
                rng_local.random_range(-1.0..1.0),
                rng_local.random_range(-1.0..1.0),
            );
            let th = rng_local.random_range(-3.0..3.0);
            let start = State::new(
                Pose::new(0.0, 0.0, th),
                model.wheel_speeds_for_body_velocity(&body),
            );
            let (mut a, mut b) = (start, start);
            for k in 0..7 {
                let u = Torque::from_fn(|_, _| rng_local.random_range(-5.0..5.0));
                a = model.predict(&a, &u, integrator);
                b = plant.step(&b, &u, k as f64 * 0.025);
            }
            pos.push((a.pose.xy() - b.pose.xy()).norm());
            head.push((a.pose.z - b.pose.z).abs());
        }
        let (pm, px) = mean_max(&pos);
        let (hm, hx) = mean_max(&head);
        println!(
            "{integrator:?}: 7-step pose error, random |u| ≤ 5 N·m, |v| ≤ 1: position mean {pm:.2e} m (max {px:.2e}), heading mean {hm:.2e} rad (max {hx:.2e})"
        );
    }
    let _ = rng.random::<f64>();

    println!(
        "\n## Plant RK4 order: error(2 sub-steps) / error(4 sub-steps), 8 steps, reference 512"
    );
    let s0 = State::new(
        Pose::new(0.0, 0.0, 0.2),
        WheelSpeeds::new(30.0, 50.0, 20.0, 45.0),
    );
    let frictionless = RobotParams {
        static_friction_coefficient: 0.0,
        ..RobotParams::default()
    };
    let accelerating = model.mass_matrix() * WheelSpeeds::new(300.0, 500.0, 200.0, 450.0);
    for (name, params, u) in [
        (
            "mu = 0, wheels through zero",
            frictionless,
            Torque::new(5.0, -3.0, 4.0, -5.0),
        ),
        (
            "friction on, away from zero",
            RobotParams::default(),
            accelerating,
        ),
    ] {
        let run = |n: usize| -> Result<State, mwmr_model::ModelError> {
            let st = PlantSettings {
                substeps: n,
                ..settings(UncertaintyMode::None)
            };
            let p = Plant::new(RobotModel::new(params.clone())?, &st, 0)?;
            let mut s = s0;
            for k in 0..8 {
                s = p.step(&s, &u, k as f64 * 0.025);
            }
            Ok(s)
        };
        let reference = run(512)?;
        let err = |s: State| {
            s.to_array()
                .iter()
                .zip(reference.to_array())
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
        };
        let (e2, e4, e8) = (err(run(2)?), err(run(4)?), err(run(8)?));
        println!(
            "{name}: errors {e2:.2e}, {e4:.2e}, {e8:.2e}; ratios {:.1}, {:.1}",
            e2 / e4,
            e4 / e8
        );
    }
    Ok(())
}
