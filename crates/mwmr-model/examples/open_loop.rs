//! A short open-loop trajectory: the prediction model and the uncertain plant under the same
//! torques (forward, then sideways, then turning in place), printed every 0.1 s.
//!
//! `cargo run -p mwmr-model --example open_loop`

use mwmr_model::{Integrator, Plant, PlantSettings, RobotModel, RobotParams, State, Torque};

fn main() -> Result<(), mwmr_model::ModelError> {
    let model = RobotModel::new(RobotParams::default())?;
    let plant = Plant::new(model.clone(), &PlantSettings::default(), 42)?;
    let t_s = model.params().sample_time;
    let phases = [
        ("forward", Torque::repeat(0.2)),
        ("sideways", Torque::new(-0.2, 0.2, 0.2, -0.2)),
        ("turn", Torque::new(-0.05, 0.05, -0.05, 0.05)),
    ];
    let (mut predicted, mut actual) = (State::default(), State::default());
    println!("    t  phase      | model x      y      θ    | plant x      y      θ");
    let mut k = 0usize;
    for (name, u) in phases {
        for _ in 0..20 {
            predicted = model.predict(&predicted, &u, Integrator::default());
            actual = plant.step(&actual, &u, k as f64 * t_s);
            k += 1;
            if k.is_multiple_of(4) {
                let (p, a) = (predicted.pose, actual.pose);
                println!(
                    "{:5.2}  {name:<9}  | {:6.3} {:6.3} {:6.3} | {:6.3} {:6.3} {:6.3}",
                    k as f64 * t_s,
                    p.x,
                    p.y,
                    p.z,
                    a.x,
                    a.y,
                    a.z
                );
            }
        }
    }
    Ok(())
}
