//! `tracing` setup shared by every executable: each line prefixed with the node name, rustdds'
//! chatter filtered out unless `RUST_LOG` asks for it.

use tracing_subscriber::fmt::{format, FmtContext, FormatEvent, FormatFields};
use tracing_subscriber::registry::LookupSpan;
use tracing_subscriber::EnvFilter;

/// Filters applied to the DDS stack, which logs routine network events at info/warn.
/// Teardown of a participant logs harmless errors from the two modules silenced here.
const DDS_QUIET: &str = "rustdds=error,rustdds::network::udp_listener=off,rustdds::dds::pubsub=off,ros2_client=warn,ros2_client::distributions=error";

struct NodePrefixed {
    node: String,
    inner: format::Format,
}

impl<S, N> FormatEvent<S, N> for NodePrefixed
where
    S: tracing::Subscriber + for<'a> LookupSpan<'a>,
    N: for<'a> FormatFields<'a> + 'static,
{
    fn format_event(
        &self,
        ctx: &FmtContext<'_, S, N>,
        mut writer: format::Writer<'_>,
        event: &tracing::Event<'_>,
    ) -> std::fmt::Result {
        write!(writer, "[{}] ", self.node)?;
        self.inner.format_event(ctx, writer, event)
    }
}

/// Colours on a terminal, unless NO_COLOR is set (https://no-color.org); plain text into files and pipes.
pub fn colour() -> bool {
    std::io::IsTerminal::is_terminal(&std::io::stderr()) && std::env::var_os("NO_COLOR").is_none()
}

/// Installs the global subscriber (stderr). `level` (from `--log-level`) applies when `RUST_LOG` is unset.
/// Calling it twice is harmless (the second call keeps the first setup).
pub fn init(node: &str, level: Option<&str>) {
    let filter = match std::env::var("RUST_LOG") {
        Ok(spec) if !spec.is_empty() => EnvFilter::new(spec),
        _ => EnvFilter::new(format!("{},{DDS_QUIET}", level.unwrap_or("info"))),
    };
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(colour())
        .event_format(NodePrefixed {
            node: node.to_owned(),
            inner: format::Format::default().with_target(false),
        })
        .try_init();
}
