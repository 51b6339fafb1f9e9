//! The virtual laser-cross rig of seed 000: the fixture with its three
//! crossed-line beams, three screens with cameras, the calibration stages
//! and the reference instruments, with realistic systematic errors.
//!
//! # What differs from the pipeline's model
//!
//! The pipeline measures with a [`LaserCrossRig`] it *believes* (the
//! `nominal` rig here: orthogonal beams, nominal l_i, a distortion-free
//! homography per camera). The virtual rig renders the crosses from a
//! `truth` that differs by [`RigErrors`]:
//!
//! - beam axis tips and fan rolls (the fixture's non-orthogonality);
//! - errors of l_x, l_y, l_z;
//! - screen rotations (mounting) and a bowed screen (not quite flat): the
//!   surface is w(a, b) = bow · ((a/A)² + (b/B)²) along the normal, with
//!   (A, B) the active half extent; the beam meets the surface (fixed-point
//!   iteration on the plane offset w), the fan lines leave it along
//!   n_local × R m (n_local the surface normal at the hit), and the cross's
//!   screen coordinates are the in-plane coordinates of the surface point
//!   (the grid is printed on the surface; the camera's view of a point w
//!   off the plane, a shift w · r / D at r from the camera axis and camera
//!   distance D, is neglected: ≤ 3 µm for w = 30 µm, r = 50 mm,
//!   D = 500 mm, and the same in the calibration images);
//! - per camera a residual lens distortion and a scale error of the
//!   homography (the grid pitch the calibration believed).
//!
//! [`RigErrors::typical`] is sized so that the uncompensated measurement
//! shows about the seed's raw error (Tables "Displacement calibration",
//! "Angle calibration": ±80 µm over 0–70 mm, ±40″ over ±5°); the tests
//! print the tables.
//!
//! # Stages and instruments
//!
//! A translation stage moves the fixture along one axis from its home at
//! −35 mm (so that 0–70 mm of travel is centred on the nominal pose), with
//! a positioning error and small pitch/yaw; a laser interferometer reads
//! the actual displacement to ±0.5 µm (uniform). A rotary stage turns the
//! fixture about one axis with a small wobble; a theodolite reads the
//! actual angle to ±0.5″ (uniform). Everything is seeded.

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector2, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::pipeline::lasercross::image_from_screen::{
    h_tilt_rad, v_tilt_rad, ImageCross, LensDistortion, ScreenCross,
};
use crate::pipeline::lasercross::inverse::{
    measure_deviation, CrossNoise, InverseOptions, PoseDeviation,
};
use crate::pipeline::lasercross::rig::{LaserCrossRig, RigGeometry};
use crate::pipeline::lasercross::rig_calibration::KnownPoseStation;
use crate::pipeline::lasercross::screen_calibration::DotCorrespondence;
use crate::pipeline::lasercross::{LaserCrossError, ScreenId};

/// The systematic differences between the believed and the actual rig.
#[derive(Debug, Clone, PartialEq)]
pub struct RigErrors {
    /// Beam axis tips [towards u, towards v] per beam (deg).
    pub beam_axis_tilt_deg: [[f64; 2]; 3],
    /// Fan rolls [h, v] per beam (deg).
    pub fan_roll_deg: [[f64; 2]; 3],
    /// Actual minus believed l_i (mm).
    pub distance_error_mm: [f64; 3],
    /// Screen rotation vectors in {Om} (deg): component i (along beam i) is
    /// the in-plane rotation of screen i, the other two tilt it.
    pub screen_rotation_deg: [[f64; 3]; 3],
    /// Screen bow: sag at the middle of an edge of the active area (mm).
    pub screen_bow_mm: [f64; 3],
    /// Residual lens distortion per camera.
    pub distortion: [LensDistortion; 3],
    /// Relative error of each homography's scale (actual/believed − 1).
    pub scale_error: [f64; 3],
}

impl RigErrors {
    /// No errors: truth = belief.
    pub fn none() -> Self {
        Self {
            beam_axis_tilt_deg: [[0.0; 2]; 3],
            fan_roll_deg: [[0.0; 2]; 3],
            distance_error_mm: [0.0; 3],
            screen_rotation_deg: [[0.0; 3]; 3],
            screen_bow_mm: [0.0; 3],
            distortion: [LensDistortion::default(); 3],
            scale_error: [0.0; 3],
        }
    }

