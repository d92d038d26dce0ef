//! SVG plots of a run, after the paper's Figures 7–21: trajectories with obstacles and
//! formation snapshots, each robot's distance to its nearest neighbour, x/y/θ tracking errors, consensus error, speeds.

use anyhow::{Result, anyhow};
use mwmr_dmpc::sim::run::RunRecord;
use mwmr_dmpc::{Obstacle, Scenario};
use plotters::prelude::*;

const W: u32 = 900;

/// One labelled line of a panel.
type Series = (String, Vec<f64>);
/// One panel: its y-axis label and its lines.
type Panel = (String, Vec<Series>);
const H: u32 = 600;

fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("drawing a plot: {e}")
}

/// Finite range of `values`, padded; a unit range around a constant.
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() || !hi.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-9);
    if hi - lo < 1e-12 {
        (lo - 0.5, hi + 0.5)
    } else {
        (lo - pad, hi + pad)
    }
}

fn obstacle_outline(o: &Obstacle) -> Vec<(f64, f64)> {
    match *o {
        Obstacle::Circle { center, radius } => (0..=72)
            .map(|k| {
                let a = f64::from(k) * std::f64::consts::TAU / 72.0;
                (center[0] + radius * a.cos(), center[1] + radius * a.sin())
            })
            .collect(),
        Obstacle::Rectangle {
            center,
            length,
            width,
            angle,
        } => {
            let (s, c) = angle.sin_cos();
            [
                (-1.0, -1.0),
                (1.0, -1.0),
                (1.0, 1.0),
                (-1.0, 1.0),
                (-1.0, -1.0),
            ]
            .iter()
            .map(|&(sx, sy)| {
                let (lx, ly) = (0.5 * length * sx, 0.5 * width * sy);
                (center[0] + c * lx - s * ly, center[1] + s * lx + c * ly)
            })
            .collect()
        }
    }
}

/// Trajectories in the plane, obstacles, the reference, formation polygons at a few times.
fn trajectories(scenario: &Scenario, r: &RunRecord) -> Result<String> {
    let mut out = String::new();
    {
        let xs = r.states.iter().flatten().map(|s| s.pose.x);
        let ys = r.states.iter().flatten().map(|s| s.pose.y);
        let ox = scenario.obstacles.iter().flat_map(obstacle_outline);
        let (mut x0, mut x1) = range(xs.chain(ox.clone().map(|p| p.0)));
        let (mut y0, mut y1) = range(ys.chain(ox.map(|p| p.1)));
        // Equal scales on both axes.
        let span = (x1 - x0).max(y1 - y0);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        (x0, x1, y0, y1) = (
            cx - span / 2.0,
            cx + span / 2.0,
            cy - span / 2.0,
            cy + span / 2.0,
        );
        // A square plotting area (the y-label column is about as wide as the caption and x-label
        // rows are tall), so that circles look like circles.
        let root = SVGBackend::with_string(&mut out, (H - 20, H)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "{} — {}: trajectories",
                    r.summary.scenario, r.summary.controller
                ),
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(45)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .draw()
            .map_err(err)?;
        for o in &scenario.obstacles {
            chart
                .draw_series(std::iter::once(Polygon::new(
                    obstacle_outline(o),
                    RGBColor(120, 120, 120).mix(0.5).filled(),
                )))
                .map_err(err)?;
        }
        if let Some(reference) = &scenario.reference {
            let pts: Vec<(f64, f64)> = r
                .time
                .iter()
                .map(|&t| {
                    let p = reference.pose(t);
                    (p.x, p.y)
                })
                .collect();
            chart
                .draw_series(LineSeries::new(pts, BLACK.mix(0.4).stroke_width(1)))
                .map_err(err)?
                .label("reference")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.4)));
        }
        for (i, id) in r.robot_ids.iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            let pts: Vec<(f64, f64)> = r
                .states
                .iter()
                .filter_map(|row| row.get(i).map(|s| (s.pose.x, s.pose.y)))
                .collect();
            chart
                .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                .map_err(err)?
                .label(format!("MWMR-{id}"))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
        }
        // Formation snapshots: robots linked around the pattern's centre, by offset angle.
        let n = r.time.len();
        for frac in [0.0, 0.2, 0.4, 0.6, 0.8, 1.0] {
            let k = ((n.saturating_sub(1)) as f64 * frac).round() as usize;
            let (Some(row), Some(&t)) = (r.states.get(k), r.time.get(k)) else {
                continue;
            };
            let offsets = scenario.formation.offsets_at(t);
            let mut order: Vec<usize> = (0..row.len().min(offsets.len())).collect();
            order.sort_by(|&a, &b| {
                offsets[a][1]
                    .atan2(offsets[a][0])
                    .total_cmp(&offsets[b][1].atan2(offsets[b][0]))
            });
            let mut poly: Vec<(f64, f64)> = order
                .iter()
                .map(|&i| (row[i].pose.x, row[i].pose.y))
                .collect();
            if let Some(&first) = poly.first() {
                poly.push(first);
            }
            chart
                .draw_series(std::iter::once(PathElement::new(
                    poly,
                    BLACK.stroke_width(1),
                )))
                .map_err(err)?;
            chart
                .draw_series(row.iter().enumerate().map(|(i, s)| {
                    Circle::new((s.pose.x, s.pose.y), 3, Palette99::pick(i).filled())
                }))
                .map_err(err)?;
        }
        // Failures: a cross where the robot was when it failed, labelled with its kind.
        for f in &r.summary.failures {
            let Some(i) = r.robot_ids.iter().position(|&id| id == f.robot) else {
                continue;
            };
            let Some(s) = r.states.get(f.step).and_then(|row| row.get(i)) else {
                continue;
            };
            let label = format!("MWMR-{}: {} at {:.2} s", f.robot, f.kind, f.time);
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at((s.pose.x, s.pose.y))
                        + Cross::new((0, 0), 6, RED.stroke_width(2))
                        + Text::new(label, (9, -6), ("sans-serif", 12).into_font().color(&RED)),
                ))
                .map_err(err)?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(out)
}

