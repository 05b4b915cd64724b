//! A received `sensor_msgs/PointCloud2` checked once into a view of its float32 `x`, `y`, `z` fields
//! (and the packed float32 `rgb` PCL writes, when present), fields found by name as
//! `sensor_msgs::PointCloud2ConstIterator` finds them. Point (u, v) lies at `v · row_step + u ·
//! point_step` (sensor_msgs/msg/PointCloud2.msg). Every size is checked without overflow before a byte
//! is read, so a reader of untrusted clouds never panics and never reads past the data.

use crate::sensor_msgs::{PointCloud2, PointField};

/// Why a PointCloud2 cannot be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CloudError {
    #[error("PointCloud2 has no float32 field '{0}' (fields: {1})")]
    MissingField(&'static str, String),
    #[error("PointCloud2 is big-endian: only little-endian clouds are read")]
    BigEndian,
    #[error("PointCloud2 field '{name}' at offset {offset} does not fit in point_step {step}")]
    FieldOutside {
        name: &'static str,
        offset: u32,
        step: u32,
    },
    #[error("PointCloud2 row_step {row_step} is shorter than width {width} × point_step {step}")]
    RowStep { row_step: u32, width: u32, step: u32 },
    #[error(
        "PointCloud2 data holds {len} bytes, expected {expected} ({height} rows of row_step {row_step})"
    )]
    Length {
        len: usize,
        expected: u128,
        height: u32,
        row_step: u32,
    },
}

/// A PointCloud2 whose x, y, z (and rgb) can be read for every point.
#[derive(Debug, Clone, Copy)]
pub struct CloudView<'a> {
    data: &'a [u8],
    width: usize,
    len: usize,
    point_step: usize,
    row_step: usize,
    xyz: [usize; 3],
    rgb: Option<usize>,
}

