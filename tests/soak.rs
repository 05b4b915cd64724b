//! Memory that stays flat: the demo chain for 300 frame sets at 3 Hz (100 s), every node's resident memory
//! sampled every 2 s by `scripts/soak.py`, and no node may hold more at the end than in the middle.
//!
//! Measure: the median RSS over 80–100 s minus the median over 40–60 s (medians, because freed frames
//! make RSS swing by a few hundred MB in the cloud node), at most 80 MB per node. Before the topic-cache
//! fix `register` showed +343 MB on this measure (8 MB/s); flat nodes show −40..+30 MB. It holds on a
//! 2-core VM of any speed: the chain skips frames it cannot keep up with (newest wins), so a slower
//! machine holds fewer, not more.

use std::collections::BTreeMap;

use plantstereo_e2e::{heavy_dds_test, loopback, python, scratch_dir, workspace};

/// MB a node may hold at the end above what it held in the middle of the run.
const MAX_GROWTH_MB: f64 = 80.0;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn no_node_grows_over_300_frames() {
    let _serial = heavy_dds_test();
    let dir = scratch_dir("soak");
    let out = loopback(python(), 94)
        .arg(workspace().join("scripts/soak.py"))
        .args(["1.667", "--rate", "3", "--warmup", "40", "--every", "2", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    eprintln!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "the soak run failed");
    let csv = std::fs::read_to_string(dir.join("rss.csv")).unwrap();
    let mut samples: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
    for line in csv.lines().skip(1) {
        let [node, t, mb] = line.split(',').collect::<Vec<_>>()[..] else {
            panic!("bad CSV line {line}")
        };
        samples
            .entry(node.to_owned())
            .or_default()
            .push((t.parse().unwrap(), mb.parse().unwrap()));
    }
    for node in ["register", "stereo", "cloud", "eval", "rerun_node"] {
        let s = &samples[node];
        let window = |a: f64, b: f64| {
            median(
                s.iter()
                    .filter(|(t, _)| (a..=b).contains(t))
                    .map(|(_, v)| *v)
                    .collect(),
            )
        };
        let (middle, end) = (window(40.0, 60.0), window(80.0, 100.0));
        eprintln!("{node}: median {middle:.0} MB at 40–60 s, {end:.0} MB at 80–100 s");
        assert!(
            end - middle <= MAX_GROWTH_MB,
            "{node} holds {:.0} MB more at the end than in the middle (bound {MAX_GROWTH_MB} MB): {s:?}",
            end - middle
        );
    }
    // The recording was streamed to disk, not held: it exists and holds the run.
    assert!(std::fs::metadata(dir.join("demo.rrd")).unwrap().len() > 10_000_000);
    std::fs::remove_dir_all(dir).unwrap();
}
