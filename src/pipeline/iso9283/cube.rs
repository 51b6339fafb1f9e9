//! The ISO 9283 test cube and the P1–P5 cycle plan (ISO 9283:1998 clause 6 test conditions,
//! §7.2; seed 000, "End-Effector Pose Repeatability Test").
//!
//! # Layout
//!
//! ISO 9283 places a cube of maximum volume in the part of the workspace
//! with the greatest anticipated use, with edges parallel to the base
//! frame. Its corners are C1..C8; the test plane is the diagonal plane
//! C1–C2–C7–C8, which contains two opposite parallel edges (here the
//! bottom front edge C1–C2 at y⁻, z⁻ and the top back edge C7–C8 at
//! y⁺, z⁺, both along x). The plane is a rectangle a × a√2 whose diagonals
//! are space diagonals of the cube, of length a√3.
//!
//! - P1 is the cube centre (seed 000 labels it "P1 (Center)");
//! - P2..P5 lie on the plane's diagonals at 10 % of the diagonal length
//!   from the corners C1, C2, C7, C8: P_k = C + 0.1 (C_opposite − C)
//!   = centre + 0.8 (C − centre).
//!
//! All points share one commanded tool orientation. One cycle visits
//! P1 → P2 → P3 → P4 → P5; a test repeats it n = 30 times (ISO 9283 and
//! the seed), at a recorded speed and load (the seed: full load, maximum
//! speed).
//!
//! # Cube size
//!
//! - [`CubeSize::EdgeMm`]: a user-given edge (only P1..P5 must be
//!   reachable: the corners themselves are never visited);
//! - [`CubeSize::Largest`]: the largest edge, up to a bound, for which all
//!   eight corners and the five points are reachable at the test
//!   orientation around the given centre (bisection on the edge; the
//!   reachable set of a 6R arm around a well-chosen centre is star-shaped
//!   enough for this to find the ISO cube).
//!
//! The centre is the caller's "frequently used part of the workspace"; the
//! virtual robots suggest one. Reachability is asked through [`ReachCheck`],
//! which a robot's kinematic model implements (inverse kinematics within
//! joint limits), so this file needs no robot model of its own.

use nalgebra::{Isometry3, Vector3};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::pipeline::geometry::pose::pose_from_xyz_abc;

/// Errors of test planning.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PlanError {
    /// A request field outside its range.
    #[error("bad test plan request: {0}")]
    BadRequest(String),
    /// A pose point the robot cannot reach at the test orientation.
    #[error("{point} at ({x:.1}, {y:.1}, {z:.1}) mm is not reachable at the test orientation")]
    Unreachable {
        /// The point's label.
        point: String,
        /// Position x (mm).
        x: f64,
        /// Position y (mm).
        y: f64,
        /// Position z (mm).
        z: f64,
    },
    /// Not even a tiny cube around the centre is reachable.
    #[error("no reachable cube around the centre (is the centre inside the workspace?)")]
    NoReachableCube,
}

/// A kinematic model that says whether a flange pose is attainable.
pub trait ReachCheck {
    /// Whether `base_from_flange` is attainable within the joint limits.
    fn reachable(&self, base_from_flange: &Isometry3<f64>) -> bool;
}

/// How large the cube is.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum CubeSize {
    /// The largest reachable cube around the centre, edge at most this (mm).
    Largest {
        /// Upper bound of the edge (mm).
        max_edge_mm: f64,
    },
    /// A given edge (mm).
    EdgeMm(f64),
}

/// What the user asks for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TestPlanRequest {
    /// Cube centre in the base frame (mm): the frequently used part.
    pub centre_mm: Vector3<f64>,
    /// Cube size.
    pub size: CubeSize,
    /// Commanded tool orientation at every point, ZYX a, b, c (deg).
    pub orientation_abc_deg: Vector3<f64>,
    /// Cycles n (ISO 9283: 30).
    pub cycles: u32,
    /// Path speed (mm/s), recorded with the results.
    pub speed_mm_s: f64,
    /// Payload (kg), recorded with the results.
    pub load_kg: f64,
}

