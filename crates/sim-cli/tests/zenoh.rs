//! `run --transport zenoh` end to end (the `zenoh` feature): the same files as the in-memory
//! run, an agent killed mid-run, Ctrl-C, and the errors that must exit 2 without hanging.
#![cfg(feature = "zenoh")]

use std::io::{BufRead, BufReader};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mwmr-sim"))
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn scratch(name: &str) -> PathBuf {
    let d =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("zenoh-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

/// `scenarios/exampleN.toml` with its `duration` replaced, written into `dir`.
fn shortened(n: u32, duration: f64, dir: &Path) -> PathBuf {
    let src = std::fs::read_to_string(root().join(format!("scenarios/example{n}.toml")))
        .expect("example");
    let out: Vec<String> = src
        .lines()
        .map(|l| {
            if l.starts_with("duration") {
                format!("duration = {duration}")
            } else {
                l.to_owned()
            }
        })
        .collect();
    let p = dir.join(format!("example{n}-short.toml"));
    std::fs::write(&p, out.join("\n")).expect("write scenario");
    p
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .expect("bind")
        .local_addr()
        .expect("addr")
        .port()
}

/// Waits for `child` at most `limit`; kills it and fails past that (no test may hang).
fn wait_for(child: &mut Child, limit: Duration) -> ExitStatus {
    let end = Instant::now() + limit;
    loop {
        if let Some(s) = child.try_wait().expect("try_wait") {
            return s;
        }
        if Instant::now() > end {
            let _ = child.kill();
            panic!("the process did not exit within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The summary without its timing fields.
fn untimed(dir: &Path) -> serde_json::Value {
    let bytes = std::fs::read(dir.join("summary.json")).expect("summary.json");
    let mut v: serde_json::Value = serde_json::from_slice(&bytes).expect("json");
    let o = v.as_object_mut().expect("object");
    o.remove("wall_time_s");
    o.remove("solve_time_us");
    v
}

fn same_files(a: &Path, b: &Path) {
    assert_eq!(untimed(a), untimed(b), "summary.json");
    for f in ["robots.csv", "clearances.csv", "consensus.csv"] {
        let x = std::fs::read(a.join(f)).expect("memory file");
        let y = std::fs::read(b.join(f)).expect("zenoh file");
        assert!(x == y, "{f} differs between memory and zenoh");
    }
}

fn run_ok(args: &[&str]) -> Output {
    let out = bin().args(args).output().expect("the binary runs");
    assert!(out.status.success(), "{args:?}: {}", text(&out.stderr));
    out
}

#[test]
fn example1_shortened_is_bit_identical_over_zenoh() {
    let dir = scratch("identical");
    let scenario = shortened(1, 1.0, &dir);
    let s = scenario.to_str().expect("utf-8");
    for controller in ["pso", "pid"] {
        let (m, z) = (
            dir.join(format!("m-{controller}")),
            dir.join(format!("z-{controller}")),
        );
        let common = [
            "run",
            s,
            "--quiet",
            "--seed",
            "1",
            "--controller",
            controller,
        ];
        run_ok(&[&common[..], &["--out", m.to_str().expect("utf-8")]].concat());
        let out = run_ok(
            &[
                &common[..],
                &["--transport", "zenoh", "--out", z.to_str().expect("utf-8")],
            ]
            .concat(),
        );
        assert!(
            text(&out.stderr).contains("0 late"),
            "{}",
            text(&out.stderr)
        );
        same_files(&m, &z);
    }
}

/// `/proc`'s view of the processes whose parent is `parent`: (pid, command line).
fn children_of(parent: u32) -> Vec<(u32, String)> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").into_iter().flatten().flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|n| n.parse::<u32>().ok()) else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(e.path().join("stat")) else {
            continue;
        };
        // `pid (comm) state ppid …`: comm may hold spaces, so split after its ')'.
        let ppid = stat
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.split_whitespace().nth(1))
            .and_then(|p| p.parse::<u32>().ok());
        if ppid == Some(parent) {
            let cmd = std::fs::read(e.path().join("cmdline")).unwrap_or_default();
            out.push((pid, text(&cmd).replace('\0', " ")));
        }
    }
    out
}

fn alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .ok()
        .and_then(|s| {
            s.rsplit_once(')')
                .and_then(|(_, r)| r.split_whitespace().next().map(|c| c != "Z"))
        })
        .unwrap_or(false)
}

/// Starts a world over Zenoh and returns it once its agents have joined, with their pids.
fn start_world(
    args: &[&str],
) -> (
    Child,
    BufReader<std::process::ChildStderr>,
    Vec<(u32, String)>,
) {
    let mut child = bin()
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let mut err = BufReader::new(child.stderr.take().expect("stderr"));
    let mut line = String::new();
    let end = Instant::now() + Duration::from_secs(60);
    loop {
        line.clear();
        let n = err.read_line(&mut line).expect("stderr line");
        assert!(n > 0, "the world stopped before its agents joined");
        if line.contains("agents joined") {
            break;
        }
        assert!(Instant::now() < end, "no join within a minute");
    }
    let agents = children_of(child.id());
    (child, err, agents)
}

fn signal(pid: u32, sig: &str) {
    let s = Command::new("kill")
        .args([sig, &pid.to_string()])
        .status()
        .expect("kill runs");
    assert!(s.success());
}

#[test]
fn killing_an_agent_mid_run_goes_on_and_names_the_robot() {
    let dir = scratch("kill");
    // Long enough (2400 steps, seconds of wall time) that the kill lands mid-run.
    let scenario = shortened(1, 60.0, &dir);
    let out = dir.join("out");
    let (mut world, mut err, agents) = start_world(&[
        "run",
        scenario.to_str().expect("utf-8"),
        "--quiet",
        "--json",
        "--transport",
        "zenoh",
        "--out",
        out.to_str().expect("utf-8"),
    ]);
    assert_eq!(agents.len(), 4, "{agents:?}");
    let (victim, _) = agents
        .iter()
        .find(|(_, cmd)| cmd.contains("--robot 3 "))
        .expect("robot 3's agent");
    std::thread::sleep(Duration::from_millis(700));
    signal(*victim, "-KILL");
    let status = wait_for(&mut world, Duration::from_secs(300));
    let mut rest = String::new();
    let _ = std::io::Read::read_to_string(&mut err, &mut rest);
    assert!(status.success(), "{rest}");
    let summary = std::fs::read_to_string(out.join("summary.json")).expect("summary");
    let v: serde_json::Value = serde_json::from_str(&summary).expect("json");
    let failures = v["failures"].as_array().expect("failures in the summary");
    assert!(!failures.is_empty(), "{summary}");
    assert_eq!(failures[0]["robot"], 3, "{summary}");
    let step = failures[0]["step"].as_u64().expect("a step");
    assert!(step > 0 && step < 2400, "{summary}");
    // The others keep formation: their last tracking errors are centimetres.
    let csv = std::fs::read_to_string(out.join("robots.csv")).expect("robots.csv");
    let last: Vec<Vec<&str>> = csv
        .lines()
        .filter(|l| l.starts_with("2400,"))
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(last.len(), 4);
    for row in last.iter().filter(|r| r[2] != "3") {
        let (ex, ey): (f64, f64) = (row[20].parse().expect("e_x"), row[21].parse().expect("e_y"));
        assert!(ex.hypot(ey) < 0.2, "robot {} ends {ex}, {ey} m off", row[2]);
    }
    for (pid, cmd) in &agents {
        assert!(!alive(*pid), "agent {pid} ({cmd}) outlived the run");
    }
}

#[test]
fn ctrl_c_stops_every_agent_and_exits_130() {
    let dir = scratch("sigint");
    let scenario = shortened(1, 60.0, &dir);
    let (mut world, _err, agents) = start_world(&[
        "run",
        scenario.to_str().expect("utf-8"),
        "--quiet",
        "--transport",
        "zenoh",
    ]);
    assert_eq!(agents.len(), 4, "{agents:?}");
    std::thread::sleep(Duration::from_millis(500));
    signal(world.id(), "-INT");
    let status = wait_for(&mut world, Duration::from_secs(30));
    assert_eq!(status.code(), Some(130));
    for (pid, cmd) in &agents {
        assert!(!alive(*pid), "agent {pid} ({cmd}) outlived the world");
    }
}

#[test]
fn a_scenario_the_agent_and_the_world_disagree_on_exits_2_on_both_sides() {
    let dir = scratch("hash");
    let scenario = root().join("crates/sim-cli/tests/data/short.toml");
    let other = dir.join("other.toml");
    let src = std::fs::read_to_string(&scenario).expect("short.toml");
    std::fs::write(&other, src.replace("duration = 1.0", "duration = 1.5")).expect("write");
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let mut world = bin()
        .args([
            "run",
            scenario.to_str().expect("utf-8"),
            "--quiet",
            "--transport",
            "zenoh",
        ])
        .args([
            "--listen",
            &endpoint,
            "--external",
            "2",
            "--join-timeout-s",
            "60",
        ])
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn world");
    std::thread::sleep(Duration::from_millis(500));
    let agent = bin()
        .args([
            "agent",
            "--connect",
            &endpoint,
            "--robot",
            "2",
            "--scenario",
        ])
        .arg(&other)
        .output()
        .expect("agent runs");
    assert_eq!(agent.status.code(), Some(2), "{}", text(&agent.stderr));
    assert!(
        text(&agent.stderr).contains("different scenario"),
        "{}",
        text(&agent.stderr)
    );
    let status = wait_for(&mut world, Duration::from_secs(30));
    let mut err = String::new();
    let _ = std::io::Read::read_to_string(&mut world.stderr.take().expect("stderr"), &mut err);
    assert_eq!(status.code(), Some(2), "{err}");
    assert!(
        err.contains("robot 2") && err.contains("different scenario"),
        "{err}"
    );
}

#[test]
fn bad_endpoints_and_a_port_in_use_exit_2() {
    let scenario = root().join("crates/sim-cli/tests/data/short.toml");
    let s = scenario.to_str().expect("utf-8");
    let held = TcpListener::bind("127.0.0.1:0").expect("bind");
    let busy = format!("tcp/127.0.0.1:{}", held.local_addr().expect("addr").port());
    for (listen, says) in [
        (busy.as_str(), "in use"),
        ("udp/127.0.0.1:7447", "tcp/HOST:PORT"),
        ("tcp/127.0.0.1", "tcp/HOST:PORT"),
    ] {
        let out = bin()
            .args([
                "run",
                s,
                "--quiet",
                "--transport",
                "zenoh",
                "--listen",
                listen,
            ])
            .output()
            .expect("runs");
        assert_eq!(
            out.status.code(),
            Some(2),
            "{listen}: {}",
            text(&out.stderr)
        );
        assert!(
            text(&out.stderr).contains(says),
            "{listen}: {}",
            text(&out.stderr)
        );
    }
    // An agent with nobody at its endpoint gives up within its join timeout.
    let nobody = format!("tcp/127.0.0.1:{}", free_port());
    let started = Instant::now();
    let out = bin()
        .args([
            "agent",
            "--connect",
            &nobody,
            "--scenario",
            s,
            "--robot",
            "1",
        ])
        .args(["--join-timeout-s", "2"])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("cannot reach"),
        "{}",
        text(&out.stderr)
    );
    assert!(started.elapsed() < Duration::from_secs(20));
    // Options of the zenoh transport are refused without it.
    let out = bin()
        .args(["run", s, "--quiet", "--listen", "tcp/127.0.0.1:7447"])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("--transport zenoh"));
}

