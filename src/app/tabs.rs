//! The dockable tabs of the central area, each drawn by its panel (the
//! list itself is [`super::tab::Tab::ALL`]).

use egui_dock::TabViewer;

use super::command::Command;
use super::panels::Panels;
pub use super::tab::Tab;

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
            Tab::Project => {
                super::project_panel::ui(ui, self.project, &mut self.panels.records, self.commands)
            }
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