impl TestPlanRequest {
    /// Seed 000's test: the ISO layout in the largest reachable cube (up to
    /// `max_edge_mm`), 30 cycles, at the robot's maximum speed and rated
    /// (full) load. The seed gives no coordinates, so the cube follows ISO.
    pub fn seed_layout(
        centre_mm: Vector3<f64>,
        orientation_abc_deg: Vector3<f64>,
        max_speed_mm_s: f64,
        rated_load_kg: f64,
        max_edge_mm: f64,
    ) -> Self {
        Self {
            centre_mm,
            size: CubeSize::Largest { max_edge_mm },
            orientation_abc_deg,
            cycles: 30,
            speed_mm_s: max_speed_mm_s,
            load_kg: rated_load_kg,
        }
    }
}

/// One pose point of the plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannedPoint {
    /// Label "P1".."P5".
    pub label: String,
    /// Commanded position (mm, base frame).
    pub position_mm: Vector3<f64>,
    /// Commanded orientation a, b, c (deg).
    pub abc_deg: Vector3<f64>,
}

impl PlannedPoint {
    /// The commanded flange pose `base_from_flange`.
    pub fn base_from_flange(&self) -> Isometry3<f64> {
        pose_from_xyz_abc(self.position_mm, self.abc_deg)
    }
}

/// One move of the run: which point, in which cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct PlannedMove {
    /// Index into [`TestPlan::points`] (0 = P1).
    pub point_index: usize,
    /// Cycle, from 1.
    pub cycle: u32,
}

/// A planned ISO 9283 test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TestPlan {
    /// Cube centre (mm).
    pub cube_centre_mm: Vector3<f64>,
    /// Cube edge a (mm).
    pub cube_edge_mm: f64,
    /// Corners C1..C8 (mm): C1–C2 bottom front edge, C7–C8 top back edge.
    pub corners_mm: [Vector3<f64>; 8],
    /// P1..P5.
    pub points: Vec<PlannedPoint>,
    /// Cycles n.
    pub cycles: u32,
    /// Path speed (mm/s).
    pub speed_mm_s: f64,
    /// Payload (kg).
    pub load_kg: f64,
    /// The moves in execution order: P1..P5, n times.
    pub moves: Vec<PlannedMove>,
}

/// Corner sign patterns (x, y, z) of C1..C8. C1, C2, C7, C8 span the test
/// plane; the others complete the cube.
const CORNER_SIGNS: [[f64; 3]; 8] = [
    [-1.0, -1.0, -1.0],
    [1.0, -1.0, -1.0],
    [1.0, 1.0, -1.0],
    [-1.0, 1.0, -1.0],
    [-1.0, -1.0, 1.0],
    [1.0, -1.0, 1.0],
    [1.0, 1.0, 1.0],
    [-1.0, 1.0, 1.0],
];

/// The corners of which P2..P5 are 10 % of the diagonal away (C1, C2, C7, C8).
const PLANE_CORNERS: [usize; 4] = [0, 1, 6, 7];

fn corners(centre: &Vector3<f64>, edge_mm: f64) -> [Vector3<f64>; 8] {
    CORNER_SIGNS.map(|s| centre + 0.5 * edge_mm * Vector3::from(s))
}

fn points(centre: &Vector3<f64>, edge_mm: f64, abc: &Vector3<f64>) -> Vec<PlannedPoint> {
    let c = corners(centre, edge_mm);
    std::iter::once(*centre)
        .chain(
            PLANE_CORNERS
                .iter()
                .map(|&k| centre + 0.8 * (c[k] - centre)),
        )
        .enumerate()
        .map(|(i, position_mm)| PlannedPoint {
            label: format!("P{}", i + 1),
            position_mm,
            abc_deg: *abc,
        })
        .collect()
}

