//! Step 1: the robot, the measuring system, the tool and where the
//! measured poses come from — and the virtual cell these choices build.

use nalgebra::Vector3;

use super::{HandEyePanel, Source};
use crate::sim::handeye_capture::{CapturePlan, HandEyeCell, MeasuringSystem, ToolTargets};
use crate::sim::robot::models;
use crate::sim::robot::virtual_robot::VirtualRobotConfig;
use crate::sim::stereo_rig::{CentreModel, StereoRigConfig};

/// The measuring system that sees the target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Instrument {
    /// The virtual IR stereo system (the rig's default).
    VirtualStereo,
    /// A virtual laser tracker with a 6-DoF probe.
    VirtualTracker,
}

impl Instrument {
    /// Its name in the wizard and the record.
    pub fn name(self) -> &'static str {
        match self {
            Instrument::VirtualStereo => "virtual IR stereo system",
            Instrument::VirtualTracker => "virtual laser tracker (6-DoF probe)",
        }
    }

    /// Half extents of its measurement volume (mm): what the stereo
    /// cameras' common field of view and a tracker's probe range allow.
    fn volume_half_extent_mm(self) -> Vector3<f64> {
        match self {
            Instrument::VirtualStereo => Vector3::new(200.0, 200.0, 150.0),
            Instrument::VirtualTracker => Vector3::new(400.0, 400.0, 300.0),
        }
    }

    /// The simulated instrument, seeded apart from the robot and the plan.
    fn system(self, seed: u64) -> MeasuringSystem {
        let seed = seed ^ 0x6d65_6173_7572_6500;
        match self {
            Instrument::VirtualStereo => MeasuringSystem::Stereo {
                config: StereoRigConfig {
                    seed,
                    ..StereoRigConfig::default()
                },
                centre_model: CentreModel::EllipseCentre,
            },
            // The AT960 class of seed 001 §3.1 (see `LaserTracker::at960`).
            Instrument::VirtualTracker => MeasuringSystem::Tracker {
                sigma_mm: 0.015,
                sigma_deg: 0.003,
                distance_mm: 4000.0,
                seed,
            },
        }
    }
}

/// The target carried on the flange (the X to find).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tool {
    /// Spindle with retro-reflective targets 180 mm down, on its side.
    SpindleTarget,
    /// A short target plate 60 mm from the flange.
    TargetPlate,
}

impl Tool {
    /// Its name in the wizard and the record.
    pub fn name(self) -> &'static str {
        match self {
            Tool::SpindleTarget => "spindle target (≈180 mm)",
            Tool::TargetPlate => "target plate (≈60 mm)",
        }
    }

    /// The virtual rig's tool (true X and target layout).
    fn targets(self) -> ToolTargets {
        match self {
            Tool::SpindleTarget => ToolTargets::spindle(),
            Tool::TargetPlate => ToolTargets::short_plate(),
        }
    }
}

fn robot_specs() -> Vec<models::RobotSpec> {
    models::all()
}

impl HandEyePanel {
    /// The virtual robot of the current choice.
    fn robot_config(&self) -> VirtualRobotConfig {
        let specs = robot_specs();
        let name = specs.get(self.robot).map(|s| s.name.as_str());
        if name == Some(models::ur5e().name.as_str()) {
            VirtualRobotConfig::ur5e(self.seed)
        } else {
            VirtualRobotConfig::irb2600(self.seed)
        }
    }

    /// The virtual cell of the current choices (with its truth).
    pub fn cell(&self) -> HandEyeCell {
        HandEyeCell::facing_tool(
            self.robot_config(),
            self.tool.targets(),
            self.measuring.system(self.seed),
        )
    }

    /// The station plan of the current choices.
    pub fn capture_plan(&self) -> CapturePlan {
        CapturePlan {
            count: self.count,
            orientation_spread_deg: self.spread_deg,
            volume_half_extent_mm: self.measuring.volume_half_extent_mm(),
            seed: self.seed,
        }
    }

    pub(super) fn robot_name(&self) -> String {
        robot_specs()
            .get(self.robot)
            .map_or_else(|| "robot".into(), |s| s.name.clone())
    }

