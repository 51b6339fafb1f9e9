//! Tests of `fronto_parallel.rs` on rendered targets with known centres.

use super::*;
use crate::pipeline::geometry::camera::tests::rig_camera;
use crate::pipeline::geometry::camera::PosedCamera;
use crate::sim::ellipse_render::RenderParams;
use crate::sim::stereo_images::{
    ir_render_params, render_target_patches, TargetPatch, PATCH_MARGIN_PX,
};
use crate::sim::stereo_rig::CircularTarget;
use nalgebra::{Isometry3, UnitQuaternion};

fn camera() -> PosedCamera {
    PosedCamera {
        model: rig_camera(),
        rig_from_camera: Isometry3::identity(),
    }
}

/// The rig camera without distortion. The renderer draws a target as an
/// exact ellipse through the distortion's affine expansion about its
/// centre (`sim::stereo_images`), which leaves out the distortion's
/// curvature: a centre shift of ~2 k₁ (a/f)² x f, 0.01 px for this test's
/// 22 px targets 0.22 off axis (4e-4 px for the seed's 8 px ones). With
/// no distortion the rendered image is exact, and so is the truth.
fn pinhole_camera() -> PosedCamera {
    let mut c = camera();
    c.model.distortion = Default::default();
    c
}

/// A 24 mm target 1.5 m away, 300 mm off axis, tilted `tilt_deg` about
/// the y axis: a perspective bias of ~0.1 px, well above the methods'
/// noise-free error.
fn tilted_target(tilt_deg: f64) -> CircularTarget {
    let t = tilt_deg.to_radians();
    CircularTarget {
        centre_mm: Point3::new(300.0, -150.0, 1500.0),
        normal: Unit::new_normalize(Vector3::new(t.sin(), 0.0, -t.cos())),
        radius_mm: 12.0,
    }
}

fn circle_of(t: &CircularTarget) -> CircleInCamera {
    CircleInCamera {
        centre_mm: t.centre_mm,
        normal: t.normal,
        radius_mm: t.radius_mm,
    }
}

fn noise_free() -> RenderParams {
    RenderParams {
        noise_sigma: 0.0,
        ..ir_render_params()
    }
}

/// The noise-free patch of one target in `cam`.
fn rendered(cam: &PosedCamera, target: &CircularTarget) -> TargetPatch {
    render_target_patches(cam, &[*target], &noise_free(), 1, PATCH_MARGIN_PX)
        .unwrap()
        .patches
        .remove(0)
}

/// Point-line re-localisation with a 12 px margin.
fn relocate(
    placed: &PlacedImage,
    model: &CameraModel,
    circle: &CircleInCamera,
    method: Method,
) -> Result<RelocatedTarget, RelocationError> {
    relocate_target(
        placed,
        model,
        circle,
        method,
        &Params::default(),
        12.0,
        &mut TargetWorkspace::default(),
    )
}

#[test]
fn the_view_is_a_circle_on_the_target_plane() {
    let cam = camera();
    let target = tilted_target(50.0);
    let patch = rendered(&cam, &target);
    let placed = &patch.patch;
    let view = fronto_parallel_view(placed, &cam.model, &circle_of(&target), 12.0).unwrap();
    let [a, b] = view.axes;
    let n = target.normal.into_inner();
    assert!(a.dot(&b).abs() < 1e-12 && a.dot(&n).abs() < 1e-12 && b.dot(&n).abs() < 1e-12);
    assert!((a.norm() - 1.0).abs() < 1e-12 && (b.norm() - 1.0).abs() < 1e-12);
    // Not mirrored: b is the camera's y axis seen in the plane.
    assert!(b.y > 0.9 && a.x > 0.5);
    let h = f64::from(view.half_size);
    assert!((view.plane_point(&Point2::new(h, h)) - target.centre_mm).norm() < 1e-12);
    // In the view the tilted ellipse is a circle again: its axes agree to
    // the interpolation's accuracy, where the raw image's ratio is cos 50°.
    let params = Params::default();
    let fit = locate_targets_with(
        &view.image,
        Method::PointLine,
        &params,
        &mut TargetWorkspace::default(),
    )
    .unwrap();
    assert_eq!(fit.targets.len(), 1, "{:?}", fit.warnings);
    let t = &fit.targets[0];
    let raw = patch.truth.ellipse;
    assert!(raw.semi_minor / raw.semi_major < 0.7, "{raw:?}");
    // The PSF, isotropic in the raw image, is stretched by 1/cos 50° along
    // one axis of the view; that changes the fitted axes slightly but, by
    // symmetry, not the centre.
    assert!(t.semi_minor / t.semi_major > 0.98, "{t:?}");
    let radius_px = target.radius_mm / view.mm_per_px;
    assert!(
        (t.semi_major / radius_px - 1.0).abs() < 0.02,
        "{t:?} vs {radius_px}"
    );
}

#[test]
fn relocation_finds_the_image_of_the_centre_not_the_ellipse_centre() {
    let cam = pinhole_camera();
    println!("tilt  |ellipse centre − truth|  |raw fit − truth|  |relocated − truth| (px)");
    for tilt in [0.0, 30.0, 45.0, 60.0] {
        let target = tilted_target(tilt);
        let p = rendered(&cam, &target);
        let truth = p.truth.centre_px;
        let raw = locate_targets_with(
            &p.patch.image,
            Method::PointLine,
            &Params::default(),
            &mut TargetWorkspace::default(),
        )
        .unwrap()
        .targets[0]
            .clone();
        let (ox, oy) = (
            f64::from(p.patch.origin_px.0),
            f64::from(p.patch.origin_px.1),
        );
        let raw_error = (Point2::new(raw.x + ox, raw.y + oy) - truth).norm();
        let bias = (p.truth.ellipse_centre_px() - truth).norm();
        let relocated =
            relocate(&p.patch, &cam.model, &circle_of(&target), Method::PointLine).unwrap();
        let error = (relocated.pixel - truth).norm();
        println!("{tilt:>4.0}°  {bias:>10.4}  {raw_error:>10.4}  {error:>10.4}");
        // Point-line's noise-free error is ~0.002 px (targets accuracy
        // table); the bias grows from 0 to ~0.15 px with the tilt.
        assert!(error < 0.004, "tilt {tilt}: relocated off by {error} px");
        if tilt >= 30.0 {
            assert!(bias > 0.05 && raw_error > 0.04, "tilt {tilt}: bias {bias}");
            assert!(
                error < 0.1 * raw_error,
                "tilt {tilt}: {error} vs {raw_error}"
            );
        }
    }
}

