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
    /// The laser-cross 6-DoF rig: three cameras, live deviation.
    LaserCross,
}

impl Tab {
    /// Every tab, in menu order.
    pub const ALL: [Tab; 3] = [Tab::Camera, Tab::Project, Tab::LaserCross];

    /// The tab's title.
    pub fn title(self) -> &'static str {
        match self {
            Tab::Camera => "Camera view",
            Tab::Project => "Project",
            Tab::LaserCross => "Laser cross rig",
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
            Tab::LaserCross => self.panels.lasercross.ui(ui),
        }
    }
}
