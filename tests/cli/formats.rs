//! Text inputs that are not UTF-8, at the binary level: every subcommand
//! that reads a CSV or JSON file refuses one with exit status 2 and names
//! the file, the 1-based line and the 1-based column of the first invalid
//! byte (FORMATS.md "Errors and edge cases").

use std::process::Command;

fn poselab(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_poselab"))
        .args(args)
        .output()
        .expect("run poselab");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn write(dir: &tempfile::TempDir, name: &str, bytes: &[u8]) -> String {
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).expect("write input");
    path.display().to_string()
}

fn assert_refused(args: &[&str], expected: &str) {
    let (status, stdout, stderr) = poselab(args);
    assert_eq!(status, 2, "{args:?}: {stderr}");
    assert!(stdout.is_empty(), "{args:?}: {stdout}");
    assert!(
        stderr.contains(expected),
        "{args:?}: expected {expected:?} in {stderr}"
    );
    assert_eq!(stderr.lines().count(), 1, "{args:?}: one message: {stderr}");
}

#[test]
fn a_measurement_table_with_a_latin1_byte_names_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    // Line 3, column 6: "P1,2," then a Latin-1 'µ' (0xb5).
    let path = write(
        &dir,
        "m.csv",
        b"point,cycle,x,y,z,a,b,c\r\nP1,1,0,0,0,0,0,0\r\nP1,2,\xb5,0,0,0,0,0\r\n",
    );
    assert_refused(
        &["repeatability", &path],
        &format!("{path}:3:6: not valid UTF-8"),
    );
}

#[test]
fn a_station_table_with_an_invalid_byte_names_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let header = "robot_x,robot_y,robot_z,robot_qw,robot_qx,robot_qy,robot_qz,\
                  meas_x,meas_y,meas_z,meas_qw,meas_qx,meas_qy,meas_qz\n";
    let mut bytes = header.as_bytes().to_vec();
    bytes.extend_from_slice(b"1,2,3,1,0,0,0,4,5,6,1,0,0,0\n1,2,3,1,0,0,0,4,5,6,1,0,0,\xff\n");
    let path = write(&dir, "poses.csv", &bytes);
    assert_refused(
        &["handeye", &path, "--method", "li"],
        &format!("{path}:3:27: not valid UTF-8"),
    );
}

#[test]
fn a_json_input_with_an_invalid_byte_names_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    // Line 2, column 9: `  "id":"` (8 characters) then a lone continuation byte.
    let obs = write(
        &dir,
        "obs.json",
        b"{\"format\":1,\"width\":640,\"height\":480,\n  \"id\":\"\x80\"}",
    );
    assert_refused(
        &["calibrate-camera", &obs],
        &format!("{obs}:2:9: not valid UTF-8"),
    );
    let rig = write(&dir, "rig.json", b"{\"format\":1,\"cameras\":[]}\n\xc3\x28");
    assert_refused(
        &["triangulate", &rig, &obs],
        &format!("{rig}:2:1: not valid UTF-8"),
    );
}
