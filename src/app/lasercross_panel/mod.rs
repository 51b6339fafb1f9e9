//! The "Laser cross rig" tab (issue #7 item 9): the three camera views of
//! the laser-cross rig side by side with the found crosses overlaid, the
//! live 6-DoF deviation from a reference pose in µm and arc-seconds with
//! 1σ uncertainties and the seed's redundancy residuals, and a rolling plot
//! of the six components while the virtual robot returns to a taught pose
//! again and again.
//!
//! Every number comes from the pipeline ([`crate::pipeline::lasercross::chain`])
//! or the virtual rig ([`crate::sim::lasercross_images`]). Rendering and
//! the cross search (three 5 MP images per pose) run in jobs; only the
//! inverse (well under a millisecond) runs on the UI thread, so that
//! "Set reference pose" takes effect at once, also while streaming.

use std::collections::VecDeque;
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::sync::Arc;
use std::time::Duration;

use egui::Color32;
use egui_plot::{Legend, Line, Plot, PlotPoints, Points};
use nalgebra::Isometry3;

use super::camera_view::CameraView;
use super::overlay::Shape;
use crate::jobs::{Job, JobError, JobState};
use crate::pipeline::image::GrayImage;
use crate::pipeline::lasercross::chain::{
    deviation_from_found, find_crosses, ChainMeasurement, ChainOptions, FoundCrosses,
};
use crate::pipeline::lasercross::ScreenId;
use crate::pipeline::stripe::CrossResult;
use crate::sim::lasercross_images::{render_rig_images, true_deviation, CrossLook, PoseScatter};
use crate::sim::lasercross_rig::VirtualLaserCrossRig;

/// Samples kept in the rolling plot.
pub const HISTORY_LEN: usize = 120;
/// Seed of the virtual rig, its trajectory and its image noise.
const SEED: u64 = 7;

/// One pose as the cameras saw it.
#[derive(Clone)]
pub struct Frame {
    /// Visit number along the trajectory.
    pub index: u64,
    /// The actual fixture pose (ground truth of the virtual rig).
    pub true_pose: Isometry3<f64>,
    /// The images of screens k, p, q.
    pub images: [Arc<GrayImage>; 3],
    /// The crosses found in them.
    pub found: FoundCrosses,
    /// The images as shown: binned by `display_bin` when a camera image is
    /// larger than the GPU's largest texture.
    pub display: [Arc<GrayImage>; 3],
    /// The display binning factor (1 = full resolution).
    pub display_bin: u32,
}

/// One measured sample: a frame against the reference.
#[derive(Clone)]
pub struct Sample {
    /// The frame's visit number.
    pub index: u64,
    /// The chain's result (deviation with uncertainties, timing).
    pub measurement: ChainMeasurement,
    /// The true deviation (mm, deg) from the virtual rig.
    pub true_translation_mm: [f64; 3],
    /// The true rotation deviation (deg).
    pub true_rotation_deg: [f64; 3],
}

struct Stream {
    job: Job<()>,
    frames: Receiver<Frame>,
}

/// The panel's state.
pub struct LaserCrossPanel {
    rig: Option<VirtualLaserCrossRig>,
    /// Why there is no rig, or the last failure.
    pub error: Option<String>,
    look: CrossLook,
    options: ChainOptions,
    scatter: PoseScatter,
    views: [CameraView; 3],
    /// The reference frame.
    pub reference: Option<Frame>,
    /// The latest frame.
    pub latest_frame: Option<Frame>,
    /// The latest measured sample.
    pub latest: Option<Sample>,
    /// The rolling history (oldest first).
    pub history: VecDeque<Sample>,
    capture: Option<Job<(Frame, Frame)>>,
    capture_progress: (f32, String),
    max_texture_side: usize,
    stream: Option<Stream>,
    next_index: u64,
    started: bool,
    /// Show the per-step timing (off in snapshot tests: it varies run to run).
    pub timing_visible: bool,
}

