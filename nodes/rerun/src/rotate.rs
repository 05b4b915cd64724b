//! Recordings that rotate, as rosbag2 splits a bag (`--max-bag-size`, `--max-bag-duration`): `--save
//! DIR` writes `DIR/plantstereo_<UTC start time>.rrd` files, each closed (with rerun's chunk manifest,
//! which `rerun rrd verify` asks for) once it holds `max_file_bytes` or has been open `max_file_age`.
//! Every file stands alone: it starts with the recording's store info, the layout (blueprint) and
//! the latest static data (cameras, axes, annotation contexts), which the sink keeps as they pass. An
//! optional cap on the files' total size removes the oldest of this run's files.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant, SystemTime};

use rerun::log::{Chunk, LogMsg};
use rerun::sink::{FileSink, FileSinkOptions};
use rerun::sink::{LogSink, SinkFlushError};

/// When a file is closed and a new one begun, and how much the files may hold in all.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Limits {
    pub max_file_bytes: Option<u64>,
    pub max_file_age: Option<Duration>,
    /// Over this, this run's oldest files are removed (the file being written stays).
    pub max_total_bytes: Option<u64>,
}

/// What every new file starts with.
#[derive(Default)]
struct Head {
    /// Store infos, one per store.
    infos: Vec<LogMsg>,
    /// The blueprint store's messages and activation, in order (sent once, at start).
    blueprint: Vec<LogMsg>,
    /// The latest static chunk per entity and set of components.
    statics: Vec<(String, LogMsg)>,
}

impl Head {
    /// Keeps `msg` if a new file must start with it; true for those (they never trigger a rotation).
    fn keep(&mut self, msg: &LogMsg) -> bool {
        match msg {
            LogMsg::SetStoreInfo(_) => {
                self.infos.retain(|m| m.store_id() != msg.store_id());
                self.infos.push(msg.clone());
                true
            }
            LogMsg::BlueprintActivationCommand(_) => {
                self.blueprint.push(msg.clone());
                true
            }
            LogMsg::ArrowMsg(store, arrow) => {
                if store.kind() == rerun::StoreKind::Blueprint {
                    self.blueprint.push(msg.clone());
                    return true;
                }
                let Ok(chunk) = Chunk::from_arrow_msg(arrow) else {
                    return false;
                };
                if !chunk.is_static() {
                    return false;
                }
                let mut components: Vec<String> = chunk
                    .component_descriptors()
                    .map(|d| d.component.to_string())
                    .collect();
                components.sort();
                let key = format!("{}|{}", chunk.entity_path(), components.join(","));
                self.statics.retain(|(k, _)| *k != key);
                self.statics.push((key, msg.clone()));
                true
            }
        }
    }

    fn messages(&self) -> impl Iterator<Item = &LogMsg> {
        self.infos
            .iter()
            .chain(&self.blueprint)
            .chain(self.statics.iter().map(|(_, m)| m))
    }
}

struct Open {
    sink: FileSink,
    path: PathBuf,
    opened: Instant,
}

struct State {
    open: Option<Open>,
    head: Head,
    /// This run's files, oldest first (the open one last).
    written: VecDeque<PathBuf>,
}

/// A rerun log sink writing rotating `.rrd` files into a folder.
pub struct RotatingFiles {
    dir: PathBuf,
    limits: Limits,
    state: Mutex<State>,
}

impl RotatingFiles {
    /// Creates `dir` if needed; the first file opens with the first message.
    pub fn new(dir: &Path, limits: Limits) -> anyhow::Result<Self> {
        std::fs::create_dir_all(dir)
            .map_err(|e| anyhow::anyhow!("--save {}: cannot create the folder: {e}", dir.display()))?;
        Ok(RotatingFiles {
            dir: dir.to_path_buf(),
            limits,
            state: Mutex::new(State {
                open: None,
                head: Head::default(),
                written: VecDeque::new(),
            }),
        })
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        // A panic while holding the lock cannot leave the state half-changed in a way that matters
        // for writing on: take it as it is.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn due(&self, open: &Open) -> bool {
        // The file's size on disk (the writer thread's, a little behind), read only with a size limit.
        let size = || std::fs::metadata(&open.path).map(|m| m.len()).unwrap_or(0);
        self.limits.max_file_bytes.is_some_and(|max| size() >= max)
            || self
                .limits
                .max_file_age
                .is_some_and(|max| open.opened.elapsed() >= max)
    }

