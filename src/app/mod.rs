//! The egui/eframe workbench (feature `gui`): the only module that draws.
//! It holds state in plain structs, draws it each frame and sends long work
//! to [`crate::workflows::job`]; it never computes geometry itself.

pub mod camera_view;
pub mod command;
pub mod file_dialog;
pub mod fonts;
pub mod handeye_panel;
pub mod help;
pub mod image_measurement;
pub mod image_source_bar;
pub mod lasercross_panel;
pub mod overlay;
pub mod panels;
pub mod plot_style;
pub mod project_panel;
pub mod project_tree;
pub mod recent;
pub mod records_panel;
pub mod repeatability_panel;
pub mod stereo_panel;
pub mod stripe_panel;
pub mod tab;
pub mod tabs;
pub mod targets_panel;
pub mod view_transform;
pub mod workbench;

use std::path::PathBuf;

pub use workbench::Workbench;

struct WorkbenchApp(Workbench);

impl eframe::App for WorkbenchApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.0.ui(ui);
    }
}

/// Opens the workbench window on `project` (default `projects/demo.ron`).
pub fn run(project: Option<PathBuf>) -> anyhow::Result<()> {
    let workbench = Workbench::open(project, recent::RecentProjects::from_config_dir());
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title(format!("poselab {}", crate::VERSION))
            .with_inner_size([1400.0, 900.0])
            .with_drag_and_drop(true),
        ..Default::default()
    };
    eframe::run_native(
        "poselab",
        options,
        Box::new(|cc| {
            fonts::install_fallback_fonts(&cc.egui_ctx);
            Ok(Box::new(WorkbenchApp(workbench)))
        }),
    )
    .map_err(|e| anyhow::anyhow!("cannot open the workbench window: {e}"))
}
