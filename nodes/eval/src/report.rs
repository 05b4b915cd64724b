//! The paper's tables from evaluation rows: per subset × split (bad-δ, EPE, RMSE) and the method
//! comparison, as markdown, CSV and JSON.

use serde::Serialize;

use crate::metrics::Metrics;

/// One line of results: a method on a group of images (a subset × split, or everything: "all").
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    pub method: String,
    pub subset: String,
    pub split: String,
    /// Which ground truth: disp_high_acc or disp.
    pub truth: String,
    pub images: usize,
    /// Pooled over all pixels of the group.
    pub pixel_weighted: Metrics,
    /// Mean of the per-image values.
    pub image_mean: Metrics,
}

fn numbers(m: &Metrics, counted: bool) -> Vec<f64> {
    let b = if counted { &m.counted } else { &m.valid_only };
    let mut v = b.bad.clone();
    v.extend([b.epe, b.rmse]);
    v
}

fn threshold_names(m: &Metrics) -> Vec<String> {
    m.thresholds
        .iter()
        .map(|t| {
            if t.fract() == 0.0 {
                format!("bad-{t:.0}")
            } else {
                format!("bad-{t}")
            }
        })
        .collect()
}

/// Markdown: the per subset × split table (pixel-weighted, invalid estimates counted and valid-only),
/// then the method comparison over all images.
pub fn markdown(rows: &[Row]) -> String {
    let Some(first) = rows.first() else {
        return "no results\n".into();
    };
    let names = threshold_names(&first.pixel_weighted);
    let mut out = String::new();
    let header = |title: &str, out: &mut String| {
        out.push_str(&format!(
            "### {title}\n\n| method | truth | subset | split | images | "
        ));
        for conv in ["", "valid-only "] {
            for n in &names {
                out.push_str(&format!("{conv}{n} % | "));
            }
            out.push_str(&format!("{conv}EPE | {conv}RMSE | "));
        }
        out.push_str("density % |\n|");
        out.push_str(&"---|".repeat(5 + 2 * (names.len() + 2) + 1));
        out.push('\n');
    };
    let line = |r: &Row, out: &mut String| {
        let m = &r.pixel_weighted;
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} |",
            r.method, r.truth, r.subset, r.split, r.images
        ));
        for v in numbers(m, true).into_iter().chain(numbers(m, false)) {
            out.push_str(&format!(" {v:.2} |"));
        }
        out.push_str(&format!(" {:.1} |\n", m.density));
    };
    header(
        "Per subset and split (pixel-weighted; invalid estimates counted as 0, then valid-only)",
        &mut out,
    );
    for r in rows.iter().filter(|r| r.subset != "all") {
        line(r, &mut out);
    }
    out.push('\n');
    header("Methods over all images", &mut out);
    for r in rows.iter().filter(|r| r.subset == "all") {
        line(r, &mut out);
    }
    out
}

/// CSV: one line per row and weighting, every number.
pub fn csv(rows: &[Row]) -> String {
    let Some(first) = rows.first() else {
        return String::new();
    };
    let names = threshold_names(&first.pixel_weighted);
    let mut out = String::from("method,truth,subset,split,images,weighting,gt_pixels,density");
    for conv in ["counted", "valid_only"] {
        for n in &names {
            out.push_str(&format!(",{conv}_{}", n.replace('-', "")));
        }
        out.push_str(&format!(",{conv}_epe,{conv}_rmse"));
    }
    out.push('\n');
    for r in rows {
        for (weighting, m) in [("pixel", &r.pixel_weighted), ("image", &r.image_mean)] {
            out.push_str(&format!(
                "{},{},{},{},{},{weighting},{},{}",
                r.method, r.truth, r.subset, r.split, r.images, m.gt_pixels, m.density
            ));
            for v in numbers(m, true).into_iter().chain(numbers(m, false)) {
                out.push_str(&format!(",{v}"));
            }
            out.push('\n');
        }
    }
    out
}

/// JSON: the rows as an array (NaN, for empty groups, becomes null).
pub fn json(rows: &[Row]) -> String {
    serde_json::to_string_pretty(rows).expect("rows serialise")
}
