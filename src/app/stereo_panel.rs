//! The "Stereo" panel: the virtual IR stereo system end to end. A job
//! calibrates both cameras from the seed's 5x5x5 tracker grid
//! (observation level), renders both cameras' frames of a 3D target set
//! (`sim::stereo_images`), locates the targets with the targets module,
//! matches them between the cameras by triangulating every pair and keeping
//! the consistent ones, and triangulates. The targets' radius and the
//! fixture's design layout are known, so the job also triangulates the
//! identified targets with the perspective bias of their ellipse centres
//! removed (`pipeline::geometry::bias_corrected_targets`); a toggle picks
//! which of the two results the panel shows, and the table gives each
//! point's correction (px per camera, µm in 3D). The panel shows the two
//! images with the located ellipses and ids, the points in top and side
//! views, per-point reprojection errors and the calibration with 1σ per
//! parameter.

use std::sync::Arc;

use egui::Color32;
use egui_plot::{Plot, PlotPoint, PlotPoints, Points, Text};
use nalgebra::{Point2, Point3};

use super::camera_view::CameraView;
use super::overlay::Shape;
use crate::jobs::{Job, JobContext, JobError, JobState, Progress};
use crate::pipeline::geometry::bias_corrected_targets::triangulate_bias_corrected;
use crate::pipeline::geometry::calibration::{
    calibrate_camera, CalibrationOptions, CalibrationView, CameraCalibration,
};
use crate::pipeline::geometry::camera::PosedCamera;
use crate::pipeline::geometry::triangulation::{triangulate_point, TriangulatedPoint};
use crate::pipeline::image::GrayImage;
use crate::pipeline::targets::{locate_targets, Method, Params, TargetReport};
use crate::sim::stereo_images::{demo_target_set, ir_render_params, render_camera_image};
use crate::sim::stereo_rig::{calibration_grid, LaserTracker, StereoRigConfig, VirtualStereoRig};

/// A pair is the same target when its triangulation reprojects within this
/// (px RMS): ~20x the localisation noise, far below the ~100 px spacing
/// of the targets' images, so no false match passes.
const MATCH_RMS_PX: f64 = 0.5;

/// A triangulated point is identified with a layout target within this
/// distance (mm); the targets are ≥ 100 mm apart.
const ID_TOLERANCE_MM: f64 = 5.0;

/// Settings of a capture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StereoSettings {
    /// Target localisation method.
    pub method: Method,
    /// Seed of the rig, the tracker and the sensor noise.
    pub seed: u64,
    /// Localisation noise of the calibration grid observations (px).
    pub grid_sigma_px: f64,
}

impl Default for StereoSettings {
    fn default() -> Self {
        Self {
            method: Method::PointLine,
            seed: 1,
            grid_sigma_px: 0.02,
        }
    }
}

/// A target triangulated from bias-corrected centres.
#[derive(Debug, Clone, PartialEq)]
pub struct CorrectedPoint {
    /// The pipeline's triangulation of the corrected centres.
    pub triangulated: TriangulatedPoint,
    /// Size of the correction of the ellipse centre in each camera (px).
    pub correction_px: [f64; 2],
    /// How far the correction moved the 3D point (µm).
    pub shift_um: f64,
    /// Distance to the true target centre (µm).
    pub error_um: f64,
}

/// One triangulated target.
#[derive(Debug, Clone, PartialEq)]
pub struct StereoPoint {
    /// The layout target's id (1-based), if identified.
    pub id: Option<usize>,
    /// Index into each camera's [`TargetReport::targets`].
    pub detections: [usize; 2],
    /// The pipeline's triangulation (rig frame, mm; px errors).
    pub triangulated: TriangulatedPoint,
    /// 3D 1σ (µm): the triangulation's covariance per px² scaled by the
    /// two detections' mean centre variance.
    pub sigma_um: Option<f64>,
    /// Distance to the true target centre (µm), if identified.
    pub error_um: Option<f64>,
    /// The bias-corrected triangulation (identified targets).
    pub corrected: Option<CorrectedPoint>,
}

