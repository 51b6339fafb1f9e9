//! Fonts. egui's built-in Ubuntu-Light lacks glyphs metrologists use every
//! day (″ for arc-seconds, → , ≤), so DejaVu Sans from the system (Debian
//! package `fonts-dejavu-core`, installed by `scripts/install-system-packages`)
//! is added as a fallback for every family. Without it text still draws,
//! with boxes for the missing glyphs.

use egui::epaint::text::{FontInsert, FontPriority, InsertFontFamily};
use egui::{FontData, FontFamily};

const FALLBACKS: [(&str, &str, FontFamily); 2] = [
    (
        "dejavu-sans",
        "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
        FontFamily::Proportional,
    ),
    (
        "dejavu-sans-mono",
        "/usr/share/fonts/truetype/dejavu/DejaVuSansMono.ttf",
        FontFamily::Monospace,
    ),
];

/// Adds the system fallback fonts that exist; returns how many were added.
pub fn install_fallback_fonts(ctx: &egui::Context) -> usize {
    let mut added = 0;
    for (name, path, family) in FALLBACKS {
        if let Ok(bytes) = std::fs::read(path) {
            ctx.add_font(FontInsert {
                name: name.to_string(),
                data: FontData::from_owned(bytes),
                families: vec![InsertFontFamily {
                    family,
                    priority: FontPriority::Lowest,
                }],
            });
            added += 1;
        }
    }
    added
}
