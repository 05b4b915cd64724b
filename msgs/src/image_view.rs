//! Validated access to `sensor_msgs/Image` data, and conversion to and from `image` crate buffers,
//! for the encodings the nodes handle: rgb8, bgr8, rgba8, bgra8, mono8, 16UC1/mono16, 32FC1.

use image::{GrayImage, ImageBuffer, Luma, RgbImage};

use crate::sensor_msgs::Image;
use crate::std_msgs::Header;

/// A 32-bit float single-channel image (depth or disparity).
pub type FloatImage = ImageBuffer<Luma<f32>, Vec<f32>>;
/// A 16-bit unsigned single-channel image (depth in mm).
pub type U16Image = ImageBuffer<Luma<u16>, Vec<u16>>;

/// A pixel encoding of `sensor_msgs/Image` (REP 118 / sensor_msgs image_encodings names).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    Rgb8,
    Bgr8,
    Rgba8,
    Bgra8,
    Mono8,
    /// `16UC1` or `mono16`.
    U16,
    /// `32FC1`.
    F32,
}

/// The encodings this crate accepts, as listed in errors.
pub const SUPPORTED_ENCODINGS: &str = "rgb8, bgr8, rgba8, bgra8, mono8, 16UC1, mono16, 32FC1";

impl Encoding {
    pub fn parse(name: &str) -> Result<Self, ImageError> {
        Ok(match name {
            "rgb8" | "8UC3" => Encoding::Rgb8,
            "bgr8" => Encoding::Bgr8,
            "rgba8" | "8UC4" => Encoding::Rgba8,
            "bgra8" => Encoding::Bgra8,
            "mono8" | "8UC1" => Encoding::Mono8,
            "16UC1" | "mono16" => Encoding::U16,
            "32FC1" => Encoding::F32,
            other => {
                return Err(ImageError::UnknownEncoding {
                    encoding: other.to_owned(),
                });
            }
        })
    }

    /// The canonical name written into messages.
    pub fn as_str(self) -> &'static str {
        match self {
            Encoding::Rgb8 => "rgb8",
            Encoding::Bgr8 => "bgr8",
            Encoding::Rgba8 => "rgba8",
            Encoding::Bgra8 => "bgra8",
            Encoding::Mono8 => "mono8",
            Encoding::U16 => "16UC1",
            Encoding::F32 => "32FC1",
        }
    }

    pub fn bytes_per_pixel(self) -> usize {
        match self {
            Encoding::Mono8 => 1,
            Encoding::U16 => 2,
            Encoding::Rgb8 | Encoding::Bgr8 => 3,
            Encoding::Rgba8 | Encoding::Bgra8 | Encoding::F32 => 4,
        }
    }

    /// Whether byte order matters (multi-byte channels).
    fn is_multibyte(self) -> bool {
        matches!(self, Encoding::U16 | Encoding::F32)
    }

    fn is_color(self) -> bool {
        matches!(
            self,
            Encoding::Rgb8 | Encoding::Bgr8 | Encoding::Rgba8 | Encoding::Bgra8
        )
    }
}

/// Why an Image message cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImageError {
    #[error("unknown image encoding '{encoding}': expected one of {SUPPORTED_ENCODINGS}")]
    UnknownEncoding { encoding: String },
    #[error("image is {width}×{height}: expected at least one pixel")]
    Empty { width: u32, height: u32 },
    #[error("image step {step} is smaller than width {width} × {bytes_per_pixel} bytes per pixel ({encoding}) = {min}")]
    StepTooSmall {
        step: u32,
        width: u32,
        bytes_per_pixel: usize,
        encoding: &'static str,
        min: usize,
    },
    #[error("image data is {len} bytes but height {height} × step {step} = {expected}")]
    DataLength {
        len: usize,
        height: u32,
        step: u32,
        expected: usize,
    },
    #[error("big-endian {encoding} images are not supported: expected is_bigendian = 0")]
    BigEndian { encoding: &'static str },
    #[error("image encoding {found} cannot be used here: expected {expected}")]
    WrongEncoding {
        found: &'static str,
        expected: &'static str,
    },
}