impl StereoPoint {
    /// The triangulation shown: corrected when asked for and available.
    pub fn shown(&self, corrected: bool) -> &TriangulatedPoint {
        match (&self.corrected, corrected) {
            (Some(c), true) => &c.triangulated,
            _ => &self.triangulated,
        }
    }
}

/// What a capture produces.
#[derive(Debug, Clone)]
pub struct StereoCapture {
    /// Settings used.
    pub settings: StereoSettings,
    /// Calibration of camera 0 and camera 1 from the grid.
    pub calibrations: Vec<CameraCalibration>,
    /// Both rendered frames.
    pub images: Vec<Arc<GrayImage>>,
    /// Located targets per camera.
    pub reports: Vec<TargetReport>,
    /// Matched and triangulated targets, by id.
    pub points: Vec<StereoPoint>,
    /// Targets of the layout (how many should be seen).
    pub layout_len: usize,
    /// The simulator's true camera parameters (fx … k3), per camera.
    pub true_params: Vec<[f64; 9]>,
    /// The targets' radius the bias correction used (mm).
    pub target_radius_mm: f64,
    /// Why the bias correction could not be applied, if it could not.
    pub correction_error: Option<String>,
}

fn failed(what: &str) -> impl Fn(String) -> JobError + '_ {
    move |e| JobError::Failed(format!("{what}: {e}"))
}

