//! A page of a certificate as a PNG, for a preview in the workbench and
//! for the snapshot test: rendered by poppler's `pdftoppm` (Debian
//! package `poppler-utils`, installed by `scripts/install-system-packages`),
//! which reads the PDF on stdin and writes the PNG on stdout. poselab has
//! no PDF rasteriser of its own; without `pdftoppm` the preview is
//! refused with that reason, and the certificate itself is unaffected.

use std::io::Write;
use std::process::{Command, Stdio};

use super::ReportError;

/// Page `page` (1-based) of `pdf` as PNG bytes at `dpi`.
pub fn render_page_png(pdf: &[u8], page: usize, dpi: u32) -> Result<Vec<u8>, ReportError> {
    if page == 0 || dpi == 0 {
        return Err(ReportError::Pdf(format!(
            "page {page} at {dpi} dpi: both start at 1"
        )));
    }
    let mut child = Command::new("pdftoppm")
        .args([
            "-png",
            "-r",
            &dpi.to_string(),
            "-f",
            &page.to_string(),
            "-l",
            &page.to_string(),
            "-singlefile",
            "-",
        ])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| {
            ReportError::Pdf(format!(
                "cannot run pdftoppm for the preview ({e}); install poppler-utils"
            ))
        })?;
    if let Some(mut stdin) = child.stdin.take() {
        stdin
            .write_all(pdf)
            .map_err(|e| ReportError::Pdf(format!("pdftoppm: {e}")))?;
    }
    let out = child
        .wait_with_output()
        .map_err(|e| ReportError::Pdf(format!("pdftoppm: {e}")))?;
    if !out.status.success() || !out.stdout.starts_with(b"\x89PNG") {
        return Err(ReportError::Pdf(format!(
            "pdftoppm could not render page {page}: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        )));
    }
    Ok(out.stdout)
}

/// Page `page` of `pdf` as an RGBA image at `dpi` (for a texture).
pub fn render_page_rgba(
    pdf: &[u8],
    page: usize,
    dpi: u32,
) -> Result<image::RgbaImage, ReportError> {
    let png = render_page_png(pdf, page, dpi)?;
    image::load_from_memory_with_format(&png, image::ImageFormat::Png)
        .map(|i| i.to_rgba8())
        .map_err(|e| ReportError::Pdf(format!("the preview PNG does not decode: {e}")))
}
