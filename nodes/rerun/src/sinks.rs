//! Where the recording goes: an `.rrd` file streamed to disk as it is logged (`--save`), a gRPC server for
//! late viewers with a bounded history (`--serve`), a running viewer (`--connect`), or several at once.

use std::path::Path;

/// The viewer's standard local gRPC address.
pub const DEFAULT_URL: &str = "rerun+http://127.0.0.1:9876/proxy";

/// What the node was asked to stream to.
#[derive(Debug, Clone, PartialEq)]
pub struct Sinks<'a> {
    pub save: Option<&'a Path>,
    /// `--save` with the RRD footer (a manifest of every chunk, for fast random access). Off by
    /// default: rerun's encoder keeps the manifest in memory until the file closes, so an hours-long
    /// recording would grow the heap without bound (re_log_encoding `FileSinkOptions::write_footer`,
    /// rerun #12623). `rerun rrd optimize` adds one afterwards.
    pub save_footer: bool,
    /// Address and port to serve on, and the history kept for late viewers (bytes; older data goes first).
    pub serve: Option<(&'a str, u16, u64)>,
    pub connect: Option<&'a str>,
}

/// A recording stream writing to every sink asked for; with none, to the standard local viewer.
pub fn recording(sinks: &Sinks) -> anyhow::Result<rerun::RecordingStream> {
    let mut out: Vec<Box<dyn rerun::sink::LogSink>> = Vec::new();
    if let Some(path) = sinks.save {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| {
                anyhow::anyhow!("--save {}: cannot create {}: {e}", path.display(), dir.display())
            })?;
        }
        let options = rerun::sink::FileSinkOptions {
            write_footer: sinks.save_footer,
        };
        out.push(Box::new(rerun::sink::FileSink::with_options(path, options)?));
        tracing::info!(path = %path.display(), footer = sinks.save_footer, "recording to file");
    }
    if let Some((bind, port, history)) = sinks.serve {
        let options = rerun::ServerOptions {
            memory_limit: rerun::MemoryLimit::from_bytes(history),
            ..Default::default()
        };
        let sink = rerun::grpc_server::GrpcServerSink::new(bind, port, options)
            .map_err(|e| anyhow::anyhow!("--serve on {bind}:{port}: {e}"))?;
        out.push(Box::new(sink));
        tracing::info!(url = %format!("rerun+http://{bind}:{port}/proxy"), history_mb = history / 1_000_000, "serving viewers");
    }
    let url = sinks
        .connect
        .or_else(|| (sinks.save.is_none() && sinks.serve.is_none()).then_some(DEFAULT_URL));
    if let Some(url) = url {
        let uri = url.parse().map_err(|e| {
            anyhow::anyhow!("--connect {url}: not a viewer address (expected e.g. {DEFAULT_URL}): {e}")
        })?;
        out.push(Box::new(rerun::sink::GrpcSink::new(uri)));
        tracing::info!(%url, "streaming to viewer");
    }
    let rec = rerun::RecordingStreamBuilder::new("plantstereo").buffered()?;
    rec.set_sinks(out);
    Ok(rec)
}