    /// Errors of a carefully built but uncompensated rig: beams within
    /// 0.03°, fans within 0.05°, l_i within 0.8 mm, screens mounted within
    /// 0.015° in plane and 0.3° out of plane, 20–30 µm bow, a low-distortion
    /// lens (|k1| ≤ 0.008 over the 2448 px normalising length, ~0.4 px at
    /// the edge of the travel), grid pitch within 350 ppm.
    pub fn typical() -> Self {
        let d = |k1: f64, p1: f64, p2: f64| LensDistortion {
            k1,
            k2: 0.0,
            p1,
            p2,
            k3: 0.0,
        };
        Self {
            beam_axis_tilt_deg: [[0.02, -0.03], [-0.025, 0.015], [0.03, 0.02]],
            fan_roll_deg: [[0.04, -0.02], [-0.03, 0.05], [0.02, 0.03]],
            distance_error_mm: [0.75, 0.8, 0.7],
            screen_rotation_deg: [[0.012, 0.3, -0.2], [-0.25, -0.015, 0.3], [0.2, 0.25, 0.01]],
            screen_bow_mm: [0.02, 0.03, -0.025],
            distortion: [
                d(-0.007, 1e-5, -2e-5),
                d(-0.006, -2e-5, 1e-5),
                d(-0.008, 1e-5, 1e-5),
            ],
            scale_error: [-3e-4, -3.5e-4, -2.5e-4],
        }
    }

    /// The actual rig: `believed` with these errors applied (the bow is
    /// kept apart, see [`VirtualLaserCrossRig`]).
    pub fn apply(&self, believed: &LaserCrossRig) -> LaserCrossRig {
        let mut truth = believed.clone();
        for i in 0..3 {
            let b = &mut truth.beams[i];
            b.axis_tilt_deg[0] += self.beam_axis_tilt_deg[i][0];
            b.axis_tilt_deg[1] += self.beam_axis_tilt_deg[i][1];
            b.h_fan_roll_deg += self.fan_roll_deg[i][0];
            b.v_fan_roll_deg += self.fan_roll_deg[i][1];
            let s = &mut truth.screens[i];
            s.distance_mm += self.distance_error_mm[i];
            for k in 0..3 {
                s.rotation_deg[k] += self.screen_rotation_deg[i][k];
            }
            let camera = &mut s.image_from_screen;
            camera.distortion = self.distortion[i];
            // Scale about the image of the screen origin: H ← H · diag(1+e, 1+e, 1).
            for row in camera.homography.iter_mut() {
                row[0] *= 1.0 + self.scale_error[i];
                row[1] *= 1.0 + self.scale_error[i];
            }
        }
        truth
    }
}

/// The laser-cross rig with its truth, noise and instruments.
#[derive(Debug, Clone)]
pub struct VirtualLaserCrossRig {
    /// What the pipeline believes (use it for measuring).
    pub nominal: LaserCrossRig,
    /// The actual flat-screen geometry.
    pub truth: LaserCrossRig,
    /// Screen bows (mm), see [`RigErrors::screen_bow_mm`].
    pub screen_bow_mm: [f64; 3],
    /// Noise added to every observed cross.
    pub noise: CrossNoise,
    /// Interferometer accuracy: readings are off by a uniform error within ± this (mm).
    pub interferometer_accuracy_mm: f64,
    /// Theodolite accuracy: uniform within ± this (deg).
    pub theodolite_accuracy_deg: f64,
    truth_geometry: RigGeometry,
    rng: ChaCha8Rng,
}

/// One station of a stage sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepStation {
    /// The stage's commanded travel from its home (translation) or from the
    /// nominal pose (rotation).
    pub commanded: StageTravel,
    /// The reference instrument's reading of the travel (interferometer or
    /// theodolite).
    pub reference_reading: StageTravel,
    /// The actual fixture pose (ground truth).
    pub meas_from_fixture: Isometry3<f64>,
    /// The crosses the three cameras see (k, p, q), with noise.
    pub crosses: [Option<ImageCross>; 3],
}

/// Which stage made a sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StageMove {
    /// The translation stage (reading in mm).
    Translation,
    /// The rotary stage (reading in deg).
    Rotation,
}

