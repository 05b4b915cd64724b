//! Memory that stays flat: the demo chain for 300 frame sets at 3 Hz (100 s), every node's resident memory
//! sampled every 2 s by `scripts/soak.py`, and the least-squares slope over the second half bounded.
//!
//! The bound, 12 MB/min (0.2 MB/s) per node, is 40× below the growth `register` showed before (8 MB/s)
//! and far above the noise of a flat node (allocator pages for 2–9 MB images come and go: a few MB either
//! way over 50 s). It holds on a 2-core VM of any speed: the chain drops frames it cannot keep up with
//! (newest wins), so a slower machine holds less, not more.

use plantstereo_e2e::{heavy_dds_test, loopback, python, scratch_dir, workspace};

/// MB per minute a node may grow over the second half of the run.
const MAX_SLOPE_MB_PER_MIN: f64 = 12.0;

#[test]
fn no_node_grows_over_300_frames() {
    let _serial = heavy_dds_test();
    let dir = scratch_dir("soak");
    let out = loopback(python(), 94)
        .arg(workspace().join("scripts/soak.py"))
        .args(["1.667", "--rate", "3", "--warmup", "50", "--every", "2", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    eprintln!("{stdout}{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "the soak run failed");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let nodes = summary["nodes"].as_object().unwrap();
    for node in ["register", "stereo", "cloud", "eval", "rerun_node"] {
        let slope = nodes[node]["slope_mb_per_min"].as_f64().unwrap();
        assert!(
            slope < MAX_SLOPE_MB_PER_MIN,
            "{node} grows {slope:.1} MB/min over the second half (bound {MAX_SLOPE_MB_PER_MIN}): {}",
            nodes[node]
        );
    }
    // The recording was streamed to disk, not held: it exists and holds the run.
    assert!(std::fs::metadata(dir.join("demo.rrd")).unwrap().len() > 10_000_000);
    std::fs::remove_dir_all(dir).unwrap();
}
