//! The laser-cross rig description (stored in the project file) and the
//! geometry derived from it.
//!
//! # What is described
//!
//! - Three **beams**, fixed in the fixture frame {A}, nominally along +X,
//!   +Y, +Z. Each is a crossed line: two fan planes that both contain the
//!   beam axis. On beam i the nominal first ("horizontal") fan spreads
//!   along u_i and the second ("vertical") along v_i, with the cyclic
//!   in-plane axes (u, v) = (Y, Z), (Z, X), (X, Y) for i = X, Y, Z. The
//!   measured non-orthogonality is given as small angles: the beam axis is
//!   tipped by `axis_tilt_deg` = [towards u, towards v],
//!   d = normalise(e_i + tan(a_u) u_i + tan(a_v) v_i); each fan is rolled
//!   about the beam axis by its own angle (so `h_fan_roll_deg −
//!   v_fan_roll_deg` is the fans' deviation from perpendicular), and its
//!   spread direction is then made exactly perpendicular to d (a fan plane
//!   contains its beam by construction).
//! - Three **screens**, fixed in the measurement frame {Om}. Screen i is
//!   the plane through l_i e_i (seed 000: "l_x, l_y, l_z are constant
//!   distances from the fixture's origin to the reception planes along the
//!   initial axes"), its frame (u_i, v_i, n_i = e_i) turned by the small
//!   rotation vector `rotation_deg`; the screen's coordinate origin is
//!   `offset_mm` from l_i e_i along (u, v). `half_extent_mm` is the active
//!   area, and `image_from_screen` its camera (homography + distortion).
//! - The **measurement range**: poses farther from nominal are refused, so
//!   that a cross on the wrong part of a screen is never silently turned
//!   into a wrong pose.
//!
//! A beam's origin offset along its own axis is the same as a change of
//! l_i, and one across it is a constant shift of the hit point that
//! cancels in a deviation; so beam origins are taken at the fixture origin.

use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::image_from_screen::ImageFromScreen;
use super::{LaserCrossError, ScreenId};

/// File format version of [`LaserCrossRig`].
pub const RIG_FORMAT: u32 = 1;

/// One crossed-line beam of the fixture, as measured.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct BeamSpec {
    /// Tip of the beam axis from nominal, [towards u, towards v] (deg).
    pub axis_tilt_deg: [f64; 2],
    /// Roll of the first (horizontal) fan about the beam axis (deg).
    pub h_fan_roll_deg: f64,
    /// Roll of the second (vertical) fan about the beam axis (deg).
    pub v_fan_roll_deg: f64,
}

/// One reception screen with its camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScreenSpec {
    /// Distance l_i of the screen plane from the origin along the beam axis (mm).
    pub distance_mm: f64,
    /// Small rotation vector of the screen frame from nominal (deg).
    pub rotation_deg: [f64; 3],
    /// Screen coordinate origin relative to l_i e_i, along (u, v) (mm).
    pub offset_mm: [f64; 2],
    /// Half size of the active area along (u, v) around the origin (mm).
    pub half_extent_mm: [f64; 2],
    /// The camera's map from the screen (mm) to its image (px).
    pub image_from_screen: ImageFromScreen,
}

/// The poses the rig measures (relative to the nominal pose).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeasurementRange {
    /// Largest accepted translation component (mm).
    pub max_translation_mm: f64,
    /// Largest accepted Euler angle (deg).
    pub max_rotation_deg: f64,
}

/// The laser-cross rig: beams, screens and range (see the module doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LaserCrossRig {
    /// Format version, [`RIG_FORMAT`].
    pub format: u32,
    /// Beams X, Y, Z.
    pub beams: [BeamSpec; 3],
    /// Screens k, p, q (perpendicular to X, Y, Z).
    pub screens: [ScreenSpec; 3],
    /// The measurement range.
    pub range: MeasurementRange,
}

/// Default screen distance l_i (mm).
pub const DEFAULT_DISTANCE_MM: f64 = 300.0;
/// Default camera resolution (px).
pub const DEFAULT_IMAGE_SIZE_PX: (u32, u32) = (2448, 2048);
/// Default screen image scale (px/mm): a 2448 x 2048 (5 MP) camera sees a
/// 122 mm x 102 mm field, room for the 70 mm travel (±35 mm about the
/// nominal pose) and, separately, the ±5° rotations (±26 mm at 300 mm).
///
/// Why 5 MP at 20 px/mm and not a 1280 x 960 camera at a few px/mm: the
/// six hit coordinates determine the six pose components almost alone
/// (the line tilts are ten times weaker at 0.002°), and solving them
/// amplifies the screen noise σ_s by √(3/2) per pose component, so a
/// deviation (two poses) has σ_Δt = √3 σ_px / scale. For ≤ 1 µm at
/// σ_px = 0.01 px the scale must be ≥ 17.3 px/mm, and the 70 mm travel
/// must still fit on the screen.
pub const DEFAULT_PX_PER_MM: f64 = 20.0;

