//! Output files of `run --out` (summary, CSV series, SVG plots, the HTML animation) and
//! `compare --out`.
//!
//! Every file is built whole in memory after the run has completed, written to a hidden
//! temporary name in the output directory and renamed into place, so an interrupted or failed
//! command never leaves a half-written file behind (a rename within one directory is atomic).

use anyhow::{Context, Result};
use mwmr_dmpc::Scenario;
use mwmr_dmpc::sim::animation::animation_html;
use mwmr_dmpc::sim::compare::Comparison;
use mwmr_dmpc::sim::run::RunRecord;
use std::path::Path;

/// Writes `bytes` to `dir/name` through a temporary file and a rename.
pub fn write_atomic(dir: &Path, name: &str, bytes: &[u8]) -> Result<()> {
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let dest = dir.join(name);
    let result = std::fs::write(&tmp, bytes)
        .and_then(|()| std::fs::rename(&tmp, &dest))
        .with_context(|| format!("writing {}", dest.display()));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

fn csv_bytes(header: &[String], rows: impl Iterator<Item = Vec<String>>) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header)?;
    for r in rows {
        w.write_record(&r)?;
    }
    w.into_inner().context("finishing a CSV buffer")
}

fn num(v: f64) -> String {
    format!("{v}")
}

/// All files of `run --out`: built in memory, then written.
/// Returns the names of the files written, in order.
pub fn write_run(dir: &Path, scenario: &Scenario, record: &RunRecord) -> Result<Vec<&'static str>> {
    let mut files: Vec<(&str, Vec<u8>)> = Vec::new();
    files.push((
        "summary.json",
        serde_json::to_vec_pretty(&record.summary).context("serialising the summary")?,
    ));
    let ids = &record.robot_ids;

    // Per step and robot.
    let header: Vec<String> = [
        "step",
        "time",
        "robot",
        "x",
        "y",
        "theta",
        "vx",
        "vy",
        "omega",
        "q1",
        "q2",
        "q3",
        "q4",
        "tau1",
        "tau2",
        "tau3",
        "tau4",
        "x_d",
        "y_d",
        "theta_d",
        "e_x",
        "e_y",
        "e_theta",
        "nearest",
        "message_age",
    ]
    .iter()
    .map(|s| (*s).to_owned())
    .collect();
    let mut rows = Vec::new();
    for (k, t) in record.time.iter().enumerate() {
        for (i, id) in ids.iter().enumerate() {
            let (Some(s), Some(d), Some(e), Some(v)) = (
                record.states.get(k).and_then(|r| r.get(i)),
                record.desired.get(k).and_then(|r| r.get(i)),
                record.errors.get(k).and_then(|r| r.get(i)),
                record.velocities.get(k).and_then(|r| r.get(i)),
            ) else {
                continue;
            };
            let tau = record.torques.get(k).and_then(|r| r.get(i));
            let mut row = vec![k.to_string(), num(*t), id.to_string()];
            row.extend([s.pose.x, s.pose.y, s.pose.z].map(num));
            row.extend([v.x, v.y, v.z].map(num));
            row.extend(s.wheel_speeds.iter().map(|q| num(*q)));
            match tau {
                Some(tau) => row.extend(tau.iter().map(|q| num(*q))),
                None => row.extend(std::iter::repeat_n(String::new(), 4)),
            }
            row.extend([d.x, d.y, d.z].map(num));
            row.extend([e.x, e.y, e.z].map(num));
            // Empty when no robot is within R_det.
            let near = record.nearest.get(k).and_then(|r| r.get(i)).copied();
            row.push(near.filter(|d| d.is_finite()).map(num).unwrap_or_default());
            // The oldest message read at this step; empty at the last sample (no step follows).
            let age = record.message_age.get(k).and_then(|r| r.get(i));
            row.push(age.map(u32::to_string).unwrap_or_default());
            rows.push(row);
        }
    }
    files.push(("robots.csv", csv_bytes(&header, rows.into_iter())?));

    // Obstacle clearances.
    if !scenario.obstacles.is_empty() {
        let mut header = vec!["step".to_owned(), "time".to_owned()];
        header.extend(ids.iter().map(|id| format!("clearance_{id}")));
        let rows = record.time.iter().enumerate().map(|(k, t)| {
            let mut row = vec![k.to_string(), num(*t)];
            if let Some(c) = record.clearances.get(k) {
                row.extend(c.iter().map(|v| num(*v)));
            }
            row
        });
        files.push(("clearances.csv", csv_bytes(&header, rows)?));
    }

    // Consensus error.
    let header = vec![
        "step".to_owned(),
        "time".to_owned(),
        "consensus_error".to_owned(),
    ];
    let rows = record.time.iter().enumerate().map(|(k, t)| {
        vec![
            k.to_string(),
            num(*t),
            record
                .consensus_error
                .get(k)
                .map_or_else(String::new, |v| num(*v)),
        ]
    });
    files.push(("consensus.csv", csv_bytes(&header, rows)?));

    for (name, svg) in crate::plots::all(scenario, record)? {
        files.push((name, svg.into_bytes()));
    }
    files.push((
        "animation.html",
        animation_html(scenario, record)
            .context("building the animation")?
            .into_bytes(),
    ));

    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    for (name, bytes) in &files {
        write_atomic(dir, name, bytes)?;
    }
    Ok(files.into_iter().map(|(name, _)| name).collect())
}

/// `compare --out`: `comparison.json` and the flat `runs.csv`.
pub fn write_comparison(dir: &Path, c: &Comparison) -> Result<()> {
    let json = serde_json::to_vec_pretty(c).context("serialising the comparison")?;
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in &c.runs {
        w.serialize(r)?;
    }
    let runs = w.into_inner().context("finishing a CSV buffer")?;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    write_atomic(dir, "comparison.json", &json)?;
    write_atomic(dir, "runs.csv", &runs)
}