/// The capture itself (the panel's job; GUI-free so tests can call it).
pub fn run_capture(settings: StereoSettings, ctx: &JobContext) -> Result<StereoCapture, JobError> {
    ctx.progress(0.0, "calibrating from the 5x5x5 grid");
    let mut sim = VirtualStereoRig::new(StereoRigConfig {
        sigma_px: settings.grid_sigma_px,
        seed: settings.seed,
        ..StereoRigConfig::default()
    })
    .map_err(|e| failed("virtual rig")(e.to_string()))?;
    let mut tracker = LaserTracker::at960(settings.seed ^ 0x7ac);
    let grid = calibration_grid(&sim.volume_centre(), 400.0);
    let observed = sim
        .observe_points(&grid)
        .map_err(|e| failed("grid observation")(e.to_string()))?;
    let measured: Vec<Point3<f64>> = grid.iter().map(|p| tracker.measure_point(p)).collect();
    let mut calibrations = Vec::with_capacity(2);
    let mut cameras = Vec::with_capacity(2);
    for k in 0..2 {
        ctx.checkpoint()?;
        let view = CalibrationView {
            object_mm: measured.clone(),
            image_px: observed.iter().map(|uv| uv[k]).collect(),
        };
        let model = &sim.cameras[k].model;
        let cal = calibrate_camera(
            model.width,
            model.height,
            &[view],
            &CalibrationOptions::default(),
        )
        .map_err(|e| failed("calibration")(e.to_string()))?;
        // The grid is given in the tracker's frame, so the calibrated pose
        // puts the camera in that (rig) frame.
        cameras.push(PosedCamera {
            model: cal.camera,
            rig_from_camera: cal.views[0].camera_from_object.inverse(),
        });
        calibrations.push(cal);
        ctx.progress(0.1 + 0.1 * k as f32, format!("camera {k} calibrated"));
    }

    let layout = demo_target_set(&sim.volume_centre());
    let mut images = Vec::with_capacity(2);
    let mut reports = Vec::with_capacity(2);
    for k in 0..2 {
        ctx.checkpoint()?;
        ctx.progress(0.3 + 0.3 * k as f32, format!("rendering camera {k}"));
        let frame = render_camera_image(
            &sim.cameras[k],
            &layout,
            &ir_render_params(),
            settings.seed.wrapping_mul(31).wrapping_add(k as u64),
        )
        .map_err(|e| failed("rendering")(e.to_string()))?;
        ctx.checkpoint()?;
        ctx.progress(
            0.45 + 0.3 * k as f32,
            format!("locating targets in camera {k}"),
        );
        let report = locate_targets(&frame.image, settings.method, &Params::default())
            .map_err(|e| failed("target localisation")(e.to_string()))?;
        images.push(Arc::new(frame.image));
        reports.push(report);
    }

    ctx.checkpoint()?;
    ctx.progress(0.9, "matching and triangulating");
    let mut candidates = Vec::new();
    for (i, a) in reports[0].targets.iter().enumerate() {
        for (j, b) in reports[1].targets.iter().enumerate() {
            if a.partial.is_some() || b.partial.is_some() {
                continue;
            }
            let pixels = [
                nalgebra::Point2::new(a.x, a.y),
                nalgebra::Point2::new(b.x, b.y),
            ];
            if let Ok(t) = triangulate_point(&cameras, &pixels) {
                if t.reproj_rms_px <= MATCH_RMS_PX {
                    candidates.push((i, j, t));
                }
            }
        }
    }
    candidates.sort_by(|x, y| x.2.reproj_rms_px.total_cmp(&y.2.reproj_rms_px));
    let (mut used0, mut used1) = (
        vec![false; reports[0].targets.len()],
        vec![false; reports[1].targets.len()],
    );
    let mut points = Vec::new();
    for (i, j, t) in candidates {
        if used0[i] || used1[j] {
            continue;
        }
        used0[i] = true;
        used1[j] = true;
        let nearest = layout
            .iter()
            .enumerate()
            .map(|(n, l)| (n, (l.centre_mm - t.point_mm).norm()))
            .min_by(|x, y| x.1.total_cmp(&y.1))
            .filter(|(_, d)| *d <= ID_TOLERANCE_MM);
        let variances: Option<Vec<f64>> = [&reports[0].targets[i], &reports[1].targets[j]]
            .iter()
            .map(|d| d.sigma_px.map(|s| s * s))
            .collect();
        let sigma_um = variances.map(|v| {
            let var_px2 = v.iter().sum::<f64>() / v.len() as f64;
            (t.covariance_per_px2.trace() * var_px2).sqrt() * 1000.0
        });
        points.push(StereoPoint {
            id: nearest.map(|(n, _)| n + 1),
            detections: [i, j],
            sigma_um,
            error_um: nearest.map(|(_, d)| d * 1000.0),
            triangulated: t,
            corrected: None,
        });
    }
    points.sort_by_key(|p| p.id.unwrap_or(usize::MAX));
    ctx.checkpoint()?;
    ctx.progress(0.95, "removing the perspective bias");
    let radius_mm = layout.first().map_or(6.0, |t| t.radius_mm);
    let correction_error = correct_bias(&mut points, &reports, &cameras, &layout, radius_mm).err();
    ctx.progress(1.0, "done");
    Ok(StereoCapture {
        settings,
        calibrations,
        images,
        reports,
        points,
        layout_len: layout.len(),
        true_params: sim.cameras.iter().map(|c| c.model.params()).collect(),
        target_radius_mm: radius_mm,
        correction_error,
    })
}

/// Triangulates the identified points again from bias-corrected centres:
/// the fixture's design layout (the demo set's positions and normals)
/// gives the rigid set whose pose supplies each target's normal.
fn correct_bias(
    points: &mut [StereoPoint],
    reports: &[TargetReport],
    cameras: &[PosedCamera],
    layout: &[crate::sim::stereo_rig::CircularTarget],
    radius_mm: f64,
) -> Result<(), String> {
    let identified: Vec<usize> = (0..points.len())
        .filter(|&i| points[i].id.is_some())
        .collect();
    let pixels: Vec<Vec<Point2<f64>>> = identified
        .iter()
        .map(|&i| {
            let p = &points[i];
            (0..2)
                .map(|k| {
                    let t = &reports[k].targets[p.detections[k]];
                    Point2::new(t.x, t.y)
                })
                .collect()
        })
        .collect();
    let design = |i: &usize| &layout[points[*i].id.unwrap_or(1) - 1];
    let layout_mm: Vec<Point3<f64>> = identified.iter().map(|i| design(i).centre_mm).collect();
    let normals: Vec<_> = identified.iter().map(|i| design(i).normal).collect();
    let fixed = triangulate_bias_corrected(cameras, &pixels, &layout_mm, &normals, radius_mm)
        .map_err(|e| format!("bias correction: {e}"))?;
    for (n, (&i, t)) in identified.iter().zip(fixed.targets).enumerate() {
        let p = &mut points[i];
        p.corrected = Some(CorrectedPoint {
            correction_px: [0, 1].map(|k| (fixed.corrected_px[n][k] - pixels[n][k]).norm()),
            shift_um: (t.point_mm - p.triangulated.point_mm).norm() * 1000.0,
            error_um: (t.point_mm - layout_mm[n]).norm() * 1000.0,
            triangulated: t,
        });
    }
    Ok(())
}

