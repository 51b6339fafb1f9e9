//! Closed-form starting values for camera calibration: Zhang's method for
//! planar boards and the DLT with RQ decomposition for a non-planar point
//! set (seed 001 §3.2: OpenCV/Bouguet calibration of a 5x5x5 grid measured
//! by a laser tracker). Distortion is ignored here; the bundle adjustment
//! in `calibration.rs` estimates it and refines everything.
//!
//! # Non-planar: DLT + RQ
//!
//! With Hartley normalisation of both point sets (centroid to the origin,
//! mean distance √3 resp. √2), each correspondence gives two rows of
//! A p = 0 for the 12 entries of P (3x4) (Hartley & Zisserman, "Multiple
//! View Geometry", 2nd ed., §7.1). P = [M | p₄] is de-normalised and its
//! sign chosen so that the points have positive depth. M = K R by RQ
//! decomposition (computed as a QR of the row-reversed transpose), with the
//! signs fixed so diag K > 0; then t = K⁻¹ p₄. At least 6 points not on one
//! plane are needed.
//!
//! # Planar: Zhang
//!
//! Zhang, "A flexible new technique for camera calibration", IEEE PAMI
//! 22(11), 2000, §3.1 and Appendix B. Each view's homography H (board plane
//! → image, normalised DLT) gives two linear constraints v₁₂ᵀb = 0,
//! (v₁₁ − v₂₂)ᵀb = 0 on b = (B₁₁, B₁₂, B₂₂, B₁₃, B₂₃, B₃₃), B = K⁻ᵀK⁻¹;
//! the zero-skew constraint B₁₂ = 0 is added, so two views in general
//! position suffice. K follows from B in closed form (Zhang Appendix B),
//! each view's pose from r₁ = λK⁻¹h₁, r₂ = λK⁻¹h₂, r₃ = r₁ × r₂,
//! t = λK⁻¹h₃, then projected onto SO(3) by SVD. Image coordinates are
//! first scaled to O(1) (a diagonal similarity N, undone afterwards:
//! K = N⁻¹K'), which Zhang's paper omits but which keeps B well conditioned.
//!
//! A board need not lie in Z = 0 of its object frame: every planar view is
//! first expressed in its own plane frame (centroid and principal axes).

use nalgebra::{
    DMatrix, Isometry3, Matrix3, Matrix3x4, Point2, Point3, Rotation3, Translation3,
    UnitQuaternion, Vector3,
};

use super::calibration_error::CalibrationError;

/// The shape of one view's object points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ViewShape {
    /// All points on one plane: `plane_from_object` maps them to z = 0.
    Planar {
        /// Object frame → a frame whose z = 0 plane holds the points.
        plane_from_object: Isometry3<f64>,
    },
    /// Points spanning 3D.
    NonPlanar,
}

/// Classifies a view's object points: non-planar, planar, or refused
/// (fewer than 4 points, all on one line, or coincident).
pub fn view_shape(view: usize, object: &[Point3<f64>]) -> Result<ViewShape, CalibrationError> {
    if object.len() < 4 {
        return Err(CalibrationError::TooFewPoints {
            view,
            points: object.len(),
            needed: 4,
        });
    }
    let n = object.len() as f64;
    let centroid = object.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
    let scatter = object.iter().fold(Matrix3::zeros(), |a, p| {
        let d = p.coords - centroid;
        a + d * d.transpose()
    });
    let eig = scatter.symmetric_eigen();
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let sv = order.map(|k| eig.eigenvalues[k].max(0.0).sqrt());
    if sv[0] <= 0.0 || sv[1] <= 1e-6 * sv[0] {
        return Err(CalibrationError::Collinear { view });
    }
    if sv[2] > 1e-6 * sv[0] {
        return Ok(ViewShape::NonPlanar);
    }
    // Rows of plane_from_object's rotation: the two principal axes and the normal.
    let e1 = eig.eigenvectors.column(order[0]).into_owned();
    let e2 = eig.eigenvectors.column(order[1]).into_owned();
    let e3 = e1.cross(&e2);
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_rows(&[
        e1.transpose(),
        e2.transpose(),
        e3.transpose(),
    ]));
    let rotation = UnitQuaternion::from_rotation_matrix(&r);
    let plane_from_object =
        Isometry3::from_parts(Translation3::from(-(rotation * centroid)), rotation);
    Ok(ViewShape::Planar { plane_from_object })
}

