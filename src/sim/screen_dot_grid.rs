//! Camera images of a dot-grid calibration plate on a laser-cross screen:
//! the input of the screen calibration
//! ([`crate::pipeline::lasercross::dot_grid`]).
//!
//! # Model
//!
//! The plate carries the grid of [`DotGridSpec`] (markers included) and is
//! larger than the camera's field: every dot whose image can reach the
//! sensor is drawn, so dots at the image border are cut as on a real
//! plate. Each dot is a circle on the screen; its image is drawn as the
//! ellipse the tangent homography of the camera's true `image_from_screen`
//! makes of it ([`circle_image_ellipse`]: the homography exactly, the lens
//! distortion to first order across the dot, 0.001 px of outline for the
//! virtual rig's lens), by the exact area-sampled ellipse renderer
//! ([`render_targets`]: pixel integration, Gaussian blur, noise, 8 bit).
//! So the rendered ellipse centres carry the perspective bias of real
//! dots, and the images of the dot centres are known exactly
//! ([`RenderedDot::image_px`]).
//!
//! On the virtual laser-cross rig ([`render_screen_dot_grid`]) the plate
//! lies on the screen's surface and the camera is the screen's true one
//! (with its lens distortion and scale error); the bow of the screen is
//! neglected as in [`super::lasercross_rig`].

use nalgebra::Vector2;
use thiserror::Error;

use super::ellipse_render::{render_targets, EllipseSpec, RenderError, RenderParams};
use super::lasercross_rig::VirtualLaserCrossRig;
use crate::pipeline::image::GrayImage;
use crate::pipeline::lasercross::dot_grid::circle_image::circle_image_ellipse;
use crate::pipeline::lasercross::dot_grid::{DotGridError, DotGridSpec};
use crate::pipeline::lasercross::image_from_screen::ImageFromScreen;
use crate::pipeline::lasercross::ScreenId;

