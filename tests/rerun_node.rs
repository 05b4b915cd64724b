//! The rerun node at the end of the whole chain over DDS: a simulator bag through register, stereo,
//! cloud and eval into `rerun_node --save --connect --serve` (the viewer's own CLI from rerun-sdk as the
//! gRPC server it connects to). The recording is read back (`rerun_node inspect`, and `rerun rrd verify`), checked against
//! the published messages, and rendered headless into a screenshot whose views must not be blank.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use plantstereo_bag::BagReader;
use plantstereo_e2e::{
    bin, heavy_dds_test, interrupt, loopback, play_bag, python, record_topics, register_and_stereo,
    scratch_with_bag, spawn_node, Guard,
};
use plantstereo_msgs::plantstereo::{EvalMetrics, PlantTraits};

/// The `rerun` CLI of the venv, with its config and data kept in `dir` and analytics off. Started through
/// Python with SIGINT at its default, so the interrupt below stops it (and it finishes its file) even
/// when this test runs under a shell that ignores SIGINT for background jobs (which children inherit).
fn rerun_cli(dir: &Path) -> Command {
    let mut cmd = Command::new(python());
    cmd.args([
        "-c",
        "import os, signal, sys; from rerun_cli.__main__ import add_exe_suffix; \
         exe = add_exe_suffix(os.path.join(os.path.dirname(__import__('rerun_cli').__file__), 'rerun')); \
         signal.signal(signal.SIGINT, signal.SIG_DFL); os.execv(exe, [exe] + sys.argv[1:])",
    ]);
    cmd.env("XDG_CONFIG_HOME", dir.join("config"))
        .env("XDG_DATA_HOME", dir.join("data"))
        .env("XDG_CACHE_HOME", dir.join("cache"))
        .env("RERUN_ANALYTICS", "0")
        .stdin(Stdio::null());
    cmd
}

