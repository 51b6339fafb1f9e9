//! The toolbar of the single-image panels (Laser cross, Targets): where the
//! image comes from — a virtual-rig render with a seed, or the image open
//! in the Camera view — and whether a measurement is running.

/// What the user asked for in the toolbar this frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SourceRequest {
    /// Nothing.
    None,
    /// Render a new virtual-rig image with the current seed and measure it.
    Render,
    /// Measure the Camera view's image.
    CameraImage,
}

/// The labels of the toolbar's two buttons.
pub struct SourceLabels {
    /// The render button, e.g. "Render and measure".
    pub render: &'static str,
    /// The Camera-view button, e.g. "Measure Camera view image".
    pub camera_image: &'static str,
}

/// Draws the seed, the two source buttons and a spinner while `busy`, after
/// whatever `extra` adds (method choice, options); the Camera-view button is
/// enabled only when `has_camera_image`.
pub fn source_bar(
    ui: &mut egui::Ui,
    seed: &mut u64,
    labels: &SourceLabels,
    has_camera_image: bool,
    busy: bool,
    extra: impl FnOnce(&mut egui::Ui),
) -> SourceRequest {
    let mut request = SourceRequest::None;
    ui.horizontal(|ui| {
        extra(ui);
        ui.add(egui::DragValue::new(seed).prefix("seed "));
        if ui.button(labels.render).clicked() {
            request = SourceRequest::Render;
        }
        if ui
            .add_enabled(has_camera_image, egui::Button::new(labels.camera_image))
            .clicked()
        {
            request = SourceRequest::CameraImage;
        }
        if busy {
            ui.spinner();
        }
    });
    request
}
