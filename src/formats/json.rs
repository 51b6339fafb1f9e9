//! JSON inputs read with the key path of every error (FORMATS.md).

use serde::de::DeserializeOwned;

use super::FormatError;

/// Parses JSON text into `T`; an error names the file, the line and the key
/// path (e.g. `cameras[1].intrinsics.fx`).
pub fn parse<T: DeserializeOwned>(text: &str, file: &str) -> Result<T, FormatError> {
    let mut de = serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let place = (path != ".").then_some(path);
        FormatError::at(
            file,
            Some(inner.line() as u64),
            place.as_deref(),
            inner.to_string(),
        )
    })
}

/// Checks a `"format"` field: only version 1 exists.
pub fn check_format_version(version: u32, file: &str) -> Result<(), FormatError> {
    if version == 1 {
        Ok(())
    } else {
        Err(FormatError::at(
            file,
            None,
            Some("format"),
            format!("format version {version} is not supported (this poselab reads version 1)"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Deserialize, Debug)]
    #[allow(dead_code)]
    struct Inner {
        fx: f64,
    }
    #[derive(serde::Deserialize, Debug)]
    #[allow(dead_code)]
    struct Outer {
        format: u32,
        cameras: Vec<Inner>,
    }

    #[test]
    fn errors_carry_the_key_path() {
        let e = parse::<Outer>(
            "{\"format\":1,\n\"cameras\":[{\"fx\":1},{\"fx\":\"a\"}]}",
            "rig.json",
        )
        .unwrap_err();
        assert_eq!(e.place.as_deref(), Some("cameras[1].fx"));
        assert_eq!(e.line, Some(2));
        assert!(matches!(
            check_format_version(2, "rig.json"),
            Err(FormatError { place: Some(ref p), .. }) if p == "format"
        ));
        assert!(matches!(
            parse::<Outer>("", "rig.json"),
            Err(FormatError { line: Some(1), .. })
        ));
    }
}