impl LaserCrossRig {
    /// A perfect rig: orthogonal beams and fans, square-on distortion-free
    /// cameras at `px_per_mm`, all screens at `distance_mm`.
    pub fn ideal(distance_mm: f64, px_per_mm: f64) -> Self {
        let (w, h) = DEFAULT_IMAGE_SIZE_PX;
        let screen = ScreenSpec {
            distance_mm,
            rotation_deg: [0.0; 3],
            offset_mm: [0.0; 2],
            half_extent_mm: [(w as f64 / 2.0) / px_per_mm, (h as f64 / 2.0) / px_per_mm],
            image_from_screen: ImageFromScreen::square_on(w, h, px_per_mm),
        };
        Self {
            format: RIG_FORMAT,
            beams: Default::default(),
            screens: [screen.clone(), screen.clone(), screen],
            range: MeasurementRange {
                max_translation_mm: 60.0,
                max_rotation_deg: 8.0,
            },
        }
    }

    /// The default rig: [`LaserCrossRig::ideal`] at the default geometry.
    pub fn default_rig() -> Self {
        Self::ideal(DEFAULT_DISTANCE_MM, DEFAULT_PX_PER_MM)
    }

    /// The screen distances (l_x, l_y, l_z) in mm.
    pub fn distances_mm(&self) -> [f64; 3] {
        [
            self.screens[0].distance_mm,
            self.screens[1].distance_mm,
            self.screens[2].distance_mm,
        ]
    }

    /// Checks the description and derives the vectors of the model.
    pub fn geometry(&self) -> Result<RigGeometry, LaserCrossError> {
        if self.format != RIG_FORMAT {
            return Err(LaserCrossError::InvalidRig(format!(
                "format {} is not supported (expected {RIG_FORMAT})",
                self.format
            )));
        }
        let r = self.range;
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !positive(r.max_translation_mm)
            || !positive(r.max_rotation_deg)
            || r.max_rotation_deg >= 45.0
        {
            return Err(LaserCrossError::InvalidRig(
                "measurement range must be positive (rotation below 45°)".into(),
            ));
        }
        let mut beams = [BeamGeometry::default(); 3];
        let mut screens = [ScreenGeometry::default(); 3];
        for id in ScreenId::ALL {
            let i = id.index();
            let (e, u, v) = nominal_axes(i);
            let b = &self.beams[i];
            let angles = [
                b.axis_tilt_deg[0],
                b.axis_tilt_deg[1],
                b.h_fan_roll_deg,
                b.v_fan_roll_deg,
            ];
            if !angles.iter().all(|a| a.is_finite() && a.abs() < 10.0) {
                return Err(LaserCrossError::InvalidRig(format!(
                    "beam of screen {id}: misalignment angles must be finite and below 10°"
                )));
            }
            let d = (e
                + u * b.axis_tilt_deg[0].to_radians().tan()
                + v * b.axis_tilt_deg[1].to_radians().tan())
            .normalize();
            let (sh, ch) = b.h_fan_roll_deg.to_radians().sin_cos();
            let (sv, cv) = b.v_fan_roll_deg.to_radians().sin_cos();
            let h_spread = perpendicular_to(u * ch + v * sh, d);
            let v_spread = perpendicular_to(v * cv - u * sv, d);
            beams[i] = BeamGeometry {
                direction: d,
                h_fan_normal: d.cross(&h_spread).normalize(),
                v_fan_normal: d.cross(&v_spread).normalize(),
            };

            let s = &self.screens[i];
            let numbers = [
                s.distance_mm,
                s.rotation_deg[0],
                s.rotation_deg[1],
                s.rotation_deg[2],
                s.offset_mm[0],
                s.offset_mm[1],
                s.half_extent_mm[0],
                s.half_extent_mm[1],
            ];
            if !numbers.iter().all(|x| x.is_finite()) {
                return Err(LaserCrossError::InvalidRig(format!(
                    "screen {id}: a number is not finite"
                )));
            }
            if s.distance_mm <= 0.0 {
                return Err(LaserCrossError::InvalidRig(format!(
                    "screen {id}: distance {} mm must be positive",
                    s.distance_mm
                )));
            }
            if s.half_extent_mm[0] <= 0.0 || s.half_extent_mm[1] <= 0.0 {
                return Err(LaserCrossError::InvalidRig(format!(
                    "screen {id}: active area is empty"
                )));
            }
            let rv = Vector3::from(s.rotation_deg).map(f64::to_radians);
            if rv.norm() > 45f64.to_radians() {
                return Err(LaserCrossError::InvalidRig(format!(
                    "screen {id}: rotation from nominal above 45°"
                )));
            }
            s.image_from_screen
                .validate()
                .map_err(|m| LaserCrossError::InvalidRig(format!("screen {id}: {m}")))?;
            let q = UnitQuaternion::from_scaled_axis(rv);
            let (su, sv_, sn) = (q * u, q * v, q * e);
            screens[i] = ScreenGeometry {
                origin: e * s.distance_mm + su * s.offset_mm[0] + sv_ * s.offset_mm[1],
                u: su,
                v: sv_,
                normal: sn,
                half_extent_mm: s.half_extent_mm,
            };
        }
        Ok(RigGeometry {
            beams,
            screens,
            range: self.range,
        })
    }
}

