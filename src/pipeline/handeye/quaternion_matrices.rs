//! Quaternion products as 4x4 matrices, for the linear quaternion methods
//! (Horaud–Dornaika, Chou–Kamel, Lu–Chou, Daniilidis).
//!
//! Quaternions here are plain 4-vectors in the order (w, x, y, z) (Hamilton,
//! w first, as in FORMATS.md). For p, q:
//!
//! p ⊗ q = L(p) q = R(q) p,
//!
//! L(p) = [[pw, −px, −py, −pz], [px, pw, −pz, py], [py, pz, pw, −px], [pz, −py, px, pw]],
//! R(q) = [[qw, −qx, −qy, −qz], [qx, qw, qz, −qy], [qy, −qz, qw, qx], [qz, qy, −qx, qw]].
//!
//! `q` and `−q` are the same rotation. An equation q_A ⊗ q_X = q_X ⊗ q_B only
//! holds with the signs of q_A and q_B chosen consistently (equal scalar
//! parts, since A and B rotate by the same angle); [`signed_pair`] picks them.
use nalgebra::{Matrix4, UnitQuaternion, Vector3, Vector4};

/// (w, x, y, z) of a unit quaternion.
pub(crate) fn wxyz(q: &UnitQuaternion<f64>) -> Vector4<f64> {
    Vector4::new(q.w, q.i, q.j, q.k)
}

/// The unit quaternion of a (w, x, y, z) 4-vector (normalised).
pub(crate) fn from_wxyz(v: &Vector4<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(v[0], v[1], v[2], v[3]))
}

/// A pure quaternion (0, v).
pub(crate) fn pure(v: &Vector3<f64>) -> Vector4<f64> {
    Vector4::new(0.0, v.x, v.y, v.z)
}

/// L(p): left multiplication by p.
pub(crate) fn left(p: &Vector4<f64>) -> Matrix4<f64> {
    let (w, x, y, z) = (p[0], p[1], p[2], p[3]);
    Matrix4::new(w, -x, -y, -z, x, w, -z, y, y, z, w, -x, z, -y, x, w)
}

/// R(q): right multiplication by q.
pub(crate) fn right(q: &Vector4<f64>) -> Matrix4<f64> {
    let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
    Matrix4::new(w, -x, -y, -z, x, w, z, -y, y, -z, w, x, z, y, -x, w)
}

/// The conjugate (w, −x, −y, −z).
pub(crate) fn conjugate(q: &Vector4<f64>) -> Vector4<f64> {
    Vector4::new(q[0], -q[1], -q[2], -q[3])
}

/// The quaternions of a motion pair with consistent signs: both scalar
/// parts non-negative. At a half-turn (both scalar parts ≈ 0) the sign is
/// not decided by w; then the vector parts' sign is left as nalgebra gives
/// it and the caller's equations (which hold for the true X only with one
/// choice) are the only arbiter — a half-turn motion is rare in a
/// calibration plan and is flagged by the diagnostics.
pub(crate) fn signed_pair(
    a: &UnitQuaternion<f64>,
    b: &UnitQuaternion<f64>,
) -> (Vector4<f64>, Vector4<f64>) {
    let mut qa = wxyz(a);
    let mut qb = wxyz(b);
    if qa[0] < 0.0 {
        qa = -qa;
    }
    if qb[0] < 0.0 {
        qb = -qb;
    }
    (qa, qb)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matrices_reproduce_the_hamilton_product() {
        let p = UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -0.2, 0.9));
        let q = UnitQuaternion::from_scaled_axis(Vector3::new(-1.1, 0.4, 0.2));
        let pq = wxyz(&(p * q));
        let via_left = left(&wxyz(&p)) * wxyz(&q);
        let via_right = right(&wxyz(&q)) * wxyz(&p);
        assert!(
            (via_left - pq).norm() < 1e-15,
            "L(p) q = {via_left}, p q = {pq}"
        );
        assert!(
            (via_right - pq).norm() < 1e-15,
            "R(q) p = {via_right}, p q = {pq}"
        );
        let back = from_wxyz(&conjugate(&wxyz(&p)));
        assert!(back.angle_to(&p.inverse()) < 1e-15);
        assert_eq!(pure(&Vector3::new(1.0, 2.0, 3.0))[0], 0.0);
    }

    #[test]
    fn signed_pair_has_non_negative_scalar_parts() {
        let a = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(-0.5, 0.5, 0.5, 0.5));
        let (qa, qb) = signed_pair(&a, &a);
        assert!(qa[0] > 0.0 && qb[0] > 0.0);
    }
}
