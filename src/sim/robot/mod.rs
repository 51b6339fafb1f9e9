//! Robots: the virtual arms that implement [`crate::devices::Robot`].
//!
//! A robot here is what a metrology test sees of a controller (see
//! [`crate::devices::robot`]); where the flange really is only a measuring
//! system can tell, so the virtual robots ([`virtual_robot`]) also expose
//! that truth for the virtual measuring systems of the rig
//! ([`crate::sim::rig`]).
//!
//! - [`dh`]: DH forward kinematics, Jacobian, numerical inverse;
//! - [`models`]: UR5e and ABB IRB 2600 from published parameters;
//! - [`virtual_robot`]: the perturbed "actual" twin with repeatability
//!   scatter and thermal drift.

pub mod dh;
pub mod models;
pub mod virtual_robot;