impl Default for LaserCrossPanel {
    fn default() -> Self {
        let (rig, error) = match VirtualLaserCrossRig::typical(SEED) {
            Ok(r) => (Some(r), None),
            Err(e) => (None, Some(format!("virtual rig: {e}"))),
        };
        Self {
            rig,
            error,
            look: CrossLook::default(),
            options: ChainOptions::default(),
            scatter: PoseScatter::typical(SEED),
            views: Default::default(),
            reference: None,
            latest_frame: None,
            latest: None,
            history: VecDeque::new(),
            capture: None,
            capture_progress: (0.0, String::new()),
            // The smallest common GPU limit until the first frame tells.
            max_texture_side: 2048,
            stream: None,
            next_index: 0,
            started: false,
            timing_visible: true,
        }
    }
}

/// Renders and searches one visit of the trajectory.
fn capture_frame(
    rig: &VirtualLaserCrossRig,
    look: &CrossLook,
    options: &ChainOptions,
    scatter: &PoseScatter,
    index: u64,
    max_side: usize,
) -> Result<Frame, JobError> {
    let pose = scatter.pose(index);
    let images = render_rig_images(
        rig,
        &pose,
        look,
        SEED.wrapping_mul(1000).wrapping_add(index),
    )
    .map_err(|e| JobError::Failed(e.to_string()))?;
    let found = find_crosses(images.images.each_ref(), options)
        .map_err(|e| JobError::Failed(e.to_string()))?;
    let images = images.images.map(Arc::new);
    let largest = images
        .iter()
        .map(|i| i.width().max(i.height()) as usize)
        .max()
        .unwrap_or(1);
    let bin = largest.div_ceil(max_side.max(1)).max(1) as u32;
    let display = images.clone().map(|i| binned(&i, bin).map_or(i, Arc::new));
    Ok(Frame {
        index,
        true_pose: pose,
        images,
        found,
        display,
        display_bin: bin,
    })
}

/// The mean of every `bin` x `bin` block, for display only (a texture
/// larger than the GPU allows would abort the frame). `None` for bin 1.
fn binned(image: &GrayImage, bin: u32) -> Option<GrayImage> {
    if bin <= 1 {
        return None;
    }
    let (w, h) = (image.width() / bin, image.height() / bin);
    let mut data = Vec::with_capacity(w as usize * h as usize);
    let n = bin * bin;
    for y in 0..h {
        for x in 0..w {
            let mut sum = 0u32;
            for dy in 0..bin {
                let row = image.row(y * bin + dy);
                for dx in 0..bin {
                    sum += row[(x * bin + dx) as usize] as u32;
                }
            }
            data.push(((sum + n / 2) / n) as u16);
        }
    }
    GrayImage::from_vec(w, h, image.depth(), data).ok()
}

/// A camera pixel coordinate in the binned display image (pixel centres
/// at integers in both, FORMATS.md).
fn to_display(x: f64, bin: u32) -> f64 {
    let f = bin.max(1) as f64;
    (x - (f - 1.0) / 2.0) / f
}

impl LaserCrossPanel {
    /// Whether a capture or a stream is running.
    pub fn is_busy(&self) -> bool {
        self.capture.is_some() || self.stream.is_some()
    }

    /// Whether the stream is running.
    pub fn is_streaming(&self) -> bool {
        self.stream.is_some()
    }

    /// Starts the capture of a reference and a first pose.
    pub fn start_capture(&mut self, notify: impl Fn() + Send + Sync + 'static) {
        let Some(rig) = self.rig.clone() else {
            return;
        };
        if self.is_busy() {
            return;
        }
        self.started = true;
        let (look, options, scatter) = (self.look, self.options, self.scatter);
        let max_side = self.max_texture_side;
        let first = self.next_index;
        self.next_index += 2;
        self.capture = Some(Job::spawn("laser-cross capture", notify, move |ctx| {
            ctx.progress(0.0, "rendering and measuring the reference pose");
            let reference = capture_frame(&rig, &look, &options, &scatter, first, max_side)?;
            ctx.checkpoint()?;
            ctx.progress(0.5, "rendering and measuring the current pose");
            let current = capture_frame(&rig, &look, &options, &scatter, first + 1, max_side)?;
            Ok((reference, current))
        }));
    }

