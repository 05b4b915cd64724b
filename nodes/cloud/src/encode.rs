//! Encodings of a labelled cloud: `sensor_msgs/PointCloud2` (x, y, z float32 + rgb packed into a
//! float32, the ROS/PCL convention; organised or dense) and binary little-endian PLY with labels.

use std::io::Write;

use plantstereo_msgs::sensor_msgs::{PointCloud2, PointField};
use plantstereo_msgs::std_msgs::Header;

use crate::{Cloud, Label};

/// Bytes per point in our PointCloud2: x, y, z, rgb, four float32.
pub const POINT_STEP: u32 = 16;

/// The rgb field's float32: its bits are 0x00RRGGBB.
pub fn pack_rgb([r, g, b]: [u8; 3]) -> f32 {
    f32::from_bits(((r as u32) << 16) | ((g as u32) << 8) | b as u32)
}

/// The points for which `keep(i)` holds, as a PointCloud2. Organised: one point per pixel of the
/// disparity image (`height`×`width`), NaN where no point is kept; dense: the kept points in a row.
pub fn point_cloud2(
    cloud: &Cloud,
    keep: impl Fn(usize) -> bool,
    organised: bool,
    header: Header,
) -> PointCloud2 {
    let fields = ["x", "y", "z", "rgb"]
        .iter()
        .enumerate()
        .map(|(i, name)| PointField {
            name: name.to_string(),
            offset: 4 * i as u32,
            datatype: PointField::FLOAT32,
            count: 1,
        })
        .collect();
    let point = |i: usize| {
        let [x, y, z] = cloud.xyz[i];
        [x, y, z, pack_rgb(cloud.rgb[i])]
    };
    let mut data = Vec::new();
    let (width, height) = if organised {
        let nan = [f32::NAN, f32::NAN, f32::NAN, 0.0];
        let mut grid = vec![nan; cloud.width * cloud.height];
        for i in (0..cloud.len()).filter(|&i| keep(i)) {
            grid[cloud.pixel[i] as usize] = point(i);
        }
        data.reserve(grid.len() * POINT_STEP as usize);
        for p in grid {
            p.iter().for_each(|v| data.extend_from_slice(&v.to_le_bytes()));
        }
        (cloud.width as u32, cloud.height as u32)
    } else {
        for i in (0..cloud.len()).filter(|&i| keep(i)) {
            point(i)
                .iter()
                .for_each(|v| data.extend_from_slice(&v.to_le_bytes()));
        }
        ((data.len() / POINT_STEP as usize) as u32, 1)
    };
    PointCloud2 {
        header,
        height,
        width,
        fields,
        is_bigendian: false,
        point_step: POINT_STEP,
        row_step: POINT_STEP * width,
        data,
        is_dense: !organised,
    }
}

/// Writes the points as binary little-endian PLY: float x, y, z (m, left optical frame), uchar red,
/// green, blue and label (0 other, 1 ground, 2 plant).
pub fn write_ply(out: &mut impl Write, cloud: &Cloud, labels: &[Label]) -> std::io::Result<()> {
    write!(
        out,
        "ply\nformat binary_little_endian 1.0\n\
         comment plantstereo cloud: ZED-left optical frame (x right, y down, z forward), metres\n\
         comment label: 0 other, 1 ground, 2 plant\n\
         element vertex {}\n\
         property float x\nproperty float y\nproperty float z\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar label\n\
         end_header\n",
        cloud.len()
    )?;
    let mut buf = Vec::with_capacity(cloud.len() * 16);
    for ((p, c), l) in cloud.xyz.iter().zip(&cloud.rgb).zip(labels) {
        p.iter().for_each(|v| buf.extend_from_slice(&v.to_le_bytes()));
        buf.extend_from_slice(c);
        buf.push(*l as u8);
    }
    out.write_all(&buf)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud() -> Cloud {
        Cloud {
            width: 3,
            height: 2,
            xyz: vec![[0.1, 0.2, 0.5], [-0.1, 0.0, 0.6]],
            rgb: vec![[255, 128, 1], [0, 200, 0]],
            pixel: vec![1, 5],
        }
    }

    #[test]
    fn organised_and_dense_layouts() {
        let c = cloud();
        let org = point_cloud2(&c, |_| true, true, Header::default());
        assert_eq!(
            (org.width, org.height, org.row_step, org.is_dense),
            (3, 2, 48, false)
        );
        assert_eq!(org.data.len(), 6 * 16);
        let f = |m: &PointCloud2, k: usize| f32::from_le_bytes(m.data[k * 4..k * 4 + 4].try_into().unwrap());
        assert!(f(&org, 0).is_nan());
        assert_eq!((f(&org, 4), f(&org, 6)), (0.1, 0.5));
        assert_eq!(f(&org, 7).to_bits(), 0x00FF_8001);
        let dense = point_cloud2(&c, |i| i == 1, false, Header::default());
        assert_eq!(
            (dense.width, dense.height, dense.row_step, dense.is_dense),
            (1, 1, 16, true)
        );
        assert_eq!(f(&dense, 2), 0.6);
        assert_eq!(dense.fields[3].name, "rgb");
        assert_eq!(dense.fields[3].offset, 12);
    }

    #[test]
    fn ply_header_and_body() {
        let mut out = Vec::new();
        write_ply(&mut out, &cloud(), &[Label::Plant, Label::Ground]).unwrap();
        let text = String::from_utf8_lossy(&out);
        let end = text.find("end_header\n").unwrap() + "end_header\n".len();
        assert!(text.contains("element vertex 2\n"));
        assert_eq!(out.len() - end, 2 * 16);
        assert_eq!(&out[end + 12..end + 16], &[255, 128, 1, 2]);
    }
}
