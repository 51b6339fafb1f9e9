//! Image sources of the rig factory for the image panels and the
//! laser-cross rig panel: the virtual laser-cross rig with its three
//! cameras (as `devices::CameraSource`s rendering the screens at the
//! fixture's current pose, and the dot-grid plates of the screen
//! calibration), the demo laser-cross image and the demo target frame, each
//! with the truth the renderer drew, as plain data.

use super::*;

use crate::devices::{CameraError, CameraInfo, CameraSource, Frame};
use crate::pipeline::image::GrayImage;
use crate::pipeline::lasercross::dot_grid::DotGridSpec;
use crate::pipeline::lasercross::image_from_screen::ImageFromScreen;
use crate::pipeline::lasercross::rig::LaserCrossRig;
use crate::pipeline::lasercross::ScreenId;
use crate::sim::ellipse_render::demo_target_frame;
use crate::sim::lasercross_images::{
    cross_scene, ideal_crosses_exact, render_scene, CrossLook, PoseScatter,
};
use crate::sim::lasercross_rig::VirtualLaserCrossRig;
use crate::sim::screen_dot_grid::{default_look, render_screen_dot_grid};
use crate::sim::stripe_render::{render_cross, CrossScene};

/// Why a virtual image source could not be built or render.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum VirtualSourceError {
    /// The renderer refused its scene.
    #[error("virtual image: {0}")]
    Render(String),
    /// The virtual laser-cross rig could not be set up.
    #[error("virtual laser-cross rig: {0}")]
    Rig(String),
}

/// The virtual clock of the laser-cross fixture: one visit of the taught
/// pose per second (s).
const VISIT_PERIOD_S: f64 = 1.0;

/// The exact geometry of a rendered laser cross (what the renderer drew).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrueCross {
    /// Centre x (px).
    pub center_x_px: f64,
    /// Centre y (px).
    pub center_y_px: f64,
    /// Horizontal line direction from +x (deg).
    pub h_angle_deg: f64,
    /// Vertical line direction from +y (deg).
    pub v_angle_deg: f64,
    /// Mean of the two (the FORMATS.md `angle_deg`).
    pub tilt_deg: f64,
}

/// A rendered laser-cross image with its truth.
#[derive(Debug, Clone)]
pub struct CrossImage {
    /// The camera image.
    pub image: GrayImage,
    /// The cross drawn.
    pub truth: TrueCross,
}

/// One target as the renderer drew it (the exact ellipse of its image).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrueTarget {
    /// Ellipse centre x (px).
    pub center_x_px: f64,
    /// Ellipse centre y (px).
    pub center_y_px: f64,
    /// Semi-major axis (px).
    pub semi_major_px: f64,
    /// Semi-minor axis (px).
    pub semi_minor_px: f64,
    /// Major-axis direction from +x (deg).
    pub angle_deg: f64,
}

/// A rendered frame of circular targets with its truth.
#[derive(Debug, Clone)]
pub struct TargetFrame {
    /// The camera image (2048x1536, 8 bit).
    pub image: GrayImage,
    /// Every target drawn.
    pub targets: Vec<TrueTarget>,
}

impl VirtualRig {
    /// The demo laser-cross image of the rig's seed: a saturated 8-bit
    /// 1280x960 cross near the image centre; `speckle_contrast` replaces
    /// the scene's laser speckle (relative rms gain) where given.
    pub fn cross_image(
        &self,
        speckle_contrast: Option<f64>,
    ) -> Result<CrossImage, VirtualSourceError> {
        let mut scene = CrossScene::typical(self.seed);
        if let Some(c) = speckle_contrast {
            scene.sensor.speckle_contrast = c;
        }
        let image = render_cross(&scene).map_err(|e| VirtualSourceError::Render(e.to_string()))?;
        let t = scene.truth();
        Ok(CrossImage {
            image,
            truth: TrueCross {
                center_x_px: t.center_x_px,
                center_y_px: t.center_y_px,
                h_angle_deg: t.h_angle_deg,
                v_angle_deg: t.v_angle_deg,
                tilt_deg: t.tilt_deg,
            },
        })
    }