    /// Starts streaming visits of the trajectory until stopped.
    pub fn start_stream(&mut self, notify: impl Fn() + Send + Sync + 'static) {
        let Some(rig) = self.rig.clone() else {
            return;
        };
        if self.is_busy() || self.reference.is_none() {
            return;
        }
        let (look, options, scatter) = (self.look, self.options, self.scatter);
        let max_side = self.max_texture_side;
        let first = self.next_index;
        let (tx, rx) = mpsc::channel();
        let job = Job::spawn("laser-cross stream", notify, move |ctx| {
            let mut index = first;
            loop {
                ctx.checkpoint()?;
                let frame = capture_frame(&rig, &look, &options, &scatter, index, max_side)?;
                if tx.send(frame).is_err() {
                    // The panel is gone: nobody wants more frames.
                    return Ok(());
                }
                index += 1;
                ctx.progress(0.0, format!("pose {index}"));
            }
        });
        self.stream = Some(Stream { job, frames: rx });
    }

    /// Stops the stream (the frame being rendered is dropped).
    pub fn stop_stream(&mut self) {
        if let Some(s) = self.stream.take() {
            s.job.cancel();
            // Frames that arrived are still measured.
            while let Ok(frame) = s.frames.try_recv() {
                self.apply_frame(frame);
            }
        }
    }

    /// Makes the latest frame the reference: later samples are deviations
    /// from it, and the plot starts again.
    pub fn set_reference(&mut self) {
        if let Some(frame) = self.latest_frame.clone() {
            self.reference = Some(frame.clone());
            self.history.clear();
            self.apply_frame(frame);
        }
    }

    /// Waits for the capture job and applies its result (for tests).
    pub fn finish_jobs_blocking(&mut self) {
        if let Some(job) = self.capture.take() {
            self.apply_capture(job.wait());
        }
    }

    /// Streams `n` samples, waiting for each, then stops (for tests).
    pub fn stream_blocking(&mut self, n: usize) {
        self.finish_jobs_blocking();
        self.start_stream(|| {});
        for _ in 0..n {
            let Some(stream) = &self.stream else {
                return;
            };
            match stream.frames.recv_timeout(Duration::from_secs(600)) {
                Ok(frame) => self.apply_frame(frame),
                Err(RecvTimeoutError::Timeout | RecvTimeoutError::Disconnected) => break,
            }
        }
        if let Some(s) = self.stream.take() {
            s.job.cancel();
            let _ = s.job.wait();
        }
    }