/// Similarity that moves points to centroid 0 and mean distance `target`.
fn normalizer2(points: &[Point2<f64>]) -> Matrix3<f64> {
    let n = points.len() as f64;
    let c = points
        .iter()
        .fold(Vector3::zeros(), |a, p| a + Vector3::new(p.x, p.y, 0.0))
        / n;
    let mean = points
        .iter()
        .map(|p| (p.x - c.x).hypot(p.y - c.y))
        .sum::<f64>()
        / n;
    let s = std::f64::consts::SQRT_2 / mean.max(1e-300);
    Matrix3::new(s, 0.0, -s * c.x, 0.0, s, -s * c.y, 0.0, 0.0, 1.0)
}

/// The null vector of A (smallest eigenvector of AᵀA) — adequate for
/// normalised starting-value problems, which the bundle adjustment refines.
fn null_vector(a: &DMatrix<f64>) -> Vec<f64> {
    let eig = (a.transpose() * a).symmetric_eigen();
    let k = (0..eig.eigenvalues.len())
        .min_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]))
        .unwrap_or(0);
    eig.eigenvectors.column(k).iter().copied().collect()
}

/// The homography (plane (x, y) → pixel) of a planar view, by normalised DLT.
pub fn homography(plane: &[Point2<f64>], image: &[Point2<f64>]) -> Matrix3<f64> {
    let (ts, ti) = (normalizer2(plane), normalizer2(image));
    let mut a = DMatrix::zeros(2 * plane.len(), 9);
    for (k, (p, q)) in plane.iter().zip(image).enumerate() {
        let s = ts * Vector3::new(p.x, p.y, 1.0);
        let d = ti * Vector3::new(q.x, q.y, 1.0);
        for c in 0..3 {
            a[(2 * k, c)] = s[c];
            a[(2 * k, 6 + c)] = -d.x * s[c];
            a[(2 * k + 1, 3 + c)] = s[c];
            a[(2 * k + 1, 6 + c)] = -d.y * s[c];
        }
    }
    let h = null_vector(&a);
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    ti.try_inverse().unwrap_or_else(Matrix3::identity) * hn * ts
}

/// The projection matrix P (3x4, up to scale, sign: positive depths) of a
/// non-planar view by normalised DLT.
pub fn projection_dlt(object: &[Point3<f64>], image: &[Point2<f64>]) -> Matrix3x4<f64> {
    let n = object.len() as f64;
    let c = object.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
    let mean = object.iter().map(|p| (p.coords - c).norm()).sum::<f64>() / n;
    let s3 = 3f64.sqrt() / mean.max(1e-300);
    let t3 = nalgebra::Matrix4::new(
        s3,
        0.0,
        0.0,
        -s3 * c.x,
        0.0,
        s3,
        0.0,
        -s3 * c.y,
        0.0,
        0.0,
        s3,
        -s3 * c.z,
        0.0,
        0.0,
        0.0,
        1.0,
    );
    let t2 = normalizer2(image);
    let mut a = DMatrix::zeros(2 * object.len(), 12);
    for (k, (p, q)) in object.iter().zip(image).enumerate() {
        let x = t3 * p.to_homogeneous();
        let u = t2 * Vector3::new(q.x, q.y, 1.0);
        for col in 0..4 {
            a[(2 * k, col)] = x[col];
            a[(2 * k, 8 + col)] = -u.x * x[col];
            a[(2 * k + 1, 4 + col)] = x[col];
            a[(2 * k + 1, 8 + col)] = -u.y * x[col];
        }
    }
    let v = null_vector(&a);
    let pn = Matrix3x4::from_row_slice(&v);
    let mut p = t2.try_inverse().unwrap_or_else(Matrix3::identity) * pn * t3;
    let depth: f64 = object
        .iter()
        .map(|x| (p.row(2) * x.to_homogeneous())[0])
        .sum();
    if depth < 0.0 {
        p = -p;
    }
    p
}

