//! The uncertain plant: seeded draws, bounds, symmetry and definiteness, the disturbance bound.

mod common;

use common::{model, plant_settings};
use mwmr_model::nalgebra::Matrix4;
use mwmr_model::{
    Plant, PlantSettings, State, Torque, UncertaintyMode, UncertaintySettings, WheelSpeeds,
};

#[test]
fn a_seed_fixes_the_draw() {
    let s = PlantSettings::default();
    let a = Plant::new(model(), &s, 99).unwrap();
    let b = Plant::new(model(), &s, 99).unwrap();
    let c = Plant::new(model(), &s, 100).unwrap();
    assert_eq!(a.delta_kinematics(), b.delta_kinematics());
    assert_eq!(a.delta_mass(), b.delta_mass());
    assert_eq!(a.delta_viscous(), b.delta_viscous());
    assert_eq!(a.delta_friction(), b.delta_friction());
    assert_eq!(a.disturbance_profile(), b.disturbance_profile());
    let s0 = State::default();
    let u = Torque::new(1.0, -2.0, 0.5, 0.0);
    assert_eq!(a.step(&s0, &u, 0.3), b.step(&s0, &u, 0.3));
    assert_ne!(a.delta_kinematics(), c.delta_kinematics());
    assert_ne!(a.step(&s0, &u, 0.3), c.step(&s0, &u, 0.3));
}

#[test]
fn changing_one_bound_leaves_the_other_draws_alone() {
    let s = PlantSettings::default();
    let mut t = s.clone();
    t.uncertainty.mass_bound = 0.05;
    let a = Plant::new(model(), &s, 4).unwrap();
    let b = Plant::new(model(), &t, 4).unwrap();
    assert_eq!(a.delta_kinematics(), b.delta_kinematics());
    assert_eq!(a.disturbance_profile(), b.disturbance_profile());
    assert_ne!(a.delta_mass(), b.delta_mass());
}

#[test]
fn every_relative_draw_lies_within_its_bounds() {
    let m = model();
    let u = UncertaintySettings::default();
    for seed in 0..300 {
        let p = Plant::new(m.clone(), &plant_settings(UncertaintyMode::Relative), seed).unwrap();
        let jp = m.jacobian_pinv();
        for (d, x) in p.delta_kinematics().iter().zip(jp.iter()) {
            assert!(d.abs() < u.kinematic_bound * x.abs(), "ΔJ {d} vs {x}");
        }
        for (d, x) in p.delta_mass().iter().zip(m.mass_matrix().iter()) {
            assert!(d.abs() < u.mass_bound * x.abs(), "ΔM {d} vs {x}");
        }
        for (d, x) in p.delta_viscous().iter().zip(m.viscous_matrix().iter()) {
            assert!(d.abs() <= u.viscous_bound * x.abs(), "ΔH {d} vs {x}");
        }
        for d in p.delta_friction().iter() {
            assert!(d.abs() < u.friction_bound * m.friction_force());
        }
        assert_eq!(p.delta_mass(), &p.delta_mass().transpose());
        assert!((m.mass_matrix() + p.delta_mass()).cholesky().is_some());
        // the disturbance: peak below the bound, every sample below the peak
        let peak = p.disturbance_profile().peak();
        assert!(
            peak.iter()
                .all(|&a| a < u.disturbance_bound && a >= 0.5 * u.disturbance_bound)
        );
        for k in 0..400 {
            let d = p.disturbance(k as f64 * 0.05);
            for i in 0..4 {
                assert!(d[i].abs() <= peak[i] * (1.0 + 1e-12));
            }
        }
    }
}

#[test]
fn every_absolute_draw_lies_within_its_bounds_and_keeps_the_mass_definite() {
    let m = model();
    let u = UncertaintySettings::default();
    for seed in 0..100 {
        let p = Plant::new(m.clone(), &plant_settings(UncertaintyMode::Absolute), seed).unwrap();
        assert!(p.delta_kinematics().amax() < u.kinematic_bound);
        assert!(p.delta_mass().amax() < u.mass_bound);
        assert!(p.delta_viscous().amax() < u.viscous_bound);
        assert!(p.delta_friction().amax() < u.friction_bound);
        assert_eq!(p.delta_viscous(), &p.delta_viscous().transpose());
        assert!((m.mass_matrix() + p.delta_mass()).cholesky().is_some());
    }
}

#[test]
fn the_disturbance_varies_in_time() {
    let p = Plant::new(model(), &PlantSettings::default(), 8).unwrap();
    let a = p.disturbance(0.0);
    let b = p.disturbance(1.3);
    assert!((a - b).amax() > 1e-3);
}

#[test]
fn mode_none_is_the_nominal_model() {
    let p = Plant::new(model(), &plant_settings(UncertaintyMode::None), 5).unwrap();
    assert_eq!(p.delta_mass(), &Matrix4::zeros());
    // exact zeros are the contract here
    assert!(p.delta_kinematics().iter().all(|&d| d == 0.0));
    assert!(p.delta_friction().iter().all(|&d| d == 0.0));
    assert_eq!(p.disturbance(0.7), Torque::zeros());
    // and its step is the RK4 solution of the nominal model: close to fine semi-implicit Euler
    let s0 = State::new(Default::default(), WheelSpeeds::new(5.0, 6.0, 7.0, 8.0));
    let u = Torque::new(0.4, 0.3, 0.2, 0.1);
    let fine = PlantSettings {
        substeps: 1000,
        ..plant_settings(UncertaintyMode::None)
    };
    let q = Plant::new(model(), &fine, 5).unwrap();
    let (a, b) = (p.step(&s0, &u, 0.0), q.step(&s0, &u, 0.0));
    assert!((a.wheel_speeds - b.wheel_speeds).amax() < 1e-9);
    assert!((a.pose - b.pose).amax() < 1e-10);
}
