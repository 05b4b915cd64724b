//! GwcNet backend against its fixture (tools/gwcnet/make_fixture.py): runtimes vs onnxruntime's golden
//! output, load-time checks of the sidecar, the disparity offset, and accuracy beside SGM on sim pairs.

use std::path::{Path, PathBuf};

use image::RgbImage;
use plantstereo_stereo::gwcnet::{shift_right, GwcNet, GwcNetError, Runtime};
use plantstereo_stereo::sgm::{compute, SgmParams};
use plantstereo_stereo::window::{value_range, window_for};
use plantstereo_stereo::{DisparityMap, Window};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/gwcnet")
        .join(name)
}

fn tiny() -> PathBuf {
    fixture("tiny-gwcnet-gc.onnx")
}

fn rgb(name: &str) -> RgbImage {
    image::open(fixture(name)).unwrap().to_rgb8()
}

fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

/// Network output of the golden pair on `runtime`, and the golden output.
fn against_golden(runtime: Runtime) -> (Vec<f32>, Vec<f32>) {
    let mut net = GwcNet::load(&tiny(), runtime, 2).unwrap();
    let out = net
        .network_disparity(&rgb("golden_left.png"), &rgb("golden_right.png"))
        .unwrap();
    let (w, h, golden) = plantstereo_msgs::float_tiff::read(&fixture("golden.tiff")).unwrap();
    assert_eq!((out.width, out.height), (w, h));
    assert_eq!(
        (w, h),
        (260, 150),
        "the golden pair is no multiple of 16: padding is exercised"
    );
    (out.data, golden)
}

#[test]
fn tract_matches_onnxruntime_golden_output() {
    let (out, golden) = against_golden(Runtime::Tract);
    let diff = max_abs_diff(&out, &golden);
    let spread =
        golden.iter().fold(f32::MIN, |m, v| m.max(*v)) - golden.iter().fold(f32::MAX, |m, v| m.min(*v));
    eprintln!(
        "tract vs onnxruntime: max |Δ| {diff:.2e} px over {} px (range {spread:.1} px)",
        out.len()
    );
    assert!(spread > 5.0, "golden output must vary: range {spread}");
    assert!(diff <= 1e-3, "max |Δ| {diff}");
}

#[cfg(feature = "ort")]
mod ort {
    use super::*;
    use plantstereo_stereo::gwcnet::Device;

    /// ONNX Runtime from the onnxruntime wheel in the workspace's .venv, unless ORT_DYLIB_PATH is set.
    fn library() {
        static FOUND: std::sync::Once = std::sync::Once::new();
        FOUND.call_once(|| {
            if std::env::var_os("ORT_DYLIB_PATH").is_some() {
                return;
            }
            let venv = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../.venv/lib");
            let found = std::fs::read_dir(&venv)
                .into_iter()
                .flatten()
                .flatten()
                .filter_map(|python| {
                    std::fs::read_dir(python.path().join("site-packages/onnxruntime/capi")).ok()
                })
                .flatten()
                .flatten()
                .map(|e| e.path())
                .find(|p| {
                    p.file_name()
                        .is_some_and(|n| n.to_string_lossy().starts_with("libonnxruntime.so"))
                })
                .expect("onnxruntime wheel in .venv (scripts/setup-python)");
            std::env::set_var("ORT_DYLIB_PATH", found);
        });
    }

    #[test]
    fn ort_cpu_matches_onnxruntime_golden_output() {
        library();
        let (out, golden) = against_golden(Runtime::Ort(Device::Cpu));
        let diff = max_abs_diff(&out, &golden);
        eprintln!("ort (cpu) vs onnxruntime: max |Δ| {diff:.2e} px");
        assert!(diff <= 1e-5, "max |Δ| {diff}");
    }

    #[test]
    fn gpu_providers_without_a_gpu_are_errors_not_a_cpu_fallback() {
        library();
        for device in [Device::Cuda, Device::TensorRt] {
            let err = GwcNet::load(&tiny(), Runtime::Ort(device), 1).unwrap_err();
            let text = err.to_string();
            eprintln!("{device:?}: {text}");
            assert!(matches!(err, GwcNetError::Runtime { .. }), "{text}");
            assert!(text.contains(&format!("{device:?}")), "{text}");
        }
    }
}

