//! Grayscale images as the pipeline sees them.
//!
//! Every camera frame, whatever its file format, becomes a [`GrayImage`]: a
//! row-major buffer of `u16` samples with its bit depth. An 8-bit image keeps
//! its values 0..=255 (it is *not* rescaled), a 16-bit image keeps its full
//! range, so `saturation()` is the type's maximum (255 or 65535) and "is this
//! pixel saturated" is an exact comparison, as the IGCF saturation rule
//! (seed 000) needs.
//!
//! Colour files are converted to luma with the Rec. 709 weights the `image`
//! crate uses (0.2126 R + 0.7152 G + 0.0722 B); float images are refused
//! because a float sample has no saturation value.
//!
//! [`ImageView`] is a cheap borrowed region of interest (no copy): the target
//! and stripe code works inside such windows so that a 2048x1536 frame is
//! never traversed more than once.
//!
//! Pixel convention (FORMATS.md): x = column, y = row, the centre of the
//! top-left pixel is (0, 0); pixel (row i, col j) covers
//! [j-0.5, j+0.5] x [i-0.5, i+0.5].

use std::io::Cursor;
use std::path::Path;

use image::{DynamicImage, ImageDecoder, ImageReader};
use thiserror::Error;

/// The file extensions of the formats [`GrayImage::decode`] reads.
pub const IMAGE_EXTENSIONS: [&str; 8] = ["png", "tif", "tiff", "bmp", "pgm", "pnm", "jpg", "jpeg"];

/// Largest image accepted, in pixels (a decompression-bomb guard): 100 Mpx,
/// well above any metrology camera (the virtual stereo cameras are 3.1 Mpx).
pub const MAX_PIXELS: u64 = 100_000_000;

/// Sample depth of a grayscale image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum BitDepth {
    /// 8 bits per sample, values 0..=255.
    Eight,
    /// 16 bits per sample, values 0..=65535.
    Sixteen,
}

impl BitDepth {
    /// The largest sample value: the sensor's saturation level.
    pub fn max_value(self) -> u16 {
        match self {
            BitDepth::Eight => u8::MAX as u16,
            BitDepth::Sixteen => u16::MAX,
        }
    }
}

/// Errors of image construction, loading and saving.
#[derive(Debug, Error)]
pub enum ImageError {
    /// Width or height is zero.
    #[error("image has no pixels ({width}x{height})")]
    Empty {
        /// Declared width.
        width: u32,
        /// Declared height.
        height: u32,
    },
    /// The buffer length does not match width x height.
    #[error("pixel buffer has {len} samples, {width}x{height} needs {expected}")]
    BufferSize {
        /// Declared width.
        width: u32,
        /// Declared height.
        height: u32,
        /// Buffer length given.
        len: usize,
        /// Buffer length needed.
        expected: usize,
    },
    /// An 8-bit image was given a sample above 255.
    #[error("sample value {value} exceeds the 8-bit range")]
    SampleRange {
        /// The offending value.
        value: u16,
    },
    /// The declared size exceeds [`MAX_PIXELS`] (checked before decoding).
    #[error("image of {width}x{height} pixels exceeds the limit of {MAX_PIXELS} pixels")]
    TooLarge {
        /// Declared width.
        width: u32,
        /// Declared height.
        height: u32,
    },
    /// The file holds float samples, which have no saturation value.
    #[error("float images are not supported (got {color}); use 8- or 16-bit integer grayscale")]
    Float {
        /// The decoder's colour type.
        color: String,
    },
    /// The file could not be read or decoded.
    #[error("cannot decode image: {0}")]
    Decode(String),
    /// The file could not be read from or written to disk.
    #[error("{source}: {path}")]
    Io {
        /// What happened.
        source: std::io::Error,
        /// The file.
        path: String,
    },
    /// A region of interest lies (partly) outside the image.
    #[error("region {x},{y} {width}x{height} is outside the {image_width}x{image_height} image")]
    RoiOutside {
        /// Left column of the region.
        x: u32,
        /// Top row of the region.
        y: u32,
        /// Region width.
        width: u32,
        /// Region height.
        height: u32,
        /// Image width.
        image_width: u32,
        /// Image height.
        image_height: u32,
    },
}

