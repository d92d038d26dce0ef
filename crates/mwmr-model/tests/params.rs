//! Constructors reject invalid values, naming the field; settings files name only what differs.

mod common;

use mwmr_model::{
    ModelError, Plant, PlantSettings, RobotModel, RobotParams, UncertaintyMode, UncertaintySettings,
};

type Setter = fn(&mut RobotParams, f64);

fn params_fields() -> Vec<(&'static str, Setter, f64)> {
    // (field, setter, an out-of-domain finite value)
    vec![
        ("mass", |p, v| p.mass = v, 0.0),
        ("sample_time", |p, v| p.sample_time = v, -0.025),
        ("wheel_radius", |p, v| p.wheel_radius = v, 0.0),
        ("inertia_z", |p, v| p.inertia_z = v, -1.0),
        ("inertia_wheel", |p, v| p.inertia_wheel = v, 0.0),
        ("half_length", |p, v| p.half_length = v, -0.1),
        ("half_width", |p, v| p.half_width = v, 0.0),
        ("viscous_friction", |p, v| p.viscous_friction = v, -0.2),
        (
            "static_friction_coefficient",
            |p, v| p.static_friction_coefficient = v,
            -0.1,
        ),
        ("gravity", |p, v| p.gravity = v, -9.8),
        ("torque_min", |p, v| p.torque_min = v, 5.0), // the paper's misprint
        ("torque_max", |p, v| p.torque_max = v, -5.0),
    ]
}

fn field_of(e: &ModelError) -> &'static str {
    match e {
        ModelError::InvalidParameter { field, .. } | ModelError::InvalidCount { field, .. } => {
            field
        }
        _ => "",
    }
}

#[test]
fn table_1_is_valid() {
    assert!(RobotParams::default().validate().is_ok());
    assert!(PlantSettings::default().validate().is_ok());
}

#[test]
fn every_robot_parameter_rejects_bad_values_by_name() {
    for (field, set, bad) in params_fields() {
        for v in [bad, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut p = RobotParams::default();
            set(&mut p, v);
            let e = RobotModel::new(p).expect_err(field);
            assert_eq!(field_of(&e), field, "{field} = {v}");
            assert!(e.to_string().contains(field) && e.to_string().contains("expected"));
        }
    }
}

#[test]
fn torque_limits_must_leave_room() {
    let p = RobotParams {
        torque_min: 0.0,
        torque_max: 0.0,
        ..RobotParams::default()
    };
    assert_eq!(field_of(&p.validate().unwrap_err()), "torque_max");
}

type USetter = fn(&mut UncertaintySettings, f64);

#[test]
fn every_plant_setting_rejects_bad_values_by_name() {
    let fields: Vec<(&'static str, USetter, f64)> = vec![
        (
            "uncertainty.kinematic_bound",
            |u, v| u.kinematic_bound = v,
            1.0,
        ),
        ("uncertainty.mass_bound", |u, v| u.mass_bound = v, -0.1),
        ("uncertainty.viscous_bound", |u, v| u.viscous_bound = v, 1.5),
        (
            "uncertainty.friction_bound",
            |u, v| u.friction_bound = v,
            -1.0,
        ),
        (
            "uncertainty.disturbance_bound",
            |u, v| u.disturbance_bound = v,
            -0.5,
        ),
        (
            "uncertainty.disturbance_min_frequency",
            |u, v| u.disturbance_min_frequency = v,
            -1.0,
        ),
        (
            "uncertainty.disturbance_max_frequency",
            |u, v| u.disturbance_max_frequency = v,
            0.05,
        ),
    ];
    let model = common::model();
    for (field, set, bad) in fields {
        for v in [bad, f64::NAN, f64::INFINITY] {
            let mut s = PlantSettings::default();
            set(&mut s.uncertainty, v);
            let e = Plant::new(model.clone(), &s, 0).expect_err(field);
            assert_eq!(field_of(&e), field, "{field} = {v}");
        }
    }
    // the relative-mode ceiling does not apply to the literal reading
    let mut s = PlantSettings::default();
    s.uncertainty.mode = UncertaintyMode::Absolute;
    s.uncertainty.kinematic_bound = 1.0;
    assert!(s.validate().is_ok());
    for (field, n, comps) in [
        ("substeps", 0, 3),
        ("substeps", 100_001, 3),
        ("uncertainty.disturbance_components", 10, 0),
        ("uncertainty.disturbance_components", 10, 9),
    ] {
        let mut s = PlantSettings {
            substeps: n,
            ..PlantSettings::default()
        };
        s.uncertainty.disturbance_components = comps;
        assert_eq!(field_of(&s.validate().unwrap_err()), field);
    }
}

#[test]
fn settings_files_name_only_what_differs_and_unknown_fields_are_rejected() {
    let p: RobotParams = serde_json::from_str(r#"{"mass": 6.0}"#).unwrap();
    assert_eq!(
        p,
        RobotParams {
            mass: 6.0,
            ..RobotParams::default()
        }
    );
    assert!(serde_json::from_str::<RobotParams>(r#"{"mas": 6.0}"#).is_err());
    let s: PlantSettings =
        serde_json::from_str(r#"{"uncertainty": {"mode": "absolute", "mass_bound": 0.01}}"#)
            .unwrap();
    assert_eq!(s.substeps, 10);
    assert_eq!(s.uncertainty.mode, UncertaintyMode::Absolute);
    assert_eq!(
        s.uncertainty,
        UncertaintySettings {
            mode: UncertaintyMode::Absolute,
            mass_bound: 0.01,
            ..UncertaintySettings::default()
        }
    );
    assert!(serde_json::from_str::<PlantSettings>(r#"{"uncertainty": {"bound": 1}}"#).is_err());
    assert!(serde_json::from_str::<UncertaintySettings>(r#"{"mode": "literal"}"#).is_err());
    let i: mwmr_model::Integrator = serde_json::from_str(r#""explicit_euler""#).unwrap();
    assert_eq!(i, mwmr_model::Integrator::ExplicitEuler);
}