/// A travel of one of the stages, with its unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StageTravel {
    /// A translation stage travel (mm).
    TranslationMm(f64),
    /// A rotary stage angle (deg).
    RotationDeg(f64),
}

impl StageTravel {
    /// The stage that moves this way.
    pub fn stage(self) -> StageMove {
        match self {
            StageTravel::TranslationMm(_) => StageMove::Translation,
            StageTravel::RotationDeg(_) => StageMove::Rotation,
        }
    }

    /// The number, in mm for a translation and deg for a rotation.
    pub fn value(self) -> f64 {
        match self {
            StageTravel::TranslationMm(v) | StageTravel::RotationDeg(v) => v,
        }
    }

    /// `self − other`, or `None` when they are travels of different stages.
    pub fn minus(self, other: StageTravel) -> Option<StageTravel> {
        match (self, other) {
            (StageTravel::TranslationMm(a), StageTravel::TranslationMm(b)) => {
                Some(StageTravel::TranslationMm(a - b))
            }
            (StageTravel::RotationDeg(a), StageTravel::RotationDeg(b)) => {
                Some(StageTravel::RotationDeg(a - b))
            }
            _ => None,
        }
    }
}

/// The axis a stage moves along or about, in the measurement frame {Om}.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StageAxis {
    /// x (translation along it; rotation α about it).
    X,
    /// y (translation; rotation θ).
    Y,
    /// z (translation; rotation γ).
    Z,
}

impl StageAxis {
    /// X, Y and Z.
    pub const ALL: [StageAxis; 3] = [StageAxis::X, StageAxis::Y, StageAxis::Z];

    /// The component index: 0, 1 or 2.
    pub fn index(self) -> usize {
        match self {
            StageAxis::X => 0,
            StageAxis::Y => 1,
            StageAxis::Z => 2,
        }
    }
}

/// An axis index that is not 0 (X), 1 (Y) or 2 (Z).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("stage axis {axis} is not 0 (X), 1 (Y) or 2 (Z)")]
pub struct BadStageAxis {
    /// The index given.
    pub axis: usize,
}

impl TryFrom<usize> for StageAxis {
    type Error = BadStageAxis;

    fn try_from(axis: usize) -> Result<Self, Self::Error> {
        StageAxis::ALL
            .get(axis)
            .copied()
            .ok_or(BadStageAxis { axis })
    }
}

impl SweepStation {
    /// The pose as the calibration knows it: the stage's nominal home and
    /// the reference instrument's reading along or about `axis` (the
    /// stage's positioning error is in the reading; its wobble is not
    /// known to anyone).
    pub fn known_pose(&self, axis: StageAxis) -> Isometry3<f64> {
        let axis = axis.index();
        match self.reference_reading {
            StageTravel::TranslationMm(reading_mm) => {
                let mut t = Vector3::zeros();
                t[axis] = STAGE_HOME_MM + reading_mm;
                Isometry3::from_parts(Translation3::from(t), UnitQuaternion::identity())
            }
            StageTravel::RotationDeg(reading_deg) => {
                let mut e = Vector3::zeros();
                e[axis] = reading_deg.to_radians();
                Isometry3::from_parts(
                    Translation3::identity(),
                    UnitQuaternion::from_euler_angles(e.x, e.y, e.z),
                )
            }
        }
    }

    /// This station as an input of the rig-constant calibration.
    pub fn known_pose_station(&self, axis: StageAxis) -> KnownPoseStation {
        KnownPoseStation {
            meas_from_fixture: self.known_pose(axis),
            crosses: self.crosses,
        }
    }
}

/// One row of a calibration table (seed 000, "System Calibration"): the
/// reference instrument's travel from the first station against the rig's
/// measured deviation — the (X_i, ΔS_i) pairs a compensation model is
/// built from.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationRow {
    /// Travel read by the reference instrument.
    pub reference: StageTravel,
    /// The same component measured by the rig.
    pub measured: StageTravel,
    /// measured − reference.
    pub error: StageTravel,
    /// The full measured deviation.
    pub deviation: PoseDeviation,
}

/// Why a calibration table could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationTableError {
    /// The stations were not all moved by the same stage.
    #[error(
        "station {station} was moved by the {found:?} stage, the first by the {first:?} stage"
    )]
    MixedStages {
        /// Index of the first station of another stage.
        station: usize,
        /// The first station's stage.
        first: StageMove,
        /// The stage of station `station`.
        found: StageMove,
    },
    /// A deviation could not be measured.
    #[error(transparent)]
    Measurement(#[from] LaserCrossError),
}

