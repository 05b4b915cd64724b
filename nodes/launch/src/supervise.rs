//! Runs the processes of a launch: each child's output line by line behind its coloured name, SIGINT
//! and SIGTERM forwarded to every child (SIGKILL after a grace period), exits reported, `respawn`
//! honoured, and the whole launch ended when a required (`on_exit: shutdown`) process ends.

use std::process::Stdio;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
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

/// A started child. Signals go through the task that owns its `Child` and are sent only while the child
/// has not been reaped: until then its pid cannot be reused (it is at least a zombie), and after it the
/// pid may belong to anyone. The exit is reported only when the child's output has ended too, which a
/// grandchild holding the pipes can delay long after the reap.
struct Handle {
    signals: mpsc::UnboundedSender<i32>,
    state: Arc<HandleState>,
}

#[derive(Default)]
struct HandleState {
    reaped: AtomicBool,
    /// Signals sent to the child (kill(2) called).
    delivered: AtomicUsize,
}

impl Handle {
    fn signal(&self, sig: i32) {
        // The task is gone once the child was reaped and its output ended: nothing to signal.
        let _ = self.signals.send(sig);
    }
}

fn start(
    spec: &ProcessSpec,
    index: usize,
    colour: bool,
    exits: mpsc::UnboundedSender<(usize, Option<i32>)>,
) -> anyhow::Result<Handle> {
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
    let (signals, mut requests) = mpsc::unbounded_channel::<i32>();
    let state = Arc::new(HandleState::default());
    let task_state = state.clone();
    tokio::spawn(async move {
        let status = loop {
            tokio::select! {
                // Cancel-safe (tokio's Child::wait): a signal request does not lose the exit.
                status = child.wait() => break status,
                Some(sig) = requests.recv() => {
                    // `id()` is None once tokio has reaped the child.
                    if let Some(pid) = child.id() {
                        // SAFETY: kill(2) has no memory preconditions; `pid` is our unreaped child's.
                        unsafe {
                            libc::kill(pid as i32, sig);
                        }
                        task_state.delivered.fetch_add(1, Ordering::SeqCst);
                    }
                }
            }
        };
        task_state.reaped.store(true, Ordering::SeqCst);
        drop(requests);
        // Let the last lines out before the exit is reported.
        let _ = tokio::join!(out_task, err_task);
        let _ = exits.send((index, status.ok().and_then(|s| s.code())));
    });
    Ok(Handle { signals, state })
}

/// Runs `specs` until they end, a required one ends, or SIGINT/SIGTERM. `grace` is how long children
/// get to stop after SIGINT before SIGKILL.
pub async fn run(specs: &[ProcessSpec], grace: Duration) -> anyhow::Result<Outcome> {
    let colour =
        std::env::var_os("NO_COLOR").is_none() && std::io::IsTerminal::is_terminal(&std::io::stdout());
    let (tx, mut exits) = mpsc::unbounded_channel();
    let mut pids: Vec<Option<Handle>> = Vec::with_capacity(specs.len());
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
                for (spec, child) in specs.iter().zip(&pids) {
                    match child {
                        Some(child) if child.state.reaped.load(Ordering::SeqCst) => {
                            tracing::warn!(process = %spec.name, "exited, but a process it started still holds its output open");
                        }
                        Some(child) => {
                            tracing::warn!(process = %spec.name, "did not stop within {:.0} s: killed", grace.as_secs_f64());
                            child.signal(libc::SIGKILL);
                        }
                        None => {}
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
            for child in pids.iter().flatten() {
                child.signal(libc::SIGINT);
            }
            deadline = Some(tokio::time::Instant::now() + grace);
        }
    }
    Ok(outcome)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shell(name: &str, script: &str) -> ProcessSpec {
        ProcessSpec {
            name: name.into(),
            program: "/bin/sh".into(),
            args: vec!["-c".into(), script.into()],
            env: Vec::new(),
            env_remove: Vec::new(),
            cwd: None,
            delay: 0.0,
            respawn: false,
            respawn_delay: 0.0,
            required: false,
        }
    }

    async fn until(what: &str, done: impl Fn() -> bool) {
        let end = tokio::time::Instant::now() + Duration::from_secs(10);
        while !done() {
            assert!(tokio::time::Instant::now() < end, "timed out waiting for {what}");
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    }

    #[tokio::test]
    async fn a_reaped_child_is_never_signalled_a_live_one_is() {
        let (tx, mut exits) = mpsc::unbounded_channel();
        // The child exits at once; the grandchild keeps its pipes open for 3 s, so the exit is
        // reported only then, while the child's pid is free for the system to reuse.
        let orphaning = start(&shell("orphaning", "sleep 3 & exit 0"), 0, false, tx.clone()).unwrap();
        until("the reap", || orphaning.state.reaped.load(Ordering::SeqCst)).await;
        assert!(
            exits.try_recv().is_err(),
            "the exit waits for the grandchild's pipes"
        );
        orphaning.signal(libc::SIGKILL);
        orphaning.signal(libc::SIGINT);
        tokio::time::sleep(Duration::from_millis(100)).await;
        assert_eq!(orphaning.state.delivered.load(Ordering::SeqCst), 0);

        let live = start(&shell("live", "exec sleep 30"), 1, false, tx).unwrap();
        live.signal(libc::SIGTERM);
        let (index, code) = tokio::time::timeout(Duration::from_secs(10), exits.recv())
            .await
            .unwrap()
            .unwrap();
        assert_eq!((index, code), (1, None), "killed by the signal, so no exit code");
        assert_eq!(live.state.delivered.load(Ordering::SeqCst), 1);
        let (index, code) = tokio::time::timeout(Duration::from_secs(10), exits.recv())
            .await
            .unwrap()
            .unwrap();
        assert_eq!((index, code), (0, Some(0)));
        assert_eq!(orphaning.state.delivered.load(Ordering::SeqCst), 0);
    }
}