/// An owned grayscale image, row-major, one `u16` sample per pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct GrayImage {
    width: u32,
    height: u32,
    depth: BitDepth,
    data: Vec<u16>,
}

impl GrayImage {
    /// An image from a row-major sample buffer.
    pub fn from_vec(
        width: u32,
        height: u32,
        depth: BitDepth,
        data: Vec<u16>,
    ) -> Result<Self, ImageError> {
        if width == 0 || height == 0 {
            return Err(ImageError::Empty { width, height });
        }
        if width as u64 * height as u64 > MAX_PIXELS {
            return Err(ImageError::TooLarge { width, height });
        }
        let expected = width as usize * height as usize;
        if data.len() != expected {
            return Err(ImageError::BufferSize {
                width,
                height,
                len: data.len(),
                expected,
            });
        }
        if depth == BitDepth::Eight {
            if let Some(&value) = data.iter().find(|&&v| v > 255) {
                return Err(ImageError::SampleRange { value });
            }
        }
        Ok(Self {
            width,
            height,
            depth,
            data,
        })
    }

    /// A uniform image.
    pub fn filled(
        width: u32,
        height: u32,
        depth: BitDepth,
        value: u16,
    ) -> Result<Self, ImageError> {
        let value = value.min(depth.max_value());
        Self::from_vec(
            width,
            height,
            depth,
            vec![value; width as usize * height as usize],
        )
    }

    /// Width in pixels (columns).
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels (rows).
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Sample depth.
    pub fn depth(&self) -> BitDepth {
        self.depth
    }

    /// The saturation value: the largest sample the sensor can report.
    pub fn saturation(&self) -> u16 {
        self.depth.max_value()
    }

    /// The row-major samples.
    pub fn data(&self) -> &[u16] {
        &self.data
    }

    /// The row-major samples, mutable (values above the depth's maximum are
    /// the caller's bug; renderers clip before writing).
    pub fn data_mut(&mut self) -> &mut [u16] {
        &mut self.data
    }

    /// Row `y` as a slice. Panics if `y >= height` (a caller bug).
    pub fn row(&self, y: u32) -> &[u16] {
        let w = self.width as usize;
        &self.data[y as usize * w..(y as usize + 1) * w]
    }

    /// The sample at column `x`, row `y`, or `None` outside the image.
    pub fn get(&self, x: u32, y: u32) -> Option<u16> {
        (x < self.width && y < self.height)
            .then(|| self.data[y as usize * self.width as usize + x as usize])
    }

