//! Constructors and solves reject wrong shapes and values, naming the field at fault; options
//! read from text default to the paper's values; special objectives behave as documented.

use mwmr_pso::test_functions::sphere;
use mwmr_pso::{GbestUpdate, Pso, PsoError, PsoOptions, Status};

fn field_of(result: Result<(), PsoError>) -> &'static str {
    match result {
        Err(PsoError::InvalidOption { field, .. }) => field,
        other => panic!("expected InvalidOption, got {other:?}"),
    }
}

#[test]
fn defaults_are_the_papers_values_and_valid() {
    let o = PsoOptions::default();
    assert_eq!((o.particles, o.iterations), (50, 5));
    approx::assert_relative_eq!(o.w_max, 0.9);
    approx::assert_relative_eq!(o.w_min, 0.4);
    approx::assert_relative_eq!(o.c1, 2.0);
    approx::assert_relative_eq!(o.c2, 2.0);
    assert!(!o.parallel);
    o.validate().expect("defaults are valid");
}

#[test]
fn invalid_options_name_their_field() {
    let base = PsoOptions::default;
    let cases: Vec<(PsoOptions, &str)> = vec![
        (
            PsoOptions {
                particles: 0,
                ..base()
            },
            "particles",
        ),
        (
            PsoOptions {
                iterations: 0,
                ..base()
            },
            "iterations",
        ),
        (PsoOptions { c1: -1.0, ..base() }, "c1"),
        (PsoOptions { c2: -0.1, ..base() }, "c2"),
        (
            PsoOptions {
                c2: f64::NAN,
                ..base()
            },
            "c2",
        ),
        (
            PsoOptions {
                w_max: -0.5,
                w_min: -1.0,
                ..base()
            },
            "w_max",
        ),
        (
            PsoOptions {
                w_min: -0.1,
                ..base()
            },
            "w_min",
        ),
        (
            PsoOptions {
                w_min: 0.95,
                ..base()
            },
            "w_min",
        ),
        (
            PsoOptions {
                w_max: f64::INFINITY,
                ..base()
            },
            "w_max",
        ),
        (
            PsoOptions {
                velocity_limit: 0.0,
                ..base()
            },
            "velocity_limit",
        ),
        (
            PsoOptions {
                velocity_limit: -1.0,
                ..base()
            },
            "velocity_limit",
        ),
        (
            PsoOptions {
                velocity_limit: f64::NAN,
                ..base()
            },
            "velocity_limit",
        ),
        (
            PsoOptions {
                parallel: true,
                gbest_update: GbestUpdate::Sequential,
                ..base()
            },
            "parallel",
        ),
    ];
    for (options, field) in cases {
        assert_eq!(field_of(options.validate()), field, "{options:?}");
        let err = Pso::new(&[0.0], &[1.0], options).expect_err("rejected");
        assert!(
            err.to_string().contains(field),
            "message names `{field}`: {err}"
        );
    }
}

#[test]
fn invalid_bounds_are_rejected() {
    let o = PsoOptions::default;
    assert!(matches!(
        Pso::new(&[], &[], o()),
        Err(PsoError::EmptyBounds)
    ));
    assert!(matches!(
        Pso::new(&[0.0, 0.0], &[1.0], o()),
        Err(PsoError::BoundsLength {
            field: "upper",
            expected: 2,
            found: 1
        })
    ));
    assert!(matches!(
        Pso::new(&[1.0], &[0.0], o()),
        Err(PsoError::InvertedBounds { index: 0, .. })
    ));
    assert!(matches!(
        Pso::new(&[0.0, f64::NAN], &[1.0, 1.0], o()),
        Err(PsoError::NonFiniteBound {
            field: "lower",
            index: 1,
            ..
        })
    ));
    assert!(matches!(
        Pso::new(&[0.0], &[f64::INFINITY], o()),
        Err(PsoError::NonFiniteBound {
            field: "upper",
            index: 0,
            ..
        })
    ));
    assert!(matches!(
        Pso::new(&[-f64::MAX], &[f64::MAX], o()),
        Err(PsoError::InvertedBounds { index: 0, .. })
    ));
    let mut pso = Pso::new(&[0.0; 3], &[1.0; 3], o()).expect("valid");
    assert!(matches!(
        pso.set_bounds(&[0.0; 2], &[1.0; 2]),
        Err(PsoError::BoundsLength {
            field: "lower",
            expected: 3,
            found: 2
        })
    ));
    assert!(matches!(
        pso.set_bounds(&[0.0; 3], &[1.0; 4]),
        Err(PsoError::BoundsLength {
            field: "upper",
            expected: 3,
            found: 4
        })
    ));
    assert!(pso.set_bounds(&[0.0, 2.0, 0.0], &[1.0, 1.0, 1.0]).is_err());
    assert_eq!(pso.lower(), &[0.0; 3], "unchanged on error");
    pso.set_bounds(&[-1.0; 3], &[2.0; 3]).expect("valid");
    assert_eq!(pso.upper(), &[2.0; 3]);
}

