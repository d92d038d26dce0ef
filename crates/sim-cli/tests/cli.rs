//! The `mwmr-sim` binary end to end: exit codes, messages naming file and field, the JSON
//! summary's keys, the files of `--out`, and `compare` with a failing controller.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mwmr-sim"))
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("the binary runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// A fresh, empty directory under the target dir (no temp-file crate needed).
fn scratch(name: &str) -> PathBuf {
    let d =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn validate_accepts_the_three_examples() {
    for n in 1..=3 {
        let p = root().join(format!("scenarios/example{n}.toml"));
        let out = run(&["validate", p.to_str().expect("utf-8 path")]);
        assert!(out.status.success(), "example{n}: {}", text(&out.stderr));
        assert!(text(&out.stdout).contains("valid"));
    }
}

#[test]
fn bad_input_exits_2_naming_file_field_and_line() {
    let p = data("bad_field.toml");
    let out = run(&["validate", p.to_str().expect("utf-8 path")]);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(err.contains("bad_field.toml:20:"), "{err}");
    assert!(err.contains("dmpc.horizon"), "{err}");
    // `run` rejects it the same way, before running anything.
    let out = run(&["run", p.to_str().expect("utf-8 path"), "--quiet"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn unknown_key_and_missing_file_exit_2() {
    let dir = scratch("unknown");
    std::fs::create_dir_all(&dir).expect("dir");
    let src = std::fs::read_to_string(data("short.toml")).expect("data");
    let bad = dir.join("typo.toml");
    std::fs::write(&bad, src.replace("[formation]", "[formation]\nofset = 2")).expect("write");
    let out = run(&["validate", bad.to_str().expect("utf-8 path")]);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("typo.toml:") && err.contains("formation.ofset"),
        "{err}"
    );
    let out = run(&["validate", "/nonexistent/none.toml"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("/nonexistent/none.toml"));
}

#[test]
fn usage_errors_exit_2() {
    let p = data("short.toml");
    let out = run(&[
        "run",
        p.to_str().expect("utf-8 path"),
        "--controller",
        "lqr",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let out = run(&["frobnicate"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn run_json_has_the_summary_keys() {
    let p = data("short.toml");
    let out = run(&[
        "run",
        p.to_str().expect("utf-8 path"),
        "--json",
        "--controller",
        "pid",
        "--seed",
        "3",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    for key in [
        "scenario",
        "controller",
        "seed",
        "robots",
        "steps",
        "rms",
        "consensus_error",
        "min_robot_distance",
        "min_obstacle_clearance",
        "safety_violations",
        "solver_fallbacks",
        "solve_time_us",
        "wall_time_s",
    ] {
        assert!(v.get(key).is_some(), "missing `{key}` in {v}");
    }
    for key in ["x", "y", "theta"] {
        assert!(v["rms"][key].is_number());
    }
    for key in ["mean", "final", "max"] {
        assert!(v["consensus_error"][key].is_number());
    }
    for key in ["mean", "p50", "p99", "max"] {
        assert!(v["solve_time_us"][key].is_number());
    }
    assert_eq!(v["controller"], "pid");
    assert_eq!(v["seed"], 3);
    assert_eq!(v["robots"], 3);
    // duration 1 s at t_s = 0.025 s.
    assert_eq!(v["steps"], 40);
}

#[test]
fn out_writes_every_file_and_no_temporaries() {
    let dir = scratch("out");
    let p = data("short.toml");
    let out = run(&[
        "run",
        p.to_str().expect("utf-8 path"),
        "--quiet",
        "--controller",
        "pid",
        "--out",
        dir.to_str().expect("utf-8 path"),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    for f in [
        "summary.json",
        "robots.csv",
        "clearances.csv",
        "consensus.csv",
        "trajectories.svg",
        "distances.svg",
        "errors.svg",
        "consensus.svg",
        "speeds.svg",
        "clearances.svg",
        "animation.html",
    ] {
        let path = dir.join(f);
        let meta = std::fs::metadata(&path).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(meta.len() > 0, "{f} is empty");
    }
    let names: Vec<String> = std::fs::read_dir(&dir)
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.starts_with('.')), "{names:?}");
    // robots.csv: a header and one row per (sample, robot): 41 samples × 3 robots.
    let csv = std::fs::read_to_string(dir.join("robots.csv")).expect("csv");
    let mut lines = csv.lines();
    let header = lines.next().expect("header");
    assert!(
        header.starts_with("step,time,robot,x,y,theta,vx,vy,omega"),
        "{header}"
    );
    assert!(header.ends_with(",e_theta,nearest,message_age"), "{header}");
    // Robot 1's nearest neighbour at t = 0: robots 2 and 3 start at (−0.6, ±0.5), √0.61 m away;
    // the messages it reads at step 0 are the announcements, one step old on this network.
    let first: Vec<&str> = csv.lines().nth(1).expect("a row").split(',').collect();
    let near: f64 = first[first.len() - 2].parse().expect("a number");
    assert!((near - 0.61f64.sqrt()).abs() < 1e-12, "{near}");
    assert_eq!(first.last(), Some(&"1"));
    assert_eq!(lines.count(), 41 * 3);
    let svg = std::fs::read_to_string(dir.join("trajectories.svg")).expect("svg");
    assert!(svg.starts_with("<svg") || svg.contains("<svg"));
}

#[test]
fn a_failing_run_writes_nothing() {
    let dir = scratch("fail");
    let p = data("bad_field.toml");
    let out = run(&[
        "run",
        p.to_str().expect("utf-8 path"),
        "--out",
        dir.to_str().expect("utf-8 path"),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(!dir.exists());
}

#[test]
fn compare_reports_every_controller() {
    let p = data("short.toml");
    let out = run(&[
        "compare",
        p.to_str().expect("utf-8 path"),
        "--seeds",
        "2",
        "--controllers",
        "pid,pso",
        "--json",
        "--quiet",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let cs = v["controllers"].as_array().expect("controllers");
    assert_eq!(cs.len(), 2);
    assert_eq!(v["runs"].as_array().expect("runs").len(), 4);
    for c in cs {
        assert_eq!(
            c["completed"].as_u64().unwrap_or(0) + c["failed"].as_u64().unwrap_or(0),
            2
        );
    }
    // Text form: one row per controller.
    let out = run(&[
        "compare",
        p.to_str().expect("utf-8 path"),
        "--seeds",
        "1",
        "--controllers",
        "pid",
        "--quiet",
    ]);
    assert!(out.status.success());
    assert!(text(&out.stdout).lines().any(|l| l.starts_with("pid")));
}

#[test]
fn compare_shows_the_papers_table() {
    // Example 1 cut to two steps: the paper's numbers (Table 4) appear beside ours.
    let dir = scratch("paper");
    std::fs::create_dir_all(&dir).expect("dir");
    let src = std::fs::read_to_string(root().join("scenarios/example1.toml")).expect("example1");
    let short = dir.join("ex1.toml");
    std::fs::write(&short, src.replace("duration = 12.0", "duration = 0.05")).expect("write");
    let out = run(&[
        "compare",
        short.to_str().expect("utf-8 path"),
        "--seeds",
        "1",
        "--controllers",
        "pid",
        "--json",
        "--quiet",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(v["paper"]["table"], 4);
    let paper_x = v["controllers"][0]["paper"]["x"].as_f64().expect("paper x");
    assert!((paper_x - 0.1166).abs() < 1e-12);
}

#[cfg(unix)]
#[test]
fn ctrl_c_stops_the_run_and_writes_nothing() {
    let dir = scratch("sigint");
    // A run far longer than the wait below (64 robots, 10 min simulated).
    let p = scratch("sigint-scenario.toml");
    let made = bin()
        .args(["generate", "--formation", "grid", "--robots", "64"])
        .args([
            "--duration",
            "600",
            "--out",
            p.to_str().expect("utf-8 path"),
        ])
        .output()
        .expect("generate");
    assert!(made.status.success(), "{}", text(&made.stderr));
    let child = bin()
        .args([
            "run",
            p.to_str().expect("utf-8 path"),
            "--quiet",
            "--out",
            dir.to_str().expect("utf-8 path"),
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn");
    std::thread::sleep(std::time::Duration::from_millis(800));
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(status.success());
    let out = child.wait_with_output().expect("wait");
    assert_eq!(out.status.code(), Some(130), "{}", text(&out.stderr));
    assert!(!dir.exists(), "output written by an interrupted run");
}

#[test]
fn generated_scenarios_validate_and_run() {
    let dir = scratch("generate");
    std::fs::create_dir_all(&dir).expect("scratch dir");
    for formation in ["grid", "line", "wedge", "circle", "random"] {
        let file = dir.join(format!("{formation}.toml"));
        let file_s = file.to_str().expect("utf-8 path");
        let out = run(&[
            "generate",
            "--formation",
            formation,
            "--robots",
            "5",
            "--spacing",
            "1.5",
            "--offset",
            "0.2",
            "--obstacles",
            "1",
            "--duration",
            "20",
            "--out",
            file_s,
        ]);
        assert!(out.status.success(), "{}", text(&out.stderr));
        let v = run(&["validate", file_s]);
        assert!(v.status.success(), "{formation}: {}", text(&v.stderr));
        assert!(
            text(&v.stdout).contains("5 robots, 1 obstacles"),
            "{}",
            text(&v.stdout)
        );
    }
    // To stdout, and what it prints runs (shortened).
    let out = run(&["generate", "--robots", "2", "--duration", "0.1"]);
    assert!(out.status.success());
    let file = dir.join("stdout.toml");
    std::fs::write(&file, &out.stdout).expect("write");
    let r = run(&["run", file.to_str().expect("utf-8"), "--json", "-q"]);
    assert!(r.status.success(), "{}", text(&r.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&r.stdout).expect("json");
    assert_eq!(summary["robots"], 2);
}

#[test]
fn generate_rejects_impossible_geometry_naming_the_option() {
    for (args, flag) in [
        (vec!["generate", "--spacing", "0.3"], "--spacing"),
        (vec!["generate", "--offset", "0.6"], "--offset"),
        (vec!["generate", "--robots", "0"], "--robots"),
        (
            vec!["generate", "--obstacles", "40", "--duration", "2"],
            "--obstacles",
        ),
    ] {
        let out = run(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(
            text(&out.stderr).contains(flag),
            "{args:?}: {}",
            text(&out.stderr)
        );
        assert!(out.stdout.is_empty(), "nothing written on error");
    }
}

/// The summary without the fields that time the run.
fn untimed(stdout: &[u8]) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_slice(stdout).expect("one JSON object");
    let o = v.as_object_mut().expect("an object");
    o.remove("solve_time_us");
    o.remove("wall_time_s");
    v
}

#[test]
fn threads_change_nothing_but_the_time_and_bad_counts_exit_2() {
    let dir = scratch("threads");
    std::fs::create_dir_all(&dir).expect("scratch dir");
    let file = dir.join("grid.toml");
    let file_s = file.to_str().expect("utf-8 path");
    let made = run(&[
        "generate",
        "--robots",
        "9",
        "--offset",
        "0.2",
        "--duration",
        "0.5",
        "--out",
        file_s,
    ]);
    assert!(made.status.success(), "{}", text(&made.stderr));
    let summaries: Vec<serde_json::Value> = ["1", "2", "3"]
        .iter()
        .map(|n| {
            let out = run(&["--threads", n, "run", file_s, "--json", "-q"]);
            assert!(out.status.success(), "{}", text(&out.stderr));
            untimed(&out.stdout)
        })
        .collect();
    assert_eq!(summaries[0], summaries[1]);
    assert_eq!(summaries[0], summaries[2]);
    assert_eq!(summaries[0]["robots"], 9);
    for bad in ["0", "100000"] {
        let out = run(&["run", file_s, "--threads", bad, "-q"]);
        assert_eq!(out.status.code(), Some(2), "{bad}");
        assert!(
            text(&out.stderr).contains("threads"),
            "{}",
            text(&out.stderr)
        );
    }
}

#[test]
fn a_closed_stdout_ends_the_program_quietly() {
    // `mwmr-sim validate … | head -0`: the reader is gone before the first line is written.
    let p = root().join("scenarios/example1.toml");
    let mut child = bin()
        .args(["validate", p.to_str().expect("utf-8 path")])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the binary runs");
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("it ends");
    let err = text(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert!(out.status.success(), "{:?}: {err}", out.status);
}