    fn apply_capture(&mut self, result: Result<(Frame, Frame), JobError>) {
        match result {
            Ok((reference, current)) => {
                self.reference = Some(reference);
                self.history.clear();
                self.apply_frame(current);
            }
            Err(JobError::Cancelled) => {}
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    /// Measures a frame against the reference and shows it.
    fn apply_frame(&mut self, frame: Frame) {
        self.next_index = self.next_index.max(frame.index + 1);
        let (Some(rig), Some(reference)) = (&self.rig, &self.reference) else {
            return;
        };
        match deviation_from_found(&rig.nominal, &reference.found, &frame.found, &self.options) {
            Ok(measurement) => {
                let (t, r) = true_deviation(&reference.true_pose, &frame.true_pose);
                let sample = Sample {
                    index: frame.index,
                    measurement,
                    true_translation_mm: t,
                    true_rotation_deg: r,
                };
                self.history.push_back(sample.clone());
                while self.history.len() > HISTORY_LEN {
                    self.history.pop_front();
                }
                self.latest = Some(sample);
                self.error = None;
            }
            Err(e) => self.error = Some(e.to_string()),
        }
        for id in ScreenId::ALL {
            let i = id.index();
            let view = &mut self.views[i];
            let bin = frame.display_bin;
            view.set_image(frame.display[i].clone());
            view.overlays.items.clear();
            let reference_center = reference.found.results[i].geometry;
            view.overlays.point(
                to_display(reference_center.center_x_px, bin),
                to_display(reference_center.center_y_px, bin),
                Color32::from_rgb(255, 150, 40),
            );
            push_cross_overlays(view, &frame.found.results[i], bin);
        }
        self.latest_frame = Some(frame);
    }

    fn poll_jobs(&mut self) {
        if let Some(job) = &mut self.capture {
            match job.poll() {
                JobState::Running(p) => self.capture_progress = (p.fraction, p.text),
                JobState::Finished(result) => {
                    self.capture = None;
                    self.apply_capture(result);
                }
                JobState::Done => self.capture = None,
            }
        }
        let mut frames = Vec::new();
        let mut ended = None;
        if let Some(stream) = &mut self.stream {
            while let Ok(frame) = stream.frames.try_recv() {
                frames.push(frame);
            }
            if let JobState::Finished(result) = stream.job.poll() {
                ended = Some(result);
            }
        }
        for frame in frames {
            self.apply_frame(frame);
        }
        if let Some(result) = ended {
            self.stream = None;
            if let Err(e) = result {
                if e != JobError::Cancelled {
                    self.error = Some(e.to_string());
                }
            }
        }
    }

    /// Draws the panel.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        let notify = {
            let c = ui.ctx().clone();
            move || c.request_repaint()
        };
        self.max_texture_side = ui.ctx().input(|i| i.max_texture_side);
        if !self.started {
            self.start_capture(notify.clone());
        }
        self.poll_jobs();
        self.toolbar(ui, notify);
        let view_height = (ui.available_height() * 0.45).clamp(160.0, 420.0);
        // Each view draws into a child of a fixed rectangle, clipped to it:
        // the camera toolbar is wider than a third of a small window, and
        // its overflow must not push the next view (or the panel) wider.
        let (row, _) = ui.allocate_exact_size(
            egui::vec2(ui.available_width(), view_height + 52.0),
            egui::Sense::hover(),
        );
        let gap = ui.spacing().item_spacing.x;
        let each = (row.width() - 2.0 * gap) / 3.0;
        for id in ScreenId::ALL {
            let x0 = row.min.x + id.index() as f32 * (each + gap);
            let rect = egui::Rect::from_min_size(
                egui::pos2(x0, row.min.y),
                egui::vec2(each, row.height()),
            );
            let mut child = ui.new_child(
                egui::UiBuilder::new()
                    .max_rect(rect)
                    .id_salt(("lasercross-view", id.index()))
                    .layout(egui::Layout::top_down(egui::Align::Min)),
            );
            child.set_clip_rect(rect.intersect(ui.clip_rect()));
            child.strong(format!("Screen {id}"));
            child.small(self.cross_caption(id));
            if let Some(f) = self.latest_frame.as_ref().filter(|f| f.display_bin > 1) {
                child.small(format!(
                    "shown {0}×{0} binned (GPU texture limit); cursor in binned px",
                    f.display_bin
                ));
            }
            self.views[id.index()].ui(&mut child);
        }
        ui.separator();
        ui.columns(2, |cols| {
            self.readout(&mut cols[0]);
            self.plots(&mut cols[1]);
        });
    }

    fn toolbar(&mut self, ui: &mut egui::Ui, notify: impl Fn() + Send + Sync + Clone + 'static) {
        ui.horizontal(|ui| {
            let busy = self.is_busy();
            if ui
                .add_enabled(!busy, egui::Button::new("Capture"))
                .on_hover_text("Render and measure a reference and a current pose")
                .clicked()
            {
                self.start_capture(notify.clone());
            }
            if self.is_streaming() {
                if ui.button("Stop").clicked() {
                    self.stop_stream();
                }
            } else if ui
                .add_enabled(
                    !busy && self.reference.is_some(),
                    egui::Button::new("Start"),
                )
                .on_hover_text("Move the virtual robot back to the taught pose again and again")
                .clicked()
            {
                self.start_stream(notify.clone());
            }
            if ui
                .add_enabled(
                    self.latest_frame.is_some() && self.capture.is_none(),
                    egui::Button::new("Set reference pose"),
                )
                .on_hover_text("Measure from the latest pose on")
                .clicked()
            {
                self.set_reference();
            }
            if let Some(job) = &self.capture {
                let p = self.capture_progress.clone();
                ui.add(egui::ProgressBar::new(p.0).text(p.1).desired_width(260.0));
                if ui.button("Cancel").clicked() {
                    job.cancel();
                }
            }
            if self.is_streaming() {
                ui.spinner();
                ui.label("streaming");
            }
            ui.label(format!(
                "{} sample(s) since the reference",
                self.history.len()
            ));
            if let Some(r) = &self.reference {
                ui.label(format!("reference: pose {}", r.index));
            }
        });
        if let Some(e) = &self.error {
            ui.colored_label(Color32::from_rgb(230, 80, 60), e);
        }
    }

