//! The node's settings: its parameters (`-p name:=value`, `--params-file`, what a launch file passes
//! one value at a time) with the command line's flags over them, turned into the sinks and the
//! scene's options.

use std::path::PathBuf;
use std::time::Duration;

use plantstereo_rerun::compact::Precision;
use plantstereo_rerun::rotate::Limits;
use plantstereo_rerun::sinks::Sinks;
use plantstereo_rerun::SceneOptions;
use plantstereo_runtime::Drivers;

use crate::Cli;

/// Node parameters; empty text and zero numbers are "not set".
#[derive(Debug, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    /// Which driver releases' topics to show (`drivers.zed`, `drivers.depth`).
    pub drivers: Drivers,
    connect: String,
    save: String,
    save_footer: bool,
    max_file_mb: f64,
    max_file_s: f64,
    max_total_mb: f64,
    serve: bool,
    serve_web: bool,
    bind: String,
    web_port: u16,
    exact: bool,
    jpeg_quality: u8,
    view_points: usize,
    image_every: u32,
    cloud_every: u32,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            drivers: Drivers::default(),
            connect: String::new(),
            save: String::new(),
            save_footer: false,
            max_file_mb: 0.0,
            max_file_s: 0.0,
            max_total_mb: 0.0,
            serve: false,
            serve_web: false,
            bind: String::new(),
            web_port: 9090,
            exact: false,
            jpeg_quality: 90,
            view_points: 0,
            image_every: 1,
            cloud_every: 1,
        }
    }
}

/// What the node streams to, and how it draws.
pub struct Settings {
    pub drivers: Drivers,
    connect: Option<String>,
    save: Option<PathBuf>,
    save_footer: bool,
    rotate: Limits,
    serve: Option<(String, u16, u64)>,
    web_port: Option<u16>,
    pub options: SceneOptions,
}

/// The flag if given, else the parameter; 0, a negative or a non-finite value is "not set".
fn limit(flag: Option<f64>, param: f64) -> Option<f64> {
    Some(flag.unwrap_or(param)).filter(|v| *v > 0.0 && v.is_finite())
}

impl Params {
    /// The settings: each flag given on the command line over the parameter of its name.
    pub fn with(self, cli: &Cli) -> anyhow::Result<Settings> {
        let text =
            |flag: &Option<String>, param: String| flag.clone().or((!param.is_empty()).then_some(param));
        // Megabytes to bytes (a float cast saturates: an absurd size is just "never").
        let bytes = |flag, param| limit(flag, param).map(|mb| (mb * 1e6) as u64).filter(|b| *b > 0);
        let max_file_age = limit(cli.max_file_s, self.max_file_s)
            .map(|s| {
                Duration::try_from_secs_f64(s)
                    .map_err(|e| anyhow::anyhow!("max_file_s {s}: not a duration ({e})"))
            })
            .transpose()?;
        let rotate = Limits {
            max_file_bytes: bytes(cli.max_file_mb, self.max_file_mb),
            max_file_age,
            max_total_bytes: bytes(cli.max_total_mb, self.max_total_mb),
        };
        let serve_web = cli.serve_web || self.serve_web;
        let bind = text(&cli.bind, self.bind).unwrap_or_else(|| "127.0.0.1".into());
        let exact = cli.exact || self.exact;
        let jpeg_quality = cli.jpeg_quality.unwrap_or(self.jpeg_quality);
        anyhow::ensure!(
            (1..=100).contains(&jpeg_quality),
            "jpeg_quality {jpeg_quality}: expected 1 to 100"
        );
        let view_points = cli
            .view_points
            .or((self.view_points > 0).then_some(self.view_points))
            .unwrap_or(if exact {
                usize::MAX
            } else {
                SceneOptions::default().view_points
            });
        let every = |flag: Option<u32>, param: u32, name: &str| {
            let n = flag.unwrap_or(param);
            anyhow::ensure!(n >= 1, "{name} {n}: expected 1 (every message) or more");
            Ok(n)
        };
        Ok(Settings {
            drivers: self.drivers,
            connect: text(&cli.connect, self.connect),
            save: text(&cli.save.as_ref().map(|p| p.display().to_string()), self.save).map(PathBuf::from),
            save_footer: cli.save_footer || self.save_footer,
            rotate,
            serve: (cli.serve || self.serve || serve_web)
                .then(|| (bind, cli.port, cli.serve_history_mb * 1_000_000)),
            web_port: serve_web.then_some(cli.web_port.unwrap_or(self.web_port)),
            options: SceneOptions {
                view_points,
                precision: if exact {
                    Precision::Exact
                } else {
                    Precision::Compact { jpeg_quality }
                },
                image_every: every(cli.image_every, self.image_every, "image_every")?,
                cloud_every: every(cli.cloud_every, self.cloud_every, "cloud_every")?,
                ..Default::default()
            },
        })
    }
}

impl Settings {
    pub fn sinks(&self) -> Sinks<'_> {
        Sinks {
            save: self.save.as_deref(),
            save_footer: self.save_footer,
            rotate: self.rotate,
            serve: self.serve.as_ref().map(|(b, p, h)| (b.as_str(), *p, *h)),
            web_port: self.web_port,
            connect: self.connect.as_deref(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    fn settings(args: &[&str]) -> anyhow::Result<Settings> {
        let cli = Cli::parse_from(std::iter::once("rerun_node").chain(args.iter().copied()));
        Params::default().with(&cli)
    }

    #[test]
    fn limits_come_from_flags_and_zero_is_off() {
        let s = settings(&["--save", "/tmp/d", "--max-file-mb", "256", "--max-file-s", "1.5"]).unwrap();
        assert_eq!(s.rotate.max_file_bytes, Some(256_000_000));
        assert_eq!(s.rotate.max_file_age, Some(Duration::from_millis(1500)));
        assert_eq!(s.rotate.max_total_bytes, None);
        let s = settings(&["--max-file-mb", "0", "--max-file-s=-3"]).unwrap();
        assert_eq!((s.rotate.max_file_bytes, s.rotate.max_file_age), (None, None));
        let err = settings(&["--max-file-s", "1e30"]).err().unwrap().to_string();
        assert!(
            err.contains("max_file_s 1000000000000000000000000000000: not a duration"),
            "{err}"
        );
        let err = settings(&["--jpeg-quality", "0"]).err().unwrap().to_string();
        assert!(err.contains("jpeg_quality 0: expected 1 to 100"), "{err}");
    }
}