/// Which part of the panel is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StereoView {
    /// Images, 3D views and reprojection errors.
    #[default]
    Points,
    /// The calibration result.
    Calibration,
}

/// The Stereo panel's state.
pub struct StereoPanel {
    /// Settings of the next capture.
    pub settings: StereoSettings,
    /// The part shown.
    pub view: StereoView,
    /// Show the triangulation of the bias-corrected centres.
    pub correct_bias: bool,
    /// The last capture.
    pub capture: Option<StereoCapture>,
    /// The last failure.
    pub error: Option<String>,
    /// Whether a capture was ever started (the first open starts one).
    started: bool,
    job: Option<Job<StereoCapture>>,
    progress: Progress,
    cameras: [CameraView; 2],
}

impl Default for StereoPanel {
    fn default() -> Self {
        Self {
            settings: StereoSettings::default(),
            view: StereoView::default(),
            correct_bias: true,
            capture: None,
            error: None,
            started: false,
            job: None,
            progress: Progress::default(),
            cameras: Default::default(),
        }
    }
}

const MATCHED: Color32 = Color32::from_rgb(60, 220, 90);
const UNMATCHED: Color32 = Color32::from_rgb(255, 160, 40);

impl StereoPanel {
    /// Starts a capture with the current settings (cancels a running one).
    pub fn start(&mut self, ctx: &egui::Context) {
        if let Some(job) = &self.job {
            job.cancel();
        }
        self.started = true;
        self.error = None;
        self.progress = Progress::default();
        let settings = self.settings;
        let c = ctx.clone();
        self.job = Some(Job::spawn(
            "Stereo capture",
            move || c.request_repaint(),
            move |job| run_capture(settings, job),
        ));
    }

    /// Whether a capture is running.
    pub fn is_running(&self) -> bool {
        self.job.is_some()
    }

    /// The running capture, for the status bar.
    pub fn job_status(&self) -> Option<crate::jobs::JobStatus> {
        self.job.as_ref().and_then(|j| j.status())
    }

    /// Waits for the running capture and applies it (tests only).
    pub fn finish_jobs_blocking(&mut self) {
        if let Some(job) = self.job.take() {
            let result = job.wait();
            self.apply(result);
        }
    }

