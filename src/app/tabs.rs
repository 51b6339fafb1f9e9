//! The dockable tabs of the central area: one explicit list (STYLE.md),
//! each tab drawn by its panel.

use egui_dock::TabViewer;

use super::command::Command;
use super::workbench::Panels;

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

/// Draws tabs from the panels' state and collects their commands.
pub struct Viewer<'a> {
    /// The panels' state.
    pub panels: &'a mut Panels,
    /// The open project.
    pub project: &'a mut crate::project::Project,
    /// Commands issued while drawing.
    pub commands: &'a mut Vec<Command>,
}

impl TabViewer for Viewer<'_> {
    type Tab = Tab;

    fn title(&mut self, tab: &mut Tab) -> egui::WidgetText {
        tab.title().into()
    }

    fn id(&mut self, tab: &mut Tab) -> egui::Id {
        egui::Id::unique(("tab", *tab))
    }

    fn ui(&mut self, ui: &mut egui::Ui, tab: &mut Tab) {
        match tab {
            Tab::Camera => self.panels.camera.ui(ui),
            Tab::Project => super::project_panel::ui(ui, self.project, self.commands),
            Tab::Repeatability => self
                .panels
                .repeatability
                .ui(ui, self.project, self.commands),
            Tab::LaserCross => {
                let image = self.panels.camera.image().cloned();
                self.panels.stripe.ui(ui, image)
            }
            Tab::Targets => {
                let image = self.panels.camera.image().cloned();
                self.panels.targets.ui(ui, image)
            }
            Tab::HandEye => self.panels.handeye.ui(ui),
            Tab::Stereo => self.panels.stereo.ui(ui),
            Tab::LaserCrossRig => self.panels.lasercross.ui(ui),
        }
    }
}