#[test]
fn tract_without_the_ort_feature_or_with_a_gpu_device_is_refused() {
    assert!(Runtime::parse("tract", "cuda").unwrap_err().contains("CPU only"));
    assert!(Runtime::parse("onnx", "cpu")
        .unwrap_err()
        .contains("expected tract or ort"));
    assert!(Runtime::parse("ort", "npu")
        .unwrap_err()
        .contains("expected cpu, cuda or tensorrt"));
    #[cfg(not(feature = "ort"))]
    assert!(GwcNet::load(&tiny(), Runtime::parse("ort", "cpu").unwrap(), 1)
        .unwrap_err()
        .to_string()
        .contains("--features ort"));
}

/// A copy of `model` (and its sidecar, edited by `edit`) in a fresh directory.
fn with_sidecar(model: &str, edit: impl Fn(&mut serde_json::Value)) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "plantstereo-gwcnet-{}-{}",
        std::process::id(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_nanos()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let onnx = dir.join("model.onnx");
    std::fs::copy(fixture(model), &onnx).unwrap();
    let source = fixture(model).with_extension("json");
    let mut sidecar: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(source).unwrap()).unwrap();
    edit(&mut sidecar);
    std::fs::write(dir.join("model.json"), sidecar.to_string()).unwrap();
    onnx
}

fn load_error(model: &Path) -> String {
    GwcNet::load(model, Runtime::Tract, 1).unwrap_err().to_string()
}

#[test]
fn sidecar_mismatches_are_errors_at_load() {
    let cases: Vec<(PathBuf, &str)> = vec![
        (
            with_sidecar("one_input.onnx", |_| ()),
            "the model has 1 inputs (left), the sidecar expects 2 (left, right)",
        ),
        (
            with_sidecar("tiny-gwcnet-gc.onnx", |s| {
                s["inputs"] = serde_json::json!(["left", "right", "extra"])
            }),
            "inputs lists 3 names, expected 2",
        ),
        (
            with_sidecar("tiny-gwcnet-gc.onnx", |s| {
                s["inputs"] = serde_json::json!(["right", "left"])
            }),
            "the model's inputs are left, right, the sidecar says right, left",
        ),
        (
            with_sidecar("tiny-gwcnet-gc.onnx", |s| s["maxdisp"] = 128.into()),
            "exported with plantstereo.maxdisp = 64, the sidecar says 128",
        ),
        (
            with_sidecar("tiny-gwcnet-gc.onnx", |s| s["maxdisp"] = 66.into()),
            "maxdisp 66 must be a positive multiple of 4",
        ),
        (
            with_sidecar("tiny-gwcnet-gc.onnx", |s| s["pad_multiple"] = 8.into()),
            "pad_multiple 8 must be a multiple of 16",
        ),
        (
            with_sidecar("fixed_150x260.onnx", |_| ()),
            "input left has a fixed size 260×150, not a multiple of pad_multiple 16",
        ),
        (
            with_sidecar("tiny-gwcnet-gc.onnx", |s| {
                s["mean"] = serde_json::json!([0.5, 0.5])
            }),
            "mean has 2 values, expected 3 (one per channel)",
        ),
    ];
    for (model, expected) in cases {
        let err = load_error(&model);
        eprintln!("{err}");
        assert!(err.contains(expected), "expected '{expected}' in: {err}");
        assert!(
            err.contains(&model.parent().unwrap().display().to_string()),
            "names the file: {err}"
        );
    }
    let missing = std::env::temp_dir().join("plantstereo-no-such-model.onnx");
    assert!(
        load_error(&missing).contains("cannot read it"),
        "{}",
        load_error(&missing)
    );
}

#[test]
fn pairs_the_network_cannot_take_are_errors() {
    let mut net = GwcNet::load(&tiny(), Runtime::Tract, 1).unwrap();
    let err = net
        .compute(&RgbImage::new(40, 32), &RgbImage::new(40, 32), 0)
        .unwrap_err();
    assert!(
        err.to_string()
            .contains("pads to width 48, which must exceed maxdisp 64"),
        "{err}"
    );
    let err = net
        .compute(&RgbImage::new(100, 32), &RgbImage::new(100, 31), 0)
        .unwrap_err();
    assert!(err.to_string().contains("100×32 but right is 100×31"), "{err}");
}

/// A full-resolution simulator frame of `plant` (the paper's crop of HD2K): left, right, ground-truth
/// disparity (0 = none).
fn sim_frame(plant: plantstereo_sim::PlantKind, seed: u64) -> (RgbImage, RgbImage, Vec<f32>, u32) {
    use plantstereo_sim::{render, Scene, SceneConfig};
    let mut config = SceneConfig {
        seed,
        ..SceneConfig::from_yaml("zed: {publish: paper_crop}", "crop.yaml").unwrap()
    };
    config.scene.plant = plant;
    let frames = render(&Scene::build(&config), 0);
    (
        frames.left,
        frames.right,
        frames.truth.disparity,
        frames.truth.width as u32,
    )
}