/// Stacked panels of time series: `panels[p] = (y label, series)`, each series `(label, values)`.
fn time_panels(
    title: &str,
    time: &[f64],
    panels: &[Panel],
    hline: Option<(f64, &str)>,
) -> Result<String> {
    let mut out = String::new();
    {
        let height = 80 + 240 * panels.len() as u32;
        let root = SVGBackend::with_string(&mut out, (W, height)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let root = root.titled(title, ("sans-serif", 18)).map_err(err)?;
        let areas = root.split_evenly((panels.len().max(1), 1));
        let (t0, t1) = range(time.iter().copied());
        let t1 = t1.max(t0 + 1e-6);
        for ((ylabel, series), area) in panels.iter().zip(areas.iter()) {
            let mut all: Vec<f64> = series.iter().flat_map(|(_, v)| v.iter().copied()).collect();
            if let Some((h, _)) = hline {
                all.push(h);
            }
            let (y0, y1) = range(all.into_iter());
            let mut chart = ChartBuilder::on(area)
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(60)
                .build_cartesian_2d(t0..t1, y0..y1)
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc("t (s)")
                .y_desc(ylabel.as_str())
                .draw()
                .map_err(err)?;
            if let Some((h, label)) = hline {
                chart
                    .draw_series(LineSeries::new(vec![(t0, h), (t1, h)], RED.stroke_width(1)))
                    .map_err(err)?
                    .label(label)
                    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
            }
            for (i, (label, values)) in series.iter().enumerate() {
                let color = Palette99::pick(i).to_rgba();
                let pts = time
                    .iter()
                    .zip(values)
                    .filter(|(_, v)| v.is_finite())
                    .map(|(t, v)| (*t, *v));
                chart
                    .draw_series(LineSeries::new(pts, color.stroke_width(1)))
                    .map_err(err)?
                    .label(label.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
            }
            if series.len() <= 16 {
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .draw()
                    .map_err(err)?;
            }
        }
        root.present().map_err(err)?;
    }
    Ok(out)
}

/// Above this many robots a per-robot plot shows the spread over robots instead of one line each.
const MAX_ROBOT_SERIES: usize = 12;

/// The minimum, median and maximum over `m` robots of `f(k, i)` at each of `samples` samples
/// (non-finite values left out), named for the legend.
fn spread(m: usize, samples: usize, f: &dyn Fn(usize, usize) -> f64) -> Vec<Series> {
    let mut lo = Vec::with_capacity(samples);
    let mut mid = Vec::with_capacity(samples);
    let mut hi = Vec::with_capacity(samples);
    let mut row = Vec::with_capacity(m);
    for k in 0..samples {
        row.clear();
        row.extend((0..m).map(|i| f(k, i)).filter(|v| v.is_finite()));
        row.sort_by(f64::total_cmp);
        let at = |q: usize| row.get(q).copied().unwrap_or(f64::NAN);
        lo.push(at(0));
        mid.push(at(row.len() / 2));
        hi.push(at(row.len().saturating_sub(1)));
    }
    vec![
        (format!("min over {m} robots"), lo),
        ("median".to_owned(), mid),
        (format!("max over {m} robots"), hi),
    ]
}

/// Every plot: `(file name, SVG text)`.
pub fn all(scenario: &Scenario, r: &RunRecord) -> Result<Vec<(&'static str, String)>> {
    let ids = &r.robot_ids;
    let head = format!("{} — {}", r.summary.scenario, r.summary.controller);
    let per_robot = |f: &dyn Fn(usize, usize) -> f64| -> Vec<Series> {
        if ids.len() > MAX_ROBOT_SERIES {
            return spread(ids.len(), r.time.len(), f);
        }
        ids.iter()
            .enumerate()
            .map(|(i, id)| {
                (
                    format!("MWMR-{id}"),
                    (0..r.time.len()).map(|k| f(k, i)).collect(),
                )
            })
            .collect()
    };
    let nan = f64::NAN;
    let err_of =
        |c: usize| per_robot(&|k, i| r.errors.get(k).and_then(|x| x.get(i)).map_or(nan, |e| e[c]));
    let vel_of = |c: usize| {
        per_robot(&|k, i| {
            r.velocities
                .get(k)
                .and_then(|x| x.get(i))
                .map_or(nan, |v| v[c])
        })
    };
    let mut files = vec![("trajectories.svg", trajectories(scenario, r)?)];
    let nearest = per_robot(&|k, i| {
        r.nearest
            .get(k)
            .and_then(|x| x.get(i))
            .copied()
            .filter(|d| d.is_finite())
            .unwrap_or(nan)
    });
    if ids.len() > 1 {
        files.push((
            "distances.svg",
            time_panels(
                &format!("{head}: distance to the nearest robot"),
                &r.time,
                &[("distance (m)".to_owned(), nearest)],
                Some((scenario.dmpc.r_coll, "R_coll")),
            )?,
        ));
    }
    files.push((
        "errors.svg",
        time_panels(
            &format!("{head}: tracking errors (actual − desired)"),
            &r.time,
            &[
                ("e_x (m)".to_owned(), err_of(0)),
                ("e_y (m)".to_owned(), err_of(1)),
                ("e_θ (rad)".to_owned(), err_of(2)),
            ],
            None,
        )?,
    ));
    files.push((
        "consensus.svg",
        time_panels(
            &format!("{head}: position consensus error (53)"),
            &r.time,
            &[(
                "e_h (m²)".to_owned(),
                vec![("e_h".to_owned(), r.consensus_error.clone())],
            )],
            None,
        )?,
    ));
    files.push((
        "speeds.svg",
        time_panels(
            &format!("{head}: world-frame speeds"),
            &r.time,
            &[
                ("v_x (m/s)".to_owned(), vel_of(0)),
                ("v_y (m/s)".to_owned(), vel_of(1)),
                ("ω (rad/s)".to_owned(), vel_of(2)),
            ],
            None,
        )?,
    ));
    if !scenario.obstacles.is_empty() {
        files.push((
            "clearances.svg",
            time_panels(
                &format!("{head}: clearance to the nearest obstacle"),
                &r.time,
                &[(
                    "clearance (m)".to_owned(),
                    per_robot(&|k, i| {
                        r.clearances
                            .get(k)
                            .and_then(|x| x.get(i))
                            .copied()
                            .unwrap_or(nan)
                    }),
                )],
                Some((scenario.dmpc.r_obs, "R_obs")),
            )?,
        ));
    }
    Ok(files)
}