/// The web viewer served by the node (`--serve-web` on 9883, its gRPC stream on 9882), opened in headless
/// Chromium (tests/python/browser_view.py): the ZED image view and the 3-D view show detail. The
/// screenshot is kept in target/artefacts/rerun-web.png. Skipped, saying so, where no Chromium is
/// installed (scripts/setup-system installs Debian's).
fn web_view_shows_the_stream(dir: &Path) {
    if Command::new("chromium").arg("--version").output().is_err() {
        eprintln!("SKIPPED the browser view: no chromium on PATH (Debian: apt-get install chromium)");
        return;
    }
    // The page the node logs ("serving the web viewer"): the viewer, told which stream to show.
    let page = "http://127.0.0.1:9883/?url=rerun%2Bhttp%3A%2F%2F127%2E0%2E0%2E1%3A9882%2Fproxy";
    let shot = dir.join("web.png");
    let out = Command::new(python())
        .arg(plantstereo_e2e::workspace().join("tests/python/browser_view.py"))
        .arg(page)
        .arg(&shot)
        // The left column (ZED image, disparities) and the 3-D view, between the viewer's side panels.
        .args(["--region", "0.14,0.08,0.33,0.3", "--region", "0.36,0.2,0.56,0.6"])
        .args(["--timeout", "240"])
        .output()
        .unwrap();
    let report = String::from_utf8_lossy(&out.stdout);
    eprintln!("browser view: {report}");
    if shot.exists() {
        let artefact = plantstereo_e2e::workspace().join("target/artefacts");
        std::fs::create_dir_all(&artefact).unwrap();
        std::fs::copy(&shot, artefact.join("rerun-web.png")).unwrap();
    }
    assert!(
        out.status.success(),
        "the web viewer shows no data: {report} {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `rerun_node ARGS` alone in `domain` while the simulator bag plays at `rate`; stopped with SIGINT
/// after it, its exit and log returned.
fn rerun_node_over_bag(domain: u16, bag: &Path, args: &[String], rate: &str) -> std::process::Output {
    let mut node = Guard(
        loopback(bin("rerun_node"), domain)
            .args(args)
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    std::thread::sleep(Duration::from_millis(1500));
    assert!(play_bag(domain, bag, &["--delay", "3", "--rate", rate])
        .wait()
        .unwrap()
        .success());
    std::thread::sleep(Duration::from_millis(1500));
    interrupt(&node.0);
    std::mem::replace(&mut node.0, Command::new("true").spawn().unwrap())
        .wait_with_output()
        .unwrap()
}

/// The standard deviation of grey levels: how much a screenshot's view shows (a blank view: ~0).
fn spread_of(values: &[f64]) -> f64 {
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / values.len() as f64).sqrt()
}

fn inspect(file: &Path) -> serde_json::Value {
    let out = Command::new(bin("rerun_node"))
        .arg("inspect")
        .arg(file)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "inspect {}: {}",
        file.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn recording_of_the_whole_chain_holds_what_was_published() {
    let _serial = heavy_dds_test();
    let (dir, sim_bag) = scratch_with_bag("rerun-node", "frames: {count: 11, mech_every: 5}\n");
    let domain = 86;
    let _ = rerun_cli(&dir).args(["analytics", "disable"]).output();
    let server_file = dir.join("server.rrd");
    let mut server = Guard(
        rerun_cli(&dir)
            .args(["--port", "9881", "--bind", "127.0.0.1", "--save"])
            .arg(&server_file)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let _register_and_stereo = register_and_stereo(domain);
    let _cloud = spawn_node("cloud", domain, &[]);
    let _eval = spawn_node("eval", domain, &[]);
    let recording = dir.join("chain.rrd");
    std::thread::sleep(Duration::from_millis(1500)); // the server listens
    let mut viewer_node = Guard(
        loopback(bin("rerun_node"), domain)
            .arg("--save")
            .arg(&recording)
            // A short recording: with rerun's chunk manifest, which `rerun rrd verify` requires.
            .arg("--save-footer")
            .args([
                "--connect",
                "rerun+http://127.0.0.1:9881/proxy",
                "--serve-web",
                "--port",
                "9882",
                "--web-port",
                "9883",
            ])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let published = dir.join("published");
    let recorder = record_topics(
        domain,
        &published,
        &["/plantstereo/eval/metrics", "/plantstereo/traits"],
    );
    std::thread::sleep(Duration::from_millis(500));
    // Paced by the stereo output: every pair is matched however fast this machine is.
    let pace = [
        "--pace-after",
        "/zed/zed_node/right/color/rect/image",
        "--pace-by",
        "/plantstereo/stereo/disparity",
    ];
    assert!(play_bag(
        domain,
        &sim_bag,
        &[&["--delay", "4", "--rate", "0.15"][..], &pace].concat()
    )
    .wait()
    .unwrap()
    .success());
    std::thread::sleep(Duration::from_millis(3000));
    // --serve: our gRPC server accepts connections on loopback while the node runs.
    assert!(
        std::net::TcpStream::connect_timeout(&"127.0.0.1:9882".parse().unwrap(), Duration::from_secs(2))
            .is_ok()
    );
    // --serve-web: rerun's web viewer, in a real headless browser, shows the stream (a late viewer: it
    // gets the history the server kept).
    web_view_shows_the_stream(&dir);
    interrupt(&recorder);
    assert!(recorder.wait_with_output().unwrap().status.success());
    interrupt(&viewer_node.0);
    assert!(
        viewer_node.0.wait().unwrap().success(),
        "rerun_node exits cleanly on SIGINT"
    );
    std::thread::sleep(Duration::from_millis(1000));
    interrupt(&server.0);
    server.0.wait().unwrap();

    let summary = inspect(&recording);
    let entity = |name: &str| {
        summary.get(name).unwrap_or_else(|| {
            panic!(
                "no entity {name} in {}",
                summary
                    .as_object()
                    .unwrap()
                    .keys()
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
    };
    let rows = |name: &str| entity(name)["rows"].as_u64().unwrap();
    eprintln!(
        "entities: {:?}",
        summary
            .as_object()
            .unwrap()
            .iter()
            .map(|(k, v)| (k.clone(), v["rows"].clone()))
            .collect::<Vec<_>>()
    );
    // Every ZED frame, at the ZED's size.
    let image = entity("/world/zed_left/image");
    assert_eq!(rows("/world/zed_left/image"), 11);
    assert!(image["image_sizes"]
        .as_array()
        .unwrap()
        .iter()
        .all(|s| s == &serde_json::json!([1104, 621])));
    assert_eq!(
        entity("/world/zed_left")["components"]["Pinhole:image_from_camera"],
        1
    );
    assert!(
        entity("/world/mechmind")["components"]["Transform3D:translation"]
            .as_u64()
            .unwrap()
            >= 1
    );
    assert!(rows("/disparity/stereo") >= 8, "stereo disparities");
    assert_eq!(rows("/disparity/registered"), 3);
    assert_eq!(rows("/world/zed_left/registered_depth"), 3);
    // Clouds of the registered frames... and of the stereo ones: the cloud node follows the stereo disparity.
    let points = entity("/world/cloud/rgb")["points"].as_array().unwrap().clone();
    // Thinned for viewing to the default 12 000 points (the whole cloud stays on DDS and in PLY).
    assert!(
        points.len() >= 8
            && points
                .iter()
                .all(|p| (9_000..=12_000).contains(&p.as_u64().unwrap())),
        "{points:?}"
    );
    assert!(rows("/world/cloud/labels/plant") >= 8 && rows("/world/cloud/labels/ground") >= 8);
    // Metrics and traits: the very values published.
    let bag = BagReader::open(&published).unwrap();
    let metrics: Vec<(u64, EvalMetrics)> = bag.decoded("/plantstereo/eval/metrics").unwrap();
    let traits: Vec<(u64, PlantTraits)> = bag.decoded("/plantstereo/traits").unwrap();
    let logged = |name: &str| -> Vec<f64> {
        entity(name)["scalars"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect()
    };
    assert!(!metrics.is_empty());
    // The chain's stereo disparity against the registered depth: sub-pixel where valid, dense.
    for (_, m) in &metrics {
        assert!(m.epe_valid_only < 1.5 && m.density > 50.0, "{m:?}");
    }
    // The same numbers (JSON text in between: equal to the last bit but for float parsing).
    let same = |name: &str, published: Vec<f64>| {
        let got = logged(name);
        assert_eq!(got.len(), published.len(), "{name}: {got:?} vs {published:?}");
        for (a, b) in got.iter().zip(&published) {
            assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{name}: {a} vs {b}");
        }
    };
    same(
        "/metrics/bad3_valid_only",
        metrics.iter().map(|(_, m)| m.bad_valid_only[1]).collect(),
    );
    same(
        "/metrics/epe_valid_only",
        metrics.iter().map(|(_, m)| m.epe_valid_only).collect(),
    );
    same(
        "/traits/plant_height_m",
        traits.iter().map(|(_, t)| t.plant_height).collect(),
    );
    assert!(logged("/nodes/rate_hz/zed_zed_node_left_color_rect_image")
        .iter()
        .any(|r| *r > 0.0));

    // The viewer's own tools accept the file, and the gRPC server got the same entities.
    let verify = rerun_cli(&dir)
        .args(["rrd", "verify"])
        .arg(&recording)
        .output()
        .unwrap();
    assert!(
        verify.status.success(),
        "rerun rrd verify: {}",
        String::from_utf8_lossy(&verify.stderr)
    );
    let served = inspect(&server_file);
    for name in [
        "/world/zed_left/image",
        "/disparity/stereo",
        "/world/cloud/rgb",
        "/metrics/bad3_valid_only",
        "/traits/plant_height_m",
    ] {
        assert_eq!(
            served[name]["rows"], summary[name]["rows"],
            "{name} over --connect"
        );
    }

    // Headless screenshot (Vulkan on lavapipe): the image view and the 3-D view are not blank.
    let shot = dir.join("shot.png");
    let render = rerun_cli(&dir)
        .args(["--headless", "--window-size", "1600x1000", "--screenshot-to"])
        .arg(&shot)
        .arg(&recording)
        .output()
        .unwrap();
    assert!(
        render.status.success() && shot.exists(),
        "screenshot: {}",
        String::from_utf8_lossy(&render.stderr)
    );
    let img = image::open(&shot).unwrap().to_luma8();
    let (w, h) = img.dimensions();
    let spread = |x0: u32, x1: u32| {
        let values: Vec<f64> = (h / 10..h * 9 / 10)
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .map(|(x, y)| img.get_pixel(x, y).0[0] as f64)
            .collect();
        spread_of(&values)
    };
    let (left_view, centre_view) = (spread(w / 20, w / 4), spread(w * 3 / 8, w * 5 / 8));
    eprintln!("screenshot {w}×{h}: image column spread {left_view:.1}, 3-D view spread {centre_view:.1}");
    assert!(
        left_view > 8.0 && centre_view > 8.0,
        "views look blank: {left_view} {centre_view}"
    );
    let artefact = plantstereo_e2e::workspace().join("target/artefacts");
    std::fs::create_dir_all(&artefact).unwrap();
    std::fs::copy(&shot, artefact.join("rerun-chain.png")).unwrap();
    std::fs::remove_dir_all(dir).unwrap();
}

/// `--save DIR --max-file-s`: the recording rotates into files named by their start time, each of which
/// the viewer's own `rerun rrd verify` accepts and which stands alone (its own layout, axes and
/// camera), and whose ZED frames add up to the frames published.
#[test]
fn rotating_recordings_each_stand_alone_and_add_up() {
    let _serial = heavy_dds_test();
    let frames = 12;
    let (dir, sim_bag) = scratch_with_bag(
        "rerun-rotate",
        &format!("frames: {{count: {frames}, mech_every: 6}}\n"),
    );
    let domain = 79;
    let save = dir.join("recordings");
    // 15 Hz played at a tenth: a frame every 0.67 s, several files.
    let mut args = vec!["--save".to_string(), save.display().to_string()];
    args.extend(["--max-file-s", "1", "--max-file-mb", "64"].map(String::from));
    let out = rerun_node_over_bag(domain, &sim_bag, &args, "0.1");
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{log}");
    assert!(log.contains(&format!("dropped=0 images={frames}")), "{log}");
    let mut files: Vec<_> = std::fs::read_dir(&save)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(files.len() >= 3, "{files:?}");
    let mut images = 0;
    for file in &files {
        let name = file.file_name().unwrap().to_string_lossy().to_string();
        assert!(
            name.starts_with("plantstereo_20") && name.ends_with("Z.rrd"),
            "{name}"
        );
        let verify = rerun_cli(&dir)
            .args(["rrd", "verify"])
            .arg(file)
            .output()
            .unwrap();
        assert!(
            verify.status.success(),
            "rerun rrd verify {name}: {}",
            String::from_utf8_lossy(&verify.stderr)
        );
        let summary = inspect(file);
        // Each file starts with the static data: the world's axes, and with images the ZED-left camera.
        assert!(
            summary["/world"]["components"]
                .as_object()
                .unwrap()
                .keys()
                .any(|c| c.starts_with("ViewCoordinates")),
            "{name}: {}",
            summary["/world"]
        );
        let rows = summary
            .get("/world/zed_left/image")
            .map(|e| e["rows"].as_u64().unwrap())
            .unwrap_or(0);
        if rows > 0 {
            assert_eq!(
                summary["/world/zed_left"]["components"]["Pinhole:image_from_camera"], 1,
                "{name}"
            );
        }
        images += rows;
    }
    assert_eq!(images, frames, "ZED frames over {} files", files.len());
    std::fs::remove_dir_all(dir).unwrap();
}

/// What compact recording costs, as the viewer shows it: the same simulator frames recorded by
/// `rerun_node` at its defaults (JPEG) and with `--exact` (raw RGB), each rendered by the viewer
/// headless (lavapipe): the ZED-left view of the two screenshots is within 35 dB PSNR. The pair is kept
/// in target/artefacts/rerun-{default,exact}.png.
#[test]
fn the_default_recording_looks_like_the_exact_one() {
    let _serial = heavy_dds_test();
    let (dir, sim_bag) = scratch_with_bag("rerun-exact", "frames: {count: 3, mech_every: 3}\n");
    let mut shots = Vec::new();
    for (k, mode) in ["default", "exact"].iter().enumerate() {
        let domain = 72 + k as u16;
        let file = dir.join(format!("{mode}.rrd"));
        let mut args = vec![
            "--save".to_string(),
            file.display().to_string(),
            "--save-footer".into(),
        ];
        if *mode == "exact" {
            args.push("--exact".into());
        }
        let out = rerun_node_over_bag(domain, &sim_bag, &args, "0.2");
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let shot = dir.join(format!("{mode}.png"));
        let render = rerun_cli(&dir)
            .args(["--headless", "--window-size", "1600x1000", "--screenshot-to"])
            .arg(&shot)
            .arg(&file)
            .output()
            .unwrap();
        assert!(
            render.status.success(),
            "screenshot: {}",
            String::from_utf8_lossy(&render.stderr)
        );
        let artefact = plantstereo_e2e::workspace().join("target/artefacts");
        std::fs::create_dir_all(&artefact).unwrap();
        std::fs::copy(&shot, artefact.join(format!("rerun-{mode}.png"))).unwrap();
        shots.push(image::open(&shot).unwrap().to_rgb8());
    }
    let (a, b) = (&shots[0], &shots[1]);
    assert_eq!(a.dimensions(), b.dimensions());
    let (w, h) = a.dimensions();
    // The ZED-left view: the top of the layout's left column, between the viewer's side panels.
    let (x0, x1, y0, y1) = (w * 13 / 100, w * 35 / 100, h * 6 / 100, h * 26 / 100);
    let (mut sum, mut n, mut spread) = (0.0f64, 0usize, Vec::new());
    for y in y0..y1 {
        for x in x0..x1 {
            let (p, q) = (a.get_pixel(x, y).0, b.get_pixel(x, y).0);
            for c in 0..3 {
                sum += (p[c] as f64 - q[c] as f64).powi(2);
                n += 1;
            }
            spread.push(p[1] as f64);
        }
    }
    let psnr = 10.0 * (255.0f64.powi(2) / (sum / n as f64)).log10();
    let std = spread_of(&spread);
    eprintln!("ZED-left view, default against --exact: PSNR {psnr:.1} dB (view spread {std:.1})");
    assert!(std > 8.0, "the ZED-left view looks blank (spread {std:.1})");
    assert!(psnr >= 35.0, "PSNR {psnr:.1} dB");
    std::fs::remove_dir_all(dir).unwrap();
}
