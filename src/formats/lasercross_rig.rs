//! The laser-cross rig description (RON, the serde form of
//! [`LaserCrossRig`]; see [`crate::pipeline::lasercross::rig`]) that
//! `poselab lasercross` and `poselab lasercross-screen` read, and that
//! `lasercross-screen --write` writes back. The reader only parses: whether
//! the geometry is usable is the pipeline's check
//! ([`LaserCrossRig::geometry`]).

use super::FormatError;
use crate::pipeline::lasercross::rig::LaserCrossRig;

/// Parses a rig file; a syntax or type error names the file and RON's
/// own position and reason.
pub fn parse_rig(text: &str, file: &str) -> Result<LaserCrossRig, FormatError> {
    ron::from_str(text).map_err(|e| FormatError::at(file, None, None, e.to_string()))
}

/// The rig as pretty-printed RON, which [`parse_rig`] reads back exactly.
pub fn write_rig(rig: &LaserCrossRig) -> Result<String, ron::Error> {
    ron::ser::to_string_pretty(rig, ron::ser::PrettyConfig::default())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_rig_round_trips() {
        let rig = LaserCrossRig::default_rig();
        let text = write_rig(&rig).unwrap();
        assert_eq!(parse_rig(&text, "rig.ron").unwrap(), rig);
    }

    #[test]
    fn a_broken_rig_names_the_file() {
        let e = parse_rig("(format: 1", "rig.ron").unwrap_err();
        assert!(e.to_string().starts_with("rig.ron: "), "{e}");
        let e = parse_rig("", "rig.ron").unwrap_err();
        assert!(e.to_string().starts_with("rig.ron"), "{e}");
    }
}
