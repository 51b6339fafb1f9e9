//! `poselab handeye POSES.csv --method M --format json|csv` (FORMATS.md),
//! and `--all-methods` for the comparison table of every method.
//!
//! The station table is read by [`crate::formats::station_csv`]; the logic
//! is in the library function [`render`] so that it is tested without
//! spawning the binary. Malformed input (CSV,
//! non-unit quaternion, NaN, too few or repeated stations, parallel axes)
//! is exit status 2 with one message naming the file and the row (the
//! 1-based CSV line, header = line 1) and, where there is one, the column.
//! A degenerate but solvable set is solved, with a warning on stderr.
use std::path::PathBuf;

use serde::Serialize;

use super::{CliError, OutputFormat};
use crate::formats::station_csv::read_stations;
use crate::pipeline::geometry::pose::PoseRecord;
use crate::pipeline::handeye::{
    calibrate, calibrate_all, EivOptions, HandEyeError, HandEyeOptions, HandEyeSolution, Method,
    NoiseEstimate, PairSelection, ResidualSummary,
};

/// Parses a FORMATS.md method name.
fn parse_method(name: &str) -> Result<Method, String> {
    Method::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
        format!("unknown method '{name}' (one of: {})", names.join(", "))
    })
}

/// Which station pairs the AX = XB methods use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PairsArg {
    /// (i, i+1): linear in the number of stations (default).
    Consecutive,
    /// Every i < j: quadratic; for small station sets.
    All,
}

/// Arguments of `poselab handeye`.
#[derive(Debug, Clone, clap::Args)]
pub struct HandeyeArgs {
    /// The station table (FORMATS.md `handeye` header).
    pub poses: PathBuf,
    /// The method: tsai, park, horaud, andreff, daniilidis, chou-kamel,
    /// lu-chou, li, shah, refined or eiv.
    #[arg(
        long,
        value_parser = parse_method,
        required_unless_present = "all_methods",
        conflicts_with = "all_methods"
    )]
    pub method: Option<Method>,
    /// Solve with every method and print a table.
    #[arg(long)]
    pub all_methods: bool,
    /// Output format.
    #[arg(long, value_enum, default_value = "json")]
    pub format: OutputFormat,
    /// Station pairs for the AX = XB methods.
    #[arg(long, value_enum, default_value = "consecutive")]
    pub pairs: PairsArg,
    /// Pairs rotating less than this are dropped (deg).
    #[arg(long, default_value_t = 1.0)]
    pub min_pair_rotation_deg: f64,
    /// `eiv`: the robot's translation noise, 1σ per axis (mm), if known.
    #[arg(long)]
    pub robot_sigma_mm: Option<f64>,
    /// `eiv`: the robot's rotation noise, 1σ per axis (deg), if known.
    #[arg(long)]
    pub robot_sigma_deg: Option<f64>,
    /// `eiv`: the measuring system's translation noise, 1σ per axis (mm).
    #[arg(long)]
    pub meas_sigma_mm: Option<f64>,
    /// `eiv`: the measuring system's rotation noise, 1σ per axis (deg).
    #[arg(long)]
    pub meas_sigma_deg: Option<f64>,
}

#[derive(Serialize)]
struct MethodJson<'a> {
    method: &'a str,
    x: PoseRecord,
    y: PoseRecord,
    residual: ResidualSummary,
}

#[derive(Serialize)]
struct SingleJson<'a> {
    format: u32,
    method: &'a str,
    n_poses: usize,
    x: PoseRecord,
    y: PoseRecord,
    residual: ResidualSummary,
    /// `eiv` only: the noise levels used, with their σ.
    #[serde(skip_serializing_if = "Option::is_none")]
    noise: Option<&'a NoiseEstimate>,
}

#[derive(Serialize)]
#[serde(untagged)]
enum Entry<'a> {
    Solved(MethodJson<'a>),
    Failed { method: &'a str, error: String },
}

#[derive(Serialize)]
struct AllJson<'a> {
    format: u32,
    n_poses: usize,
    methods: Vec<Entry<'a>>,
}