/// RQ decomposition of P's left 3x3 block: K (upper triangular, positive
/// diagonal, K₂₂ = 1) and `camera_from_object`. `None` for a reflected
/// (det M < 0) or singular M.
pub fn decompose_projection(p: &Matrix3x4<f64>) -> Option<(Matrix3<f64>, Isometry3<f64>)> {
    let m = p.fixed_view::<3, 3>(0, 0).into_owned();
    if m.determinant() <= 0.0 {
        return None;
    }
    let flip = Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0);
    let qr = (flip * m).transpose().qr();
    let (q, r) = (qr.q(), qr.r());
    let mut k = flip * r.transpose() * flip;
    let mut rot = flip * q.transpose();
    let d = Matrix3::from_diagonal(&Vector3::new(
        k[(0, 0)].signum(),
        k[(1, 1)].signum(),
        k[(2, 2)].signum(),
    ));
    k *= d;
    rot = d * rot;
    if rot.determinant() < 0.0 || k[(2, 2)] <= 0.0 {
        return None;
    }
    let t = k.try_inverse()? * p.column(3);
    k /= k[(2, 2)];
    let rotation = UnitQuaternion::from_matrix(&rot);
    Some((k, Isometry3::from_parts(Translation3::from(t), rotation)))
}

/// The nearest rotation to a 3x3 matrix (SVD, det fixed to +1).
fn nearest_rotation(m: &Matrix3<f64>) -> UnitQuaternion<f64> {
    let svd = m.svd(true, true);
    match (svd.u, svd.v_t) {
        (Some(u), Some(v_t)) => {
            let d = (u * v_t).determinant().signum();
            let r = u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * v_t;
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r))
        }
        _ => UnitQuaternion::identity(),
    }
}

/// `camera_from_plane` of a board from its homography and K (Zhang §3.1).
pub fn pose_from_homography(k: &Matrix3<f64>, h: &Matrix3<f64>) -> Option<Isometry3<f64>> {
    let k_inv = k.try_inverse()?;
    let a = k_inv * h;
    let lambda = 1.0 / a.column(0).norm();
    let mut r1 = a.column(0) * lambda;
    let mut r2 = a.column(1) * lambda;
    let mut t = a.column(2) * lambda;
    if t.z < 0.0 {
        r1 = -r1;
        r2 = -r2;
        t = -t;
    }
    let r3 = r1.cross(&r2);
    let rotation = nearest_rotation(&Matrix3::from_columns(&[r1, r2, r3]));
    Some(Isometry3::from_parts(Translation3::from(t), rotation))
}

/// `camera_from_object` of a non-planar view with known K: DLT on
/// normalised coordinates K⁻¹(u, v, 1), then the nearest rotation.
pub fn pose_from_dlt(
    k: &Matrix3<f64>,
    object: &[Point3<f64>],
    image: &[Point2<f64>],
) -> Option<Isometry3<f64>> {
    let k_inv = k.try_inverse()?;
    let normalized: Vec<Point2<f64>> = image
        .iter()
        .map(|q| {
            let x = k_inv * Vector3::new(q.x, q.y, 1.0);
            Point2::new(x.x / x.z, x.y / x.z)
        })
        .collect();
    let p = projection_dlt(object, &normalized);
    let m = p.fixed_view::<3, 3>(0, 0).into_owned();
    let scale = m.svd(false, false).singular_values.mean();
    let rotation = nearest_rotation(&(m / scale));
    Some(Isometry3::from_parts(
        Translation3::from(p.column(3) / scale),
        rotation,
    ))
}

fn zhang_v(h: &Matrix3<f64>, i: usize, j: usize) -> [f64; 6] {
    let (hi, hj) = (h.column(i), h.column(j));
    [
        hi[0] * hj[0],
        hi[0] * hj[1] + hi[1] * hj[0],
        hi[1] * hj[1],
        hi[2] * hj[0] + hi[0] * hj[2],
        hi[2] * hj[1] + hi[1] * hj[2],
        hi[2] * hj[2],
    ]
}

