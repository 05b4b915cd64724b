//! ROS messages → the plain data Rerun archetypes take: float images, metres from disparity, points and
//! colours from PointCloud2 (read through `cloud_view::CloudView`), with a point budget.

use plantstereo_msgs::builtin_interfaces::Time;
use plantstereo_msgs::cloud_view::{CloudError, CloudView};
use plantstereo_msgs::roi::Window;
use plantstereo_msgs::sensor_msgs::PointCloud2;
use plantstereo_msgs::stereo_msgs::DisparityImage;
use plantstereo_runtime::roi::BySize;

/// Why a message cannot be shown.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConvertError {
    #[error("{0}")]
    Image(String),
    #[error(transparent)]
    Cloud(#[from] CloudError),
}

/// Where an image cut to a window of its frame lies in the frame (image_proc's crop convention: the
/// camera_info of its size says, `runtime::roi::BySize`). Rerun shows every disparity over the whole
/// ZED-left camera, so a window's pixels are placed into a frame-sized image.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Placement {
    /// The frame's size.
    pub frame: (u32, u32),
    pub window: Window,
}

impl Placement {
    /// The placement of a `width`×`height` image stamped `stamp` from the camera_infos kept
    /// (`BySize::of_image`); `None` when it is a whole frame or no camera_info of its size came yet.
    pub fn of(windows: &BySize, stamp: Time, width: u32, height: u32) -> Option<Placement> {
        let info = windows.of_image(stamp, width, height)?;
        let window = Window::of_info(info).ok()?;
        let frame = (info.width, info.height);
        (window != Window::full(frame.0, frame.1)).then_some(Placement { frame, window })
    }

    /// A frame-sized image with `values` (the window's, row-major) in the window and `fill` elsewhere;
    /// `None` when `values` is not the window's size.
    pub fn place<T: Copy>(&self, values: &[T], fill: T) -> Option<Vec<T>> {
        let (w, h) = self.frame;
        self.window.place(values, w as usize, h as usize, fill)
    }
}

/// A disparity image as (width, height, raw disparity px, depth m); NaN where invalid.
pub fn disparity_and_depth(msg: &DisparityImage) -> Result<(u32, u32, Vec<f32>, Vec<f32>), ConvertError> {
    let img = msg
        .values()
        .map_err(|e| ConvertError::Image(format!("disparity image: {e}")))?;
    let fb = msg.f * msg.t.abs();
    // Zero or negative disparities have no depth.
    let raw: Vec<f32> = img
        .as_raw()
        .iter()
        .map(|&d| if d > 0.0 { d } else { f32::NAN })
        .collect();
    let depth = raw.iter().map(|d| fb / d).collect();
    Ok((img.width(), img.height(), raw, depth))
}

/// The points drawn of a cloud: positions, colours when it has an rgb field, and how many valid points
/// it had before thinning.
pub type CloudPoints = (Vec<[f32; 3]>, Option<Vec<[u8; 3]>>, usize);

