//! The README's correction figures (`cargo run --release
//! --no-default-features --example correction_study -- [CELLS]`): on
//! CELLS seeded drilling cells (default 50) from 1 mm / 1° random starts,
//! the iterative loop's moves to the seed's tolerance and the floor it
//! reaches, and the PID with Table II against the auto-tuned gains: how
//! many enter the tolerance band and stay, and how soon each reaches the
//! floor band (norm ≤ 0.06 mm and ≤ 0.03°, twice the floor). The gains
//! are auto-tuned once, on cell 1 (as one tunes a cell type once), and
//! used on every cell.

use poselab::pipeline::correction::PidGains;
use poselab::sim::rig::DrillingCellSpec;
use poselab::workflows::correction_run::autotune::{autotune, AutoTuneSettings};
use poselab::workflows::correction_run::{
    prepare, run_correction, virtual_cell, CorrectionRun, CorrectionSettings, Mode,
};
use poselab::workflows::job::JobContext;

const FLOOR_BAND: (f64, f64) = (0.06, 0.03);

fn norm3(e: &[f64]) -> f64 {
    (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt()
}

fn time_to_floor(run: &CorrectionRun) -> Option<f64> {
    run.steps
        .iter()
        .find(|s| s.norm_mm <= FLOOR_BAND.0 && s.norm_deg <= FLOOR_BAND.1)
        .map(|s| s.t_s)
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

fn main() {
    let cells: u64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(50);
    let ctx = JobContext::foreground();
    let spec = DrillingCellSpec::ur5e_default();
    let (mut within2, mut within4, mut floor_mm, mut floor_deg) = (0, 0, Vec::new(), Vec::new());
    let (mut table_stays, mut tuned_stays) = (0, 0);
    let (mut t_table, mut t_tuned) = (Vec::new(), Vec::new());
    let mut unstable_predicted = 0;
    let mut tuned: Option<PidGains> = None;
    for seed in 1..=cells {
        let cell = virtual_cell(&spec, Some(seed)).expect("cell");
        let prepared = prepare(&ctx, &cell).expect("prepare");
        let it = run_correction(
            &ctx,
            &cell,
            &prepared,
            &CorrectionSettings {
                mode: Mode::Iterative,
                gains: PidGains::table_ii(),
            },
            |_| {},
            |_| true,
        )
        .expect("iterative");
        let moves = it.steps_to_tolerance;
        within2 += usize::from(moves.is_some_and(|m| m <= 2));
        within4 += usize::from(moves.is_some_and(|m| m <= 4));
        if let Some(last) = it.steps.last().and_then(|s| s.true_error) {
            floor_mm.push(norm3(&last[..3]));
            floor_deg.push(norm3(&last[3..]));
        }
        let tuned_gains = match tuned {
            Some(g) => g,
            None => {
                let tune = autotune(
                    &ctx,
                    &cell,
                    &prepared,
                    &PidGains::table_ii(),
                    &AutoTuneSettings::default(),
                )
                .expect("autotune");
                unstable_predicted += tune
                    .axes
                    .iter()
                    .filter(|a| !a.tuned_stability.stable)
                    .count();
                for (a, g) in tune.axes.iter().zip(&tune.gains.axes) {
                    eprintln!(
                        "{}: {:?} -> kp {:.3} ki {:.3} kd {:.3}",
                        a.axis, a.model, g.kp, g.ki, g.kd
                    );
                }
                eprintln!("dt {:.3} s", tune.dt_s);
                tuned = Some(tune.gains);
                tune.gains
            }
        };
        for (gains, stays, times) in [
            (PidGains::table_ii(), &mut table_stays, &mut t_table),
            (tuned_gains, &mut tuned_stays, &mut t_tuned),
        ] {
            let run = run_correction(
                &ctx,
                &cell,
                &prepared,
                &CorrectionSettings {
                    mode: Mode::Pid,
                    gains,
                },
                |_| {},
                |_| true,
            )
            .expect("pid");
            *stays += usize::from(run.converged);
            times.push(time_to_floor(&run).unwrap_or(f64::INFINITY));
        }
        eprintln!(
            "cell {seed}: iterative {moves:?} moves, PID floor at {:.2} s (Table II) / {:.2} s (tuned)",
            t_table.last().unwrap(),
            t_tuned.last().unwrap(),
        );
    }
    let n = cells as f64;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    println!("| cells | {cells} |");
    println!(
        "| iterative: within 0.1 mm / 0.1° in ≤ 2 moves | {:.0} % |",
        100.0 * within2 as f64 / n
    );
    println!(
        "| iterative: within it in ≤ 4 moves | {:.0} % |",
        100.0 * within4 as f64 / n
    );
    let (mut fm, mut fd) = (floor_mm.clone(), floor_deg.clone());
    println!(
        "| iterative: true error at the end, median (max) | {:.3} mm ({:.3}), {:.4}° ({:.4}) |",
        median(&mut fm),
        fm.iter().cloned().fold(0.0, f64::max),
        median(&mut fd),
        fd.iter().cloned().fold(0.0, f64::max)
    );
    println!("| PID Table II: enter the band and stay | {table_stays} of {cells} |");
    println!("| PID auto-tuned: enter the band and stay | {tuned_stays} of {cells} |");
    println!(
        "| time to the floor band, mean (median): Table II | {:.3} s ({:.3}) |",
        mean(&t_table),
        median(&mut t_table.clone())
    );
    println!(
        "| time to the floor band, mean (median): auto-tuned | {:.3} s ({:.3}) |",
        mean(&t_tuned),
        median(&mut t_tuned.clone())
    );
    println!(
        "| auto-tuned sooner by | {:.0} % |",
        100.0 * (1.0 - mean(&t_tuned) / mean(&t_table))
    );
    println!("| auto-tuned axes predicted unstable | {unstable_predicted} |");
}
