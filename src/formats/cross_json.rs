//! The output of `poselab cross` read back as an input (FORMATS.md
//! `cross`), as `poselab lasercross` takes it: `center.x`, `center.y`,
//! `h_line.angle_deg` and `v_line.angle_deg` are used, other keys ignored.
//! `"format": 1` is required. A document without `center` (the search found
//! no cross) is valid and reads as `None`; one with `center` but without
//! both lines is refused.

use serde::Deserialize;

use super::json::{check_format_version, parse};
use super::FormatError;
use crate::pipeline::lasercross::image_from_screen::ImageCross;

#[derive(Deserialize)]
struct Xy {
    x: f64,
    y: f64,
}

#[derive(Deserialize)]
struct Line {
    angle_deg: f64,
}

#[derive(Deserialize)]
struct CrossFile {
    format: u32,
    #[serde(default)]
    center: Option<Xy>,
    #[serde(default)]
    h_line: Option<Line>,
    #[serde(default)]
    v_line: Option<Line>,
}

/// Parses one `poselab cross` output; `None` when it found no cross.
pub fn parse_cross(text: &str, file: &str) -> Result<Option<ImageCross>, FormatError> {
    let c: CrossFile = parse(text, file)?;
    check_format_version(c.format, file)?;
    match (c.center, c.h_line, c.v_line) {
        (Some(center), Some(h), Some(v)) => Ok(Some(ImageCross {
            center_px: [center.x, center.y],
            h_angle_deg: h.angle_deg,
            v_angle_deg: v.angle_deg,
        })),
        (None, _, _) => Ok(None),
        _ => Err(FormatError::at(
            file,
            None,
            None,
            "a cross needs center, h_line and v_line",
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cross_output_reads_back_and_extra_keys_are_ignored() {
        let text = "{\"format\":1,\"image\":\"k0.png\",\"center\":{\"x\":1021.5,\"y\":760.25},\
                    \"angle_deg\":0.412,\"h_line\":{\"angle_deg\":0.409,\"points_used\":1830},\
                    \"v_line\":{\"angle_deg\":0.415,\"points_used\":1402},\"elapsed_ms\":0.9}";
        let c = parse_cross(text, "k.json").unwrap().unwrap();
        assert_eq!(c.center_px, [1021.5, 760.25]);
        assert_eq!((c.h_angle_deg, c.v_angle_deg), (0.409, 0.415));
        let none = parse_cross(
            "{\"format\":1,\"image\":\"q.png\",\"center\":null}",
            "q.json",
        );
        assert_eq!(none.unwrap(), None);
    }

    #[test]
    fn bad_documents_name_the_file_and_key() {
        let e =
            parse_cross("{\"format\":1,\"center\":{\"x\":\"a\",\"y\":1}}", "p.json").unwrap_err();
        assert_eq!(
            (e.file.as_str(), e.place.as_deref()),
            ("p.json", Some("center.x"))
        );
        let e = parse_cross("{\"format\":2}", "p.json").unwrap_err();
        assert_eq!(e.place.as_deref(), Some("format"));
        let e = parse_cross("{\"format\":1,\"center\":{\"x\":1,\"y\":1}}", "p.json").unwrap_err();
        assert_eq!(
            e.to_string(),
            "p.json: a cross needs center, h_line and v_line"
        );
        let e = parse_cross("", "p.json").unwrap_err();
        assert!(e.to_string().starts_with("p.json"), "{e}");
    }
}
