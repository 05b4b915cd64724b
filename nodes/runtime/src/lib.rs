//! The runtime every plantstereo node shares: `--ros-args`, parameters, name resolution, QoS presets,
//! DDS context on loopback when asked, approximate-time sync, logging and graceful shutdown.

pub mod args;
pub mod dds;
pub mod drivers;
pub mod inputs;
pub mod job;
pub mod logging;
pub mod names;
pub mod pace;
pub mod params;
pub mod qos;
pub mod raw;
pub mod roi;
pub mod shutdown;
pub mod simd;
pub mod sync;
pub mod tf;
pub mod throttle;
pub mod topics;

pub use args::{parse_command_line, CommandLine, RosArgs};
pub use dds::{DdsEnvironment, Publish, RosNode};
pub use drivers::Drivers;
pub use pace::Pacer;
pub use params::Parameters;
pub use sync::ApproximateTimeSync;
pub use tf::{TfBuffer, TfListener};
pub use throttle::Throttle;

/// Parses the process command line: the node's own flags with clap (`C`), ROS arguments with rcl's rules,
/// and sets up logging for `node`. Exits with a usage message on bad arguments, as clap does.
pub fn init<C: clap::Parser>(node: &str) -> (C, RosArgs) {
    cap_malloc_arenas();
    let line = match parse_command_line(std::env::args()) {
        Ok(line) => line,
        Err(e) => {
            eprintln!("{node}: {e}");
            std::process::exit(2);
        }
    };
    let cli = C::parse_from(&line.user_args);
    logging::init(
        line.ros.node_name.as_deref().unwrap_or(node),
        line.ros.log_level.as_deref(),
    );
    (cli, line.ros)
}

/// The allocator settings for nodes that move megabyte frames between threads (glibc): two arenas for
/// the whole process instead of 8 per core, and blocks from 1 MiB on (images, depth, clouds and their point arrays) always mapped on their own (glibc
/// otherwise raises that threshold to 32 MiB after the first large free and serves later frames from
/// fragmenting heaps). Freed frames then go back to the system at once: resident memory follows what the
/// node holds, instead of climbing for minutes (the cloud node reached ~700 MB). Called first thing in
/// `init`, before any thread starts.
fn cap_malloc_arenas() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets allocator tunables; it reads no memory of ours and is called before
    // other threads exist.
    unsafe {
        libc::mallopt(libc::M_ARENA_MAX, 2);
        libc::mallopt(libc::M_MMAP_THRESHOLD, 1 << 20);
    }
}
