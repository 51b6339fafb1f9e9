//! The exact forward model: fixture pose → the three crosses on the screens.
//!
//! # Model
//!
//! The fixture pose in the measurement frame is (R, t), R = Rz(γ) Ry(θ)
//! Rx(α) (seed 000). Beam i starts at t with direction R d_i (d_i its
//! measured direction in the fixture frame, see [`super::rig`]). Screen i
//! is the plane through c_i with unit normal n_i and in-plane axes u_i,
//! v_i.
//!
//! - **Hit point** (ray–plane): s = n·(c − t) / n·(R d), h = t + s R d; the
//!   cross centre is (u·(h − c), v·(h − c)) in mm. It exists for
//!   n·(R d) > 0 (the beam runs towards the screen) and s > 0 (the screen is
//!   in front of the fixture); near-grazing incidence (more than 75° from
//!   the normal) is refused as singular.
//! - **Fan lines** (plane–plane): fan plane j of beam i contains the beam
//!   and has unit normal R m_ij; it meets the screen in a line through h
//!   with direction L = n × R m_ij, whose screen components
//!   (u·L, v·L) give the tilt (from +u for the first fan, from +v for the
//!   second, see [`super::image_from_screen`]).
//!
//! These are exact for flat screens; they replace the seed's first-order
//! expressions (see [`super::first_order`]). Each screen gives three
//! numbers that move with the pose: two centre coordinates and the cross
//! rotation (the seed's mean of the two line angles), nine in all for six
//! unknowns; the difference of a screen's two line angles barely depends
//! on the pose but is returned, so the inverse can use both lines.

use nalgebra::{Isometry3, Matrix3, Vector2, Vector3};

use super::image_from_screen::{h_tilt_rad, v_tilt_rad, ScreenCross};
use super::rig::RigGeometry;
use super::{LaserCrossError, ScreenId};

/// Incidence angles above this (deg from the screen normal) are singular.
pub const MAX_INCIDENCE_DEG: f64 = 75.0;

/// The cross on one screen for the fixture pose (R, t), without the
/// measurement-range and active-area checks (the solver evaluates poses in
/// between).
pub fn screen_cross_unchecked(
    geometry: &RigGeometry,
    screen: ScreenId,
    rotation: &Matrix3<f64>,
    translation_mm: &Vector3<f64>,
) -> Result<ScreenCross, LaserCrossError> {
    let i = screen.index();
    let beam = &geometry.beams[i];
    let plane = &geometry.screens[i];
    let d = rotation * beam.direction;
    let cos_incidence = plane.normal.dot(&d);
    if cos_incidence < MAX_INCIDENCE_DEG.to_radians().cos() {
        return Err(LaserCrossError::GrazingBeam {
            screen,
            angle_deg: cos_incidence.clamp(-1.0, 1.0).acos().to_degrees(),
        });
    }
    let s = plane.normal.dot(&(plane.origin - translation_mm)) / cos_incidence;
    if s <= 0.0 {
        return Err(LaserCrossError::PoseOutOfRange(format!(
            "the fixture is at or behind screen {screen}"
        )));
    }
    let offset = translation_mm + d * s - plane.origin;
    let center = [plane.u.dot(&offset), plane.v.dot(&offset)];
    let line = |normal: &Vector3<f64>, name: &'static str| {
        let l = plane.normal.cross(&(rotation * normal));
        let on_screen = Vector2::new(plane.u.dot(&l), plane.v.dot(&l));
        if on_screen.norm() < 1e-6 {
            Err(LaserCrossError::FanParallel { screen, line: name })
        } else {
            Ok(on_screen)
        }
    };
    let h = line(&beam.h_fan_normal, "horizontal")?;
    let v = line(&beam.v_fan_normal, "vertical")?;
    Ok(ScreenCross {
        center_mm: center,
        h_tilt_rad: h_tilt_rad(h),
        v_tilt_rad: v_tilt_rad(v),
    })
}

/// Checks a pose against the rig's measurement range.
pub fn check_range(
    geometry: &RigGeometry,
    meas_from_fixture: &Isometry3<f64>,
) -> Result<(), LaserCrossError> {
    let t = meas_from_fixture.translation.vector;
    let (a, b, c) = meas_from_fixture.rotation.euler_angles();
    let range = geometry.range;
    if !t.iter().chain([a, b, c].iter()).all(|v| v.is_finite()) {
        return Err(LaserCrossError::PoseOutOfRange(
            "the pose is not finite".into(),
        ));
    }
    if let Some(k) = (0..3).find(|&k| t[k].abs() > range.max_translation_mm) {
        return Err(LaserCrossError::PoseOutOfRange(format!(
            "translation {} = {:.3} mm exceeds ±{} mm",
            ["x", "y", "z"][k],
            t[k],
            range.max_translation_mm
        )));
    }
    for (name, angle) in [("α", a), ("θ", b), ("γ", c)] {
        if angle.to_degrees().abs() > range.max_rotation_deg {
            return Err(LaserCrossError::PoseOutOfRange(format!(
                "rotation {name} = {:.4}° exceeds ±{}°",
                angle.to_degrees(),
                range.max_rotation_deg
            )));
        }
    }
    Ok(())
}