    fn apply(&mut self, result: Result<StereoCapture, JobError>) {
        match result {
            Ok(capture) => {
                for (k, view) in self.cameras.iter_mut().enumerate() {
                    if let Some(img) = capture.images.get(k) {
                        view.set_image(img.clone());
                    }
                    // At fit zoom an 8 px target is 2 screen points: open
                    // at 1:1 on the middle of the located targets instead.
                    if let Some(report) = capture.reports.get(k).filter(|r| !r.targets.is_empty()) {
                        let n = report.targets.len() as f64;
                        let mx = report.targets.iter().map(|t| t.x).sum::<f64>() / n;
                        let my = report.targets.iter().map(|t| t.y).sum::<f64>() / n;
                        view.look_at(mx, my, 1.0);
                    }
                    view.overlays.items.clear();
                    if let Some(report) = capture.reports.get(k) {
                        for (n, t) in report.targets.iter().enumerate() {
                            let point = capture.points.iter().find(|p| p.detections[k] == n);
                            let color = if point.is_some() { MATCHED } else { UNMATCHED };
                            view.overlays.push(
                                Shape::Ellipse {
                                    center: (t.x, t.y),
                                    semi_major: t.semi_major,
                                    semi_minor: t.semi_minor,
                                    angle_deg: t.angle_deg,
                                },
                                color,
                                1.5,
                            );
                            let label = match point.and_then(|p| p.id) {
                                Some(id) => format!("T{id}"),
                                None if point.is_some() => "T?".to_string(),
                                None => "unmatched".to_string(),
                            };
                            view.overlays.push(
                                Shape::Label {
                                    x: t.x + t.semi_major + 6.0,
                                    y: t.y - t.semi_major - 18.0,
                                    text: label,
                                },
                                color,
                                1.0,
                            );
                        }
                    }
                }
                self.capture = Some(capture);
            }
            Err(JobError::Cancelled) => self.error = Some("capture cancelled".into()),
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    fn poll(&mut self) {
        let Some(job) = &mut self.job else {
            return;
        };
        match job.poll() {
            JobState::Running(p) => self.progress = p,
            JobState::Finished(result) => {
                self.job = None;
                self.apply(result);
            }
            JobState::Done => self.job = None,
        }
    }

    /// Draws the panel.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        if !self.started {
            self.start(ui.ctx());
        }
        self.poll();
        self.toolbar_ui(ui);
        ui.separator();
        if let Some(e) = &self.error {
            ui.colored_label(ui.visuals().error_fg_color, e);
        }
        if self.capture.is_none() {
            ui.label("No capture yet.");
            return;
        }
        match self.view {
            StereoView::Points => self.points_ui(ui),
            StereoView::Calibration => self.calibration_ui(ui),
        }
    }