#[test]
fn a_second_agent_for_a_robot_is_rejected_and_the_run_goes_on_with_the_first() {
    let scenario = root().join("crates/sim-cli/tests/data/short.toml");
    let s = scenario.to_str().expect("utf-8");
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    // Robots 2 and 3 are external: the world keeps the handshake open until robot 3 joins, so
    // the second agent for robot 2 arrives while it is being handed out.
    let mut world = bin()
        .args(["run", s, "--quiet", "--json", "--transport", "zenoh"])
        .args(["--listen", &endpoint, "--external", "2,3"])
        .args(["--join-timeout-s", "60"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn world");
    let agent = |robot: &str| {
        bin()
            .args([
                "agent",
                "--connect",
                &endpoint,
                "--robot",
                robot,
                "--scenario",
                s,
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn agent")
    };
    std::thread::sleep(Duration::from_millis(500));
    let mut first = agent("2");
    std::thread::sleep(Duration::from_millis(1500));
    let second = agent("2").wait_with_output().expect("second agent ends");
    assert_eq!(second.status.code(), Some(2), "{}", text(&second.stderr));
    assert!(
        text(&second.stderr).contains("already has an agent"),
        "{}",
        text(&second.stderr)
    );
    let mut third = agent("3");
    let status = wait_for(&mut world, Duration::from_secs(120));
    let mut out = String::new();
    let _ = std::io::Read::read_to_string(&mut world.stdout.take().expect("stdout"), &mut out);
    assert!(status.success(), "world: {status:?}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("summary json");
    assert_eq!(v["robots"], 3, "{out}");
    assert!(v["failures"].as_array().is_some_and(Vec::is_empty), "{out}");
    for a in [&mut first, &mut third] {
        assert!(wait_for(a, Duration::from_secs(30)).success());
    }
}
