//! Loading and validating scenario files: the three examples, defaults, and every kind of bad
//! input rejected with the file, the field and the line named.

#![deny(clippy::float_cmp)]

mod common;

use approx::assert_relative_eq;
use common::example_path;
use mwmr_dmpc::{Obstacle, Reference, Scenario, ScenarioError};

fn err(text: &str) -> ScenarioError {
    match Scenario::from_toml_str(text, "bad.toml") {
        Ok(_) => panic!("accepted a bad scenario:\n{text}"),
        Err(e) => e,
    }
}

const MINIMAL: &str = r#"
name = "minimal"
[[robots]]
id = 1
position = [0.0, 0.0]
heading = 0.0
leader = true

[[robots]]
id = 2
position = [1.0, 0.0]
heading = 0.0

[formation]
offsets = [[-0.5, 0.0], [0.5, 0.0]]

[reference]
type = "line"
start = [0.5, 0.0]
velocity = [0.2, 0.0]
heading = 0.0
"#;

#[test]
fn examples_load_without_warnings() {
    for n in 1..=3 {
        let s = Scenario::load(&example_path(n)).unwrap_or_else(|e| panic!("example{n}: {e}"));
        let w = s.validate().expect("valid");
        assert!(w.is_empty(), "example{n}: {w:?}");
        assert_eq!(s.name, format!("example{n}"));
    }
}

#[test]
fn example1_is_tables_2_and_3() {
    let s = Scenario::load(&example_path(1)).expect("example1");
    assert_eq!(s.robots.len(), 4);
    assert_eq!(s.paper_table, Some(4));
    let r2 = &s.robots[1];
    assert_relative_eq!(r2.position[0], 2.0);
    assert_relative_eq!(r2.position[1], 3.0);
    assert_relative_eq!(r2.heading, std::f64::consts::FRAC_PI_3, epsilon = 1e-15);
    assert_relative_eq!(
        r2.angular_velocity,
        std::f64::consts::FRAC_PI_4,
        epsilon = 1e-15
    );
    assert!(s.robots[0].leader && s.robots.iter().filter(|r| r.leader).count() == 1);
    // Square of side 1 m centred on the origin: every side 1, diagonals √2.
    let o = &s.formation.offsets;
    let d = |a: usize, b: usize| (o[a][0] - o[b][0]).hypot(o[a][1] - o[b][1]);
    assert_relative_eq!(d(0, 1), 1.0);
    assert_relative_eq!(d(0, 2), 1.0);
    assert_relative_eq!(d(1, 3), 1.0);
    assert_relative_eq!(d(2, 3), 1.0);
    assert_relative_eq!(d(0, 3), 2f64.sqrt());
    // Eq (54) at t = 3: (5, 5).
    let p = s.reference.as_ref().expect("reference").pose(3.0);
    assert_relative_eq!(p.x, 5.0, epsilon = 1e-12);
    assert_relative_eq!(p.y, 5.0, epsilon = 1e-12);
    assert_eq!(
        s.obstacles[1],
        Obstacle::Circle {
            center: [8.0, 10.0],
            radius: 1.0
        }
    );
    // Defaults are the paper's (§4), but for the swarm's size.
    assert_eq!(s.dmpc.horizon, 7);
    assert_eq!(s.pso.particles, mwmr_dmpc::DMPC_PARTICLES);
    assert_eq!(s.pso.iterations, 5);
    assert_relative_eq!(s.dmpc.detection_range, 5.0);
    assert_relative_eq!(s.robot.sample_time, 0.025);
}

#[test]
fn example2_triangle_is_equilateral_of_side_1() {
    let s = Scenario::load(&example_path(2)).expect("example2");
    let o = &s.formation.offsets;
    for (a, b) in [(0, 1), (1, 2), (0, 2)] {
        let d = (o[a][0] - o[b][0]).hypot(o[a][1] - o[b][1]);
        assert_relative_eq!(d, 1.0, epsilon = 1e-12);
    }
    assert!(matches!(s.reference, Some(Reference::Circle { .. })));
    // Eq (55): the reference starts at (12.5, 7.5), where the leader is (Table 5).
    let p = s.reference.as_ref().expect("reference").pose(0.0);
    assert_relative_eq!(p.x, 12.5, epsilon = 1e-12);
    assert_relative_eq!(p.y, 7.5, epsilon = 1e-12);
    // Long enough to pass the obstacle at polar angle atan2(4, −0.5).
    let phi_obstacle = 4f64.atan2(-0.5);
    assert!(0.035 * s.duration > phi_obstacle + 0.3);
}