    fn toolbar_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            let running = self.job.is_some();
            if ui
                .add_enabled(!running, egui::Button::new("Capture"))
                .on_hover_text("Render both cameras of the virtual rig, locate, match, triangulate")
                .clicked()
            {
                self.start(ui.ctx());
            }
            egui::ComboBox::new("stereo-method", "Method")
                .selected_text(self.settings.method.name())
                .show_ui(ui, |ui| {
                    for m in Method::ALL {
                        ui.selectable_value(&mut self.settings.method, m, m.name());
                    }
                });
            ui.checkbox(&mut self.correct_bias, "Correct perspective bias")
                .on_hover_text(
                    "Triangulate the identified targets from ellipse centres corrected for the \
                     perspective bias (known radius and layout)",
                );
            ui.separator();
            ui.selectable_value(&mut self.view, StereoView::Points, "Images & points");
            ui.selectable_value(&mut self.view, StereoView::Calibration, "Calibration");
            ui.separator();
            if running {
                ui.add(
                    egui::ProgressBar::new(self.progress.fraction)
                        .desired_width(200.0)
                        .text(self.progress.text.as_str()),
                );
                if ui.button("Cancel").clicked() {
                    if let Some(job) = &self.job {
                        job.cancel();
                    }
                }
            } else if let Some(c) = &self.capture {
                let found: Vec<String> = c
                    .reports
                    .iter()
                    .map(|r| r.targets.len().to_string())
                    .collect();
                ui.label(format!(
                    "{} of {} targets triangulated · located {} (cameras 0/1) · {}",
                    c.points.len(),
                    c.layout_len,
                    found.join("/"),
                    c.settings.method.name()
                ));
            }
        });
    }

    fn points_ui(&mut self, ui: &mut egui::Ui) {
        let Some(capture) = &self.capture else {
            return;
        };
        let corrected = self.correct_bias;
        if corrected {
            match &capture.correction_error {
                Some(e) => {
                    ui.colored_label(ui.visuals().warn_fg_color, e);
                }
                None => {
                    ui.label(bias_summary(capture));
                }
            }
        }
        let avail = ui.available_size();
        let image_h = (avail.y * 0.5).max(150.0);
        let half_w = (avail.x - ui.spacing().item_spacing.x) / 2.0;
        ui.horizontal(|ui| {
            for (k, view) in self.cameras.iter_mut().enumerate() {
                ui.allocate_ui(egui::vec2(half_w, image_h), |ui| {
                    // Both views have a "Display" combo box: separate ids.
                    ui.push_id(("stereo-camera", k), |ui| {
                        ui.vertical(|ui| {
                            ui.strong(format!("Camera {k}"));
                            view.ui(ui);
                        });
                    });
                });
            }
        });
        ui.separator();
        let rest_h = ui.available_height();
        let plot_w = (ui.available_width() * 0.18).max(160.0);
        ui.horizontal(|ui| {
            let xz: Vec<[f64; 2]> = capture
                .points
                .iter()
                .map(|p| [p.shown(corrected).point_mm.x, p.shown(corrected).point_mm.z])
                .collect();
            let zy: Vec<[f64; 2]> = capture
                .points
                .iter()
                .map(|p| {
                    [
                        p.shown(corrected).point_mm.z,
                        -p.shown(corrected).point_mm.y,
                    ]
                })
                .collect();
            let labels: Vec<String> = capture
                .points
                .iter()
                .map(|p| p.id.map_or("T?".to_string(), |id| format!("T{id}")))
                .collect();
            for (title, id, data, x_label, y_label) in [
                ("Top view", "stereo-top", xz, "X (mm)", "Z (mm)"),
                ("Side view", "stereo-side", zy, "Z (mm)", "−Y (mm, up)"),
            ] {
                ui.vertical(|ui| {
                    ui.strong(title);
                    Plot::new(id)
                        .width(plot_w)
                        .height(rest_h - 24.0)
                        .data_aspect(1.0)
                        .x_axis_label(x_label)
                        .y_axis_label(y_label)
                        .allow_scroll(false)
                        .show(ui, |plot| {
                            for (p, l) in data.iter().zip(&labels) {
                                plot.text(
                                    Text::new(
                                        "ids",
                                        PlotPoint::new(p[0] + 12.0, p[1] + 12.0),
                                        l.as_str(),
                                    )
                                    .color(MATCHED),
                                );
                            }
                            plot.points(
                                Points::new("triangulated", PlotPoints::from(data.clone()))
                                    .radius(3.5)
                                    .color(MATCHED),
                            );
                        });
                });
            }
            ui.vertical(|ui| {
                ui.strong("Triangulated targets (rig frame)");
                egui::ScrollArea::both()
                    .id_salt("stereo-points-table")
                    .max_height(rest_h - 24.0)
                    .show(ui, |ui| points_table(ui, capture, corrected));
            });
        });
    }

    fn calibration_ui(&mut self, ui: &mut egui::Ui) {
        let Some(capture) = &self.capture else {
            return;
        };
        ui.label(format!(
            "Each camera calibrated from the 5x5x5 grid (400 mm cube at 2 m, laser tracker σ 15 µm, \
             target σ {:.3} px): DLT + RQ, then Levenberg–Marquardt; ±1σ from the covariance at the optimum.",
            capture.settings.grid_sigma_px
        ));
        ui.add_space(4.0);
        ui.columns(capture.calibrations.len().max(1), |cols| {
            for (k, (ui, cal)) in cols.iter_mut().zip(&capture.calibrations).enumerate() {
                ui.strong(format!("Camera {k}"));
                ui.label(format!(
                    "RMS reprojection {:.4} px · {} points · {} iterations · condition {:.1e}",
                    cal.rms_px,
                    cal.views
                        .iter()
                        .map(|v| v.residuals_px.len())
                        .sum::<usize>(),
                    cal.iterations,
                    cal.condition_number
                ));
                let truth = capture.true_params.get(k);
                egui::Grid::new(("stereo-calibration", k))
                    .striped(true)
                    .num_columns(5)
                    .show(ui, |ui| {
                        ui.strong("parameter");
                        ui.strong("value ± 1σ");
                        ui.strong("truth (sim)");
                        ui.strong("1σ at corner");
                        ui.strong("");
                        ui.end_row();
                        for (j, p) in cal.parameters.iter().enumerate() {
                            ui.monospace(p.name);
                            let is_px = matches!(p.name, "fx" | "fy" | "cx" | "cy");
                            let text = if p.fixed {
                                format!("{:.6} (fixed)", p.value)
                            } else if is_px {
                                format!("{:.3} ± {:.3} px", p.value, p.std)
                            } else {
                                format!("{:+.6} ± {:.1e}", p.value, p.std)
                            };
                            ui.monospace(text);
                            ui.monospace(truth.map_or("–".into(), |t| {
                                if is_px {
                                    format!("{:.3} px", t[j])
                                } else {
                                    format!("{:+.6}", t[j])
                                }
                            }));
                            ui.monospace(format!("{:.3} px", p.effect_px));
                            if p.poorly_observed {
                                ui.colored_label(ui.visuals().warn_fg_color, "⚠ poorly observed");
                            } else {
                                ui.label("");
                            }
                            ui.end_row();
                        }
                    });
                for w in &cal.warnings {
                    ui.colored_label(ui.visuals().warn_fg_color, w);
                }
            }
        });
    }
}