    /// The demo frame of circular targets of the rig's seed: 30 ellipses
    /// of 6–18 px semi-major axis on a 6 x 5 jittered grid, blur σ 1 px,
    /// noise σ 2 gray levels.
    pub fn target_frame(&self) -> Result<TargetFrame, VirtualSourceError> {
        let (image, ellipses) =
            demo_target_frame(self.seed).map_err(|e| VirtualSourceError::Render(e.to_string()))?;
        Ok(TargetFrame {
            image,
            targets: ellipses
                .iter()
                .map(|e| TrueTarget {
                    center_x_px: e.x,
                    center_y_px: e.y,
                    semi_major_px: e.semi_major,
                    semi_minor_px: e.semi_minor,
                    angle_deg: e.angle_deg,
                })
                .collect(),
        })
    }

    /// The virtual laser-cross rig of the rig's seed: the default rig with
    /// typical systematic errors, its fixture returning to a taught pose
    /// again and again (2 µm, 1″ scatter and a slow drift), three 8-bit
    /// cameras with a saturated stripe.
    pub fn laser_cross(&self) -> Result<VirtualLaserCross, VirtualSourceError> {
        let rig = VirtualLaserCrossRig::typical_with_known_lenses(self.seed)
            .map_err(|e| VirtualSourceError::Rig(e.to_string()))?;
        let scatter = PoseScatter::typical(self.seed);
        let visit = FixtureVisit {
            index: 0,
            meas_from_fixture: scatter.pose(0),
        };
        Ok(VirtualLaserCross {
            rig,
            look: CrossLook::default(),
            scatter,
            seed: self.seed,
            visit: Arc::new(Mutex::new(visit)),
        })
    }
}

/// Where the fixture is: the visit number along its trajectory and the
/// actual pose of that visit.
#[derive(Debug, Clone, Copy)]
struct FixtureVisit {
    index: u64,
    meas_from_fixture: Isometry3<f64>,
}

