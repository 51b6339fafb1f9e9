//! The measurement core: every algorithm of the two seed papers, free of any
//! GUI, file dialog or global state. Functions take plain data and return
//! `Result`s with a typed error per module area; randomness is always seeded.
//!
//! # Conventions
//!
//! The same as `../shared/FORMATS.md`, everywhere in this module:
//!
//! | quantity | convention |
//! |---|---|
//! | length | millimetre, `f64` |
//! | angle | radians inside computations, degrees at the file/CLI edge (`*_deg`) |
//! | pixel coordinates | x = column, y = row, origin at the *centre* of the top-left pixel: pixel (row i, col j) covers [j-0.5, j+0.5] x [i-0.5, i+0.5] |
//! | image angle | from +x towards +y (clockwise as displayed) |
//! | transforms | `a_from_b` maps coordinates in frame b to frame a: p_a = R p_b + t |
//! | quaternions | Hamilton, (w, x, y, z) in files; a norm off by more than 1e-6 is an error |
//! | Euler a, b, c | about fixed X, Y, Z: R = Rz(c) Ry(b) Rx(a) (ISO 9283, seed 000) |
//! | camera | pinhole fx, fy, cx, cy with OpenCV distortion k1, k2, p1, p2, k3 |

pub mod binning;
pub mod compensation;
pub mod correction;
pub mod geometry;
pub mod handeye;
pub mod image;
pub mod iso9283;
pub mod lasercross;
pub mod levenberg_marquardt;
pub mod robust_stats;
pub mod stripe;
pub mod targets;