/// Measures every station of a sweep against its first station with the
/// believed `rig` and compares with the reference instrument.
pub fn calibration_table(
    rig: &LaserCrossRig,
    stations: &[SweepStation],
    axis: StageAxis,
    noise: &CrossNoise,
) -> Result<Vec<CalibrationRow>, CalibrationTableError> {
    let Some(first) = stations.first() else {
        return Ok(Vec::new());
    };
    let k = axis.index();
    stations
        .iter()
        .enumerate()
        .skip(1)
        .map(|(i, s)| {
            let reference = s.reference_reading.minus(first.reference_reading).ok_or(
                CalibrationTableError::MixedStages {
                    station: i,
                    first: first.reference_reading.stage(),
                    found: s.reference_reading.stage(),
                },
            )?;
            let deviation = measure_deviation(
                rig,
                &first.crosses,
                &s.crosses,
                noise,
                &InverseOptions::default(),
            )?;
            let (measured, error) = match reference {
                StageTravel::TranslationMm(r) => {
                    let m = deviation.translation_mm[k];
                    (
                        StageTravel::TranslationMm(m),
                        StageTravel::TranslationMm(m - r),
                    )
                }
                StageTravel::RotationDeg(r) => {
                    let m = deviation.rotation_deg[k];
                    (StageTravel::RotationDeg(m), StageTravel::RotationDeg(m - r))
                }
            };
            Ok(CalibrationRow {
                reference,
                measured,
                error,
                deviation,
            })
        })
        .collect()
}

/// Distance of the translation stage's home from the nominal pose (mm).
pub const STAGE_HOME_MM: f64 = -35.0;

impl VirtualLaserCrossRig {
    /// A virtual rig believed to be `nominal`, actually `errors` off it.
    pub fn new(
        nominal: LaserCrossRig,
        errors: &RigErrors,
        noise: CrossNoise,
        seed: u64,
    ) -> Result<Self, LaserCrossError> {
        let truth = errors.apply(&nominal);
        let truth_geometry = truth.geometry()?;
        nominal.geometry()?;
        Ok(Self {
            nominal,
            truth,
            screen_bow_mm: errors.screen_bow_mm,
            noise,
            interferometer_accuracy_mm: 0.5e-3,
            theodolite_accuracy_deg: 0.5 / 3600.0,
            truth_geometry,
            rng: ChaCha8Rng::seed_from_u64(seed),
        })
    }

    /// The default rig with [`RigErrors::typical`] and the default noise.
    pub fn typical(seed: u64) -> Result<Self, LaserCrossError> {
        Self::new(
            LaserCrossRig::default_rig(),
            &RigErrors::typical(),
            CrossNoise::default(),
            seed,
        )
    }

    /// [`Self::typical`] with each camera's lens known to the rig file (as
    /// a dot-grid screen calibration gives it): the believed rig declares
    /// the lens distortion the truth has, so the image chain, which
    /// undistorts the stripes before fitting, measures through it; the
    /// other systematic errors stay unknown. The virtual fixture's image
    /// meter and cameras use this rig.
    pub fn typical_with_known_lenses(seed: u64) -> Result<Self, LaserCrossError> {
        let errors = RigErrors::typical();
        let mut believed = LaserCrossRig::default_rig();
        for (screen, lens) in believed.screens.iter_mut().zip(errors.distortion) {
            screen.image_from_screen.distortion = lens;
        }
        Self::new(believed, &errors, CrossNoise::default(), seed)
    }

    /// The actual crosses on the screens (noise-free) for a fixture pose.
    pub fn screen_crosses(
        &self,
        meas_from_fixture: &Isometry3<f64>,
    ) -> Result<[ScreenCross; 3], LaserCrossError> {
        let rotation = *meas_from_fixture.rotation.to_rotation_matrix().matrix();
        let t = meas_from_fixture.translation.vector;
        let mut out = [ScreenCross::ZERO; 3];
        for id in ScreenId::ALL {
            out[id.index()] = self.bowed_cross(id, &rotation, &t)?;
        }
        Ok(out)
    }