const CSV_HEADER: &str = "method,n_poses,x_x,x_y,x_z,x_qw,x_qx,x_qy,x_qz,y_x,y_y,y_z,y_qw,y_qx,y_qy,y_qz,e_m,rms_mm,rms_deg";

fn csv_line(s: &HandEyeSolution, n: usize) -> String {
    let x = PoseRecord::from_isometry(&s.flange_from_target);
    let y = PoseRecord::from_isometry(&s.meas_from_base);
    let mut fields = vec![s.method.name().to_string(), n.to_string()];
    for p in [x, y] {
        for v in [p.x, p.y, p.z, p.qw, p.qx, p.qy, p.qz] {
            fields.push(v.to_string());
        }
    }
    for v in [s.residual.e_m, s.residual.rms_mm, s.residual.rms_deg] {
        fields.push(v.to_string());
    }
    fields.join(",")
}

fn solver_error(file: &str, e: HandEyeError) -> CliError {
    match e {
        HandEyeError::NotFinite | HandEyeError::Refinement(_) => {
            CliError::failure(format!("{file}: {e}"))
        }
        other => CliError::bad_input(format!("{file}: {other}")),
    }
}

/// The output text and the warnings (one line each) for `args` on the
/// file contents `text` named `file`.
pub fn render(
    text: &str,
    file: &str,
    args: &HandeyeArgs,
) -> Result<(String, Vec<String>), CliError> {
    if !(args.min_pair_rotation_deg.is_finite() && args.min_pair_rotation_deg >= 0.0) {
        return Err(CliError::bad_input(
            "--min-pair-rotation-deg must be a finite, non-negative number",
        ));
    }
    let stations = read_stations(text, file).map_err(CliError::bad_input)?;
    let options = HandEyeOptions {
        pairs: match args.pairs {
            PairsArg::Consecutive => PairSelection::Consecutive,
            PairsArg::All => PairSelection::AllPairs,
        },
        min_pair_rotation_deg: args.min_pair_rotation_deg,
        eiv: EivOptions {
            robot_sigma_mm: args.robot_sigma_mm,
            robot_sigma_deg: args.robot_sigma_deg,
            meas_sigma_mm: args.meas_sigma_mm,
            meas_sigma_deg: args.meas_sigma_deg,
        },
        ..HandEyeOptions::default()
    };
    let n = stations.len();
    let serialize = |v: &dyn erased::Json| {
        v.json()
            .map_err(|e| CliError::failure(format!("cannot write JSON: {e}")))
    };
    match (args.all_methods, args.method) {
        (false, Some(method)) => {
            let s = calibrate(&stations, method, &options).map_err(|e| solver_error(file, e))?;
            let warnings = s.warnings.iter().map(|w| w.to_string()).collect();
            let out = match args.format {
                OutputFormat::Json => serialize(&SingleJson {
                    format: 1,
                    method: s.method.name(),
                    n_poses: n,
                    x: PoseRecord::from_isometry(&s.flange_from_target),
                    y: PoseRecord::from_isometry(&s.meas_from_base),
                    residual: s.residual,
                    noise: s.noise.as_ref(),
                })?,
                OutputFormat::Csv => format!("{CSV_HEADER}\n{}\n", csv_line(&s, n)),
            };
            Ok((out, warnings))
        }
        _ => {
            let all = calibrate_all(&stations, &options).map_err(|e| solver_error(file, e))?;
            let mut warnings: Vec<String> = Vec::new();
            // The set's own warnings are the same for every method; give
            // them once, then each method's failures.
            if let Some((_, Ok(first))) = all.iter().find(|(_, r)| r.is_ok()) {
                warnings.extend(
                    first
                        .warnings
                        .iter()
                        .filter(|w| {
                            !matches!(w, crate::pipeline::handeye::Warning::OutlierStation { .. })
                        })
                        .map(|w| w.to_string()),
                );
            }
            for (m, r) in &all {
                if let Err(e) = r {
                    warnings.push(format!("{}: {e}", m.name()));
                }
            }
            let out = match args.format {
                OutputFormat::Json => {
                    let methods = all
                        .iter()
                        .map(|(m, r)| match r {
                            Ok(s) => Entry::Solved(MethodJson {
                                method: m.name(),
                                x: PoseRecord::from_isometry(&s.flange_from_target),
                                y: PoseRecord::from_isometry(&s.meas_from_base),
                                residual: s.residual,
                            }),
                            Err(e) => Entry::Failed {
                                method: m.name(),
                                error: e.to_string(),
                            },
                        })
                        .collect();
                    serialize(&AllJson {
                        format: 1,
                        n_poses: n,
                        methods,
                    })?
                }
                OutputFormat::Csv => {
                    let mut out = format!("{CSV_HEADER}\n");
                    for (_, r) in &all {
                        if let Ok(s) = r {
                            out.push_str(&csv_line(s, n));
                            out.push('\n');
                        }
                    }
                    out
                }
            };
            Ok((out, warnings))
        }
    }
}