    fn cross_caption(&self, id: ScreenId) -> String {
        let Some(frame) = &self.latest_frame else {
            return "no image yet".into();
        };
        let g = &frame.found.results[id.index()].geometry;
        format!(
            "centre ({:.3}, {:.3}) px, fit σ ({:.4}, {:.4}) px; h {:.4}°, v {:.4}°",
            g.center_x_px,
            g.center_y_px,
            g.sigma_center_x_px,
            g.sigma_center_y_px,
            g.h_angle_deg,
            g.v_angle_deg
        )
    }

    fn readout(&self, ui: &mut egui::Ui) {
        let Some(s) = &self.latest else {
            ui.label("No measurement yet.");
            return;
        };
        let d = &s.measurement.deviation;
        ui.strong(format!(
            "6-DoF deviation of pose {} from the reference (1σ)",
            s.index
        ));
        egui::Grid::new("lasercross-readout")
            .num_columns(5)
            .striped(true)
            .show(ui, |ui| {
                for h in ["", "measured", "±1σ", "true (virtual rig)", "error"] {
                    ui.strong(h);
                }
                ui.end_row();
                for k in 0..3 {
                    let name = ["Δx", "Δy", "Δz"][k];
                    let m = d.translation_mm[k] * 1e3;
                    let t = s.true_translation_mm[k] * 1e3;
                    ui.label(name);
                    ui.monospace(format!("{m:+10.3} µm"));
                    ui.monospace(format!("±{:.3} µm", d.translation_sigma_mm[k] * 1e3));
                    ui.monospace(format!("{t:+10.3} µm"));
                    ui.monospace(format!("{:+.3} µm", m - t));
                    ui.end_row();
                }
                for k in 0..3 {
                    let name = ["Δα (about X)", "Δθ (about Y)", "Δγ (about Z)"][k];
                    let m = d.rotation_deg[k] * 3600.0;
                    let t = s.true_rotation_deg[k] * 3600.0;
                    ui.label(name);
                    ui.monospace(format!("{m:+10.3}″"));
                    ui.monospace(format!("±{:.3}″", d.rotation_sigma_deg[k] * 3600.0));
                    ui.monospace(format!("{t:+10.3}″"));
                    ui.monospace(format!("{:+.3}″", m - t));
                    ui.end_row();
                }
            });
        ui.add_space(4.0);
        ui.strong("Redundancy residuals (seed's two estimates of each translation)");
        egui::Grid::new("lasercross-redundancy")
            .num_columns(4)
            .show(ui, |ui| {
                for (k, r) in d.redundancy.iter().enumerate() {
                    ui.label(["x", "y", "z"][k]);
                    ui.monospace(format!(
                        "{} − {}",
                        screen_letter(r.screens[0]),
                        screen_letter(r.screens[1])
                    ));
                    ui.monospace(format!("{:+.3} µm", r.difference_mm * 1e3));
                    ui.monospace(format!(
                        "({:+.3} / {:+.3} µm)",
                        r.estimates_mm[0] * 1e3,
                        r.estimates_mm[1] * 1e3
                    ));
                    ui.end_row();
                }
            });
        ui.label(format!(
            "Largest residual per screen k, p, q: reference {}, current {} (σ; the virtual rig's uncompensated systematic errors); condition number {:.2e}",
            sigmas(&d.reference_residual_sigma),
            sigmas(&d.current_residual_sigma),
            d.condition_number
        ));
        if self.timing_visible {
            let t = &s.measurement.timing;
            ui.label(format!(
                "Timing per pose: crosses {:.1} + {:.1} + {:.1} ms, screen mapping {:.3} ms, inverse {:.3} ms, total {:.1} ms",
                t.find_current_ms[0],
                t.find_current_ms[1],
                t.find_current_ms[2],
                t.screen_map_ms,
                t.inverse_ms,
                t.per_pose_ms()
            ));
        }
    }