#[test]
fn invalid_warm_starts_are_rejected() {
    let o = PsoOptions {
        particles: 2,
        ..PsoOptions::default()
    };
    let mut pso = Pso::new(&[0.0; 3], &[1.0; 3], o).expect("valid");
    let short = [0.5; 2];
    let good = [0.5; 3];
    assert!(matches!(
        pso.minimize(&sphere, &[&good, &short], 0),
        Err(PsoError::WarmStartLength {
            index: 1,
            expected: 3,
            found: 2
        })
    ));
    let nan = [0.5, f64::NAN, 0.5];
    assert!(matches!(
        pso.minimize(&sphere, &[&nan], 0),
        Err(PsoError::WarmStartNaN {
            index: 0,
            component: 1
        })
    ));
    assert!(matches!(
        pso.minimize(&sphere, &[&good, &good, &good], 0),
        Err(PsoError::TooManyWarmStarts {
            expected: 2,
            found: 3
        })
    ));
}

#[test]
fn a_warm_start_at_the_optimum_returns_the_optimum() {
    let optimum = [0.25, -1.5, 3.0, 0.0, 2.0];
    let f = |x: &[f64]| {
        x.iter()
            .zip(&optimum)
            .map(|(a, o)| (a - o) * (a - o))
            .sum::<f64>()
    };
    for update in [GbestUpdate::Synchronous, GbestUpdate::Sequential] {
        let options = PsoOptions {
            gbest_update: update,
            ..PsoOptions::default()
        };
        let mut pso = Pso::new(&[-5.0; 5], &[5.0; 5], options).expect("valid");
        let s = pso.minimize(&f, &[&optimum], 9).expect("solve");
        assert_eq!(s.best_position, optimum, "{update:?}");
        assert_eq!(s.best_cost.to_bits(), 0.0f64.to_bits());
    }
}

#[test]
fn a_swarm_of_warm_starts_only_solves_in_every_mode() {
    // No particle is drawn at random: the first round evaluates exactly the warm starts.
    let f = |x: &[f64]| x.iter().map(|v| (v - 1.0) * (v - 1.0)).sum::<f64>();
    let starts: Vec<[f64; 3]> = (0..6).map(|i| [i as f64 - 2.0; 3]).collect();
    let starts: Vec<&[f64]> = starts.iter().map(|s| &s[..]).collect();
    for (update, parallel) in [
        (GbestUpdate::Synchronous, false),
        (GbestUpdate::Synchronous, true),
        (GbestUpdate::Sequential, false),
    ] {
        let options = PsoOptions {
            particles: 6,
            iterations: 4,
            gbest_update: update,
            parallel,
            ..PsoOptions::default()
        };
        let mut pso = Pso::new(&[-5.0; 3], &[5.0; 3], options).expect("valid");
        let s = pso.minimize(&f, &starts, 3).expect("solve");
        // The warm start at (1, 1, 1) is the optimum, and the result can only match it.
        assert_eq!(
            s.history[0].to_bits(),
            0.0f64.to_bits(),
            "{update:?} {parallel}"
        );
        assert_eq!(s.best_position, [1.0; 3], "{update:?} {parallel}");
    }
}