#[test]
fn example3_patterns_and_path_clear_the_obstacles() {
    let s = Scenario::load(&example_path(3)).expect("example3");
    assert_eq!(s.robots.len(), 6);
    let tri = &s.formation.offsets;
    let rect = &s.formation.changes[0].offsets;
    // Table 8's positions are the triangle plus the formation origin.
    let origin = [7.0 / 3.0, 13.0];
    for (r, h) in s.robots.iter().zip(tri) {
        assert_relative_eq!(r.position[0], origin[0] + h[0], epsilon = 1e-12);
        assert_relative_eq!(r.position[1], origin[1] + h[1], epsilon = 1e-12);
    }
    // Triangle: base 2 m (robots 4 and 6), height 1 m (apex to base).
    assert_relative_eq!(tri[3][1] - tri[5][1], 2.0, epsilon = 1e-12);
    assert_relative_eq!(tri[0][0] - tri[4][0], 1.0, epsilon = 1e-12);
    // Rectangle 1 m × 1 m.
    let (xmin, xmax) = rect
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), h| (a.min(h[0]), b.max(h[0])));
    let (ymin, ymax) = rect
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), h| (a.min(h[1]), b.max(h[1])));
    assert_relative_eq!(xmax - xmin, 1.0, epsilon = 1e-12);
    assert_relative_eq!(ymax - ymin, 1.0, epsilon = 1e-12);
    let reference = s.reference.as_ref().expect("reference");
    // The path starts at the formation origin and lasts about the run.
    let p0 = reference.pose(0.0);
    assert_relative_eq!(p0.x, origin[0], epsilon = 1e-12);
    let end = reference.path_duration().expect("a path");
    assert!(end >= s.duration && end < s.duration + 2.0);
    // Two semicircles.
    if let Some(Reference::Path { segments, .. }) = &s.reference {
        let semis = segments
            .iter()
            .filter(|g| matches!(g, mwmr_dmpc::PathSegment::Arc { angle, .. } if (angle.abs() - std::f64::consts::PI).abs() < 1e-12))
            .count();
        assert_eq!(semis, 2);
    }
    // Every robot's desired position keeps at least R_obs from both rectangles, all along.
    let mut t = 0.0;
    while t <= s.duration {
        let p = reference.pose(t);
        for h in s.formation.offsets_at(t) {
            let q = nalgebra::Vector2::new(p.x + h[0], p.y + h[1]);
            for o in &s.obstacles {
                assert!(
                    o.clearance(&q) >= s.dmpc.r_obs,
                    "t = {t}: {q:?} too close to {o:?}"
                );
            }
        }
        t += 0.05;
    }
}

#[test]
fn minimal_scenario_takes_the_papers_defaults() {
    let s = Scenario::from_toml_str(MINIMAL, "m.toml").expect("valid");
    assert_eq!(s.dmpc, mwmr_dmpc::DmpcSettings::default());
    let swarm = mwmr_pso::PsoOptions {
        particles: 10,
        ..mwmr_pso::PsoOptions::default()
    };
    assert_eq!(s.pso, swarm);
    assert_eq!(s.robot, mwmr_model::RobotParams::default());
    assert_relative_eq!(s.robots[1].velocity[0], 0.0);
    assert_eq!(s.paper_table, None);
}

#[test]
fn a_partial_pso_table_keeps_the_scenarios_swarm_size_and_the_paper_preset_has_50() {
    let partial = format!("{MINIMAL}\n[pso]\niterations = 9\n");
    let s = Scenario::from_toml_str(&partial, "p.toml").expect("valid");
    assert_eq!((s.pso.particles, s.pso.iterations), (10, 9));
    let paper = format!("preset = \"paper\"\n{partial}");
    let s = Scenario::from_toml_str(&paper, "p.toml").expect("valid");
    assert_eq!((s.pso.particles, s.pso.iterations), (50, 9));
    let named = format!("{MINIMAL}\n[pso]\nparticles = 7\n");
    let s = Scenario::from_toml_str(&named, "p.toml").expect("valid");
    assert_eq!((s.pso.particles, s.pso.iterations), (7, 5));
}

#[test]
fn to_toml_round_trips() {
    for n in 1..=3 {
        let s = Scenario::load(&example_path(n)).expect("example");
        let t = s.to_toml_string().expect("toml");
        let back = Scenario::from_toml_str(&t, "round.toml").unwrap_or_else(|e| panic!("{e}\n{t}"));
        assert_eq!(back, s);
    }
}

