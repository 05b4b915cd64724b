//! One frame through the cloud pipeline, from ROS messages to ROS messages: disparity + left image +
//! camera_info → all / plant / ground PointCloud2s and PlantTraits. Used by the node and the CLI. A
//! disparity of a window of the frame comes with the camera_info of that window (`roi`); the left image
//! may be the whole frame.

use std::borrow::Cow;

use plantstereo_msgs::geometry_msgs::Vector3;
use plantstereo_msgs::image_view::ImageView;
use plantstereo_msgs::plantstereo::{PlantTraits, StereoSource};
use plantstereo_msgs::roi::Window;
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image, PointCloud2};
use plantstereo_msgs::stereo_msgs::DisparityImage;

use crate::encode::point_cloud2;
use crate::filter::{remove_outliers, thin_evenly, thin_grid, voxel_downsample};
use crate::{plant_traits, points_from_disparity, segment, Cloud, CloudParams, Label, SegmentParams};
use crate::{StereoGeometry, TraitParams};

/// Everything a frame gives.
#[derive(Debug, Clone)]
pub struct FrameOutput {
    pub cloud: Cloud,
    pub labels: Vec<Label>,
    pub all: PointCloud2,
    pub plant: PointCloud2,
    pub ground: PointCloud2,
    pub traits: PlantTraits,
}

/// Settings of the whole pipeline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    pub cloud: CloudParams,
    pub segment: SegmentParams,
    pub traits: TraitParams,
    /// One point per pixel (NaN where none) instead of only the points.
    pub organised: bool,
    /// Statistical outlier removal over a (2r + 1)² pixel window; 0 off.
    pub outlier_radius: usize,
    /// Points farther from their neighbours than the mean by this many standard deviations go.
    pub outlier_std_ratio: f64,
    /// The published clouds' voxel down-sampling cube side (m); 0 off.
    pub voxel_size: f64,
    /// Points a published cloud holds at most (thinned evenly; an organised one on every s-th pixel
    /// row and column); 0 no limit.
    pub max_points: usize,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            cloud: Default::default(),
            segment: Default::default(),
            traits: Default::default(),
            organised: false,
            outlier_radius: 0,
            outlier_std_ratio: 2.0,
            voxel_size: 0.0,
            max_points: 300_000,
        }
    }
}

/// The geometry of a disparity message: f and T from it, principal point and fy from the left
/// camera_info (fy = f when the camera_info's K has none), the principal point moved by the offsets of
/// the camera_info's `roi` (a window's pixels, as image_geometry reads a crop; [`plantstereo_msgs::roi`]).
pub fn geometry(disparity: &DisparityImage, info: &CameraInfo) -> StereoGeometry {
    let window = Window::of_info(info).unwrap_or(Window::full(info.width, info.height));
    let f = disparity.f as f64;
    let fy = if info.k[4] != 0.0 {
        info.k[4] * f / info.k[0].max(f64::MIN_POSITIVE)
    } else {
        f
    };
    StereoGeometry {
        fx: f,
        fy,
        cx: info.k[2] - window.x as f64,
        cy: info.k[5] - window.y as f64,
        baseline: disparity.t as f64,
    }
}

/// Which sources of a dense stereo disparity are kept (`/plantstereo/stereo/confidence`, mono8
/// [`StereoSource`] values).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sources(u8);

impl Sources {
    pub fn keeps(self, source: u8) -> bool {
        source < 8 && self.0 & (1 << source) != 0
    }
}

impl std::str::FromStr for Sources {
    type Err = String;

    /// A comma-separated list of matched, border, interpolated, plane.
    fn from_str(text: &str) -> Result<Self, String> {
        let mut mask = 0u8;
        for name in text.split(',').map(str::trim).filter(|n| !n.is_empty()) {
            let source = StereoSource::WITH_DISPARITY
                .into_iter()
                .find(|s| s.name() == name)
                .ok_or_else(|| {
                    format!(
                        "'{name}' is not a disparity source: expected matched, border, interpolated or plane"
                    )
                })?;
            mask |= 1 << source as u8;
        }
        if mask == 0 {
            return Err("no source named: expected a list of matched, border, interpolated, plane".into());
        }
        Ok(Sources(mask))
    }
}

