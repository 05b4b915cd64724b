//! Where the recording goes: an `.rrd` file streamed to disk as it is logged (`--save FILE.rrd`), or
//! rotating files in a folder (`--save DIR`, see [`crate::rotate`]), a gRPC server for late viewers
//! with a bounded history (`--serve`), rerun's web viewer beside it for a browser (`--serve-web`), a
//! running viewer (`--connect`), or several at once.

use std::path::Path;

use crate::rotate::{Limits, RotatingFiles};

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
    /// When `save` is a folder: when its files rotate.
    pub rotate: Limits,
    /// Address and port to serve on, and the history kept for late viewers (bytes; older data goes first).
    pub serve: Option<(&'a str, u16, u64)>,
    /// Port of the web viewer served beside `serve` (on its address).
    pub web_port: Option<u16>,
    pub connect: Option<&'a str>,
}

/// A recording stream and what must live as long as it (the web viewer's HTTP server).
pub struct Recording {
    pub rec: rerun::RecordingStream,
    _web: Option<Box<dyn std::any::Any + Send>>,
}

/// Whether `--save PATH` names one file (`….rrd`) rather than a folder of rotating files.
pub fn is_one_file(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("rrd"))
}

/// A recording stream writing to every sink asked for; with none, to the standard local viewer.
pub fn recording(sinks: &Sinks) -> anyhow::Result<Recording> {
    let mut out: Vec<Box<dyn rerun::sink::LogSink>> = Vec::new();
    let rotating = sinks.rotate != Limits::default();
    match sinks.save {
        Some(path) if is_one_file(path) => {
            anyhow::ensure!(
                !rotating,
                "--save {}: --max-file-mb, --max-file-s and --max-total-mb rotate files in a folder: give a folder, not a .rrd file",
                path.display()
            );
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
        Some(dir) => {
            out.push(Box::new(RotatingFiles::new(dir, sinks.rotate)?));
            tracing::info!(dir = %dir.display(), limits = ?sinks.rotate, "recording to rotating files");
        }
        None => anyhow::ensure!(
            !rotating,
            "--max-file-mb, --max-file-s and --max-total-mb need --save DIR"
        ),
    }
    let mut web = None;
    if let Some((bind, port, history)) = sinks.serve {
        let options = rerun::ServerOptions {
            memory_limit: rerun::MemoryLimit::from_bytes(history),
            ..Default::default()
        };
        let sink = rerun::grpc_server::GrpcServerSink::new(bind, port, options)
            .map_err(|e| anyhow::anyhow!("--serve on {bind}:{port}: {e}"))?;
        out.push(Box::new(sink));
        // What a browser on this machine connects to; from another machine, its address replaces the host.
        let host = if bind == "0.0.0.0" { "127.0.0.1" } else { bind };
        let url = format!("rerun+http://{host}:{port}/proxy");
        tracing::info!(%url, history_mb = history / 1_000_000, "serving viewers");
        if let Some(web_port) = sinks.web_port {
            let server = rerun::web_viewer::WebViewerConfig {
                bind_ip: bind.to_owned(),
                web_port: web_port.into(),
                connect_to: vec![url.clone()],
                open_browser: false,
                ..Default::default()
            }
            .host_web_viewer()
            .map_err(|e| anyhow::anyhow!("--serve-web on {bind}:{web_port}: {e}"))?;
            tracing::info!(page = %web_page(host, web_port, &url), "serving the web viewer");
            web = Some(Box::new(server) as Box<dyn std::any::Any + Send>);
        }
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
    Ok(Recording { rec, _web: web })
}

/// The page a browser opens: the web viewer, told which gRPC stream to show (percent-encoded, as
/// rerun's own `WebViewerConfig` builds it).
pub fn web_page(host: &str, web_port: u16, grpc_url: &str) -> String {
    let encoded: String = grpc_url
        .bytes()
        .map(|b| {
            if b.is_ascii_alphanumeric() {
                (b as char).to_string()
            } else {
                format!("%{b:02X}")
            }
        })
        .collect();
    format!("http://{host}:{web_port}/?url={encoded}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_web_page_names_the_stream() {
        assert_eq!(
            web_page("127.0.0.1", 9090, "rerun+http://127.0.0.1:9876/proxy"),
            "http://127.0.0.1:9090/?url=rerun%2Bhttp%3A%2F%2F127%2E0%2E0%2E1%3A9876%2Fproxy"
        );
    }

    #[test]
    fn limits_ask_for_a_folder() {
        let limits = Limits {
            max_file_bytes: Some(1),
            ..Default::default()
        };
        let sinks = |save| Sinks {
            save,
            save_footer: false,
            rotate: limits,
            serve: None,
            web_port: None,
            connect: None,
        };
        let err = recording(&sinks(Some(Path::new("/tmp/x.rrd"))))
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("give a folder, not a .rrd file"), "{err}");
        let err = recording(&sinks(None)).err().unwrap().to_string();
        assert!(err.contains("need --save DIR"), "{err}");
    }
}