/// The crop x ∈ [x0, x0 + w), y ∈ [y0, y0 + h) of both views and the truth.
fn crop(
    frame: &(RgbImage, RgbImage, Vec<f32>, u32),
    x0: u32,
    y0: u32,
    w: u32,
    h: u32,
) -> (RgbImage, RgbImage, Vec<f32>) {
    let (l, r, truth, width) = frame;
    let cut = |img: &RgbImage| image::imageops::crop_imm(img, x0, y0, w, h).to_image();
    let t = (y0..y0 + h)
        .flat_map(|y| (x0..x0 + w).map(move |x| (y * width + x) as usize))
        .map(|k| truth[k])
        .collect();
    (cut(l), cut(r), t)
}

/// Valid-only EPE (px) over pixels with truth inside `window` and a result, and the share of such
/// pixels with a result.
fn epe(map: &DisparityMap, truth: &[f32], window: Window, skip_left: usize) -> (f64, f64) {
    let hi = (window.min_disparity + window.num_disparities as i32) as f32;
    let (mut sum, mut n, mut total) = (0.0f64, 0usize, 0usize);
    for (k, (&d, &g)) in map.data.iter().zip(truth).enumerate() {
        if g <= window.min_disparity as f32 || g >= hi || k % map.width < skip_left {
            continue;
        }
        total += 1;
        if d.is_finite() {
            sum += (d - g).abs() as f64;
            n += 1;
        }
    }
    (sum / n.max(1) as f64, n as f64 / total.max(1) as f64)
}

#[test]
fn with_a_disparity_offset_a_maxdisp_64_network_matches_200_to_260_px_plants() {
    use plantstereo_sim::PlantKind;
    let mut net = GwcNet::load(&tiny(), Runtime::Tract, 2).unwrap();
    let mut rows = Vec::new();
    for (i, plant) in PlantKind::ALL.into_iter().enumerate() {
        let frame = sim_frame(plant, 1000 + i as u64);
        // A 480-px-wide band through the plant, left border included in the search.
        let (left, right, truth) = crop(&frame, 290, 220, 480, 160);
        let range = value_range(&truth).expect("plant in view");
        assert!(range.0 > 150.0, "close-range plant: {range:?}");
        let window = Window {
            num_disparities: 64,
            ..window_for(range, 4.0, 16)
        };
        let offset = window.min_disparity as u32;
        let with_offset = net.compute(&left, &right, offset).unwrap();
        // The unshifted equivalent: the right view shifted beforehand, no offset, offset added after.
        let equivalent = net.compute(&left, &shift_right(&right, offset), 0).unwrap();
        let mut compared = 0;
        for (x, (a, b)) in with_offset
            .data
            .iter()
            .zip(&equivalent.data)
            .enumerate()
            .map(|(k, v)| (k % 480, v))
        {
            if (x as u32) < offset {
                assert!(a.is_nan(), "left border x < offset has no match");
                continue;
            }
            if a.is_finite() && b.is_finite() {
                assert!((a - (b + offset as f32)).abs() < 1e-3, "{a} vs {b} + {offset}");
                compared += 1;
            }
        }
        assert!(compared > 20_000, "{compared} pixels compared");
        let sgm = compute(&left, &right, window, &SgmParams::default()).unwrap();
        // Scored where every disparity of the window has its match inside the crop.
        let matchable = offset as usize + 64;
        let (net_epe, net_density) = epe(&with_offset, &truth, window, matchable);
        let (sgm_epe, sgm_density) = epe(&sgm, &truth, window, matchable);
        eprintln!(
            "{:8} window {}..{}: GwcNet (tiny, offset) EPE {net_epe:.2} px density {:.1} % | SGM EPE {sgm_epe:.2} px density {:.1} %",
            plant.name(),
            window.min_disparity,
            window.min_disparity + 63,
            net_density * 100.0,
            sgm_density * 100.0
        );
        rows.push((net_epe, net_density));
    }
    let mean_epe = rows.iter().map(|r| r.0).sum::<f64>() / rows.len() as f64;
    assert!(mean_epe < 1.5, "tiny GwcNet EPE {mean_epe}");
    assert!(
        rows.iter().all(|r| r.1 > 0.9),
        "GwcNet answers almost everywhere: {rows:?}"
    );
}