/// The points a frame publishes, with their labels: the full-resolution cloud (what the traits and PLY
/// use) voxel down-sampled per label with `voxel_size`, then thinned to `max_points`; borrowed when
/// neither applies (no copy of a frame's points on the node's path).
pub fn published_points<'a>(
    cloud: &'a Cloud,
    labels: &'a [Label],
    settings: &Settings,
) -> (Cow<'a, Cloud>, Cow<'a, [Label]>) {
    let (mut shown, mut shown_labels) = (Cow::Borrowed(cloud), Cow::Borrowed(labels));
    if settings.voxel_size > 0.0 {
        let mut merged = Cloud {
            width: cloud.width,
            height: cloud.height,
            ..Default::default()
        };
        let mut merged_labels = Vec::new();
        for class in [Label::Plant, Label::Ground, Label::Other] {
            let of_class: Vec<usize> = (0..cloud.len()).filter(|&i| labels[i] == class).collect();
            let cubes = voxel_downsample(&cloud.select(&of_class), settings.voxel_size);
            merged_labels.extend(std::iter::repeat_n(class, cubes.len()));
            merged.xyz.extend(cubes.xyz);
            merged.rgb.extend(cubes.rgb);
            merged.pixel.extend(cubes.pixel);
        }
        (shown, shown_labels) = (Cow::Owned(merged), Cow::Owned(merged_labels));
    }
    let max = settings.max_points;
    let too_many = if settings.organised {
        shown.width * shown.height
    } else {
        shown.len()
    } > max;
    if max > 0 && too_many {
        let (thinned, kept) = if settings.organised {
            thin_grid(&shown, max)
        } else {
            let kept = thin_evenly(shown.len(), max);
            (shown.select(&kept), kept)
        };
        shown_labels = Cow::Owned(kept.iter().map(|&i| shown_labels[i]).collect());
        shown = Cow::Owned(thinned);
    }
    (shown, shown_labels)
}

/// Runs the pipeline on one frame.
pub fn process(
    disparity: &DisparityImage,
    image: &Image,
    info: &CameraInfo,
    settings: &Settings,
) -> anyhow::Result<FrameOutput> {
    process_with_sources(disparity, image, None, info, settings)
}