/// An Image message whose encoding, step and data length were checked.
#[derive(Debug, Clone, Copy)]
pub struct ImageView<'a> {
    pub encoding: Encoding,
    pub width: usize,
    pub height: usize,
    pub step: usize,
    data: &'a [u8],
}

impl<'a> ImageView<'a> {
    /// Validates `img`: known encoding, at least one pixel, `step ≥ width·bpp`, `data.len() ==
    /// height·step`, little-endian.
    pub fn new(img: &'a Image) -> Result<Self, ImageError> {
        let encoding = Encoding::parse(&img.encoding)?;
        // No pixels is no image; and a zero width with a huge height has no data to check against
        // (every row is 0 bytes), but billions of rows to walk.
        if img.width == 0 || img.height == 0 {
            return Err(ImageError::Empty {
                width: img.width,
                height: img.height,
            });
        }
        let bpp = encoding.bytes_per_pixel();
        let min = img.width as usize * bpp;
        if (img.step as usize) < min {
            return Err(ImageError::StepTooSmall {
                step: img.step,
                width: img.width,
                bytes_per_pixel: bpp,
                encoding: encoding.as_str(),
                min,
            });
        }
        let expected = img.height as usize * img.step as usize;
        if img.data.len() != expected {
            return Err(ImageError::DataLength {
                len: img.data.len(),
                height: img.height,
                step: img.step,
                expected,
            });
        }
        if img.is_bigendian != 0 && encoding.is_multibyte() {
            return Err(ImageError::BigEndian {
                encoding: encoding.as_str(),
            });
        }
        Ok(ImageView {
            encoding,
            width: img.width as usize,
            height: img.height as usize,
            step: img.step as usize,
            data: &img.data,
        })
    }