/// The nominal beam axis e_i and the screen's in-plane axes (u_i, v_i),
/// cyclic: (X; Y, Z), (Y; Z, X), (Z; X, Y).
pub fn nominal_axes(i: usize) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let axis = |k: usize| {
        let mut a = Vector3::zeros();
        a[k % 3] = 1.0;
        a
    };
    (axis(i), axis(i + 1), axis(i + 2))
}

fn perpendicular_to(a: Vector3<f64>, d: Vector3<f64>) -> Vector3<f64> {
    (a - d * a.dot(&d)).normalize()
}

/// A beam in the fixture frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BeamGeometry {
    /// Unit beam direction.
    pub direction: Vector3<f64>,
    /// Unit normal of the first (horizontal) fan plane.
    pub h_fan_normal: Vector3<f64>,
    /// Unit normal of the second (vertical) fan plane.
    pub v_fan_normal: Vector3<f64>,
}

/// A screen in the measurement frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ScreenGeometry {
    /// The screen coordinate origin (mm).
    pub origin: Vector3<f64>,
    /// Unit in-plane axis u.
    pub u: Vector3<f64>,
    /// Unit in-plane axis v.
    pub v: Vector3<f64>,
    /// Unit normal.
    pub normal: Vector3<f64>,
    /// Active half size along (u, v) (mm).
    pub half_extent_mm: [f64; 2],
}

/// The validated rig as vectors, ready for the forward model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigGeometry {
    /// Beams X, Y, Z in the fixture frame.
    pub beams: [BeamGeometry; 3],
    /// Screens k, p, q in the measurement frame.
    pub screens: [ScreenGeometry; 3],
    /// The measurement range.
    pub range: MeasurementRange,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ideal_rig_has_orthonormal_beams_and_screens() {
        let g = LaserCrossRig::default_rig().geometry().unwrap();
        for i in 0..3 {
            let (e, u, v) = nominal_axes(i);
            assert!((g.beams[i].direction - e).norm() < 1e-15);
            // h fan spreads along u, so its normal is e × u = v.
            assert!((g.beams[i].h_fan_normal - v).norm() < 1e-15);
            assert!((g.beams[i].v_fan_normal + u).norm() < 1e-15);
            assert!((g.screens[i].origin - e * DEFAULT_DISTANCE_MM).norm() < 1e-12);
            assert!((g.screens[i].normal - e).norm() < 1e-15);
        }
    }

    #[test]
    fn misalignment_angles_are_applied_as_described() {
        let mut rig = LaserCrossRig::default_rig();
        rig.beams[0].axis_tilt_deg = [0.1, -0.2];
        rig.beams[0].h_fan_roll_deg = 0.3;
        rig.beams[0].v_fan_roll_deg = -0.1;
        let g = rig.geometry().unwrap();
        let b = g.beams[0];
        // Tip towards u (= Y on the X beam) by 0.1°, towards v (= Z) by −0.2°.
        assert!((b.direction.y / b.direction.x - 0.1f64.to_radians().tan()).abs() < 1e-15);
        assert!((b.direction.z / b.direction.x + 0.2f64.to_radians().tan()).abs() < 1e-15);
        // Both fan planes contain the beam.
        assert!(b.h_fan_normal.dot(&b.direction).abs() < 1e-15);
        assert!(b.v_fan_normal.dot(&b.direction).abs() < 1e-15);
        // The fans are 0.4° from perpendicular (to first order in the tips).
        let between = b
            .h_fan_normal
            .dot(&b.v_fan_normal)
            .abs()
            .asin()
            .to_degrees();
        assert!((between - 0.4).abs() < 1e-3, "{between}");
    }

    #[test]
    fn bad_rigs_are_refused_with_the_screen_named() {
        let mut rig = LaserCrossRig::default_rig();
        rig.screens[1].distance_mm = 0.0;
        let err = rig.geometry().unwrap_err();
        assert!(err.to_string().contains("p (Y beam)"), "{err}");
        let mut rig = LaserCrossRig::default_rig();
        rig.beams[2].h_fan_roll_deg = f64::NAN;
        assert!(rig
            .geometry()
            .unwrap_err()
            .to_string()
            .contains("q (Z beam)"));
        let mut rig = LaserCrossRig::default_rig();
        rig.format = 2;
        assert!(matches!(
            rig.geometry(),
            Err(LaserCrossError::InvalidRig(_))
        ));
    }

    #[test]
    fn the_rig_round_trips_through_ron() {
        let mut rig = LaserCrossRig::default_rig();
        rig.beams[1].axis_tilt_deg = [0.01, 0.02];
        let text = ron::ser::to_string_pretty(&rig, Default::default()).unwrap();
        let back: LaserCrossRig = ron::from_str(&text).unwrap();
        assert_eq!(back, rig);
    }
}
