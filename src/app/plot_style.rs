//! One look for every chart of the workbench: axis ticks on the 1-2-5
//! sequence dense enough that every axis carries at least three labelled
//! values, a title above the plot, headroom for the legend, and one colour
//! per ISO 9283 pose point wherever points are drawn.
//!
//! egui_plot's default grid steps are powers of ten; an x axis needs 60 px
//! between labels, so a 300 px plot spanning ±45 µm showed the single tick
//! "0". Steps of 1, 2 and 5 × 10ᵏ give a label every 60–150 px instead.

use egui::Color32;
use std::ops::RangeInclusive;

use egui_plot::{uniform_grid_spacer, AxisHints, GridInput, GridMark, Plot};

/// Pixels between x labels: labels fade in from 40 px and are full at
/// 50 px (egui_plot's default is 60–80 px, too wide for short numbers;
/// it still skips a label that does not fit).
const X_LABEL_PX: f64 = 46.0;
/// Pixels between y labels (full strength from 20 px; a label is about
/// 14 px high).
const Y_LABEL_PX: f64 = 20.0;
/// Pixels per `GridInput::base_step_size` (egui_plot's minimum grid
/// spacing, 8 px).
const BASE_STEP_PX: f64 = 8.0;

/// The smallest of 1, 2, 5 × 10ᵏ that is at least `min` (`min` > 0 and
/// finite; anything else gives 1).
pub fn nice_step(min: f64) -> f64 {
    if !(min.is_finite() && min > 0.0) {
        return 1.0;
    }
    let decade = 10f64.powf(min.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * decade)
        .find(|&s| s >= min * (1.0 - 1e-12))
        .unwrap_or(10.0 * decade)
}

/// Grid steps (fine, labelled, coarse) for an axis whose labels need
/// `label_px` between them.
fn steps(input: GridInput, label_px: f64) -> [f64; 3] {
    let fine = nice_step(input.base_step_size);
    let labelled = nice_step(input.base_step_size * label_px / BASE_STEP_PX).max(fine);
    [fine, labelled, labelled * 10.0]
}

/// `plot` with its axis titles (with units) and 1-2-5 grid steps labelled
/// densely enough on both axes.
pub fn readable<'a>(plot: Plot<'a>, x_label: &str, y_label: &str) -> Plot<'a> {
    let x = AxisHints::new_x()
        .label(x_label)
        .formatter(tick_label)
        .label_spacing((X_LABEL_PX as f32 - 10.0)..=X_LABEL_PX as f32);
    let y = AxisHints::new_y()
        .label(y_label)
        .formatter(tick_label)
        .label_spacing((Y_LABEL_PX as f32 - 6.0)..=Y_LABEL_PX as f32);
    plot.custom_x_axes(vec![x])
        .custom_y_axes(vec![y])
        .x_grid_spacer(uniform_grid_spacer(|i| steps(i, X_LABEL_PX)))
        .y_grid_spacer(uniform_grid_spacer(|i| steps(i, Y_LABEL_PX)))
}

/// A tick's value with as many decimals as its step needs (0.5 → one,
/// 20 → none), so that neighbouring labels never read alike.
fn tick_label(mark: GridMark, _range: &RangeInclusive<f64>) -> String {
    let decimals = if mark.step_size > 0.0 && mark.step_size.is_finite() {
        (-mark.step_size.log10().floor()).clamp(0.0, 6.0) as usize
    } else {
        0
    };
    let text = format!("{:.*}", decimals, mark.value);
    // "-0" reads as a different value from "0".
    if text
        .trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        text.trim_start_matches('-').to_string()
    } else {
        text
    }
}

/// The colour of pose point `k` (0 = P1), the same in every chart.
pub fn point_color(k: usize) -> Color32 {
    const COLORS: [Color32; 5] = [
        Color32::from_rgb(230, 90, 90),
        Color32::from_rgb(90, 160, 255),
        Color32::from_rgb(120, 200, 90),
        Color32::from_rgb(230, 170, 50),
        Color32::from_rgb(190, 110, 230),
    ];
    COLORS[k % COLORS.len()]
}

/// A chart's title, drawn above it.
pub fn title(ui: &mut egui::Ui, text: impl Into<String>) {
    ui.label(egui::RichText::new(text.into()).strong());
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps_follow_the_1_2_5_sequence() {
        for (min, step) in [
            (0.7, 1.0),
            (1.0, 1.0),
            (1.01, 2.0),
            (3.0, 5.0),
            (7.5, 10.0),
            (12.0, 20.0),
            (0.0031, 0.005),
            (4.0e5, 5.0e5),
        ] {
            let got = nice_step(min);
            assert!((got - step).abs() <= step * 1e-12, "{min}: {got} != {step}");
        }
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert_eq!(nice_step(bad), 1.0);
        }
    }

    #[test]
    fn tick_labels_carry_the_decimals_of_their_step() {
        let r = 0.0..=10.0;
        let label = |value, step_size| tick_label(GridMark { value, step_size }, &r);
        assert_eq!(label(1.5, 0.5), "1.5");
        assert_eq!(label(2.0, 0.5), "2.0");
        assert_eq!(label(40.0, 20.0), "40");
        assert_eq!(label(0.004, 0.002), "0.004");
        assert_eq!(label(-0.0, 5.0), "0");
        assert_eq!(label(-1e-17, 0.1), "0.0");
    }

    #[test]
    fn a_300_px_axis_over_90_um_gets_at_least_three_labels() {
        // ±45 µm over 300 px: base step = 8 px worth of data.
        let span = 90.0;
        let input = GridInput {
            bounds: (-45.0, 45.0),
            base_step_size: span / 300.0 * BASE_STEP_PX,
        };
        let [_, labelled, _] = steps(input, X_LABEL_PX);
        let labels = (span / labelled).floor() as usize + 1;
        assert!(labels >= 3, "step {labelled} µm gives {labels} labels");
        // And the labels are far enough apart for egui_plot to draw them.
        assert!(labelled / span * 300.0 >= X_LABEL_PX);
    }
}
