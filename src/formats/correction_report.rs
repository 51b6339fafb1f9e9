//! What `poselab correction` prints (FORMATS.md "Online pose correction"):
//! the JSON document with every step, or a CSV of the steps
//! (`step,t_s,x,y,z,a,b,c,norm_mm,norm_deg`). Besides the FORMATS.md keys
//! the JSON has `seed`, `stopped` (why the run stopped early — "not
//! converging: …", a safety stop — or null) and `warnings` (lost frames,
//! limited steps).

use serde::Serialize;

use crate::pipeline::correction::Tolerance;
use crate::workflows::correction_run::{CorrectionRun, StepRecord};

#[derive(Serialize)]
struct Axes {
    x: f64,
    y: f64,
    z: f64,
    a: f64,
    b: f64,
    c: f64,
}

impl From<[f64; 6]> for Axes {
    fn from(e: [f64; 6]) -> Self {
        Self {
            x: e[0],
            y: e[1],
            z: e[2],
            a: e[3],
            b: e[4],
            c: e[5],
        }
    }
}

#[derive(Serialize)]
struct Step {
    step: usize,
    t_s: f64,
    error: Axes,
    norm_mm: f64,
    norm_deg: f64,
}

#[derive(Serialize)]
struct Report<'a> {
    format: u32,
    mode: &'a str,
    tolerance: Tolerance,
    seed: u64,
    steps: Vec<Step>,
    converged: bool,
    steps_to_tolerance: Option<usize>,
    #[serde(rename = "final")]
    final_error: Axes,
    stopped: Option<&'a str>,
    warnings: &'a [String],
}

fn step(s: &StepRecord) -> Step {
    Step {
        step: s.step,
        t_s: s.t_s,
        error: s.error.into(),
        norm_mm: s.norm_mm,
        norm_deg: s.norm_deg,
    }
}

/// The run as FORMATS.md's JSON document (one line).
pub fn correction_json(run: &CorrectionRun) -> String {
    let report = Report {
        format: 1,
        mode: run.mode.name(),
        tolerance: run.tolerance,
        seed: run.seed,
        steps: run.steps.iter().map(step).collect(),
        converged: run.converged,
        steps_to_tolerance: run.steps_to_tolerance,
        final_error: run.final_error.into(),
        stopped: run.stopped.as_deref(),
        warnings: &run.warnings,
    };
    // Plain numbers and strings only: serialising cannot fail.
    serde_json::to_string(&report).unwrap_or_default()
}

/// The steps as CSV.
pub fn correction_csv(run: &CorrectionRun) -> String {
    let mut out = String::from("step,t_s,x,y,z,a,b,c,norm_mm,norm_deg\n");
    for s in &run.steps {
        let e = s.error;
        out.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{}\n",
            s.step, s.t_s, e[0], e[1], e[2], e[3], e[4], e[5], s.norm_mm, s.norm_deg
        ));
    }
    out
}