#[test]
fn a_warm_start_outside_the_box_is_clamped() {
    let mut pso = Pso::new(
        &[0.0; 2],
        &[1.0; 2],
        PsoOptions {
            iterations: 1,
            ..PsoOptions::default()
        },
    )
    .expect("valid");
    // The optimum of this cost over the box is the corner (1, 0), which the clamped warm start hits.
    let f = |x: &[f64]| -x[0] + x[1];
    let s = pso
        .minimize(&f, &[&[7.0, f64::NEG_INFINITY]], 0)
        .expect("solve");
    assert_eq!(s.best_position, [1.0, 0.0]);
}

#[test]
fn non_finite_costs_do_not_poison_the_swarm() {
    // NaN, −∞ and +∞ on half the box; the other half is a sphere around 0.5.
    let f = |x: &[f64]| {
        if x[0] < 0.0 {
            [f64::NAN, f64::NEG_INFINITY, f64::INFINITY][(x[1].abs() * 10.0) as usize % 3]
        } else {
            x.iter().map(|v| (v - 0.5) * (v - 0.5)).sum()
        }
    };
    let options = PsoOptions {
        iterations: 50,
        ..PsoOptions::default()
    };
    let mut pso = Pso::new(&[-1.0; 4], &[1.0; 4], options).expect("valid");
    let s = pso.minimize(&f, &[], 4).expect("solve");
    assert_eq!(s.status, Status::MaxIterations);
    assert!(
        s.best_cost.is_finite() && s.best_cost < 1e-2,
        "{}",
        s.best_cost
    );
    assert!(s.best_position[0] >= 0.0);
    assert!(s.history.iter().all(|h| !h.is_nan()));
}

#[test]
fn an_objective_that_is_never_finite_reports_it() {
    let mut pso = Pso::new(&[-1.0; 3], &[1.0; 3], PsoOptions::default()).expect("valid");
    let s = pso.minimize(&|_: &[f64]| f64::NAN, &[], 0).expect("solve");
    assert_eq!(s.status, Status::NoFiniteCost);
    assert!(s.best_cost.is_infinite() && s.best_cost > 0.0);
    assert!(s.best_position.iter().all(|x| (-1.0..=1.0).contains(x)));
}

#[test]
fn inertia_runs_from_w_max_to_w_min_over_the_moves() {
    let o = PsoOptions::default(); // 5 rounds → 4 moves
    let w: Vec<f64> = (1..5).map(|nc| o.inertia(nc)).collect();
    approx::assert_relative_eq!(w[0], 0.9);
    approx::assert_relative_eq!(w[3], 0.4);
    assert!(w.windows(2).all(|p| p[1] < p[0]));
    approx::assert_relative_eq!(w[1], 0.9 - 0.5 / 3.0);
    let two = PsoOptions {
        iterations: 2,
        ..PsoOptions::default()
    };
    approx::assert_relative_eq!(two.inertia(1), 0.9);
}

#[test]
fn options_from_text_fill_in_the_paper_and_reject_unknown_fields() {
    use serde::Deserialize;
    use serde::de::value::{Error, MapDeserializer, StrDeserializer};
    let map =
        |entries: Vec<(&'static str, u64)>| MapDeserializer::<_, Error>::new(entries.into_iter());
    let o = PsoOptions::deserialize(map(vec![("particles", 20)])).expect("valid");
    assert_eq!(
        o,
        PsoOptions {
            particles: 20,
            ..PsoOptions::default()
        }
    );
    let err = PsoOptions::deserialize(map(vec![("particle", 20)])).expect_err("unknown field");
    assert!(err.to_string().contains("particle"), "{err}");
    let update =
        GbestUpdate::deserialize(StrDeserializer::<Error>::new("sequential")).expect("valid");
    assert_eq!(update, GbestUpdate::Sequential);
}