/// Errors of the dot-grid renderer.
#[derive(Debug, Error)]
pub enum DotGridRenderError {
    /// The grid description is unusable.
    #[error(transparent)]
    Spec(#[from] DotGridError),
    /// The camera cannot see the plate (its image corners do not map back
    /// to the screen).
    #[error("the camera does not see the screen: {0}")]
    NoView(String),
    /// The grid would have more dots than the renderer accepts.
    #[error("{0} dots in the field are too many (pitch too small for the camera)")]
    TooManyDots(usize),
    /// The ellipse renderer refused.
    #[error(transparent)]
    Render(#[from] RenderError),
}

/// One drawn dot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderedDot {
    /// Grid index (i, j).
    pub index: [i32; 2],
    /// Centre on the screen (mm).
    pub screen_mm: [f64; 2],
    /// The exact image of the dot's centre (px).
    pub image_px: [f64; 2],
    /// The drawn ellipse (its centre is the dot's ellipse centre).
    pub ellipse: EllipseSpec,
}

/// A rendered dot-grid image with its ground truth.
#[derive(Debug, Clone)]
pub struct DotGridImage {
    /// The camera image.
    pub image: GrayImage,
    /// Every dot drawn, whole or cut by the border.
    pub dots: Vec<RenderedDot>,
}

/// The look of a back-lit dot plate: background 20, dots 180 above it,
/// blur σ 1 px, noise σ 2 gray levels, 8 bit, 16 strips per pixel row.
pub fn default_look() -> RenderParams {
    RenderParams {
        noise_sigma: 2.0,
        supersample: 16,
        ..RenderParams::default()
    }
}

/// Most dots drawn in one image.
const MAX_DOTS: usize = 100_000;

/// The grid-index range covering the camera's field: the screen points of
/// the image border (sampled every 64 px), bounded.
fn index_range(camera: &ImageFromScreen, pitch_mm: f64) -> Result<[[i64; 2]; 2], String> {
    let (w, h) = (camera.width_px as f64, camera.height_px as f64);
    let mut border = Vec::new();
    let n = ((w.max(h) / 64.0).ceil() as usize).max(2);
    for k in 0..=n {
        let t = k as f64 / n as f64;
        let (x, y) = (-0.5 + t * w, -0.5 + t * h);
        border.extend([
            Vector2::new(x, -0.5),
            Vector2::new(x, h - 0.5),
            Vector2::new(-0.5, y),
            Vector2::new(w - 0.5, y),
        ]);
    }
    let [a, b, c] = camera.homography[2];
    let depth_sign = |p: Vector2<f64>| -> Result<(Vector2<f64>, f64), String> {
        let s = camera.screen_from_image(p).ok_or_else(|| {
            format!(
                "image point ({:.0}, {:.0}) px has no screen point",
                p.x, p.y
            )
        })?;
        Ok((s, (a * s.x + b * s.y + c).signum()))
    };
    // Screen points in front of the camera share the sign of H's third
    // row; an image point beyond the screen's horizon has the other one.
    let (_, front) = depth_sign(Vector2::new((w - 1.0) / 2.0, (h - 1.0) / 2.0))?;
    let mut lo = Vector2::repeat(f64::INFINITY);
    let mut hi = Vector2::repeat(f64::NEG_INFINITY);
    for p in border {
        let (s, sign) = depth_sign(p)?;
        if sign != front {
            return Err(format!(
                "image point ({:.0}, {:.0}) px lies beyond the screen's horizon",
                p.x, p.y
            ));
        }
        lo = lo.inf(&s);
        hi = hi.sup(&s);
    }
    // One pitch of margin: dots just outside the field still blur into it.
    let index = |v: f64| v / pitch_mm;
    Ok([
        [
            index(lo.x).floor() as i64 - 1,
            index(hi.x).ceil() as i64 + 1,
        ],
        [
            index(lo.y).floor() as i64 - 1,
            index(hi.y).ceil() as i64 + 1,
        ],
    ])
}

/// Renders `spec`'s plate as `camera` sees it (see the module doc); `seed`
/// seeds the noise.
pub fn render_dot_grid(
    camera: &ImageFromScreen,
    spec: &DotGridSpec,
    look: &RenderParams,
    seed: u64,
) -> Result<DotGridImage, DotGridRenderError> {
    spec.validate()?;
    camera.validate().map_err(DotGridRenderError::NoView)?;
    let [[i0, i1], [j0, j1]] =
        index_range(camera, spec.pitch_mm).map_err(DotGridRenderError::NoView)?;
    let count = ((i1 - i0 + 1) * (j1 - j0 + 1)).max(0) as usize;
    if count > MAX_DOTS {
        return Err(DotGridRenderError::TooManyDots(count));
    }
    let (w, h) = (camera.width_px as f64, camera.height_px as f64);
    let reach = 4.0 * look.blur_sigma_px + 2.0;
    let mut dots = Vec::new();
    for j in j0..=j1 {
        for i in i0..=i1 {
            let index = [i as i32, j as i32];
            let s = spec.screen_mm(index);
            let Some(ellipse) = circle_image_ellipse(camera, s, spec.radius_mm(index)) else {
                continue;
            };
            let margin = ellipse.semi_major + reach;
            let visible = ellipse.x > -0.5 - margin
                && ellipse.y > -0.5 - margin
                && ellipse.x < w - 0.5 + margin
                && ellipse.y < h - 0.5 + margin;
            let Some(x) = camera.image_from_screen(s) else {
                continue;
            };
            if visible {
                dots.push(RenderedDot {
                    index,
                    screen_mm: s.into(),
                    image_px: x.into(),
                    ellipse,
                });
            }
        }
    }
    let ellipses: Vec<EllipseSpec> = dots.iter().map(|d| d.ellipse).collect();
    let image = render_targets(camera.width_px, camera.height_px, &ellipses, look, seed)?;
    Ok(DotGridImage { image, dots })
}

/// The dot-grid image of one screen of the virtual laser-cross rig, seen by
/// its true camera.
pub fn render_screen_dot_grid(
    rig: &VirtualLaserCrossRig,
    screen: ScreenId,
    spec: &DotGridSpec,
    look: &RenderParams,
    seed: u64,
) -> Result<DotGridImage, DotGridRenderError> {
    let camera = &rig.truth.screens[screen.index()].image_from_screen;
    render_dot_grid(
        camera,
        spec,
        look,
        seed.wrapping_mul(3).wrapping_add(screen.index() as u64),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::targets::{locate_targets, Method, Params};

    #[test]
    fn the_plate_covers_the_field_and_the_dots_are_where_drawn() {
        let camera = ImageFromScreen::square_on(640, 480, 10.0);
        let out =
            render_dot_grid(&camera, &DotGridSpec::with_pitch(5.0), &default_look(), 1).unwrap();
        // 64 x 48 mm field, 5 mm pitch: indices −6..=6 by −4..=4 are
        // inside; one more ring reaches the border.
        let inside = out
            .dots
            .iter()
            .filter(|d| d.image_px[0] > 0.0 && d.image_px[0] < 639.0)
            .filter(|d| d.image_px[1] > 0.0 && d.image_px[1] < 479.0)
            .count();
        assert_eq!(inside, 13 * 9, "{inside}");
        let report = locate_targets(&out.image, Method::PointLine, &Params::default()).unwrap();
        let mut worst = 0.0f64;
        for t in report.targets.iter().filter(|t| t.partial.is_none()) {
            let d = out
                .dots
                .iter()
                .min_by(|a, b| {
                    let da = (a.ellipse.x - t.x).hypot(a.ellipse.y - t.y);
                    let db = (b.ellipse.x - t.x).hypot(b.ellipse.y - t.y);
                    da.total_cmp(&db)
                })
                .unwrap();
            worst = worst.max((d.ellipse.x - t.x).hypot(d.ellipse.y - t.y));
        }
        // Point-line at noise 2 on 10 px dots: ~0.005 px per axis.
        assert!(worst < 0.05, "{worst} px");
        // Square-on: no perspective, the ellipse centre is the dot centre.
        let d = out.dots[0];
        assert!((d.ellipse.x - d.image_px[0]).abs() < 1e-9);
    }

    #[test]
    fn a_camera_that_cannot_see_the_screen_is_refused() {
        let mut camera = ImageFromScreen::square_on(640, 480, 10.0);
        // The screen's horizon (vanishing line) is the image column
        // x = h00/h20 = 200: the image left of it sees no screen.
        camera.homography = [[10.0, 0.0, 320.0], [0.0, 10.0, 240.0], [0.05, 0.0, 1.0]];
        let e = render_dot_grid(&camera, &DotGridSpec::default(), &default_look(), 1).unwrap_err();
        assert!(e.to_string().contains("horizon"), "{e}");
        let bad = DotGridSpec {
            marker_diameter_mm: 1.0,
            ..DotGridSpec::with_pitch(5.0)
        };
        let e = render_dot_grid(
            &ImageFromScreen::square_on(64, 48, 1.0),
            &bad,
            &default_look(),
            1,
        )
        .unwrap_err();
        assert!(e.to_string().contains("markers"), "{e}");
    }
}