/// The three crosses (screens k, p, q) for a fixture pose, with the range
/// and active-area checks.
pub fn screen_crosses(
    geometry: &RigGeometry,
    meas_from_fixture: &Isometry3<f64>,
) -> Result<[ScreenCross; 3], LaserCrossError> {
    check_range(geometry, meas_from_fixture)?;
    let rotation = *meas_from_fixture.rotation.to_rotation_matrix().matrix();
    let t = meas_from_fixture.translation.vector;
    let mut out = [ScreenCross::ZERO; 3];
    for id in ScreenId::ALL {
        let cross = screen_cross_unchecked(geometry, id, &rotation, &t)?;
        check_on_screen(geometry, id, &cross)?;
        out[id.index()] = cross;
    }
    Ok(out)
}

/// Checks that a cross lies in its screen's active area.
pub fn check_on_screen(
    geometry: &RigGeometry,
    screen: ScreenId,
    cross: &ScreenCross,
) -> Result<(), LaserCrossError> {
    let half = geometry.screens[screen.index()].half_extent_mm;
    let [u, v] = cross.center_mm;
    if !(u.abs() <= half[0] && v.abs() <= half[1]) {
        return Err(LaserCrossError::CrossOffScreen {
            screen,
            u,
            v,
            unit: "mm",
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::geometry::pose::pose_from_xyz_abc;
    use crate::pipeline::lasercross::rig::LaserCrossRig;

    fn ideal() -> RigGeometry {
        LaserCrossRig::ideal(300.0, 10.0).geometry().unwrap()
    }

    #[test]
    fn the_nominal_pose_puts_every_cross_at_the_origin_untilted() {
        let crosses = screen_crosses(&ideal(), &Isometry3::identity()).unwrap();
        for c in crosses {
            assert!(c.center_mm[0].abs() < 1e-12 && c.center_mm[1].abs() < 1e-12);
            assert!(c.h_tilt_rad.abs() < 1e-15 && c.v_tilt_rad.abs() < 1e-15);
        }
    }

    #[test]
    fn a_translation_moves_the_two_screens_that_see_it() {
        // Translation along X moves the crosses on p (v = X) and q (u = X)
        // by exactly that much, and not the cross on k.
        let pose = pose_from_xyz_abc(Vector3::new(20.0, 0.0, 0.0), Vector3::zeros());
        let c = screen_crosses(&ideal(), &pose).unwrap();
        assert!(c[0].center_mm[0].abs() < 1e-12 && c[0].center_mm[1].abs() < 1e-12);
        assert!((c[1].center_mm[1] - 20.0).abs() < 1e-12);
        assert!((c[2].center_mm[0] - 20.0).abs() < 1e-12);
    }

    #[test]
    fn a_rotation_about_a_beam_tilts_its_cross_and_swings_the_others() {
        // α about X: the k cross turns by exactly α; the Y beam swings to
        // z = l tan α on screen p (u = Z); the Z beam to y = −l tan α on q.
        let alpha = 3.0f64;
        let pose = pose_from_xyz_abc(Vector3::zeros(), Vector3::new(alpha, 0.0, 0.0));
        let c = screen_crosses(&ideal(), &pose).unwrap();
        let a = alpha.to_radians();
        assert!((c[0].h_tilt_rad - a).abs() < 1e-14 && (c[0].v_tilt_rad - a).abs() < 1e-14);
        assert!((c[1].center_mm[0] - 300.0 * a.tan()).abs() < 1e-12);
        assert!((c[2].center_mm[1] + 300.0 * a.tan()).abs() < 1e-12);
        assert!(c[1].h_tilt_rad.abs() < 1e-14 && c[2].v_tilt_rad.abs() < 1e-14);
    }

    #[test]
    fn poses_out_of_range_and_off_screen_name_the_problem() {
        let g = ideal();
        let far = pose_from_xyz_abc(Vector3::new(0.0, 70.0, 0.0), Vector3::zeros());
        assert!(matches!(
            screen_crosses(&g, &far),
            Err(LaserCrossError::PoseOutOfRange(_))
        ));
        let turned = pose_from_xyz_abc(Vector3::zeros(), Vector3::new(0.0, 0.0, 9.0));
        assert!(matches!(
            screen_crosses(&g, &turned),
            Err(LaserCrossError::PoseOutOfRange(_))
        ));
        // 55 mm along Y is in range, but screen q (v = Y) is only ±40 mm high.
        let mut rig = LaserCrossRig::ideal(300.0, 10.0);
        rig.screens[2].half_extent_mm = [60.0, 40.0];
        let off = pose_from_xyz_abc(Vector3::new(0.0, 55.0, 0.0), Vector3::zeros());
        let err = screen_crosses(&rig.geometry().unwrap(), &off).unwrap_err();
        assert!(
            matches!(
                err,
                LaserCrossError::CrossOffScreen {
                    screen: ScreenId::Q,
                    ..
                }
            ),
            "{err}"
        );
    }

    #[test]
    fn a_grazing_beam_is_singular_and_named() {
        let mut rig = LaserCrossRig::ideal(300.0, 10.0);
        rig.screens[1].rotation_deg = [0.0, 0.0, 44.0];
        rig.beams[1].axis_tilt_deg = [9.0, 0.0];
        let mut g = rig.geometry().unwrap();
        // Turn screen p's normal to 80° from the beam by hand (beyond what a
        // rig file may state, as a broken calibration might).
        let n = Vector3::new(80f64.to_radians().sin(), 80f64.to_radians().cos(), 0.0);
        g.screens[1].normal = n;
        let err = screen_crosses(&g, &Isometry3::identity()).unwrap_err();
        assert!(
            matches!(
                err,
                LaserCrossError::GrazingBeam {
                    screen: ScreenId::P,
                    ..
                }
            ),
            "{err}"
        );
    }
}