impl<'a> CloudView<'a> {
    /// Checks `msg`: little-endian, float32 x, y and z inside point_step, rows that hold their points
    /// and data that holds its rows.
    pub fn new(msg: &'a PointCloud2) -> Result<Self, CloudError> {
        if msg.is_bigendian {
            return Err(CloudError::BigEndian);
        }
        let field = |name: &'static str| {
            msg.fields
                .iter()
                .find(|f| f.name == name && f.datatype == PointField::FLOAT32)
        };
        let inside = |name: &'static str, f: &PointField| {
            if u64::from(f.offset) + 4 <= u64::from(msg.point_step) {
                Ok(f.offset as usize)
            } else {
                Err(CloudError::FieldOutside {
                    name,
                    offset: f.offset,
                    step: msg.point_step,
                })
            }
        };
        let mut xyz = [0; 3];
        for (slot, name) in xyz.iter_mut().zip(["x", "y", "z"]) {
            let f = field(name).ok_or_else(|| {
                let names: Vec<&str> = msg.fields.iter().map(|f| f.name.as_str()).collect();
                CloudError::MissingField(name, names.join(", "))
            })?;
            *slot = inside(name, f)?;
        }
        let rgb = field("rgb").map(|f| inside("rgb", f)).transpose()?;
        let row_bytes = u64::from(msg.width) * u64::from(msg.point_step);
        if msg.height > 1 && u64::from(msg.row_step) < row_bytes {
            return Err(CloudError::RowStep {
                row_step: msg.row_step,
                width: msg.width,
                step: msg.point_step,
            });
        }
        // The last row needs only its points; the ones before it their whole row_step.
        let expected = match msg.height {
            0 => 0,
            h => u128::from(h - 1) * u128::from(msg.row_step) + u128::from(row_bytes),
        };
        let len = msg.data.len();
        if msg.width > 0 && (len as u128) < expected {
            return Err(CloudError::Length {
                len,
                expected,
                height: msg.height,
                row_step: msg.row_step,
            });
        }
        // Below the data's length, so every product below fits in usize.
        let width = msg.width as usize;
        Ok(CloudView {
            data: &msg.data,
            width,
            len: width * msg.height as usize,
            point_step: msg.point_step as usize,
            row_step: msg.row_step as usize,
            xyz,
            rgb,
        })
    }

    /// Points in the cloud (width × height).
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn has_rgb(&self) -> bool {
        self.rgb.is_some()
    }

    fn f32_at(&self, p: usize, offset: usize) -> f32 {
        assert!(p < self.len, "point {p} of a cloud of {}", self.len);
        let at = (p / self.width) * self.row_step + (p % self.width) * self.point_step + offset;
        let bytes: [u8; 4] = self.data[at..at + 4].try_into().expect("4 bytes");
        f32::from_le_bytes(bytes)
    }

    /// Point `p`'s position (row-major index below [`CloudView::len`]).
    pub fn xyz(&self, p: usize) -> [f32; 3] {
        self.xyz.map(|o| self.f32_at(p, o))
    }

    /// Point `p`'s colour, when the cloud has a packed rgb field.
    pub fn rgb(&self, p: usize) -> Option<[u8; 3]> {
        self.rgb.map(|o| {
            let v = self.f32_at(p, o).to_bits();
            [(v >> 16) as u8, (v >> 8) as u8, v as u8]
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(name: &str, offset: u32) -> PointField {
        PointField {
            name: name.into(),
            offset,
            datatype: PointField::FLOAT32,
            count: 1,
        }
    }

    /// A `width` × `height` cloud of 16-byte points (x y z rgb), rows padded by `pad` bytes.
    fn cloud(width: u32, height: u32, pad: u32) -> PointCloud2 {
        let row_step = width * 16 + pad;
        let mut data = Vec::new();
        for v in 0..height {
            for u in 0..width {
                for value in [u as f32, v as f32, 1.0, f32::from_bits(0x00ff_8001)] {
                    data.extend_from_slice(&value.to_le_bytes());
                }
            }
            data.extend(std::iter::repeat_n(0xee, pad as usize));
        }
        PointCloud2 {
            height,
            width,
            fields: vec![field("x", 0), field("y", 4), field("z", 8), field("rgb", 12)],
            point_step: 16,
            row_step,
            data,
            ..Default::default()
        }
    }

    #[test]
    fn points_are_read_row_by_row_across_padded_rows() {
        let msg = cloud(3, 2, 8);
        let view = CloudView::new(&msg).unwrap();
        assert_eq!(view.len(), 6);
        assert_eq!(view.xyz(4), [1.0, 1.0, 1.0]);
        assert_eq!(view.xyz(5), [2.0, 1.0, 1.0]);
        assert_eq!(view.rgb(3), Some([255, 128, 1]));
    }

    #[test]
    fn bad_layouts_are_errors_naming_what_is_wrong() {
        let mut no_z = cloud(2, 1, 0);
        no_z.fields.retain(|f| f.name != "z");
        let e = CloudView::new(&no_z).unwrap_err();
        assert_eq!(
            e.to_string(),
            "PointCloud2 has no float32 field 'z' (fields: x, y, rgb)"
        );
        let mut short = cloud(2, 2, 0);
        short.data.truncate(47);
        assert!(matches!(
            CloudView::new(&short),
            Err(CloudError::Length { expected: 64, .. })
        ));
        let mut outside = cloud(2, 1, 0);
        outside.fields[3].offset = 13;
        assert!(matches!(
            CloudView::new(&outside),
            Err(CloudError::FieldOutside { name: "rgb", .. })
        ));
        let mut rows = cloud(2, 2, 0);
        rows.row_step = 31;
        assert!(matches!(CloudView::new(&rows), Err(CloudError::RowStep { .. })));
        let mut big = cloud(1, 1, 0);
        big.is_bigendian = true;
        assert_eq!(CloudView::new(&big).unwrap_err(), CloudError::BigEndian);
    }

    #[test]
    fn claimed_sizes_beyond_the_data_do_not_overflow() {
        // width × height and rows × row_step overflow u32 (and width × height × point_step u64).
        let mut huge = cloud(1, 1, 0);
        (huge.width, huge.height, huge.point_step, huge.row_step) = (u32::MAX, u32::MAX, u32::MAX, u32::MAX);
        huge.fields.iter_mut().for_each(|f| f.offset = 0);
        assert!(matches!(CloudView::new(&huge), Err(CloudError::RowStep { .. })));
        huge.height = 1;
        assert!(matches!(CloudView::new(&huge), Err(CloudError::Length { .. })));
        (huge.width, huge.height, huge.point_step) = (1, u32::MAX, 16);
        assert!(matches!(CloudView::new(&huge), Err(CloudError::Length { .. })));
        huge.fields[0].offset = u32::MAX;
        assert!(matches!(
            CloudView::new(&huge),
            Err(CloudError::FieldOutside { name: "x", .. })
        ));
        let mut empty = cloud(0, 5, 0);
        empty.row_step = 0;
        assert!(CloudView::new(&empty).unwrap().is_empty());
    }
}