/// Serialisation of the output structs behind one object-safe trait.
mod erased {
    /// A value that can be written as one JSON line.
    pub trait Json {
        /// The JSON text with a final newline.
        fn json(&self) -> Result<String, serde_json::Error>;
    }
    impl<T: serde::Serialize> Json for T {
        fn json(&self) -> Result<String, serde_json::Error> {
            serde_json::to_string(self).map(|s| s + "\n")
        }
    }
}

/// Runs the subcommand: reads the file, prints the output on stdout and
/// the warnings on stderr.
pub fn run(args: &HandeyeArgs) -> Result<(), CliError> {
    let file = args.poses.display().to_string();
    let text = super::read_text_or(&args.poses, |e| format!("cannot read {file}: {e}"))?;
    let (out, warnings) = render(&text, &file, args)?;
    for w in warnings {
        eprintln!("poselab: warning: {file}: {w}");
    }
    print!("{out}");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::station_csv::{write_stations, COLUMNS};
    use crate::sim::handeye_stations::{simulate_stations, StationPlan};

    fn args(method: Option<Method>, format: OutputFormat) -> HandeyeArgs {
        HandeyeArgs {
            poses: PathBuf::from("poses.csv"),
            method,
            all_methods: method.is_none(),
            format,
            pairs: PairsArg::Consecutive,
            min_pair_rotation_deg: 1.0,
            robot_sigma_mm: None,
            robot_sigma_deg: None,
            meas_sigma_mm: None,
            meas_sigma_deg: None,
        }
    }

    fn exact_table(count: usize) -> (String, crate::sim::handeye_stations::SimulatedStations) {
        let sim = simulate_stations(&StationPlan {
            count,
            meas_noise_mm: 0.0,
            meas_noise_rad: 0.0,
            ..StationPlan::default()
        })
        .unwrap();
        (write_stations(&sim.stations), sim)
    }

    #[test]
    fn json_output_has_exactly_the_formats_keys_and_the_true_x() {
        let (text, sim) = exact_table(12);
        let (out, warnings) = render(
            &text,
            "poses.csv",
            &args(Some(Method::Li), OutputFormat::Json),
        )
        .unwrap();
        assert!(warnings.is_empty(), "{warnings:?}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        // Key order as in FORMATS.md (serde_json's Value sorts, so check
        // the text).
        assert!(
            out.starts_with("{\"format\":1,\"method\":\"li\",\"n_poses\":12,\"x\":{\"x\":"),
            "{out}"
        );
        let (iy, ir) = (
            out.find(",\"y\":{\"x\":").unwrap(),
            out.find(",\"residual\":{\"e_m\":").unwrap(),
        );
        assert!(iy < ir && out.contains("\"rms_mm\":") && out.contains("\"rms_deg\":"));
        assert_eq!(v.as_object().unwrap().len(), 6);
        assert_eq!(v["method"], "li");
        assert_eq!(v["n_poses"], 12);
        let x = &v["x"];
        let t = sim.flange_from_target.translation.vector;
        // Printed shortest-round-trip: exact data gives X to ~1e-12 mm.
        assert!((x["x"].as_f64().unwrap() - t.x).abs() < 1e-9);
        assert!((x["z"].as_f64().unwrap() - t.z).abs() < 1e-9);
        let r = &v["residual"];
        assert!(r["e_m"].as_f64().unwrap() < 1e-9 && r["rms_mm"].as_f64().unwrap() < 1e-9);
        assert!(r["rms_deg"].as_f64().unwrap() < 1e-9);
    }

    #[test]
    fn all_methods_json_and_csv_list_every_method() {
        let (text, _) = exact_table(10);
        let (out, _) = render(&text, "poses.csv", &args(None, OutputFormat::Json)).unwrap();
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        let names: Vec<&str> = v["methods"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| m["method"].as_str().unwrap())
            .collect();
        assert_eq!(names, Method::ALL.map(|m| m.name()));
        let (csv, _) = render(&text, "poses.csv", &args(None, OutputFormat::Csv)).unwrap();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 12);
        assert_eq!(lines[0], CSV_HEADER);
        assert!(lines[10].starts_with("refined,10,"));
        assert!(lines[11].starts_with("eiv,10,"));
        assert_eq!(lines[1].split(',').count(), 19);
    }

    #[test]
    fn a_non_unit_quaternion_names_the_line_and_column() {
        let (text, _) = exact_table(5);
        // Line 3 (second station): scale robot_qw.
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        let mut f: Vec<String> = lines[2].split(',').map(str::to_string).collect();
        f[3] = "0.5".into();
        lines[2] = f.join(",");
        let bad = lines.join("\n");
        let err = render(
            &bad,
            "poses.csv",
            &args(Some(Method::Tsai), OutputFormat::Json),
        )
        .unwrap_err();
        assert_eq!(err.status, 2);
        assert!(
            err.message.starts_with("poses.csv:3: robot_qw:"),
            "{}",
            err.message
        );
    }

    #[test]
    fn nan_missing_columns_and_too_few_rows_are_exit_2() {
        let (text, _) = exact_table(5);
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        let mut f: Vec<String> = lines[4].split(',').map(str::to_string).collect();
        f[9] = "NaN".into();
        lines[4] = f.join(",");
        let err = render(
            &lines.join("\n"),
            "p.csv",
            &args(Some(Method::Li), OutputFormat::Json),
        )
        .unwrap_err();
        assert_eq!(err.status, 2);
        assert!(
            err.message.starts_with("p.csv:5: meas_z:"),
            "{}",
            err.message
        );
        let header_only = COLUMNS[..13].join(",") + "\n";
        let err = render(
            &header_only,
            "p.csv",
            &args(Some(Method::Li), OutputFormat::Json),
        )
        .unwrap_err();
        assert_eq!(err.status, 2);
        assert!(err.message.contains("meas_qz"), "{}", err.message);
        let two: String = text.lines().take(3).collect::<Vec<_>>().join("\n");
        let err = render(&two, "p.csv", &args(Some(Method::Li), OutputFormat::Json)).unwrap_err();
        assert_eq!(err.status, 2);
        assert!(err.message.contains("2 stations"), "{}", err.message);
    }

    #[test]
    fn a_repeated_row_is_named() {
        let (text, _) = exact_table(5);
        let lines: Vec<&str> = text.lines().collect();
        let repeated = format!("{}\n{}\n", text.trim_end(), lines[2]);
        let err = render(
            &repeated,
            "p.csv",
            &args(Some(Method::Park), OutputFormat::Json),
        )
        .unwrap_err();
        assert_eq!(err.status, 2);
        assert!(
            err.message.contains("row 7 repeats the station of row 3"),
            "{}",
            err.message
        );
    }

    #[test]
    fn few_stations_are_solved_with_a_warning() {
        let (text, _) = exact_table(4);
        let (_, warnings) = render(
            &text,
            "p.csv",
            &args(Some(Method::Refined), OutputFormat::Json),
        )
        .unwrap();
        assert!(
            warnings.iter().any(|w| w.contains("only 4 stations")),
            "{warnings:?}"
        );
    }
}
