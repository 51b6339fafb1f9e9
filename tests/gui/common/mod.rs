//! The snapshot tests' shared harness helpers (one copy for every
//! module of `tests/gui/`).

use std::path::{Path, PathBuf};

use egui_kittest::Harness;

/// A path inside the package.
pub fn manifest(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// The same fonts as the application (see `app::fonts`); the snapshots need
/// the system's DejaVu Sans, which `make test` installs.
pub fn with_fonts(ctx: &egui::Context) {
    assert_eq!(
        poselab::app::fonts::install_fallback_fonts(ctx),
        2,
        "fonts-dejavu-core missing"
    );
}

/// Snapshot-compares and, with `POSELAB_SCREENSHOTS=1`, writes the same
/// render to `screenshots/` for the README.
pub fn snapshot<T>(h: &mut Harness<'_, T>, name: &str) {
    h.snapshot(name);
    if std::env::var_os("POSELAB_SCREENSHOTS").is_some() {
        let image = h.render().expect("render for screenshot");
        let dir = manifest("screenshots");
        std::fs::create_dir_all(&dir).expect("screenshots dir");
        image
            .save(dir.join(format!("{name}.png")))
            .expect("write screenshot");
    }
}