/// The first of the points and corners that is not reachable, if any.
fn first_unreachable(
    reach: &dyn ReachCheck,
    centre: &Vector3<f64>,
    edge_mm: f64,
    abc: &Vector3<f64>,
) -> Option<PlannedPoint> {
    let pts = points(centre, edge_mm, abc);
    let corner_pts = corners(centre, edge_mm)
        .into_iter()
        .enumerate()
        .map(|(k, p)| PlannedPoint {
            label: format!("C{}", k + 1),
            position_mm: p,
            abc_deg: *abc,
        });
    pts.into_iter()
        .chain(corner_pts)
        .find(|p| !reach.reachable(&p.base_from_flange()))
}

/// Plans an ISO 9283 test: the cube, P1..P5 and the cycle order, checked
/// for reachability on `reach`.
pub fn plan_test(request: &TestPlanRequest, reach: &dyn ReachCheck) -> Result<TestPlan, PlanError> {
    let bad = |m: String| Err(PlanError::BadRequest(m));
    let r = request;
    if r.centre_mm
        .iter()
        .chain(r.orientation_abc_deg.iter())
        .any(|v| !v.is_finite())
    {
        return bad("centre and orientation must be finite".into());
    }
    if r.cycles < 2 {
        return bad(format!("{} cycle(s); at least 2 are needed", r.cycles));
    }
    if !(r.speed_mm_s.is_finite() && r.speed_mm_s > 0.0) {
        return bad(format!("speed {} mm/s must be positive", r.speed_mm_s));
    }
    if !(r.load_kg.is_finite() && r.load_kg >= 0.0) {
        return bad(format!("load {} kg must be non-negative", r.load_kg));
    }
    let abc = r.orientation_abc_deg;
    let edge_mm = match r.size {
        CubeSize::EdgeMm(a) => {
            if !(a.is_finite() && a > 0.0) {
                return bad(format!("cube edge {a} mm must be positive"));
            }
            if let Some(p) = points(&r.centre_mm, a, &abc)
                .into_iter()
                .find(|p| !reach.reachable(&p.base_from_flange()))
            {
                return Err(PlanError::Unreachable {
                    point: p.label,
                    x: p.position_mm.x,
                    y: p.position_mm.y,
                    z: p.position_mm.z,
                });
            }
            a
        }
        CubeSize::Largest { max_edge_mm } => {
            if !(max_edge_mm.is_finite() && max_edge_mm > 1.0) {
                return bad(format!(
                    "largest edge bound {max_edge_mm} mm must exceed 1 mm"
                ));
            }
            largest_edge(reach, &r.centre_mm, &abc, max_edge_mm)?
        }
    };
    let moves = (1..=r.cycles)
        .flat_map(|cycle| (0..5).map(move |point_index| PlannedMove { point_index, cycle }))
        .collect();
    Ok(TestPlan {
        cube_centre_mm: r.centre_mm,
        cube_edge_mm: edge_mm,
        corners_mm: corners(&r.centre_mm, edge_mm),
        points: points(&r.centre_mm, edge_mm, &abc),
        cycles: r.cycles,
        speed_mm_s: r.speed_mm_s,
        load_kg: r.load_kg,
        moves,
    })
}

