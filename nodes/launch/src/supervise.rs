//! Runs the processes of a launch: each child's output line by line behind its coloured name, SIGINT
//! and SIGTERM forwarded to every child (SIGKILL after a grace period), exits reported, `respawn`
//! honoured, and the whole launch ended when a required (`on_exit: shutdown`) process ends.

use std::process::Stdio;
use std::time::Duration;

use anyhow::Context;
use tokio::io::{AsyncBufReadExt, BufReader};
use tokio::process::{Child, Command};
use tokio::sync::mpsc;

use crate::ProcessSpec;

const COLOURS: [&str; 6] = ["32", "36", "33", "35", "34", "31"];

/// How a launch ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Outcome {
    /// Every process ended (or a required one ended cleanly), or we were interrupted.
    Finished,
    /// A required process failed with this exit code (or was killed: None).
    RequiredFailed { name: String, code: Option<i32> },
}

fn start(
    spec: &ProcessSpec,
    index: usize,
    colour: bool,
    exits: mpsc::UnboundedSender<(usize, Option<i32>)>,
) -> anyhow::Result<u32> {
    let mut command = Command::new(&spec.program);
    for name in &spec.env_remove {
        command.env_remove(name);
    }
    if let Some(dir) = &spec.cwd {
        command.current_dir(dir);
    }
    command
        .args(&spec.args)
        .envs(spec.env.iter().cloned())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    // A launch started as a background job inherits SIGINT and SIGQUIT ignored, and ignored signals
    // survive exec: children would never see the interrupt that stops them. Give them the defaults.
    // SAFETY: only async-signal-safe calls (signal(2)) between fork and exec.
    unsafe {
        command.pre_exec(|| {
            libc::signal(libc::SIGINT, libc::SIG_DFL);
            libc::signal(libc::SIGQUIT, libc::SIG_DFL);
            Ok(())
        });
    }
    let mut child: Child = command
        .spawn()
        .with_context(|| format!("cannot start {} ({})", spec.name, spec.program.display()))?;
    let pid = child.id().unwrap_or(0);
    let prefix = if colour {
        format!("\x1b[{}m[{}]\x1b[0m", COLOURS[index % COLOURS.len()], spec.name)
    } else {
        format!("[{}]", spec.name)
    };
    let (out, err) = (child.stdout.take(), child.stderr.take());
    let forward =
        |stream: Option<Box<dyn tokio::io::AsyncRead + Unpin + Send>>, to_stderr: bool, prefix: String| {
            tokio::spawn(async move {
                let Some(stream) = stream else { return };
                let mut lines = BufReader::new(stream).lines();
                while let Ok(Some(line)) = lines.next_line().await {
                    if to_stderr {
                        eprintln!("{prefix} {line}");
                    } else {
                        println!("{prefix} {line}");
                    }
                }
            })
        };
    let out_task = forward(out.map(|s| Box::new(s) as _), false, prefix.clone());
    let err_task = forward(err.map(|s| Box::new(s) as _), true, prefix);
    tokio::spawn(async move {
        let status = child.wait().await;
        // Let the last lines out before the exit is reported.
        let _ = tokio::join!(out_task, err_task);
        let _ = exits.send((index, status.ok().and_then(|s| s.code())));
    });
    Ok(pid)
}

fn signal(pid: u32, sig: i32) {
    if pid > 0 {
        // SAFETY: kill(2) with a pid we started; a stale pid only makes it fail.
        unsafe {
            libc::kill(pid as i32, sig);
        }
    }
}

/// Runs `specs` until they end, a required one ends, or SIGINT/SIGTERM. `grace` is how long children
/// get to stop after SIGINT before SIGKILL.
pub async fn run(specs: &[ProcessSpec], grace: Duration) -> anyhow::Result<Outcome> {
    let colour =
        std::env::var_os("NO_COLOR").is_none() && std::io::IsTerminal::is_terminal(&std::io::stdout());
    let (tx, mut exits) = mpsc::unbounded_channel();
    let mut pids: Vec<Option<u32>> = Vec::with_capacity(specs.len());
    // `timer` children start `delay` seconds after the launch, in that order.
    let launched = tokio::time::Instant::now();
    let mut pending: Vec<usize> = Vec::new();
    for (i, spec) in specs.iter().enumerate() {
        if spec.delay > 0.0 {
            pids.push(None);
            pending.push(i);
        } else {
            pids.push(Some(start(spec, i, colour, tx.clone())?));
        }
    }
    pending.sort_by(|a, b| specs[*a].delay.total_cmp(&specs[*b].delay));
    let mut interrupt = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::interrupt())?;
    let mut terminate = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())?;
    let mut outcome = Outcome::Finished;
    let mut stopping = false;
    let mut deadline = None;
    loop {
        if pids.iter().all(Option::is_none) && (pending.is_empty() || stopping) {
            break;
        }
        let next_start = pending
            .first()
            .filter(|_| !stopping)
            .map(|&i| launched + Duration::from_secs_f64(specs[i].delay));
        let start_next = async {
            match next_start {
                Some(at) => tokio::time::sleep_until(at).await,
                None => std::future::pending().await,
            }
        };
        let kill_at = async {
            match deadline {
                Some(at) => tokio::time::sleep_until(at).await,
                None => std::future::pending().await,
            }
        };
        tokio::select! {
            _ = interrupt.recv(), if !stopping => { tracing::info!("SIGINT: stopping every process"); stopping = true; }
            _ = terminate.recv(), if !stopping => { tracing::info!("SIGTERM: stopping every process"); stopping = true; }
            _ = kill_at => {
                for (spec, pid) in specs.iter().zip(&pids) {
                    if let Some(pid) = pid {
                        tracing::warn!(process = %spec.name, "did not stop within {:.0} s: killed", grace.as_secs_f64());
                        signal(*pid, libc::SIGKILL);
                    }
                }
                deadline = None;
            }
            _ = start_next => {
                let i = pending.remove(0);
                pids[i] = Some(start(&specs[i], i, colour, tx.clone())?);
            }
            Some((i, code)) = exits.recv() => {
                pids[i] = None;
                let spec = &specs[i];
                if stopping {
                    tracing::info!(process = %spec.name, code, "stopped");
                    continue;
                }
                if code == Some(0) {
                    tracing::info!(process = %spec.name, "exited cleanly");
                } else {
                    tracing::warn!(process = %spec.name, code, "exited with an error");
                }
                if spec.respawn {
                    tracing::info!(process = %spec.name, "respawning in {:.1} s", spec.respawn_delay);
                    tokio::time::sleep(Duration::from_secs_f64(spec.respawn_delay.max(0.0))).await;
                    pids[i] = Some(start(spec, i, colour, tx.clone())?);
                } else if spec.required {
                    if code != Some(0) {
                        outcome = Outcome::RequiredFailed { name: spec.name.clone(), code };
                    }
                    tracing::info!(process = %spec.name, "required process ended: stopping the launch");
                    stopping = true;
                }
            }
        }
        if stopping && deadline.is_none() {
            for pid in pids.iter().flatten() {
                signal(*pid, libc::SIGINT);
            }
            deadline = Some(tokio::time::Instant::now() + grace);
        }
    }
    Ok(outcome)
}
