//! The region of interest (ROI) of a detected target: the rectangle of
//! pixels the sub-pixel methods work in (the blob's bounding box plus a
//! margin, clipped to the image; `detection.rs`).

/// A rectangle of pixels in image coordinates: columns x0..x0+width,
/// rows y0..y0+height.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Roi {
    /// Left column.
    pub x0: u32,
    /// Top row.
    pub y0: u32,
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
}