    pub(super) fn setup_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Robot, measuring system and tool");
        ui.label("The unknowns: X = flange_from_target (the tool's target on the flange) and Y = meas_from_base (the robot base in the measuring frame), meas_i = Y · robot_i · X.");
        ui.add_space(6.0);
        let specs = robot_specs();
        let current = specs.get(self.robot).map_or("?", |s| s.name.as_str());
        egui::ComboBox::new("handeye-robot", "Robot")
            .selected_text(format!("virtual {current}"))
            .width(300.0)
            .show_ui(ui, |ui| {
                for (i, s) in specs.iter().enumerate() {
                    ui.selectable_value(&mut self.robot, i, format!("virtual {}", s.name));
                }
            });
        let robot = self.robot_config();
        let scatter_arcsec = robot.joint_scatter_covariance_rad2[(0, 0)]
            .sqrt()
            .to_degrees()
            * 3600.0;
        ui.label(format!(
            "    data-sheet RP {:.0} µm, payload {} kg; actual twin: joint zeros σ {:.2}°, links {:.1} mm, twists {:.2}° (accuracy 0.1–3 mm), joint scatter {:.1}″ per move",
            robot.spec.datasheet_rp_mm * 1000.0,
            robot.spec.rated_payload_kg,
            robot.twin.joint_offset_sigma_rad.to_degrees(),
            robot.twin.link_sigma_mm,
            robot.twin.twist_sigma_rad.to_degrees(),
            scatter_arcsec
        ));
        ui.add_space(4.0);
        egui::ComboBox::new("handeye-meas", "Measuring system")
            .selected_text(self.measuring.name())
            .width(300.0)
            .show_ui(ui, |ui| {
                for m in [Instrument::VirtualStereo, Instrument::VirtualTracker] {
                    ui.selectable_value(&mut self.measuring, m, m.name());
                }
            });
        let half = self.measuring.volume_half_extent_mm();
        let cell = self.cell();
        let sensor = match cell.system {
            MeasuringSystem::Stereo { config, .. } => format!(
                "two 2048x1536 cameras {:.0} mm apart, target centres σ {} px, {} targets Ø{:.0} mm on the tool ({} visible needed)",
                config.baseline_mm,
                config.sigma_px,
                cell.tool.layout.len(),
                2.0 * cell.tool.layout.first().map_or(0.0, |t| t.radius_mm),
                cell.min_targets
            ),
            MeasuringSystem::Tracker {
                sigma_mm, sigma_deg, ..
            } => format!(
                "probe pose σ {:.0} µm, {:.0}″ per axis",
                sigma_mm * 1000.0,
                sigma_deg * 3600.0
            ),
        };
        ui.label(format!(
            "    {sensor}; measurement volume {:.0} x {:.0} x {:.0} mm at {:.1} m",
            2.0 * half.x,
            2.0 * half.y,
            2.0 * half.z,
            cell.system.distance_mm() / 1000.0
        ));
        ui.add_space(4.0);
        egui::ComboBox::new("handeye-tool", "Tool")
            .selected_text(self.tool.name())
            .width(300.0)
            .show_ui(ui, |ui| {
                for t in [Tool::SpindleTarget, Tool::TargetPlate] {
                    ui.selectable_value(&mut self.tool, t, t.name());
                }
            });
        ui.add_space(8.0);
        ui.strong("Measured poses from");
        let virt = matches!(self.source, Source::Virtual);
        if ui
            .radio(
                virt,
                "virtual rig (the robot moves, the measuring system measures)",
            )
            .clicked()
        {
            self.source = Source::Virtual;
        }
        if ui
            .radio(!virt, "CSV import (FORMATS.md handeye stations)")
            .clicked()
        {
            self.source = Source::Csv(self.csv_path.clone());
        }
        if matches!(self.source, Source::Csv(_)) {
            ui.horizontal(|ui| {
                let label = ui.label("CSV file");
                if ui
                    .text_edit_singleline(&mut self.csv_path)
                    .labelled_by(label.id)
                    .changed()
                {
                    self.source = Source::Csv(self.csv_path.clone());
                }
            });
        }
    }
}
