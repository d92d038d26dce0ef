//! One prediction step (the PSO-DMPC inner loop evaluates it `N_p` times per particle) and one
//! plant step (10 RK4 sub-steps with disturbance), from a moving state.

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, criterion_group};
use mwmr_model::{
    Integrator, Plant, PlantSettings, Pose, RobotModel, RobotParams, State, Torque,
    UncertaintyMode, UncertaintySettings, WheelSpeeds,
};

fn bench(c: &mut Criterion) {
    let model = RobotModel::new(RobotParams::default()).expect("Table 1 is valid");
    let plant =
        Plant::new(model.clone(), &PlantSettings::default(), 1).expect("defaults are valid");
    let s = State::new(
        Pose::new(1.0, 2.0, 0.3),
        WheelSpeeds::new(4.0, 6.0, 5.0, 3.0),
    );
    let u = Torque::new(1.5, -0.5, 2.0, 0.7);
    let rest = State::new(Pose::new(1.0, 2.0, 0.3), WheelSpeeds::zeros());
    let small = Torque::new(0.01, -0.02, 0.0, 0.015);

    // what one heading costs on its own: the floor under a prediction step
    c.bench_function("baseline/sin_cos", |b| {
        b.iter(|| black_box(0.3f64).sin_cos())
    });
    c.bench_function("predict/semi_implicit_euler", |b| {
        b.iter(|| model.predict(black_box(&s), black_box(&u), Integrator::SemiImplicitEuler))
    });
    c.bench_function("predict/explicit_euler", |b| {
        b.iter(|| model.predict(black_box(&s), black_box(&u), Integrator::ExplicitEuler))
    });
    c.bench_function("predict/at_rest_held_by_friction", |b| {
        b.iter(|| {
            model.predict(
                black_box(&rest),
                black_box(&small),
                Integrator::SemiImplicitEuler,
            )
        })
    });
    c.bench_function("predict/horizon_7", |b| {
        b.iter(|| {
            let mut st = *black_box(&s);
            for _ in 0..7 {
                st = model.predict(&st, black_box(&u), Integrator::SemiImplicitEuler);
            }
            st
        })
    });
    c.bench_function("plant/step_10_rk4_substeps", |b| {
        b.iter(|| plant.step(black_box(&s), black_box(&u), black_box(0.5)))
    });
}

/// Fastest of many short batches, ns per call: robust to other work on the machine, printed
/// before criterion's own (mean-based) figures.
fn fastest_batch_ns(mut f: impl FnMut(), calls: u32) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..300 {
        let t = Instant::now();
        for _ in 0..calls {
            f();
        }
        best = best.min(t.elapsed().as_secs_f64() * 1e9 / f64::from(calls));
    }
    best
}

/// Name, closure, calls per batch.
type Row<'a> = (&'static str, Box<dyn FnMut() + 'a>, u32);

fn fastest_batches() {
    let model = RobotModel::new(RobotParams::default()).expect("Table 1 is valid");
    let plant =
        Plant::new(model.clone(), &PlantSettings::default(), 1).expect("defaults are valid");
    let s = State::new(
        Pose::new(1.0, 2.0, 0.3),
        WheelSpeeds::new(4.0, 6.0, 5.0, 3.0),
    );
    let u = Torque::new(1.5, -0.5, 2.0, 0.7);
    let rest = State::new(Pose::new(1.0, 2.0, 0.3), WheelSpeeds::zeros());
    let small = Torque::new(0.01, -0.02, 0.0, 0.015);
    println!("fastest of 300 batches (ns per call):");
    let nominal = Plant::new(
        model.clone(),
        &PlantSettings {
            uncertainty: UncertaintySettings {
                mode: UncertaintyMode::None,
                ..UncertaintySettings::default()
            },
            ..PlantSettings::default()
        },
        1,
    )
    .expect("valid");
    let rows: [Row<'_>; 7] = [
        (
            "baseline/sin_cos",
            Box::new(|| {
                black_box(black_box(0.3f64).sin_cos());
            }),
            10_000,
        ),
        (
            "predict/semi_implicit_euler",
            Box::new(|| {
                black_box(model.predict(
                    black_box(&s),
                    black_box(&u),
                    Integrator::SemiImplicitEuler,
                ));
            }),
            10_000,
        ),
        (
            "predict/explicit_euler",
            Box::new(|| {
                black_box(model.predict(black_box(&s), black_box(&u), Integrator::ExplicitEuler));
            }),
            10_000,
        ),
        (
            "predict/at_rest_held_by_friction",
            Box::new(|| {
                black_box(model.predict(
                    black_box(&rest),
                    black_box(&small),
                    Integrator::SemiImplicitEuler,
                ));
            }),
            10_000,
        ),
        (
            "plant/step_10_rk4_substeps",
            Box::new(|| {
                black_box(plant.step(black_box(&s), black_box(&u), black_box(0.5)));
            }),
            200,
        ),
        (
            "plant/step_nominal_no_disturbance",
            Box::new(|| {
                black_box(nominal.step(black_box(&s), black_box(&u), black_box(0.5)));
            }),
            200,
        ),
        (
            "plant/step_at_rest_held",
            Box::new(|| {
                black_box(plant.step(black_box(&rest), black_box(&small), black_box(0.5)));
            }),
            200,
        ),
    ];
    for (name, mut f, calls) in rows {
        println!("  {name:<36} {:>9.1}", fastest_batch_ns(&mut f, calls));
    }
}

criterion_group!(benches, bench);

fn main() {
    fastest_batches();
    benches();
    Criterion::default().configure_from_args().final_summary();
}