#[test]
fn a_slightly_wrong_model_still_finds_the_centre() {
    // The view is sampled through the same model that maps the centre
    // back, so model errors cancel to first order (module documentation):
    // a camera 0.1 % off in focal length, 1 px off in principal point,
    // 5 % off in k1, and a target plane 1° and 1.5 mm off, all well
    // beyond a first calibration's errors.
    let cam = pinhole_camera();
    let target = tilted_target(45.0);
    let p = rendered(&cam, &target);
    let at = |model: &CameraModel, circle: &CircleInCamera| {
        relocate(&p.patch, model, circle, Method::PointLine)
            .unwrap()
            .pixel
    };
    let exact = at(&cam.model, &circle_of(&target));
    let mut wrong = cam.model;
    wrong.intrinsics.fx *= 1.001;
    wrong.intrinsics.fy *= 1.001;
    wrong.intrinsics.cx += 1.0;
    wrong.distortion.k1 = -0.005;
    let tilt = UnitQuaternion::from_euler_angles(0.0, 1f64.to_radians(), 0.0);
    let guess = CircleInCamera {
        centre_mm: target.centre_mm + Vector3::new(1.0, -0.5, 1.0),
        normal: tilt * target.normal,
        radius_mm: target.radius_mm,
    };
    let moved = (at(&wrong, &guess) - exact).norm();
    // The plane's 1° error leaves the bias of a circle tilted by 1°,
    // f (r/Z)² δ = 2800 · (12/1500)² · 0.0175 = 0.0031 px; each of the
    // other errors moves the centre by under 0.001 px.
    let plane_tilt_px = 2800.0 * (12.0f64 / 1500.0).powi(2) * 1f64.to_radians();
    assert!(
        moved < plane_tilt_px + 0.002,
        "the wrong model moved the centre {moved} px"
    );
    assert!((exact - p.truth.centre_px).norm() < 0.004);
}

#[test]
fn with_the_seeds_targets_the_distortion_left_out_by_the_renderer_is_negligible() {
    // 12 mm at 2 m, 200 mm off axis, with the rig camera's distortion:
    // relocation with the full model is within the renderer's neglected
    // curvature (~4e-4 px) plus the method's noise-free error.
    let cam = camera();
    let target = CircularTarget {
        centre_mm: Point3::new(200.0, 150.0, 2000.0),
        normal: Unit::new_normalize(Vector3::new(0.4, -0.2, -1.0)),
        radius_mm: 6.0,
    };
    let p = rendered(&cam, &target);
    let found = relocate(&p.patch, &cam.model, &circle_of(&target), Method::PointLine).unwrap();
    let error = (found.pixel - p.truth.centre_px).norm();
    let bias = (p.truth.ellipse_centre_px() - p.truth.centre_px).norm();
    assert!(bias > 0.003, "bias {bias}");
    assert!(
        error < 0.003,
        "relocated off by {error} px (bias {bias} px)"
    );
}

#[test]
fn bad_inputs_are_refused() {
    let cam = camera();
    let target = tilted_target(30.0);
    let patch = rendered(&cam, &target);
    let placed = &patch.patch;
    let circle = circle_of(&target);
    let view =
        |c: &CircleInCamera, margin: f64| fronto_parallel_view(placed, &cam.model, c, margin);
    assert!(matches!(
        view(
            &CircleInCamera {
                radius_mm: 0.0,
                ..circle
            },
            12.0
        ),
        Err(RelocationError::BadParameter {
            name: "radius_mm",
            ..
        })
    ));
    assert!(matches!(
        view(&circle, f64::NAN),
        Err(RelocationError::BadParameter {
            name: "margin_px",
            ..
        })
    ));
    let behind = CircleInCamera {
        centre_mm: Point3::new(0.0, 0.0, -100.0),
        ..circle
    };
    assert!(matches!(
        view(&behind, 12.0),
        Err(RelocationError::Camera(_))
    ));
    let edge_on = CircleInCamera {
        normal: Unit::new_normalize(circle.centre_mm.coords.cross(&Vector3::y())),
        ..circle
    };
    assert!(matches!(
        view(&edge_on, 12.0),
        Err(RelocationError::TooOblique { .. })
    ));
    // A target predicted 40 px away from its patch.
    let moved = CircleInCamera {
        centre_mm: circle.centre_mm + Vector3::new(30.0, 0.0, 0.0),
        ..circle
    };
    assert!(matches!(
        view(&moved, 12.0),
        Err(RelocationError::OutsideImage { .. })
    ));
    // An empty image: nothing to find.
    let blank = PlacedImage {
        image: GrayImage::filled(
            placed.image.width(),
            placed.image.height(),
            BitDepth::Eight,
            12,
        )
        .unwrap(),
        origin_px: placed.origin_px,
    };
    let found = relocate(&blank, &cam.model, &circle, Method::Centroid);
    assert!(
        matches!(found, Err(RelocationError::NotFound(_))),
        "{found:?}"
    );
}