#[test]
fn unknown_key_names_file_field_and_line() {
    let t = MINIMAL.replace("[formation]", "[formation]\nofsets = 1");
    let e = err(&t);
    assert!(e.message.starts_with("bad.toml:15:"), "{}", e.message);
    assert_eq!(e.field(), Some("formation.ofsets"));
    assert!(e.message.contains("ofsets"), "{}", e.message);
    let e = err(&format!("horizon = 3\n{MINIMAL}"));
    assert_eq!(e.line(), Some(1));
    let e = err(&format!("{MINIMAL}\n[dmpc]\nhorizn = 3\n"));
    assert_eq!(e.field(), Some("dmpc.horizn"));
}

#[test]
fn wrong_type_and_malformed_toml() {
    let e = err(&MINIMAL.replace("id = 2", "id = \"two\""));
    assert_eq!(e.field(), Some("robots[1].id"));
    assert_eq!(e.line(), Some(10));
    let e = err("name = \"x\"\n[robots\n");
    assert_eq!(e.line(), Some(2));
    assert!(e.message.starts_with("bad.toml:2:"), "{}", e.message);
}

#[test]
fn non_finite_and_non_positive_numbers() {
    let e = err(&MINIMAL.replace("heading = 0.0\nleader", "heading = nan\nleader"));
    assert_eq!(e.field(), Some("robots[0].heading"));
    assert_eq!(e.line(), Some(6));
    let e = err(&format!("duration = inf\n{MINIMAL}"));
    assert_eq!(e.field(), Some("duration"));
    let e = err(&format!("duration = -1.0\n{MINIMAL}"));
    assert!(e.message.contains("> 0"), "{}", e.message);
    let e = err(&format!("{MINIMAL}\n[dmpc]\ndetection_range = 0.0\n"));
    assert_eq!(e.field(), Some("dmpc.detection_range"));
    let e = err(&format!("{MINIMAL}\n[dmpc]\nr_obs = -0.1\n"));
    assert_eq!(e.field(), Some("dmpc.r_obs"));
    let e = err(&format!(
        "{MINIMAL}\n[[obstacles]]\nshape = \"circle\"\ncenter = [5.0, 5.0]\nradius = 0.0\n"
    ));
    assert_eq!(e.field(), Some("obstacles[0].radius"));
    let e = err(&format!("{MINIMAL}\n[dmpc]\nhorizon = 0\n"));
    assert_eq!(e.field(), Some("dmpc.horizon"));
    // A finite but absurd value is named and shown short, not as 309 digits.
    let e = err(&MINIMAL.replace("position = [1.0, 0.0]", "position = [1.0, -1e308]"));
    assert_eq!(e.field(), Some("robots[1].position[1]"));
    assert!(e.message.ends_with("found -1e308"), "{}", e.message);
    let e = err(&MINIMAL.replace("position = [1.0, 0.0]", "position = [1.0, 2e6]"));
    assert!(e.message.ends_with("found 2000000"), "{}", e.message);
}

#[test]
fn nested_settings_are_validated_with_their_paths() {
    let e = err(&format!("{MINIMAL}\n[robot]\nmass = -5.0\n"));
    assert_eq!(e.field(), Some("robot.mass"));
    assert!(e.line().is_some());
    let e = err(&format!("{MINIMAL}\n[pso]\nparticles = 0\n"));
    assert_eq!(e.field(), Some("pso.particles"));
    let e = err(&format!("{MINIMAL}\n[plant]\nsubsteps = 0\n"));
    assert_eq!(e.field(), Some("plant.substeps"));
    let e = err(&format!("{MINIMAL}\n[dmpc]\npso_rate_weight = -1.0\n"));
    assert_eq!(e.field(), Some("dmpc.pso_rate_weight"));
    let e = err(&format!("{MINIMAL}\n[dmpc]\npso_late_polish_band = -0.1\n"));
    assert_eq!(e.field(), Some("dmpc.pso_late_polish_band"));
    let e = err(&format!("{MINIMAL}\n[dmpc]\npso_late_polish_error = nan\n"));
    assert_eq!(e.field(), Some("dmpc.pso_late_polish_error"));
    let e = err(&format!("{MINIMAL}\n[dmpc]\nsensed_velocity_time = 1e9\n"));
    assert_eq!(e.field(), Some("dmpc.sensed_velocity_time"));
    let e = err(&format!("{MINIMAL}\n[dmpc]\npso_refine_steps = 1000000\n"));
    assert_eq!(e.field(), Some("dmpc.pso_refine_steps"));
    let e = err(&format!("{MINIMAL}\n[dmpc]\npso_cold_refine_steps = 21\n"));
    assert_eq!(e.field(), Some("dmpc.pso_cold_refine_steps"));
}