/// Bisection for the largest edge whose corners and points are reachable,
/// to 1 mm (a cube edge is not a metrological quantity; 1 mm is plenty).
fn largest_edge(
    reach: &dyn ReachCheck,
    centre: &Vector3<f64>,
    abc: &Vector3<f64>,
    max_edge_mm: f64,
) -> Result<f64, PlanError> {
    if first_unreachable(reach, centre, max_edge_mm, abc).is_none() {
        return Ok(max_edge_mm);
    }
    let (mut lo, mut hi) = (1.0, max_edge_mm);
    if first_unreachable(reach, centre, lo, abc).is_some() {
        return Err(PlanError::NoReachableCube);
    }
    while hi - lo > 1.0 {
        let mid = 0.5 * (lo + hi);
        if first_unreachable(reach, centre, mid, abc).is_none() {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(lo)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ball-shaped workspace of radius 1000 mm around the origin.
    struct Ball;
    impl ReachCheck for Ball {
        fn reachable(&self, p: &Isometry3<f64>) -> bool {
            p.translation.vector.norm() <= 1000.0
        }
    }

    fn request(size: CubeSize) -> TestPlanRequest {
        TestPlanRequest {
            centre_mm: Vector3::new(0.0, 0.0, 0.0),
            size,
            orientation_abc_deg: Vector3::new(180.0, 0.0, 0.0),
            cycles: 30,
            speed_mm_s: 1000.0,
            load_kg: 12.0,
        }
    }

    #[test]
    fn points_are_at_ten_percent_of_the_diagonal_from_the_corners() {
        let plan = plan_test(&request(CubeSize::EdgeMm(400.0)), &Ball).unwrap();
        assert_eq!(plan.points.len(), 5);
        assert_eq!(plan.points[0].position_mm, Vector3::zeros());
        let diagonal = 400.0 * 3f64.sqrt();
        for (p, &k) in plan.points[1..].iter().zip(&PLANE_CORNERS) {
            let from_corner = (p.position_mm - plan.corners_mm[k]).norm();
            assert!((from_corner - 0.1 * diagonal).abs() < 1e-9, "{}", p.label);
        }
        // P2..P5 and C1, C2, C7, C8 lie in one plane through the centre,
        // with normal (0, 1, −1)/√2 for this cube.
        let normal = Vector3::new(0.0, 1.0, -1.0).normalize();
        for p in &plan.points {
            assert!(p.position_mm.dot(&normal).abs() < 1e-9, "{}", p.label);
        }
        assert_eq!(plan.moves.len(), 150);
        assert_eq!(
            plan.moves[4],
            PlannedMove {
                point_index: 4,
                cycle: 1
            }
        );
        assert_eq!(
            plan.moves[5],
            PlannedMove {
                point_index: 0,
                cycle: 2
            }
        );
        assert_eq!((plan.speed_mm_s, plan.load_kg), (1000.0, 12.0));
    }

    #[test]
    fn largest_cube_in_a_ball_is_inscribed() {
        // Corners at distance a√3/2 from the centre: a = 2000/√3 ≈ 1154.7.
        let plan = plan_test(
            &request(CubeSize::Largest {
                max_edge_mm: 3000.0,
            }),
            &Ball,
        )
        .unwrap();
        assert!(
            (plan.cube_edge_mm - 2000.0 / 3f64.sqrt()).abs() < 1.0,
            "{}",
            plan.cube_edge_mm
        );
        let bounded = plan_test(&request(CubeSize::Largest { max_edge_mm: 500.0 }), &Ball).unwrap();
        assert_eq!(bounded.cube_edge_mm, 500.0);
    }

    #[test]
    fn unreachable_and_bad_requests_are_refused() {
        let e = plan_test(&request(CubeSize::EdgeMm(2400.0)), &Ball).unwrap_err();
        assert!(
            matches!(e, PlanError::Unreachable { ref point, .. } if point == "P2"),
            "{e}"
        );
        let mut far = request(CubeSize::Largest { max_edge_mm: 500.0 });
        far.centre_mm = Vector3::new(5000.0, 0.0, 0.0);
        assert_eq!(plan_test(&far, &Ball), Err(PlanError::NoReachableCube));
        for r in [
            TestPlanRequest {
                cycles: 1,
                ..request(CubeSize::EdgeMm(100.0))
            },
            TestPlanRequest {
                speed_mm_s: 0.0,
                ..request(CubeSize::EdgeMm(100.0))
            },
            TestPlanRequest {
                load_kg: f64::NAN,
                ..request(CubeSize::EdgeMm(100.0))
            },
            request(CubeSize::EdgeMm(-1.0)),
            request(CubeSize::Largest {
                max_edge_mm: f64::INFINITY,
            }),
            TestPlanRequest {
                centre_mm: Vector3::new(f64::NAN, 0.0, 0.0),
                ..request(CubeSize::EdgeMm(1.0))
            },
        ] {
            assert!(
                matches!(plan_test(&r, &Ball), Err(PlanError::BadRequest(_))),
                "{r:?}"
            );
        }
    }
}
