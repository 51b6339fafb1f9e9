//! Pose accuracy AP, APa, APb, APc of ISO 9283:1998 §7.2.1.
//!
//! # Model
//!
//! Accuracy is the difference between a commanded pose and the mean of the
//! attained poses when the pose is approached n times from the same
//! direction. It needs the commanded pose *in the measuring system's
//! frame*, i.e. the measuring system registered to the robot base (and the
//! tool frame known); without that registration only repeatability is
//! observable.
//!
//! # Equations (ISO 9283:1998 §7.2.1 "pose accuracy")
//!
//! - AP_p = √((x̄ − x_c)² + (ȳ − y_c)² + (z̄ − z_c)²), with components
//!   AP_x = x̄ − x_c, AP_y, AP_z;
//! - APa = ā − a_c, APb = b̄ − b_c, APc = c̄ − c_c, where ā, b̄, c̄ are the
//!   wrap-safe means of [`super::repeatability`] and each difference is
//!   wrapped to (−180°, 180°] so that a command of 180° and a mean of
//!   −179.99° give 0.01°, not −359.99°.
//!
//! Orientation accuracy as three Euler differences is ISO's definition;
//! it is meaningful only away from b = ±90°, where a and c separate.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::repeatability::PointRepeatability;
use super::{wrap_deg, Iso9283Error};

/// The ISO 9283 pose accuracy of one point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointAccuracy {
    /// The point's label.
    pub point: String,
    /// AP_p: distance of the barycentre from the commanded position (mm).
    pub ap_mm: f64,
    /// AP_x, AP_y, AP_z: barycentre minus commanded position (mm).
    pub ap_xyz_mm: Vector3<f64>,
    /// APa, APb, APc: mean angles minus commanded angles (deg, wrapped).
    pub ap_abc_deg: Vector3<f64>,
}

/// The accuracy of a point from its repeatability statistics (which hold
/// the barycentre and mean angles) and the commanded pose (position mm,
/// ZYX angles deg, in the measuring frame).
pub fn point_accuracy(
    repeatability: &PointRepeatability,
    commanded_position_mm: &Vector3<f64>,
    commanded_abc_deg: &Vector3<f64>,
) -> Result<PointAccuracy, Iso9283Error> {
    if commanded_position_mm
        .iter()
        .chain(commanded_abc_deg.iter())
        .any(|v| !v.is_finite())
    {
        return Err(Iso9283Error::BadParameter(format!(
            "point {}: the commanded pose is not finite",
            repeatability.point
        )));
    }
    let ap_xyz_mm = repeatability.barycenter_mm - commanded_position_mm;
    let d = repeatability.mean_abc_deg - commanded_abc_deg;
    Ok(PointAccuracy {
        point: repeatability.point.clone(),
        ap_mm: ap_xyz_mm.norm(),
        ap_xyz_mm,
        ap_abc_deg: d.map(wrap_deg),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::iso9283::{point_repeatability, Attained};

    #[test]
    fn accuracy_of_a_known_offset_and_an_angle_across_the_cut() {
        // Attained poses symmetric about (100.03, 200, 299.96): the
        // barycentre is exact, AP = √(0.03² + 0.04²) = 0.05 mm.
        let s: Vec<Attained> = [-1.0, 1.0]
            .iter()
            .enumerate()
            .map(|(j, sign)| Attained {
                cycle: j as u32 + 1,
                position_mm: Vector3::new(100.03 + sign * 0.01, 200.0, 299.96),
                abc_deg: Vector3::new(-179.995 + sign * 1e-3, 0.5, 90.0),
            })
            .collect();
        let r = point_repeatability("P3", &s).unwrap();
        let a = point_accuracy(
            &r,
            &Vector3::new(100.0, 200.0, 300.0),
            &Vector3::new(180.0, 0.5, 90.02),
        )
        .unwrap();
        assert!((a.ap_mm - 0.05).abs() < 1e-12, "{a:?}");
        assert!((a.ap_xyz_mm.z + 0.04).abs() < 1e-12);
        // −179.995 − 180 = −359.995 ≡ 0.005°.
        assert!((a.ap_abc_deg.x - 0.005).abs() < 1e-9, "{a:?}");
        assert!((a.ap_abc_deg.z + 0.02).abs() < 1e-9, "{a:?}");
        assert_eq!(a.point, "P3");
    }

    #[test]
    fn a_non_finite_command_is_refused() {
        let s = [0.0, 1.0].map(|x| Attained {
            cycle: x as u32 + 1,
            position_mm: Vector3::new(x, 0.0, 0.0),
            abc_deg: Vector3::zeros(),
        });
        let r = point_repeatability("P1", &s).unwrap();
        let e = point_accuracy(&r, &Vector3::new(0.0, f64::NAN, 0.0), &Vector3::zeros());
        assert!(matches!(e, Err(Iso9283Error::BadParameter(m)) if m.contains("P1")));
    }
}