#[test]
fn leaders_ids_and_sizes() {
    let e = err(&MINIMAL.replace("leader = true", ""));
    assert!(e.message.contains("leader"), "{}", e.message);
    let e = err(&MINIMAL.replace(
        "heading = 0.0\n\n[formation]",
        "heading = 0.0\nleader = true\n\n[formation]",
    ));
    assert_eq!(e.field(), Some("robots[1].leader"));
    let e = err(&MINIMAL.replace("id = 2", "id = 1"));
    assert_eq!(e.field(), Some("robots[1].id"));
    let e = err(&MINIMAL.replace(
        "offsets = [[-0.5, 0.0], [0.5, 0.0]]",
        "offsets = [[0.0, 0.0]]",
    ));
    assert_eq!(e.field(), Some("formation.offsets"));
    assert!(
        e.message.contains("one offset per robot (2)"),
        "{}",
        e.message
    );
    let e = err(&format!(
        "{MINIMAL}\n[[formation.changes]]\ntime = 1.0\noffsets = [[0.0, 0.0]]\n"
    ));
    assert_eq!(e.field(), Some("formation.changes[0].offsets"));
    let e = err(&MINIMAL.replace(
        "[reference]\ntype = \"line\"\nstart = [0.5, 0.0]\nvelocity = [0.2, 0.0]\nheading = 0.0\n",
        "",
    ));
    assert_eq!(e.field(), Some("reference"));
    let e = err("name = \"empty\"\n");
    assert_eq!(e.field(), Some("robots"));
}

#[test]
fn overlapping_starts_are_rejected() {
    let e = err(&MINIMAL.replace("position = [1.0, 0.0]", "position = [0.1, 0.0]"));
    assert_eq!(e.field(), Some("robots[1].position"));
    assert!(e.message.contains("overlap"), "{}", e.message);
    let e = err(&format!(
        "{MINIMAL}\n[[obstacles]]\nshape = \"rectangle\"\ncenter = [1.0, 0.5]\nlength = 1.0\nwidth = 1.0\n"
    ));
    assert_eq!(e.field(), Some("robots[1].position"));
    assert!(e.message.contains("obstacles[0]"), "{}", e.message);
}

#[test]
fn warnings_for_assumption_2_and_margins() {
    let far = MINIMAL
        .replace("position = [1.0, 0.0]", "position = [9.0, 0.0]")
        .replace("[[-0.5, 0.0], [0.5, 0.0]]", "[[-4.5, 0.0], [4.5, 0.0]]")
        .replace("start = [0.5, 0.0]", "start = [4.5, 0.0]");
    let s = Scenario::from_toml_str(&far, "far.toml").expect("valid, with a warning");
    let w = s.validate().expect("valid");
    assert!(w.iter().any(|m| m.contains("Assumption 2")), "{w:?}");
    let near = format!(
        "{MINIMAL}\n[[obstacles]]\nshape = \"circle\"\ncenter = [1.0, 1.0]\nradius = 0.8\n"
    );
    let s = Scenario::from_toml_str(&near, "near.toml").expect("valid");
    let w = s.validate().expect("valid");
    assert!(w.iter().any(|m| m.contains("r_obs")), "{w:?}");
}

#[test]
fn load_reports_missing_files() {
    let e = Scenario::load(std::path::Path::new("/nonexistent/x.toml")).expect_err("missing");
    assert!(
        e.message.starts_with("/nonexistent/x.toml"),
        "{}",
        e.message
    );
}

#[test]
fn baseline_settings_are_validated_with_their_paths() {
    let e = err(&format!("{MINIMAL}\n[sqp]\nmax_iterations = 0\n"));
    assert_eq!(e.field(), Some("sqp.max_iterations"));
    assert!(e.line().is_some());
    let e = err(&format!("{MINIMAL}\n[pid]\nkp = -1.0\n"));
    assert_eq!(e.field(), Some("pid.kp"));
    let e = err(&format!("{MINIMAL}\n[sqp]\narmijo = 2.0\n"));
    assert_eq!(e.field(), Some("sqp.armijo"));
}
