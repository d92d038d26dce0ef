//! The agent processes the world spawns, and the guarantee that none outlives it.
//!
//! Three layers, so that no agent is orphaned whatever happens to the world:
//! - an orderly end sends `Stop` (in `world.rs`), then [`AgentProcesses::shutdown`] waits a
//!   moment and kills what is left, and reaps every child;
//! - `Drop` does the same on any early return (an error, Ctrl-C);
//! - each child's standard input is a pipe from the world that it watches (`agent
//!   --exit-with-stdin`): if the world dies without running its destructors (SIGKILL, a second
//!   Ctrl-C), the kernel closes the pipe and every agent exits at once.
//!
//! Children get their own process group, so a Ctrl-C at the terminal reaches the world alone,
//! which then stops them in order (exit 130) instead of every agent dying with its own message.

use mwmr_dmpc::messages::RobotId;
use std::path::Path;
use std::process::{Child, ChildStdin, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

#[derive(Debug)]
struct Spawned {
    robot: RobotId,
    child: Child,
    /// Held open for the child's life; closing it tells the child to exit.
    stdin: Option<ChildStdin>,
    status: Option<ExitStatus>,
}

/// The spawned `mwmr-sim agent` processes of one run.
#[derive(Debug, Default)]
pub struct AgentProcesses {
    children: Vec<Spawned>,
}

impl AgentProcesses {
    /// Starts `exe agent --connect ENDPOINT --scenario FILE --robot ID --exit-with-stdin EXTRA…`
    /// for each of `robots`.
    ///
    /// ## Errors
    /// When a process cannot be started; those already started are stopped.
    pub fn spawn(
        exe: &Path,
        scenario_file: &Path,
        endpoint: &str,
        robots: &[RobotId],
        extra: &[&str],
    ) -> Result<Self, String> {
        let mut all = AgentProcesses::default();
        for &robot in robots {
            let mut cmd = Command::new(exe);
            cmd.arg("agent")
                .args(["--connect", endpoint])
                .arg("--scenario")
                .arg(scenario_file)
                .args(["--robot", &robot.to_string(), "--exit-with-stdin"])
                .args(extra)
                .stdin(Stdio::piped())
                .stdout(Stdio::null())
                .stderr(Stdio::inherit());
            #[cfg(unix)]
            {
                use std::os::unix::process::CommandExt;
                cmd.process_group(0);
            }
            let mut child = cmd.spawn().map_err(|e| {
                format!(
                    "starting the agent of robot {robot} ({}): {e}",
                    exe.display()
                )
            })?;
            let stdin = child.stdin.take();
            all.children.push(Spawned {
                robot,
                child,
                stdin,
                status: None,
            });
        }
        Ok(all)
    }

    /// The robots whose process has exited since the last call, with its status.
    pub fn newly_exited(&mut self) -> Vec<(RobotId, ExitStatus)> {
        let mut out = Vec::new();
        for s in &mut self.children {
            if s.status.is_none()
                && let Ok(Some(status)) = s.child.try_wait()
            {
                s.status = Some(status);
                out.push((s.robot, status));
            }
        }
        out
    }

    /// Closes every child's standard input, waits up to `grace` for them to exit, then kills
    /// the rest; reaps all. Idempotent.
    pub fn shutdown(&mut self, grace: Duration) {
        for s in &mut self.children {
            s.stdin = None;
        }
        let deadline = Instant::now() + grace;
        loop {
            let _ = self.newly_exited();
            if self.children.iter().all(|s| s.status.is_some()) || Instant::now() >= deadline {
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        for s in &mut self.children {
            if s.status.is_none() {
                let _ = s.child.kill();
                s.status = s.child.wait().ok();
            }
        }
    }
}

impl Drop for AgentProcesses {
    fn drop(&mut self) {
        self.shutdown(Duration::from_millis(500));
    }
}

/// How a child's exit reads in a message: its code, or the signal that ended it.
pub fn describe(status: ExitStatus) -> String {
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        if let Some(sig) = status.signal() {
            return format!("killed by signal {sig}");
        }
    }
    match status.code() {
        Some(c) => format!("exited with code {c}"),
        None => "exited".to_owned(),
    }
}
