//! The tabs of the central dock area: one explicit list (STYLE.md).

/// A tab of the central dock area.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Tab {
    /// The camera view (loaded or live image with overlays).
    Camera,
    /// Project overview and certificate metadata.
    Project,
    /// ISO 9283 pose repeatability test.
    Repeatability,
    /// Laser cross in one image (stripe centres, lines, centre, tilt).
    LaserCross,
    /// Circular targets (five localization methods).
    Targets,
    /// The hand-eye calibration wizard.
    HandEye,
    /// The virtual IR stereo system: images, triangulation, calibration.
    Stereo,
    /// The laser-cross 6-DoF rig: three cameras, live deviation.
    LaserCrossRig,
}

impl Tab {
    /// Every tab, in menu order.
    pub const ALL: [Tab; 8] = [
        Tab::LaserCross,
        Tab::Targets,
        Tab::Repeatability,
        Tab::HandEye,
        Tab::Stereo,
        Tab::LaserCrossRig,
        Tab::Camera,
        Tab::Project,
    ];

    /// The tab's title.
    pub fn title(self) -> &'static str {
        match self {
            Tab::Camera => "Camera view",
            Tab::Project => "Project",
            Tab::Repeatability => "Repeatability",
            Tab::LaserCross => "Laser cross",
            Tab::Targets => "Targets",
            Tab::HandEye => "Hand-eye calibration",
            Tab::Stereo => "Stereo",
            Tab::LaserCrossRig => "Laser cross rig",
        }
    }
}
