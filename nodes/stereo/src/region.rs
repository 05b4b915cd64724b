//! A window of the frame matched as the whole frame matches it, at the window's cost.
//!
//! Contract: [`match_region`] returns, for every pixel of `region`, the disparity the matcher finds
//! there with every candidate of the search window in view: the pair is cut wider on the left by the
//! search's reach (min + D px, clipped at the frame's edge), so a region pixel's match lies in the cut
//! right image however far left it is; SGM then matches from the region's first column on only (its
//! OpenCV borders start at min + D, which is where the region begins), so the cost is the region's
//! pixels times D, not the widened cut's. Where the frame's edge clips the reach, the matcher's own
//! borders apply, as on the whole frame. The results are cut back to the region, with the region's
//! camera_info (image_proc's crop convention) and the rig.

use image::RgbImage;
use plantstereo_msgs::camera_model::StereoCamera;
use plantstereo_msgs::roi::Window as Region;
use plantstereo_msgs::sensor_msgs::CameraInfo;

use crate::matcher::Matcher;
use crate::messages::{crop_pair, PairError};
use crate::{DisparityMap, Window};

/// What [`match_region`] found over the region.
#[derive(Debug, Clone)]
pub struct RegionMatch {
    /// The region's disparities (its size).
    pub map: DisparityMap,
    /// With `dense`: per pixel, what the fill did (`dense::densify`'s source), the region's size.
    pub source: Option<Vec<u8>>,
    pub rig: StereoCamera,
    /// The left camera_info of the region (the frame's K/P, the region in `roi`).
    pub info: CameraInfo,
}

/// The cut of the frame matched for `region` with `window`: the region widened on the left by the
/// search's reach, clipped at the frame; and how many columns of it precede the region.
pub fn widened(region: Region, window: Window) -> (Region, u32) {
    let x = region.x.saturating_sub(reach(window));
    let wide = Region {
        x,
        width: region.width + (region.x - x),
        ..region
    };
    (wide, region.x - x)
}

/// How far left of a pixel its match can lie: min + D (0 for windows of negative disparities).
fn reach(window: Window) -> u32 {
    (window.min_disparity as i64 + window.num_disparities as i64).clamp(0, u32::MAX as i64) as u32
}

/// Matches `region` of a validated pair (the whole frames and their camera_infos) over the disparity
/// `window`, and with `dense` fills it (see the module's contract). Run it on the matcher's pool.
pub fn match_region(
    matcher: &Matcher,
    (left, right): (&RgbImage, &RgbImage),
    (left_info, right_info): (&CameraInfo, &CameraInfo),
    region: Region,
    window: Window,
    dense: bool,
) -> anyhow::Result<RegionMatch> {
    // The region itself first, so that an error names it.
    let info = region.crop_info(left_info).map_err(PairError::Region)?;
    let right_region = region.crop_info(right_info).map_err(PairError::Region)?;
    let rig = StereoCamera::from_camera_infos(&info, &right_region).map_err(PairError::Camera)?;
    let (wide, skip) = widened(region, window);
    let (l, r, _, _) = crop_pair((left, right), (left_info, right_info), wide)?;
    let matcher = if skip == reach(window) {
        matcher.with_opencv_borders()
    } else {
        matcher.clone()
    };
    let mut map = matcher.run(&l, &r, window)?;
    let mut source = None;
    if dense {
        let filled = crate::dense::densify_for(&map, &l, &r, &Default::default(), window);
        map = filled.map;
        source = Some(filled.source);
    }
    if skip > 0 {
        // The region's columns of the widened cut.
        let columns = Region {
            x: skip,
            y: 0,
            ..region
        };
        map.data = columns.crop(&map.data, map.width, 1);
        source = source.map(|s| columns.crop(&s, map.width, 1));
        map.width = region.width as usize;
    }
    Ok(RegionMatch {
        map,
        source,
        rig,
        info,
    })
}