fn lock_visit(visit: &Mutex<FixtureVisit>) -> FixtureVisit {
    // The state is one plain value, consistent after any completed write.
    *visit
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// The virtual laser-cross rig: the fixture (moved visit by visit), the
/// rig the measurement believes (calibrations replace its screen maps),
/// the truth it is rendered from, and its cameras.
///
/// A clone is a separate fixture (its own current visit), with cameras of
/// its own.
#[derive(Debug)]
pub struct VirtualLaserCross {
    rig: VirtualLaserCrossRig,
    look: CrossLook,
    scatter: PoseScatter,
    seed: u64,
    visit: Arc<Mutex<FixtureVisit>>,
}

impl Clone for VirtualLaserCross {
    fn clone(&self) -> Self {
        Self {
            rig: self.rig.clone(),
            look: self.look,
            scatter: self.scatter,
            seed: self.seed,
            visit: Arc::new(Mutex::new(lock_visit(&self.visit))),
        }
    }
}

impl VirtualLaserCross {
    /// The rig the measurement believes (nominal geometry, the screen maps
    /// of the last calibration).
    pub fn believed(&self) -> &LaserCrossRig {
        &self.rig.nominal
    }

    /// Stores a calibrated `image_from_screen` of `screen` in the believed rig.
    pub fn set_believed_map(&mut self, screen: ScreenId, map: ImageFromScreen) {
        self.rig.nominal.screens[screen.index()].image_from_screen = map;
    }

    /// The true `image_from_screen` of `screen`'s camera and the screen's
    /// active half extent (mm): what only the simulator knows.
    pub fn true_map(&self, screen: ScreenId) -> (&ImageFromScreen, [f64; 2]) {
        let s = &self.rig.truth.screens[screen.index()];
        (&s.image_from_screen, s.half_extent_mm)
    }

    /// Moves the fixture to visit `index` of its trajectory (the same pose
    /// for the same seed and index) and returns the actual pose
    /// `meas_from_fixture` there (the truth).
    pub fn move_to_visit(&self, index: u64) -> Isometry3<f64> {
        let meas_from_fixture = self.scatter.pose(index);
        let mut visit = self
            .visit
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        *visit = FixtureVisit {
            index,
            meas_from_fixture,
        };
        meas_from_fixture
    }

    /// The cameras of screens k, p, q: each grab renders its screen's
    /// image of the laser cross at the fixture's current visit (the noise
    /// seeded by the rig seed and the visit, so a visit's frames are the
    /// same however often they are taken).
    pub fn cameras(&self) -> [Box<dyn CameraSource>; 3] {
        ScreenId::ALL.map(|screen| {
            Box::new(LaserCrossCamera {
                rig: self.rig.clone(),
                look: self.look,
                seed: self.seed,
                screen,
                visit: self.visit.clone(),
            }) as Box<dyn CameraSource>
        })
    }

    /// The camera of `screen` looking at a back-lit dot-grid plate of
    /// `spec` on the screen's surface (through the true lens; blur σ 1 px,
    /// noise σ 2 gray levels, 8 bit), for the screen calibration.
    pub fn dot_grid_camera(&self, screen: ScreenId, spec: &DotGridSpec) -> Box<dyn CameraSource> {
        Box::new(DotGridCamera {
            rig: self.rig.clone(),
            spec: *spec,
            seed: self.seed,
            screen,
        })
    }
}

/// The true deviation of `current` from `reference` in the laser-cross
/// measurement's convention (ΔR = R₁R₀ᵀ as Euler angles (α, θ, γ) in deg,
/// Δt = t₁ − t₀ in mm): what a perfect rig would report.
pub fn true_deviation(
    reference: &Isometry3<f64>,
    current: &Isometry3<f64>,
) -> ([f64; 3], [f64; 3]) {
    crate::sim::lasercross_images::true_deviation(reference, current)
}

fn camera_name(screen: ScreenId) -> String {
    format!("virtual camera {screen}")
}

fn camera_info(rig: &VirtualLaserCrossRig, screen: ScreenId, look: &CrossLook) -> CameraInfo {
    let camera = &rig.truth.screens[screen.index()].image_from_screen;
    CameraInfo {
        name: camera_name(screen),
        width: camera.width_px,
        height: camera.height_px,
        bit_depth: look.depth,
    }
}

/// A camera of the virtual laser-cross rig (see [`VirtualLaserCross::cameras`]).
struct LaserCrossCamera {
    rig: VirtualLaserCrossRig,
    look: CrossLook,
    seed: u64,
    screen: ScreenId,
    visit: Arc<Mutex<FixtureVisit>>,
}

impl CameraSource for LaserCrossCamera {
    fn info(&self) -> CameraInfo {
        camera_info(&self.rig, self.screen, &self.look)
    }

    fn grab(&mut self) -> Result<Frame, CameraError> {
        let visit = lock_visit(&self.visit);
        let failed = |message: String| CameraError::Acquisition {
            camera: camera_name(self.screen),
            message,
        };
        // The ideal crosses, drawn through each camera's lens (curved
        // stripes where it distorts), as `render_rig_images` draws them.
        let crosses = ideal_crosses_exact(&self.rig, &visit.meas_from_fixture)
            .map_err(|e| failed(e.to_string()))?;
        // The frame seed of the workbench's laser-cross panel since it
        // began: rig seed × 1000 + visit.
        let frame_seed = self.seed.wrapping_mul(1000).wrapping_add(visit.index);
        let scene = cross_scene(
            &self.rig,
            self.screen,
            &crosses[self.screen.index()],
            &self.look,
            frame_seed,
        );
        let image =
            render_scene(&self.rig, self.screen, &scene).map_err(|e| failed(e.to_string()))?;
        Ok(Frame {
            image,
            timestamp_s: visit.index as f64 * VISIT_PERIOD_S,
            exposure_us: None,
            gain_db: None,
        })
    }
}

/// A camera of the virtual rig looking at a dot-grid plate (see
/// [`VirtualLaserCross::dot_grid_camera`]).
struct DotGridCamera {
    rig: VirtualLaserCrossRig,
    spec: DotGridSpec,
    seed: u64,
    screen: ScreenId,
}

impl CameraSource for DotGridCamera {
    fn info(&self) -> CameraInfo {
        let camera = &self.rig.truth.screens[self.screen.index()].image_from_screen;
        CameraInfo {
            name: camera_name(self.screen),
            width: camera.width_px,
            height: camera.height_px,
            bit_depth: default_look().depth,
        }
    }

    fn grab(&mut self) -> Result<Frame, CameraError> {
        let grid = render_screen_dot_grid(
            &self.rig,
            self.screen,
            &self.spec,
            &default_look(),
            self.seed,
        )
        .map_err(|e| CameraError::Acquisition {
            camera: camera_name(self.screen),
            message: e.to_string(),
        })?;
        Ok(Frame {
            image: grid.image,
            timestamp_s: 0.0,
            exposure_us: None,
            gain_db: None,
        })
    }
}

#[cfg(test)]
mod image_source_tests {
    use super::*;
    use crate::sim::lasercross_images::render_rig_images;

    #[test]
    fn the_cameras_render_the_images_the_workbench_always_rendered() {
        let fixture = VirtualRig::new(7).laser_cross().unwrap();
        let pose = fixture.move_to_visit(3);
        assert_eq!(pose, PoseScatter::typical(7).pose(3));
        let mut cameras = fixture.cameras();
        let frames: Vec<Frame> = cameras.iter_mut().map(|c| c.grab().unwrap()).collect();
        let rig = VirtualLaserCrossRig::typical(7).unwrap();
        let before = render_rig_images(&rig, &pose, &CrossLook::default(), 7 * 1000 + 3).unwrap();
        for (frame, image) in frames.iter().zip(&before.images) {
            assert_eq!(&frame.image, image);
            assert_eq!(frame.timestamp_s, 3.0);
        }
        let info = cameras[1].info();
        assert_eq!((info.width, info.height), (image_size(&before.images[1])));
        assert_eq!(info.name, "virtual camera p (Y beam)");
        // A clone is a separate fixture: moving it leaves the original.
        let other = fixture.clone();
        other.move_to_visit(9);
        assert_eq!(cameras[0].grab().unwrap().image, before.images[0]);
    }

    fn image_size(image: &GrayImage) -> (u32, u32) {
        (image.width(), image.height())
    }

    #[test]
    fn the_dot_grid_camera_and_the_demo_frames_are_the_renderers_own() {
        let fixture = VirtualRig::new(7).laser_cross().unwrap();
        let spec = DotGridSpec::default();
        let grabbed = fixture
            .dot_grid_camera(ScreenId::Q, &spec)
            .grab()
            .unwrap()
            .image;
        let rig = VirtualLaserCrossRig::typical(7).unwrap();
        let direct = render_screen_dot_grid(&rig, ScreenId::Q, &spec, &default_look(), 7).unwrap();
        assert_eq!(grabbed, direct.image);
        let frame = VirtualRig::new(1).target_frame().unwrap();
        let (image, ellipses) = demo_target_frame(1).unwrap();
        assert_eq!(frame.image, image);
        assert_eq!(frame.targets.len(), ellipses.len());
        assert_eq!(frame.targets[4].center_x_px, ellipses[4].x);
        let cross = VirtualRig::new(1).cross_image(None).unwrap();
        let scene = CrossScene::typical(1);
        assert_eq!(cross.image, render_cross(&scene).unwrap());
        assert_eq!(cross.truth.center_y_px, scene.truth().center_y_px);
    }

    #[test]
    fn bad_render_settings_are_errors() {
        let e = VirtualRig::new(1).cross_image(Some(-1.0)).unwrap_err();
        assert!(matches!(e, VirtualSourceError::Render(_)), "{e}");
        let fixture = VirtualRig::new(7).laser_cross().unwrap();
        let bad = DotGridSpec {
            pitch_mm: f64::NAN,
            ..DotGridSpec::default()
        };
        let e = fixture
            .dot_grid_camera(ScreenId::K, &bad)
            .grab()
            .unwrap_err();
        assert!(e.to_string().contains("virtual camera k"), "{e}");
    }
}