    /// The `width·bpp` pixel bytes of row `y` (without row padding).
    pub fn row(&self, y: usize) -> &'a [u8] {
        let start = y * self.step;
        &self.data[start..start + self.width * self.encoding.bytes_per_pixel()]
    }

    fn rows(&self) -> impl Iterator<Item = &'a [u8]> + '_ {
        (0..self.height).map(move |y| self.row(y))
    }

    fn wrong(&self, expected: &'static str) -> ImageError {
        ImageError::WrongEncoding {
            found: self.encoding.as_str(),
            expected,
        }
    }

    /// RGB pixels of a colour or mono8 image.
    pub fn to_rgb8(&self) -> Result<RgbImage, ImageError> {
        let mut out = Vec::with_capacity(self.width * self.height * 3);
        let (r, g, b, n) = match self.encoding {
            Encoding::Rgb8 => (0, 1, 2, 3),
            Encoding::Bgr8 => (2, 1, 0, 3),
            Encoding::Rgba8 => (0, 1, 2, 4),
            Encoding::Bgra8 => (2, 1, 0, 4),
            Encoding::Mono8 => (0, 0, 0, 1),
            _ => return Err(self.wrong("rgb8, bgr8, rgba8, bgra8 or mono8")),
        };
        for row in self.rows() {
            for px in row.chunks_exact(n) {
                out.extend_from_slice(&[px[r], px[g], px[b]]);
            }
        }
        Ok(RgbImage::from_raw(self.width as u32, self.height as u32, out).expect("size checked"))
    }

    /// Grey levels of a colour or mono8 image; colour uses OpenCV's fixed-point BT.601 weights
    /// (`cvtColor(…, COLOR_BGR2GRAY)`), so matchers see the same input as OpenCV's.
    pub fn to_luma8(&self) -> Result<GrayImage, ImageError> {
        if self.encoding == Encoding::Mono8 {
            let mut out = Vec::with_capacity(self.width * self.height);
            self.rows().for_each(|row| out.extend_from_slice(row));
            return Ok(GrayImage::from_raw(self.width as u32, self.height as u32, out).expect("size checked"));
        }
        if !self.encoding.is_color() {
            return Err(self.wrong("rgb8, bgr8, rgba8, bgra8 or mono8"));
        }
        let (r, b, n) = match self.encoding {
            Encoding::Rgb8 => (0, 2, 3),
            Encoding::Bgr8 => (2, 0, 3),
            Encoding::Rgba8 => (0, 2, 4),
            _ => (2, 0, 4),
        };
        let mut out = Vec::with_capacity(self.width * self.height);
        for row in self.rows() {
            for px in row.chunks_exact(n) {
                out.push(luma_bt601(px[r], px[1], px[b]));
            }
        }
        Ok(GrayImage::from_raw(self.width as u32, self.height as u32, out).expect("size checked"))
    }

    /// The values of a 32FC1 image.
    pub fn to_f32(&self) -> Result<FloatImage, ImageError> {
        if self.encoding != Encoding::F32 {
            return Err(self.wrong("32FC1"));
        }
        let mut out = Vec::with_capacity(self.width * self.height);
        for row in self.rows() {
            out.extend(
                row.chunks_exact(4)
                    .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            );
        }
        Ok(FloatImage::from_raw(self.width as u32, self.height as u32, out).expect("size checked"))
    }

    /// The values of a 16UC1 / mono16 image.
    pub fn to_u16(&self) -> Result<U16Image, ImageError> {
        if self.encoding != Encoding::U16 {
            return Err(self.wrong("16UC1 or mono16"));
        }
        let mut out = Vec::with_capacity(self.width * self.height);
        for row in self.rows() {
            out.extend(row.chunks_exact(2).map(|b| u16::from_le_bytes([b[0], b[1]])));
        }
        Ok(U16Image::from_raw(self.width as u32, self.height as u32, out).expect("size checked"))
    }
}

/// OpenCV's `RGB2GRAY` in fixed point: (4899·R + 9617·G + 1868·B + 2¹³) >> 14.
pub fn luma_bt601(r: u8, g: u8, b: u8) -> u8 {
    ((r as u32 * 4899 + g as u32 * 9617 + b as u32 * 1868 + (1 << 13)) >> 14) as u8
}

fn packed(header: Header, width: u32, height: u32, encoding: Encoding, data: Vec<u8>) -> Image {
    Image {
        header,
        height,
        width,
        encoding: encoding.as_str().to_owned(),
        is_bigendian: 0,
        step: width * encoding.bytes_per_pixel() as u32,
        data,
    }
}

/// An rgb8 Image message from an RGB buffer.
pub fn from_rgb8(header: Header, img: &RgbImage) -> Image {
    packed(
        header,
        img.width(),
        img.height(),
        Encoding::Rgb8,
        img.as_raw().clone(),
    )
}

/// A bgra8 Image message (alpha 255) from an RGB buffer: what the ZED wrapper publishes by default.
pub fn bgra8_from_rgb(header: Header, img: &RgbImage) -> Image {
    let data = img
        .as_raw()
        .chunks_exact(3)
        .flat_map(|p| [p[2], p[1], p[0], 255])
        .collect();
    packed(header, img.width(), img.height(), Encoding::Bgra8, data)
}

/// A bgr8 Image message from an RGB buffer: what the Mech-Eye interface publishes for a 2D capture.
pub fn bgr8_from_rgb(header: Header, img: &RgbImage) -> Image {
    let data = img
        .as_raw()
        .chunks_exact(3)
        .flat_map(|p| [p[2], p[1], p[0]])
        .collect();
    packed(header, img.width(), img.height(), Encoding::Bgr8, data)
}

/// A mono8 Image message from a grey buffer.
pub fn from_luma8(header: Header, img: &GrayImage) -> Image {
    mono8(header, img.width(), img.height(), img.as_raw().clone())
}