/// [`process`] keeping only the disparities whose source (`source`, the stereo node's mono8 image of
/// the same frame) is one of `keep`.
pub fn process_with_sources(
    disparity: &DisparityImage,
    image: &Image,
    sources: Option<(&Image, Sources)>,
    info: &CameraInfo,
    settings: &Settings,
) -> anyhow::Result<FrameOutput> {
    let values = disparity
        .values()
        .map_err(|e| anyhow::anyhow!("disparity image: {e}"))?;
    let (w, h) = (values.width() as usize, values.height() as usize);
    let mut data = values.into_raw();
    if let Some((source, keep)) = sources {
        anyhow::ensure!(
            source.encoding == "mono8" && (source.width as usize, source.height as usize) == (w, h),
            "source image is {} {}×{} but the disparity is {w}×{h}: expected mono8 of its size",
            source.encoding,
            source.width,
            source.height
        );
        let step = source.step as usize;
        anyhow::ensure!(
            step >= w && source.data.len() >= step * h,
            "source image: {} bytes for {h} rows of step {step}",
            source.data.len()
        );
        for y in 0..h {
            for (d, s) in data[y * w..(y + 1) * w]
                .iter_mut()
                .zip(&source.data[y * step..y * step + w])
            {
                if !keep.keeps(*s) {
                    *d = f32::NAN;
                }
            }
        }
    }
    let mut rgb = ImageView::new(image)
        .and_then(|v| v.to_rgb8())
        .map_err(|e| anyhow::anyhow!("left image: {e}"))?;
    if info.roi.width != 0 || info.roi.height != 0 {
        // A disparity of a window of the frame: the left image may be the whole frame.
        let window = Window::of_info(info).map_err(|e| anyhow::anyhow!("camera_info: roi: {e}"))?;
        anyhow::ensure!(
            (w as u32, h as u32) == (window.width, window.height),
            "the disparity is {w}×{h} but its camera_info describes a {}×{} image (roi {window} of {}×{})",
            window.width,
            window.height,
            info.width,
            info.height
        );
        if rgb.dimensions() == (info.width, info.height) {
            rgb = window.cut(&rgb);
        }
    }
    let mut cloud = points_from_disparity(&data, w, h, &rgb, &geometry(disparity, info), &settings.cloud)?;
    if settings.outlier_radius > 0 {
        cloud = remove_outliers(&cloud, settings.outlier_radius, settings.outlier_std_ratio);
    }
    let (plane, labels) = segment(&cloud, &settings.segment);
    let traits = plant_traits(&cloud, &labels, plane.as_ref(), &settings.traits);
    let header = disparity.header.clone();
    let (shown, shown_labels) = published_points(&cloud, &labels, settings);
    let of = |class: Label| {
        let labels = &shown_labels;
        point_cloud2(
            &shown,
            move |i| labels[i] == class,
            settings.organised,
            header.clone(),
        )
    };
    let (plant, ground) = (of(Label::Plant), of(Label::Ground));
    let all = point_cloud2(&shown, |_| true, settings.organised, header.clone());
    let count = |class: Label| labels.iter().filter(|l| **l == class).count() as u32;
    let traits = PlantTraits {
        header,
        plant_height: traits.plant_height,
        canopy_area: traits.canopy_area,
        footprint_area: traits.footprint_area,
        plant_points: traits.plant_points as u32,
        ground_points: count(Label::Ground),
        ground_normal: plane.map_or(Vector3::default(), |p| Vector3 {
            x: p.normal.x,
            y: p.normal.y,
            z: p.normal.z,
        }),
        ground_offset: plane.map_or(0.0, |p| p.offset),
        ground_found: plane.is_some(),
    };
    Ok(FrameOutput {
        cloud,
        labels,
        all,
        plant,
        ground,
        traits,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    use plantstereo_msgs::image_view::{from_f32, from_rgb8, FloatImage};
    use plantstereo_msgs::std_msgs::Header;

    fn inputs(value: f32) -> (DisparityImage, Image, CameraInfo) {
        let disparity = DisparityImage {
            image: from_f32(
                Header::default(),
                &FloatImage::from_pixel(8, 6, image::Luma([value])),
            ),
            f: 1000.0,
            t: 0.12,
            min_disparity: 100.0,
            ..Default::default()
        };
        let image = from_rgb8(
            Header::default(),
            &image::RgbImage::from_pixel(8, 6, image::Rgb([9, 200, 9])),
        );
        let info = CameraInfo {
            k: [1000.0, 0.0, 4.0, 0.0, 1000.0, 3.0, 0.0, 0.0, 1.0],
            ..Default::default()
        };
        (disparity, image, info)
    }

    #[test]
    fn all_invalid_disparity_gives_empty_clouds() {
        // 50 px is below min_disparity: invalid everywhere.
        let (d, i, info) = inputs(50.0);
        let out = process(&d, &i, &info, &Settings::default()).unwrap();
        assert!(out.cloud.is_empty());
        assert_eq!((out.all.width, out.all.height, out.all.data.len()), (0, 1, 0));
        assert!(!out.traits.ground_found);
        assert_eq!(out.traits.plant_points, 0);
    }

    #[test]
    fn valid_frame_and_bad_inputs() {
        let (d, i, info) = inputs(240.0);
        let out = process(
            &d,
            &i,
            &info,
            &Settings {
                organised: true,
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(out.cloud.len(), 48);
        assert_eq!((out.all.width, out.all.height), (8, 6));
        let mut zero_f = d.clone();
        zero_f.f = 0.0;
        let err = process(&zero_f, &i, &info, &Settings::default()).unwrap_err();
        assert!(
            err.to_string().contains("fx must be finite and non-zero"),
            "{err}"
        );
        let mut wrong = i.clone();
        wrong.encoding = "yuv422".into();
        let err = process(&d, &wrong, &info, &Settings::default()).unwrap_err();
        assert!(err.to_string().starts_with("left image:"), "{err}");
    }

    #[test]
    fn a_window_of_the_frame_gives_the_frames_points() {
        let (fw, fh) = (40u32, 30u32);
        // Disparities varying over the frame, colours by pixel.
        let values = FloatImage::from_fn(fw, fh, |x, y| {
            image::Luma([200.0 + x as f32 * 1.5 + y as f32 * 0.75])
        });
        let colours = image::RgbImage::from_fn(fw, fh, |x, y| image::Rgb([x as u8, y as u8, 7]));
        let disparity = |img: &FloatImage| DisparityImage {
            image: from_f32(Header::default(), img),
            f: 1000.0,
            t: 0.12,
            min_disparity: 100.0,
            ..Default::default()
        };
        let full_info = CameraInfo {
            width: fw,
            height: fh,
            k: [1000.0, 0.0, 19.5, 0.0, 1010.0, 14.25, 0.0, 0.0, 1.0],
            ..Default::default()
        };
        let window = Window {
            x: 5,
            y: 4,
            width: 20,
            height: 12,
        };
        let cut = image::imageops::crop_imm(&values, 5, 4, 20, 12).to_image();
        let info = window.crop_info(&full_info).unwrap();
        let image = from_rgb8(Header::default(), &colours);
        let settings = Settings::default();
        let full = process(&disparity(&values), &image, &full_info, &settings)
            .unwrap()
            .cloud;
        // The whole frame's image with the window's disparity and camera_info.
        let part = process(&disparity(&cut), &image, &info, &settings).unwrap().cloud;
        assert_eq!(part.len(), 240);
        for k in 0..part.len() {
            let (u, v) = (part.pixel[k] % 20 + 5, part.pixel[k] / 20 + 4);
            let i = full.pixel.iter().position(|&p| p == v * fw + u).unwrap();
            let d: f32 = (0..3).map(|c| (part.xyz[k][c] - full.xyz[i][c]).abs()).sum();
            assert!(
                d < 1e-6,
                "pixel ({u}, {v}): {:?} vs {:?}",
                part.xyz[k],
                full.xyz[i]
            );
            assert_eq!(part.rgb[k], [u as u8, v as u8, 7]);
        }
        // The window's own image works too; a camera_info of another window is named.
        let own = from_rgb8(
            Header::default(),
            &image::imageops::crop_imm(&colours, 5, 4, 20, 12).to_image(),
        );
        assert_eq!(
            process(&disparity(&cut), &own, &info, &settings)
                .unwrap()
                .cloud
                .xyz,
            part.xyz
        );
        let other = Window { width: 10, ..window }.crop_info(&full_info).unwrap();
        let err = process(&disparity(&cut), &image, &other, &settings)
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("the disparity is 20×12 but its camera_info describes a 10×12 image"),
            "{err}"
        );
    }

    #[test]
    fn published_clouds_are_bounded_and_the_traits_use_every_point() {
        let (w, h) = (40u32, 30u32);
        let values = FloatImage::from_fn(w, h, |x, _| image::Luma([200.0 + x as f32]));
        let d = DisparityImage {
            image: from_f32(Header::default(), &values),
            f: 1000.0,
            t: 0.12,
            min_disparity: 100.0,
            ..Default::default()
        };
        let i = from_rgb8(
            Header::default(),
            &image::RgbImage::from_pixel(w, h, image::Rgb([9, 200, 9])),
        );
        let info = CameraInfo {
            k: [1000.0, 0.0, 20.0, 0.0, 1000.0, 15.0, 0.0, 0.0, 1.0],
            ..Default::default()
        };
        let all = process(&d, &i, &info, &Settings::default()).unwrap();
        let capped = Settings {
            max_points: 100,
            ..Default::default()
        };
        let out = process(&d, &i, &info, &capped).unwrap();
        assert_eq!(
            (all.cloud.len(), out.cloud.len()),
            (1200, 1200),
            "the PLY's cloud keeps every point"
        );
        assert_eq!(out.traits, all.traits, "traits from every point");
        assert_eq!((all.all.width, out.all.width), (1200, 100));
        let published = |m: &PointCloud2| (m.width * m.height) as usize;
        assert!(published(&out.plant) + published(&out.ground) <= 100);
        // Organised: every s-th row and column, the grid within max_points.
        let organised = Settings {
            organised: true,
            ..capped
        };
        let out = process(&d, &i, &info, &organised).unwrap();
        assert_eq!(
            (out.all.width, out.all.height),
            (10, 8),
            "stride 4: 10×8 = 80 ≤ 100"
        );
        assert_eq!(out.traits, all.traits);
        // Voxels thin what is published, not the traits.
        let voxels = Settings {
            voxel_size: 0.01,
            max_points: 0,
            ..Default::default()
        };
        let out = process(&d, &i, &info, &voxels).unwrap();
        assert!(out.all.width < 600 && out.all.width > 10, "{}", out.all.width);
        assert_eq!(out.traits, all.traits);
    }

    #[test]
    fn sources_parse_and_mask_the_disparity() {
        let keep: Sources = "matched, plane".parse().unwrap();
        assert!(keep.keeps(1) && keep.keeps(4) && !keep.keeps(2) && !keep.keeps(3) && !keep.keeps(0));
        assert!("matched,sky"
            .parse::<Sources>()
            .unwrap_err()
            .contains("'sky' is not a disparity source"));
        assert!("".parse::<Sources>().is_err());
        // An 8 × 6 frame: the left half matched, the right half interpolated.
        let (d, i, info) = inputs(240.0);
        let source = Image {
            encoding: "mono8".into(),
            width: 8,
            height: 6,
            step: 8,
            data: (0..48).map(|k| if k % 8 < 4 { 1 } else { 3 }).collect(),
            ..Default::default()
        };
        let matched = "matched".parse().unwrap();
        let out =
            process_with_sources(&d, &i, Some((&source, matched)), &info, &Settings::default()).unwrap();
        assert_eq!(out.cloud.len(), 24);
        assert!(out.cloud.pixel.iter().all(|p| p % 8 < 4));
        let all = process_with_sources(
            &d,
            &i,
            Some((&source, "matched,interpolated".parse().unwrap())),
            &info,
            &Settings::default(),
        )
        .unwrap();
        assert_eq!(all.cloud.len(), 48);
        let wrong = Image { width: 4, ..source };
        let err =
            process_with_sources(&d, &i, Some((&wrong, matched)), &info, &Settings::default()).unwrap_err();
        assert!(
            err.to_string()
                .contains("source image is mono8 4×6 but the disparity is 8×6"),
            "{err}"
        );
    }
}