    /// The whole image as a view.
    pub fn view(&self) -> ImageView<'_> {
        ImageView {
            image: self,
            x0: 0,
            y0: 0,
            width: self.width,
            height: self.height,
        }
    }

    /// A region of interest `width` x `height` whose top-left pixel is
    /// (`x`, `y`). No copy is made.
    pub fn roi(
        &self,
        x: u32,
        y: u32,
        width: u32,
        height: u32,
    ) -> Result<ImageView<'_>, ImageError> {
        let inside = width > 0
            && height > 0
            && x as u64 + width as u64 <= self.width as u64
            && y as u64 + height as u64 <= self.height as u64;
        if !inside {
            return Err(ImageError::RoiOutside {
                x,
                y,
                width,
                height,
                image_width: self.width,
                image_height: self.height,
            });
        }
        Ok(ImageView {
            image: self,
            x0: x,
            y0: y,
            width,
            height,
        })
    }

    /// The region of interest clipped to the image: the part of the
    /// rectangle [x0, x1) x [y0, y1) (signed, may stick out) inside the
    /// image, or `None` if nothing is left.
    pub fn roi_clipped(&self, x0: i64, y0: i64, x1: i64, y1: i64) -> Option<ImageView<'_>> {
        let cx0 = x0.clamp(0, self.width as i64);
        let cy0 = y0.clamp(0, self.height as i64);
        let cx1 = x1.clamp(0, self.width as i64);
        let cy1 = y1.clamp(0, self.height as i64);
        (cx1 > cx0 && cy1 > cy0).then(|| ImageView {
            image: self,
            x0: cx0 as u32,
            y0: cy0 as u32,
            width: (cx1 - cx0) as u32,
            height: (cy1 - cy0) as u32,
        })
    }

    /// Decodes an 8- or 16-bit PNG, TIFF or PNM (PGM), an 8-bit BMP or a
    /// JPEG from memory (JPEG's compression artefacts cost sub-pixel
    /// accuracy; industrial cameras' lossless formats do not). Colour is converted to luma,
    /// alpha dropped, floats refused; the declared size is checked against
    /// [`MAX_PIXELS`] before any pixel is decoded.
    pub fn decode(bytes: &[u8]) -> Result<Self, ImageError> {
        let reader = ImageReader::new(Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| ImageError::Decode(e.to_string()))?;
        let decoder = reader
            .into_decoder()
            .map_err(|e| ImageError::Decode(e.to_string()))?;
        let (width, height) = decoder.dimensions();
        if width == 0 || height == 0 {
            return Err(ImageError::Empty { width, height });
        }
        if width as u64 * height as u64 > MAX_PIXELS {
            return Err(ImageError::TooLarge { width, height });
        }
        let color = decoder.color_type();
        if matches!(color, image::ColorType::Rgb32F | image::ColorType::Rgba32F) {
            return Err(ImageError::Float {
                color: format!("{color:?}"),
            });
        }
        let sixteen = color.bytes_per_pixel() / color.channel_count() >= 2;
        let dynamic =
            DynamicImage::from_decoder(decoder).map_err(|e| ImageError::Decode(e.to_string()))?;
        let (depth, data) = if sixteen {
            (BitDepth::Sixteen, dynamic.into_luma16().into_raw())
        } else {
            let raw = dynamic.into_luma8().into_raw();
            (BitDepth::Eight, raw.into_iter().map(u16::from).collect())
        };
        Self::from_vec(width, height, depth, data)
    }

    /// Loads an image file (see [`GrayImage::decode`]).
    pub fn load(path: &Path) -> Result<Self, ImageError> {
        let bytes = std::fs::read(path).map_err(|source| ImageError::Io {
            source,
            path: path.display().to_string(),
        })?;
        Self::decode(&bytes)
    }

    /// Encodes the image as a PNG of its own bit depth.
    pub fn encode_png(&self) -> Result<Vec<u8>, ImageError> {
        let mut out = Vec::new();
        let dynamic = match self.depth {
            BitDepth::Eight => {
                let raw: Vec<u8> = self.data.iter().map(|&v| v as u8).collect();
                image::GrayImage::from_raw(self.width, self.height, raw)
                    .map(DynamicImage::ImageLuma8)
            }
            BitDepth::Sixteen => {
                image::ImageBuffer::from_raw(self.width, self.height, self.data.clone())
                    .map(DynamicImage::ImageLuma16)
            }
        }
        .ok_or_else(|| ImageError::Decode("internal buffer size mismatch".into()))?;
        dynamic
            .write_to(&mut Cursor::new(&mut out), image::ImageFormat::Png)
            .map_err(|e| ImageError::Decode(e.to_string()))?;
        Ok(out)
    }

    /// Saves the image as PNG.
    pub fn save_png(&self, path: &Path) -> Result<(), ImageError> {
        let bytes = self.encode_png()?;
        std::fs::write(path, bytes).map_err(|source| ImageError::Io {
            source,
            path: path.display().to_string(),
        })
    }
}

/// A borrowed rectangular region of a [`GrayImage`]. Coordinates passed to
/// its methods are local to the region; [`ImageView::origin`] converts back.
#[derive(Debug, Clone, Copy)]
pub struct ImageView<'a> {
    image: &'a GrayImage,
    x0: u32,
    y0: u32,
    width: u32,
    height: u32,
}

impl<'a> ImageView<'a> {
    /// Region width.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Region height.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The region's top-left pixel in image coordinates.
    pub fn origin(&self) -> (u32, u32) {
        (self.x0, self.y0)
    }

    /// The saturation value of the underlying image.
    pub fn saturation(&self) -> u16 {
        self.image.saturation()
    }