    fn plots(&self, ui: &mut egui::Ui) {
        let height = ((ui.available_height() - 40.0) / 2.0).max(100.0);
        let series = |f: &dyn Fn(&Sample) -> f64| -> Vec<[f64; 2]> {
            self.history
                .iter()
                .map(|s| [s.index as f64, f(s)])
                .collect()
        };
        let colors = [
            Color32::from_rgb(230, 90, 80),
            Color32::from_rgb(90, 200, 110),
            Color32::from_rgb(90, 150, 240),
        ];
        ui.strong("Translation deviation (µm)");
        Plot::new("lasercross-translation")
            .height(height)
            .legend(Legend::default())
            .x_axis_label("pose")
            .y_axis_label("µm")
            .show(ui, |p| {
                for k in 0..3 {
                    let name = ["Δx", "Δy", "Δz"][k];
                    let pts = series(&|s| s.measurement.deviation.translation_mm[k] * 1e3);
                    // Markers too: a single sample draws no line.
                    p.points(
                        Points::new(name, PlotPoints::from(pts.clone()))
                            .radius(2.5)
                            .color(colors[k]),
                    );
                    p.line(Line::new(name, PlotPoints::from(pts)).color(colors[k]));
                }
            });
        ui.strong("Rotation deviation (″)");
        Plot::new("lasercross-rotation")
            .height(height)
            .legend(Legend::default())
            .x_axis_label("pose")
            .y_axis_label("″")
            .show(ui, |p| {
                for k in 0..3 {
                    let name = ["Δα", "Δθ", "Δγ"][k];
                    let pts = series(&|s| s.measurement.deviation.rotation_deg[k] * 3600.0);
                    p.points(
                        Points::new(name, PlotPoints::from(pts.clone()))
                            .radius(2.5)
                            .color(colors[k]),
                    );
                    p.line(Line::new(name, PlotPoints::from(pts)).color(colors[k]));
                }
            });
    }
}

fn screen_letter(id: ScreenId) -> &'static str {
    match id {
        ScreenId::K => "k",
        ScreenId::P => "p",
        ScreenId::Q => "q",
    }
}

fn sigmas(v: &[f64; 3]) -> String {
    format!("{:.1}/{:.1}/{:.1}", v[0], v[1], v[2])
}

/// Section centres (every 100th, outliers all), fitted lines and the centre.
fn push_cross_overlays(view: &mut CameraView, r: &CrossResult, bin: u32) {
    let d = |x: f64| to_display(x, bin);
    let inlier = Color32::from_rgb(250, 220, 60);
    let outlier = Color32::from_rgb(240, 60, 60);
    for line in [&r.h_line, &r.v_line] {
        for (k, p) in line.points.iter().enumerate() {
            if !p.inlier {
                view.overlays
                    .point(d(p.point.x_px), d(p.point.y_px), outlier);
            } else if k % 100 == 0 {
                view.overlays
                    .point(d(p.point.x_px), d(p.point.y_px), inlier);
            }
        }
    }
    for (line, color) in [
        (&r.h_line, Color32::from_rgb(80, 200, 255)),
        (&r.v_line, Color32::from_rgb(230, 110, 255)),
    ] {
        view.overlays.push(
            Shape::Line {
                point: (d(line.fit.point_x_px), d(line.fit.point_y_px)),
                angle_deg: line.fit.dir_y.atan2(line.fit.dir_x).to_degrees(),
            },
            color,
            1.0,
        );
    }
    let g = &r.geometry;
    view.overlays.push(
        Shape::Point {
            x: d(g.center_x_px),
            y: d(g.center_y_px),
        },
        Color32::from_rgb(60, 255, 120),
        2.0,
    );
}