    /// Closes the open file (its footer is written as it drops) and begins the next with the head.
    fn begin(&self, state: &mut State) {
        drop(state.open.take());
        let mut path = self
            .dir
            .join(format!("plantstereo_{}.rrd", utc_name(SystemTime::now())));
        // Two files begun within a millisecond: keep both.
        let mut n = 1;
        while path.exists() || state.written.contains(&path) {
            path = self
                .dir
                .join(format!("plantstereo_{}_{n}.rrd", utc_name(SystemTime::now())));
            n += 1;
        }
        match FileSink::with_options(&path, FileSinkOptions { write_footer: true }) {
            Ok(sink) => {
                for msg in state.head.messages() {
                    sink.send(msg.clone());
                }
                tracing::info!(path = %path.display(), "recording to a new file");
                state.written.push_back(path.clone());
                state.open = Some(Open {
                    sink,
                    path,
                    opened: Instant::now(),
                });
            }
            Err(e) => tracing::error!(path = %path.display(), "cannot begin a recording file: {e}"),
        }
        self.enforce_total(state);
    }

    fn enforce_total(&self, state: &mut State) {
        let Some(max) = self.limits.max_total_bytes else {
            return;
        };
        let size = |p: &PathBuf| std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
        while state.written.len() > 1 && state.written.iter().map(size).sum::<u64>() > max {
            let oldest = state.written.pop_front().expect("more than one");
            match std::fs::remove_file(&oldest) {
                Ok(()) => {
                    tracing::info!(path = %oldest.display(), "removed the oldest recording (max total size)")
                }
                Err(e) => tracing::warn!(path = %oldest.display(), "cannot remove the oldest recording: {e}"),
            }
        }
    }
}

impl LogSink for RotatingFiles {
    fn send(&self, msg: LogMsg) {
        let mut state = self.lock();
        let head = state.head.keep(&msg);
        let rotate = match &state.open {
            None => true,
            Some(open) => !head && self.due(open),
        };
        if rotate {
            // The head (just updated) goes first into the new file; a head message is in it already.
            self.begin(&mut state);
            if head {
                return;
            }
        }
        if let Some(open) = &state.open {
            open.sink.send(msg);
        }
    }

    fn flush_blocking(&self, timeout: Duration) -> Result<(), SinkFlushError> {
        match &self.lock().open {
            Some(open) => LogSink::flush_blocking(&open.sink, timeout),
            None => Ok(()),
        }
    }
}

/// A file name's UTC time: `2026-12-21T12-16-06.123Z` (sorts as it reads; no colons).
pub fn utc_name(t: SystemTime) -> String {
    let since = t.duration_since(SystemTime::UNIX_EPOCH).unwrap_or_default();
    let secs = since.as_secs();
    let (days, rest) = (secs / 86_400, secs % 86_400);
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}-{:02}-{:02}.{:03}Z",
        rest / 3600,
        rest % 3600 / 60,
        rest % 60,
        since.subsec_millis()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_names_are_utc_times() {
        let at = |s: u64, ms: u64| SystemTime::UNIX_EPOCH + Duration::from_millis(s * 1000 + ms);
        assert_eq!(utc_name(at(0, 0)), "1970-01-01T00-00-00.000Z");
        // 2026-12-21 12:16:06.123 UTC
        assert_eq!(utc_name(at(1_797_855_366, 123)), "2026-12-21T12-16-06.123Z");
        // A leap day.
        assert_eq!(utc_name(at(951_782_400, 5)), "2000-02-29T00-00-00.005Z");
    }
}