    /// The underlying image.
    pub fn image(&self) -> &'a GrayImage {
        self.image
    }

    /// Local row `y` of the region. Panics if `y >= height` (a caller bug).
    pub fn row(&self, y: u32) -> &'a [u16] {
        let full = self.image.row(self.y0 + y);
        &full[self.x0 as usize..(self.x0 + self.width) as usize]
    }

    /// The sample at local (`x`, `y`), or `None` outside the region.
    pub fn get(&self, x: u32, y: u32) -> Option<u16> {
        (x < self.width && y < self.height).then(|| self.row(y)[x as usize])
    }

    /// Copies the region into an owned image.
    pub fn to_image(&self) -> GrayImage {
        let mut data = Vec::with_capacity(self.width as usize * self.height as usize);
        for y in 0..self.height {
            data.extend_from_slice(self.row(y));
        }
        GrayImage {
            width: self.width,
            height: self.height,
            depth: self.image.depth,
            data,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(width: u32, height: u32, depth: BitDepth) -> GrayImage {
        let scale = if depth == BitDepth::Eight { 1 } else { 257 };
        let data = (0..width * height)
            .map(|i| ((i % 256) * scale) as u16)
            .collect();
        GrayImage::from_vec(width, height, depth, data).unwrap()
    }

    #[test]
    fn png_round_trip_keeps_values_and_depth() {
        for depth in [BitDepth::Eight, BitDepth::Sixteen] {
            let img = ramp(37, 11, depth);
            let back = GrayImage::decode(&img.encode_png().unwrap()).unwrap();
            assert_eq!(back, img, "{depth:?}");
            assert_eq!(back.saturation(), depth.max_value());
        }
    }

    #[test]
    fn tiff_16_bit_and_colour_to_luma() {
        let buf: image::ImageBuffer<image::Luma<u16>, Vec<u16>> =
            image::ImageBuffer::from_fn(5, 4, |x, y| image::Luma([(x * 1000 + y * 7) as u16]));
        let mut bytes = Vec::new();
        DynamicImage::ImageLuma16(buf)
            .write_to(&mut Cursor::new(&mut bytes), image::ImageFormat::Tiff)
            .unwrap();
        let img = GrayImage::decode(&bytes).unwrap();
        assert_eq!(img.depth(), BitDepth::Sixteen);
        assert_eq!(img.get(3, 2), Some(3014));

        let rgb = image::RgbImage::from_pixel(3, 2, image::Rgb([255, 0, 0]));
        let mut bytes = Vec::new();
        DynamicImage::ImageRgb8(rgb)
            .write_to(&mut Cursor::new(&mut bytes), image::ImageFormat::Png)
            .unwrap();
        let img = GrayImage::decode(&bytes).unwrap();
        assert_eq!(img.depth(), BitDepth::Eight);
        // Rec. 709 luma of pure red: 0.2126 * 255 = 54.2.
        assert_eq!(img.get(0, 0), Some(54));
    }

    #[test]
    fn bmp_pgm_and_jpeg_are_read_too() {
        let img = ramp(37, 11, BitDepth::Eight);
        let luma8 =
            image::GrayImage::from_fn(37, 11, |x, y| image::Luma([img.get(x, y).unwrap() as u8]));
        for format in [image::ImageFormat::Bmp, image::ImageFormat::Pnm] {
            let mut bytes = Vec::new();
            DynamicImage::ImageLuma8(luma8.clone())
                .write_to(&mut Cursor::new(&mut bytes), format)
                .unwrap();
            assert_eq!(GrayImage::decode(&bytes).unwrap(), img, "{format:?}");
        }
        // A 16-bit PGM (maxval 65535) keeps its depth.
        let wide = ramp(9, 5, BitDepth::Sixteen);
        let luma16: image::ImageBuffer<image::Luma<u16>, Vec<u16>> =
            image::ImageBuffer::from_fn(9, 5, |x, y| image::Luma([wide.get(x, y).unwrap()]));
        let mut bytes = Vec::new();
        DynamicImage::ImageLuma16(luma16)
            .write_to(&mut Cursor::new(&mut bytes), image::ImageFormat::Pnm)
            .unwrap();
        assert_eq!(GrayImage::decode(&bytes).unwrap(), wide);
        // JPEG is lossy: a flat gray survives within a level.
        let flat = image::GrayImage::from_pixel(16, 16, image::Luma([120]));
        let mut bytes = Vec::new();
        DynamicImage::ImageLuma8(flat)
            .write_to(&mut Cursor::new(&mut bytes), image::ImageFormat::Jpeg)
            .unwrap();
        let back = GrayImage::decode(&bytes).unwrap();
        assert_eq!(
            (back.width(), back.height(), back.depth()),
            (16, 16, BitDepth::Eight)
        );
        assert!(back.data().iter().all(|&v| v.abs_diff(120) <= 1));
    }

    #[test]
    fn float_and_garbage_are_refused() {
        let f = image::Rgb32FImage::from_pixel(2, 2, image::Rgb([0.5, 0.5, 0.5]));
        let mut bytes = Vec::new();
        DynamicImage::ImageRgb32F(f)
            .write_to(&mut Cursor::new(&mut bytes), image::ImageFormat::Tiff)
            .unwrap();
        assert!(matches!(
            GrayImage::decode(&bytes),
            Err(ImageError::Float { .. })
        ));
        assert!(matches!(
            GrayImage::decode(b"not an image at all"),
            Err(ImageError::Decode(_))
        ));
        assert!(matches!(GrayImage::decode(&[]), Err(ImageError::Decode(_))));
    }

    #[test]
    fn decompression_bomb_is_refused_before_decoding() {
        // A PNG header declaring 60000 x 60000 pixels with no image data.
        let mut png = Vec::new();
        png.extend_from_slice(&[0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a]);
        let mut ihdr = Vec::new();
        ihdr.extend_from_slice(b"IHDR");
        ihdr.extend_from_slice(&60000u32.to_be_bytes());
        ihdr.extend_from_slice(&60000u32.to_be_bytes());
        ihdr.extend_from_slice(&[8, 0, 0, 0, 0]);
        let crc = crc32(&ihdr);
        png.extend_from_slice(&13u32.to_be_bytes());
        png.extend_from_slice(&ihdr);
        png.extend_from_slice(&crc.to_be_bytes());
        // An empty IDAT and IEND so that the decoder gets past its header.
        for chunk in [&b"IDAT"[..], &b"IEND"[..]] {
            png.extend_from_slice(&0u32.to_be_bytes());
            png.extend_from_slice(chunk);
            png.extend_from_slice(&crc32(chunk).to_be_bytes());
        }
        match GrayImage::decode(&png) {
            Err(ImageError::TooLarge { width, height }) => {
                assert_eq!((width, height), (60000, 60000))
            }
            other => panic!("expected TooLarge, got {other:?}"),
        }
    }

    fn crc32(bytes: &[u8]) -> u32 {
        let mut crc = 0xffff_ffffu32;
        for &b in bytes {
            crc ^= b as u32;
            for _ in 0..8 {
                crc = if crc & 1 != 0 {
                    (crc >> 1) ^ 0xedb8_8320
                } else {
                    crc >> 1
                };
            }
        }
        !crc
    }

    #[test]
    fn bad_construction_is_an_error() {
        assert!(matches!(
            GrayImage::from_vec(0, 5, BitDepth::Eight, vec![]),
            Err(ImageError::Empty { .. })
        ));
        assert!(matches!(
            GrayImage::from_vec(2, 2, BitDepth::Eight, vec![0; 3]),
            Err(ImageError::BufferSize { expected: 4, .. })
        ));
        assert!(matches!(
            GrayImage::from_vec(1, 1, BitDepth::Eight, vec![300]),
            Err(ImageError::SampleRange { value: 300 })
        ));
    }

    #[test]
    fn roi_views_address_the_right_pixels() {
        let img = ramp(20, 10, BitDepth::Eight);
        let roi = img.roi(3, 2, 5, 4).unwrap();
        assert_eq!(roi.origin(), (3, 2));
        assert_eq!(roi.get(0, 0), img.get(3, 2));
        assert_eq!(roi.get(4, 3), img.get(7, 5));
        assert_eq!(roi.get(5, 0), None);
        assert_eq!(roi.row(1), &img.row(3)[3..8]);
        assert_eq!(roi.to_image().width(), 5);
        assert!(matches!(
            img.roi(18, 0, 3, 1),
            Err(ImageError::RoiOutside { x: 18, .. })
        ));
        assert!(matches!(
            img.roi(0, 0, 0, 1),
            Err(ImageError::RoiOutside { width: 0, .. })
        ));
        let clipped = img.roi_clipped(-4, 8, 3, 30).unwrap();
        assert_eq!(
            (clipped.origin(), clipped.width(), clipped.height()),
            ((0, 8), 3, 2)
        );
        assert!(img.roi_clipped(25, 0, 30, 5).is_none());
    }
}