/// Positions and colours of a PointCloud2 (x, y, z float32 and optional packed rgb), NaN points left
/// out, evenly thinned to at most `budget` points. Returns the points kept and how many the cloud had.
pub fn cloud_points(msg: &PointCloud2, budget: usize) -> Result<CloudPoints, ConvertError> {
    let cloud = CloudView::new(msg)?;
    let valid: Vec<usize> = (0..cloud.len())
        .filter(|&p| cloud.xyz(p).iter().all(|c| c.is_finite()))
        .collect();
    let stride = valid.len().div_ceil(budget.max(1)).max(1);
    let kept: Vec<usize> = valid.iter().copied().step_by(stride).collect();
    let positions = kept.iter().map(|&p| cloud.xyz(p)).collect();
    let colours = cloud
        .has_rgb()
        .then(|| kept.iter().filter_map(|&p| cloud.rgb(p)).collect());
    Ok((positions, colours, valid.len()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use plantstereo_msgs::image_view::{from_f32, FloatImage};
    use plantstereo_msgs::std_msgs::Header;

    /// A dense cloud of `xyz` points of one colour, encoded by the cloud node's library.
    fn cloud(xyz: &[[f32; 3]], rgb: [u8; 3]) -> PointCloud2 {
        let c = plantstereo_cloud::Cloud {
            width: xyz.len(),
            height: 1,
            xyz: xyz.to_vec(),
            rgb: vec![rgb; xyz.len()],
            pixel: (0..xyz.len() as u32).collect(),
        };
        plantstereo_cloud::encode::point_cloud2(&c, |_| true, false, Header::default())
    }

    #[test]
    fn clouds_decode_thin_and_reject_bad_layouts() {
        let pts: Vec<[f32; 3]> = (0..10)
            .map(|i| [i as f32, 0.0, 1.0])
            .chain([[f32::NAN, 0.0, 0.0]])
            .collect();
        let (pos, col, total) = cloud_points(&cloud(&pts, [255, 128, 1]), 100).unwrap();
        assert_eq!((pos.len(), total), (10, 10));
        assert_eq!(col.unwrap()[3], [255, 128, 1]);
        let (pos, _, total) = cloud_points(&cloud(&pts, [255, 128, 1]), 4).unwrap();
        assert_eq!((pos.len(), total), (4, 10));
        assert_eq!(pos[1], [3.0, 0.0, 1.0]);
        let mut no_z = cloud(&pts, [0; 3]);
        no_z.fields.retain(|f| f.name != "z");
        assert!(cloud_points(&no_z, 10)
            .unwrap_err()
            .to_string()
            .contains("no float32 field 'z' (fields: x, y, rgb)"));
        let mut short = cloud(&pts, [0; 3]);
        short.data.truncate(20);
        assert!(matches!(
            cloud_points(&short, 10),
            Err(ConvertError::Cloud(CloudError::Length { .. }))
        ));
    }

    #[test]
    fn disparity_becomes_metres() {
        let img = FloatImage::from_raw(2, 1, vec![240.0, -1.0]).unwrap();
        let msg = DisparityImage {
            image: from_f32(Header::default(), &img),
            f: 1000.0,
            t: 0.12,
            ..Default::default()
        };
        let (w, h, raw, depth) = disparity_and_depth(&msg).unwrap();
        assert_eq!((w, h), (2, 1));
        assert_eq!(raw[0], 240.0);
        assert!(raw[1].is_nan() && depth[1].is_nan());
        assert!((depth[0] - 0.5).abs() < 1e-6);
    }

    #[test]
    fn a_window_is_placed_in_its_frame_by_its_camera_info() {
        use plantstereo_msgs::sensor_msgs::CameraInfo;
        let frame = CameraInfo {
            width: 6,
            height: 4,
            ..Default::default()
        };
        let window = Window {
            x: 3,
            y: 1,
            width: 2,
            height: 2,
        };
        let mut windows = BySize::default();
        assert_eq!(
            Placement::of(&windows, Time::default(), 2, 2),
            None,
            "no camera_info yet"
        );
        windows.keep(frame.clone());
        assert_eq!(
            Placement::of(&windows, Time::default(), 6, 4),
            None,
            "a whole frame stays as it is"
        );
        windows.keep(window.crop_info(&frame).unwrap());
        let placed = Placement::of(&windows, Time::default(), 2, 2).unwrap();
        assert_eq!(
            placed,
            Placement {
                frame: (6, 4),
                window
            }
        );
        let out = placed.place(&[1, 2, 3, 4], 0).unwrap();
        assert_eq!(
            out,
            vec![0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 2, 0, 0, 0, 0, 3, 4, 0, 0, 0, 0, 0, 0, 0]
        );
        assert_eq!(placed.place(&[1, 2, 3], 0), None, "not the window's size");
    }
}
