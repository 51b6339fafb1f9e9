//! The triangulated points in top (X–Z) and side (Z–up) views, labelled
//! with their ids.

use egui_plot::{Plot, PlotPoint, PlotPoints, Points, Text};

use super::MATCHED;
use crate::workflows::stereo_capture::StereoCapture;

/// Draws the two views side by side, each `width` x `height` points.
pub(super) fn top_and_side_views(
    ui: &mut egui::Ui,
    capture: &StereoCapture,
    corrected: bool,
    width: f32,
    height: f32,
) {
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
            crate::app::plot_style::readable(
                Plot::new(id)
                    .width(width)
                    .height(height)
                    .data_aspect(1.0)
                    .allow_scroll(false),
                x_label,
                y_label,
            )
            .show(ui, |plot| {
                for (p, l) in data.iter().zip(&labels) {
                    plot.text(
                        Text::new("ids", PlotPoint::new(p[0] + 12.0, p[1] + 12.0), l.as_str())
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
}