    /// The beam and fan lines on the bowed screen (see the module doc).
    fn bowed_cross(
        &self,
        screen: ScreenId,
        rotation: &Matrix3<f64>,
        t: &Vector3<f64>,
    ) -> Result<ScreenCross, LaserCrossError> {
        let i = screen.index();
        let g = &self.truth_geometry;
        let (beam, plane) = (&g.beams[i], &g.screens[i]);
        let [ha, hb] = plane.half_extent_mm;
        let bow = self.screen_bow_mm[i];
        let sag = |a: f64, b: f64| bow * ((a / ha).powi(2) + (b / hb).powi(2));
        let d = rotation * beam.direction;
        let cos_incidence = plane.normal.dot(&d);
        if cos_incidence < 0.26 {
            return Err(LaserCrossError::GrazingBeam {
                screen,
                angle_deg: cos_incidence.clamp(-1.0, 1.0).acos().to_degrees(),
            });
        }
        let (mut a, mut b, mut w) = (0.0, 0.0, 0.0);
        for _ in 0..8 {
            let s = (plane.normal.dot(&(plane.origin - t)) + w) / cos_incidence;
            let offset = t + d * s - plane.origin;
            a = plane.u.dot(&offset);
            b = plane.v.dot(&offset);
            w = sag(a, b);
        }
        let local_normal = (plane.normal
            - plane.u * (2.0 * bow * a / (ha * ha))
            - plane.v * (2.0 * bow * b / (hb * hb)))
            .normalize();
        let line = |m: &Vector3<f64>| {
            let l = local_normal.cross(&(rotation * m));
            Vector2::new(plane.u.dot(&l), plane.v.dot(&l))
        };
        let h = line(&beam.h_fan_normal);
        let v = line(&beam.v_fan_normal);
        if h.norm() < 1e-6 || v.norm() < 1e-6 {
            return Err(LaserCrossError::FanParallel {
                screen,
                line: "horizontal or vertical",
            });
        }
        let cross = ScreenCross {
            center_mm: [a, b],
            h_tilt_rad: h_tilt_rad(h),
            v_tilt_rad: v_tilt_rad(v),
        };
        crate::pipeline::lasercross::forward::check_on_screen(g, screen, &cross)?;
        Ok(cross)
    }

    /// The crosses as the three cameras see them, noise-free: per screen
    /// the centre (px), the horizontal stripe's angle from +x and the
    /// vertical stripe's angle from +y (deg) — the input of the stripe
    /// renderer.
    pub fn image_crosses_exact(
        &self,
        meas_from_fixture: &Isometry3<f64>,
    ) -> Result<[ImageCross; 3], LaserCrossError> {
        let screen = self.screen_crosses(meas_from_fixture)?;
        let mut out = [ImageCross {
            center_px: [0.0; 2],
            h_angle_deg: 0.0,
            v_angle_deg: 0.0,
        }; 3];
        for id in ScreenId::ALL {
            let camera = &self.truth.screens[id.index()].image_from_screen;
            out[id.index()] = camera.image_cross_from_screen(id, &screen[id.index()])?;
        }
        Ok(out)
    }

    /// The crosses the cameras see, with the cross noise added (what the
    /// stripe module would report).
    pub fn observe(
        &mut self,
        meas_from_fixture: &Isometry3<f64>,
    ) -> Result<[Option<ImageCross>; 3], LaserCrossError> {
        let exact = self.image_crosses_exact(meas_from_fixture)?;
        let c = Normal::new(0.0, self.noise.center_sigma_px)
            .map_err(|e| LaserCrossError::InvalidRig(e.to_string()))?;
        let t = Normal::new(0.0, self.noise.tilt_sigma_deg)
            .map_err(|e| LaserCrossError::InvalidRig(e.to_string()))?;
        let rng = &mut self.rng;
        Ok(exact.map(|x| {
            Some(ImageCross {
                center_px: [
                    x.center_px[0] + c.sample(rng),
                    x.center_px[1] + c.sample(rng),
                ],
                h_angle_deg: x.h_angle_deg + t.sample(rng),
                v_angle_deg: x.v_angle_deg + t.sample(rng),
            })
        }))
    }