/// K from the homographies of two or more planar views (Zhang, zero skew).
/// `None` if the views do not determine K (repeated or parallel boards).
pub fn zhang_intrinsics(
    homographies: &[Matrix3<f64>],
    width: u32,
    height: u32,
) -> Option<Matrix3<f64>> {
    let s = 2.0 / f64::from(width + height).max(1.0);
    let n = Matrix3::new(
        s,
        0.0,
        -s * f64::from(width) / 2.0,
        0.0,
        s,
        -s * f64::from(height) / 2.0,
        0.0,
        0.0,
        1.0,
    );
    let mut v = DMatrix::zeros(2 * homographies.len() + 1, 6);
    for (k, h) in homographies.iter().enumerate() {
        // The constraints are homogeneous in h₁, h₂ jointly (a rescaled
        // board plane), so balance them against h₃ before stacking:
        // otherwise mm-scaled board coordinates make the rows ~1e-6.
        let mut hn = n * h;
        let balance =
            2.0 * hn.column(2).norm() / (hn.column(0).norm() + hn.column(1).norm()).max(1e-300);
        for c in 0..2 {
            let col = hn.column(c) * balance;
            hn.set_column(c, &col);
        }
        let hn = hn / hn.norm();
        let (v12, v11, v22) = (zhang_v(&hn, 0, 1), zhang_v(&hn, 0, 0), zhang_v(&hn, 1, 1));
        for c in 0..6 {
            v[(2 * k, c)] = v12[c];
            v[(2 * k + 1, c)] = v11[c] - v22[c];
        }
    }
    v[(2 * homographies.len(), 1)] = 1.0;
    let eig = (v.transpose() * &v).symmetric_eigen();
    let mut order: Vec<usize> = (0..6).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    let top = eig.eigenvalues[order[5]];
    if eig.eigenvalues[order[1]] <= 1e-10 * top {
        return None;
    }
    let mut b: Vec<f64> = eig.eigenvectors.column(order[0]).iter().copied().collect();
    if b[0] < 0.0 {
        b.iter_mut().for_each(|x| *x = -*x);
    }
    let (b11, b12, b22, b13, b23, b33) = (b[0], b[1], b[2], b[3], b[4], b[5]);
    let den = b11 * b22 - b12 * b12;
    if den <= 0.0 || b11 <= 0.0 {
        return None;
    }
    let v0 = (b12 * b13 - b11 * b23) / den;
    let lambda = b33 - (b13 * b13 + v0 * (b12 * b13 - b11 * b23)) / b11;
    let alpha2 = lambda / b11;
    let beta2 = lambda * b11 / den;
    if !(alpha2 > 0.0 && beta2 > 0.0) {
        return None;
    }
    let (alpha, beta) = (alpha2.sqrt(), beta2.sqrt());
    let u0 = -b13 * alpha2 / lambda;
    let kn = Matrix3::new(alpha, 0.0, u0, 0.0, beta, v0, 0.0, 0.0, 1.0);
    let k = n.try_inverse()? * kn;
    k.iter().all(|x| x.is_finite()).then_some(k)
}

/// `camera_from_object` of one view with known K from ideal (undistorted)
/// pixels: the homography for a planar view, the DLT otherwise.
pub fn initial_pose(
    k: &Matrix3<f64>,
    view: usize,
    object: &[Point3<f64>],
    ideal_px: &[Point2<f64>],
) -> Result<Isometry3<f64>, CalibrationError> {
    let pose = match view_shape(view, object)? {
        ViewShape::Planar { plane_from_object } => {
            let plane: Vec<Point2<f64>> = object
                .iter()
                .map(|x| (plane_from_object * x).xy())
                .collect();
            pose_from_homography(k, &homography(&plane, ideal_px)).map(|c| c * plane_from_object)
        }
        ViewShape::NonPlanar if object.len() < 6 => {
            return Err(CalibrationError::TooFewPoints {
                view,
                points: object.len(),
                needed: 6,
            });
        }
        ViewShape::NonPlanar => pose_from_dlt(k, object, ideal_px),
    };
    pose.ok_or_else(|| {
        CalibrationError::Undetermined(format!("the pose of view {view} could not be initialised"))
    })
}