/// The line above the points: the size of the bias correction.
fn bias_summary(capture: &StereoCapture) -> String {
    let corrected: Vec<&CorrectedPoint> = capture
        .points
        .iter()
        .filter_map(|p| p.corrected.as_ref())
        .collect();
    let px = corrected
        .iter()
        .flat_map(|c| c.correction_px)
        .fold(0.0, f64::max);
    let um = corrected.iter().map(|c| c.shift_um).fold(0.0, f64::max);
    format!(
        "Perspective bias removed from {} of {} points (radius {} mm): ellipse centres moved up to {px:.4} px, points up to {um:.1} µm",
        corrected.len(),
        capture.points.len(),
        capture.target_radius_mm
    )
}

fn points_table(ui: &mut egui::Ui, capture: &StereoCapture, corrected: bool) {
    let with_bias = corrected && capture.correction_error.is_none();
    // Two-line headers carry the units, so the columns stay as narrow as
    // their numbers.
    let mut headers = vec![
        "id",
        "X\n(mm)",
        "Y\n(mm)",
        "Z\n(mm)",
        "σ 3D\n(µm)",
        "|e| cam 0\n(px)",
        "|e| cam 1\n(px)",
        "RMS\n(px)",
        "Δ truth\n(µm)",
    ];
    if with_bias {
        headers.extend(["bias cam 0\n(px)", "bias cam 1\n(px)", "3D shift\n(µm)"]);
    }
    egui::Grid::new("stereo-points")
        .striped(true)
        .num_columns(headers.len())
        .show(ui, |ui| {
            for h in &headers {
                ui.strong(*h);
            }
            ui.end_row();
            for p in &capture.points {
                let fix = p.corrected.as_ref().filter(|_| with_bias);
                let t = p.shown(with_bias);
                ui.monospace(p.id.map_or("T?".to_string(), |id| format!("T{id}")));
                for v in [t.point_mm.x, t.point_mm.y, t.point_mm.z] {
                    ui.monospace(format!("{v:.3}"));
                }
                ui.monospace(p.sigma_um.map_or("–".into(), |s| format!("{s:.1}")));
                for e in &t.reprojection_errors_px {
                    ui.monospace(format!("{:.4}", e.norm()));
                }
                ui.monospace(format!("{:.4}", t.reproj_rms_px));
                let error = fix.map(|c| c.error_um).or(p.error_um);
                ui.monospace(error.map_or("–".into(), |e| format!("{e:.1}")));
                if with_bias {
                    match fix {
                        Some(c) => {
                            for b in c.correction_px {
                                ui.monospace(format!("{b:.4}"));
                            }
                            ui.monospace(format!("{:.1}", c.shift_um));
                        }
                        None => {
                            for _ in 0..3 {
                                ui.monospace("–");
                            }
                        }
                    }
                }
                ui.end_row();
            }
        });
    for (k, r) in capture.reports.iter().enumerate() {
        for w in &r.warnings {
            ui.colored_label(ui.visuals().warn_fg_color, format!("camera {k}: {w}"));
        }
    }
}