/// A mono8 Image message of `width`·`height` bytes, row-major.
pub fn mono8(header: Header, width: u32, height: u32, data: Vec<u8>) -> Image {
    debug_assert_eq!(data.len(), (width * height) as usize, "one byte per pixel");
    packed(header, width, height, Encoding::Mono8, data)
}

/// A 32FC1 Image message (little-endian) from a float buffer.
pub fn from_f32(header: Header, img: &FloatImage) -> Image {
    let data = img.as_raw().iter().flat_map(|v| v.to_le_bytes()).collect();
    packed(header, img.width(), img.height(), Encoding::F32, data)
}

/// A 16UC1 Image message (little-endian) from a u16 buffer.
pub fn from_u16(header: Header, img: &U16Image) -> Image {
    let data = img.as_raw().iter().flat_map(|v| v.to_le_bytes()).collect();
    packed(header, img.width(), img.height(), Encoding::U16, data)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(encoding: &str, width: u32, height: u32, step: u32, len: usize) -> Image {
        Image {
            header: Header::default(),
            height,
            width,
            encoding: encoding.into(),
            is_bigendian: 0,
            step,
            data: (0..len).map(|i| i as u8).collect(),
        }
    }

    #[test]
    fn unknown_encoding_is_named() {
        let err = ImageView::new(&image("yuv422_yuy2", 2, 2, 4, 8)).unwrap_err();
        assert_eq!(
            err,
            ImageError::UnknownEncoding {
                encoding: "yuv422_yuy2".into()
            }
        );
        assert!(err.to_string().contains("'yuv422_yuy2'") && err.to_string().contains("32FC1"));
    }

    #[test]
    fn step_smaller_than_row_is_rejected() {
        let err = ImageView::new(&image("rgb8", 4, 2, 11, 22)).unwrap_err();
        assert!(
            matches!(
                err,
                ImageError::StepTooSmall {
                    step: 11,
                    min: 12,
                    ..
                }
            ),
            "{err}"
        );
        let err = ImageView::new(&image("32FC1", 4, 2, 15, 30)).unwrap_err();
        assert!(
            matches!(
                err,
                ImageError::StepTooSmall {
                    step: 15,
                    min: 16,
                    ..
                }
            ),
            "{err}"
        );
    }

    #[test]
    fn images_without_pixels_are_rejected() {
        // Found by fuzzing (fuzz/ cdr_image): 0 × 4·10⁹ with no data passed, and walking its rows took
        // seconds a message.
        for (w, h) in [(0, 4_000_000_000), (5, 0), (0, 0)] {
            let err = ImageView::new(&image("mono8", w, h, 0, 0)).unwrap_err();
            assert_eq!(err, ImageError::Empty { width: w, height: h });
        }
        assert_eq!(
            ImageError::Empty { width: 0, height: 7 }.to_string(),
            "image is 0×7: expected at least one pixel"
        );
    }

    #[test]
    fn data_length_must_be_height_times_step() {
        let err = ImageView::new(&image("mono8", 4, 3, 4, 11)).unwrap_err();
        assert_eq!(
            err,
            ImageError::DataLength {
                len: 11,
                height: 3,
                step: 4,
                expected: 12
            }
        );
        assert!(ImageView::new(&image("mono8", 4, 3, 4, 13)).is_err());
    }

    #[test]
    fn big_endian_multibyte_is_rejected_but_bytes_are_fine() {
        let mut img = image("16UC1", 2, 2, 4, 8);
        img.is_bigendian = 1;
        assert_eq!(
            ImageView::new(&img).unwrap_err(),
            ImageError::BigEndian { encoding: "16UC1" }
        );
        let mut img = image("32FC1", 2, 2, 8, 16);
        img.is_bigendian = 1;
        assert_eq!(
            ImageView::new(&img).unwrap_err(),
            ImageError::BigEndian { encoding: "32FC1" }
        );
        let mut img = image("rgb8", 2, 2, 6, 12);
        img.is_bigendian = 1;
        assert!(ImageView::new(&img).is_ok());
    }

    #[test]
    fn wrong_encoding_for_conversion() {
        let img = image("rgb8", 2, 2, 6, 12);
        let view = ImageView::new(&img).unwrap();
        assert_eq!(
            view.to_f32().unwrap_err(),
            ImageError::WrongEncoding {
                found: "rgb8",
                expected: "32FC1"
            }
        );
        assert!(view.to_u16().is_err());
        let depth = image("32FC1", 2, 2, 8, 16);
        assert!(ImageView::new(&depth).unwrap().to_rgb8().is_err());
    }

    #[test]
    fn padded_rows_are_skipped() {
        // 2×2 bgr8 with 2 bytes of padding per row.
        let img = Image {
            encoding: "bgr8".into(),
            width: 2,
            height: 2,
            step: 8,
            data: vec![1, 2, 3, 4, 5, 6, 99, 99, 7, 8, 9, 10, 11, 12, 99, 99],
            ..Default::default()
        };
        let rgb = ImageView::new(&img).unwrap().to_rgb8().unwrap();
        assert_eq!(rgb.as_raw(), &[3, 2, 1, 6, 5, 4, 9, 8, 7, 12, 11, 10]);
        let bgra = Image {
            encoding: "bgra8".into(),
            width: 1,
            height: 1,
            step: 4,
            data: vec![10, 20, 30, 255],
            ..Default::default()
        };
        assert_eq!(
            ImageView::new(&bgra).unwrap().to_rgb8().unwrap().as_raw(),
            &[30, 20, 10]
        );
    }

    #[test]
    fn luma_matches_opencv_weights() {
        assert_eq!(luma_bt601(255, 255, 255), 255);
        assert_eq!(luma_bt601(0, 0, 0), 0);
        // cv2.cvtColor(np.uint8([[[30, 20, 10]]]), cv2.COLOR_RGB2GRAY) == 22
        assert_eq!(luma_bt601(30, 20, 10), 22);
        let img = from_rgb8(
            Header::default(),
            &RgbImage::from_raw(1, 1, vec![30, 20, 10]).unwrap(),
        );
        assert_eq!(ImageView::new(&img).unwrap().to_luma8().unwrap().as_raw(), &[22]);
    }

    #[test]
    fn bgr8_messages_keep_the_colours() {
        let rgb = RgbImage::from_raw(2, 1, vec![10, 20, 30, 200, 100, 0]).unwrap();
        let msg = bgr8_from_rgb(Header::default(), &rgb);
        assert_eq!(
            (msg.encoding.as_str(), msg.step, &msg.data[..3]),
            ("bgr8", 6, &[30, 20, 10][..])
        );
        assert_eq!(ImageView::new(&msg).unwrap().to_rgb8().unwrap(), rgb);
    }

    #[test]
    fn float_and_u16_round_trip() {
        let depth = FloatImage::from_raw(3, 1, vec![650.5, f32::NAN, 0.0]).unwrap();
        let msg = from_f32(Header::default(), &depth);
        assert_eq!((msg.step, msg.encoding.as_str()), (12, "32FC1"));
        let back = ImageView::new(&msg).unwrap().to_f32().unwrap();
        assert_eq!(back.as_raw()[0], 650.5);
        assert!(back.as_raw()[1].is_nan());
        let mm = U16Image::from_raw(2, 1, vec![650, 65535]).unwrap();
        let msg = from_u16(Header::default(), &mm);
        assert_eq!(ImageView::new(&msg).unwrap().to_u16().unwrap(), mm);
        let mono16 = Image {
            encoding: "mono16".into(),
            ..msg
        };
        assert_eq!(ImageView::new(&mono16).unwrap().to_u16().unwrap(), mm);
    }
}