    /// The dot-grid image of a screen as target localization would report
    /// it: a grid of `pitch_mm` over the screen's active area (dots whose
    /// image falls off the camera are left out), every dot centre with
    /// Gaussian noise of `sigma_px`. The grid is printed on the (bowed)
    /// surface at its nominal positions.
    pub fn dot_grid(
        &mut self,
        screen: ScreenId,
        pitch_mm: f64,
        sigma_px: f64,
    ) -> Result<Vec<DotCorrespondence>, LaserCrossError> {
        if !(pitch_mm.is_finite() && pitch_mm > 0.0) {
            return Err(LaserCrossError::Calibration(
                "grid pitch must be positive".into(),
            ));
        }
        let noise = Normal::new(0.0, sigma_px.max(0.0))
            .map_err(|e| LaserCrossError::Calibration(e.to_string()))?;
        let s = &self.truth.screens[screen.index()];
        let camera = &s.image_from_screen;
        let [ha, hb] = s.half_extent_mm;
        let (na, nb) = (
            (ha / pitch_mm).floor() as i64,
            (hb / pitch_mm).floor() as i64,
        );
        let mut dots = Vec::new();
        for i in -na..=na {
            for j in -nb..=nb {
                let p = Vector2::new(i as f64 * pitch_mm, j as f64 * pitch_mm);
                let Some(x) = camera.image_from_screen(p) else {
                    continue;
                };
                if !camera.contains(x) {
                    continue;
                }
                dots.push(DotCorrespondence {
                    screen_mm: [p.x, p.y],
                    image_px: [
                        x.x + noise.sample(&mut self.rng),
                        x.y + noise.sample(&mut self.rng),
                    ],
                });
            }
        }
        Ok(dots)
    }

    /// Moves the fixture with the translation stage along `axis`
    /// to each travel in `travel_mm` (from the home at [`STAGE_HOME_MM`]),
    /// reading the interferometer and the cameras. The stage positions to
    /// ±1 µm and pitches/yaws by up to 2″ over the travel.
    pub fn translation_sweep(
        &mut self,
        axis: StageAxis,
        travel_mm: &[f64],
    ) -> Result<Vec<SweepStation>, LaserCrossError> {
        let axis = axis.index();
        let mut out = Vec::with_capacity(travel_mm.len());
        for &s in travel_mm {
            let actual = s + self.rng.random_range(-1e-3..1e-3);
            let mut t = Vector3::zeros();
            t[axis] = STAGE_HOME_MM + actual;
            let tilt = (2.0 / 3600.0f64).to_radians() * (s / 70.0);
            let mut wobble = Vector3::zeros();
            wobble[(axis + 1) % 3] = tilt;
            wobble[(axis + 2) % 3] = -0.5 * tilt;
            let pose = Isometry3::from_parts(
                Translation3::from(t),
                UnitQuaternion::from_scaled_axis(wobble),
            );
            let reading =
                actual + self.rng.random_range(-1.0..1.0) * self.interferometer_accuracy_mm;
            let crosses = self.observe(&pose)?;
            out.push(SweepStation {
                commanded: StageTravel::TranslationMm(s),
                reference_reading: StageTravel::TranslationMm(reading),
                meas_from_fixture: pose,
                crosses,
            });
        }
        Ok(out)
    }

    /// Turns the fixture with the rotary stage about `axis` to each
    /// angle in `angles_deg` (about the nominal pose), reading the
    /// theodolite and the cameras. The stage positions to ±2″ and wobbles
    /// by up to 1″.
    pub fn rotation_sweep(
        &mut self,
        axis: StageAxis,
        angles_deg: &[f64],
    ) -> Result<Vec<SweepStation>, LaserCrossError> {
        let axis = axis.index();
        let mut out = Vec::with_capacity(angles_deg.len());
        for &angle in angles_deg {
            let actual = angle + self.rng.random_range(-2.0..2.0) / 3600.0;
            let mut euler = Vector3::zeros();
            euler[axis] = actual.to_radians();
            euler[(axis + 1) % 3] = (1.0 / 3600.0f64).to_radians() * (angle / 5.0);
            let pose = Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_euler_angles(euler.x, euler.y, euler.z),
            );
            let reading = actual + self.rng.random_range(-1.0..1.0) * self.theodolite_accuracy_deg;
            let crosses = self.observe(&pose)?;
            out.push(SweepStation {
                commanded: StageTravel::RotationDeg(angle),
                reference_reading: StageTravel::RotationDeg(reading),
                meas_from_fixture: pose,
                crosses,
            });
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests;
