use super::autotune::{autotune, AutoTuneSettings};
use super::*;

#[test]
fn explore() {
    let ctx = JobContext::foreground();
    let cell = virtual_cell(&DrillingCellSpec::ur5e_default(), Some(3)).unwrap();
    let prepared = prepare(&ctx, &cell).unwrap();
    let t = std::time::Instant::now();
    let tune = autotune(
        &ctx,
        &cell,
        &prepared,
        &PidGains::table_ii(),
        &AutoTuneSettings::default(),
    )
    .unwrap();
    eprintln!("autotune {:?} dt {}", t.elapsed(), tune.dt_s);
    for a in &tune.axes {
        eprintln!(
            "{} {:?} tuned {:?} given {:?} {:?}",
            a.axis,
            a.model,
            a.tuned_stability,
            a.given_stability,
            a.test
                .samples
                .iter()
                .map(|s| (s.0 * 1000.0).round() / 1000.0)
                .collect::<Vec<_>>()
        );
    }
    for gains in [PidGains::table_ii(), tune.gains] {
        let t = std::time::Instant::now();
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
        .unwrap();
        eprintln!(
            "pid {:?} conv {} k {:?} stopped {:?}",
            t.elapsed(),
            run.converged,
            run.steps_to_tolerance,
            run.stopped
        );
        for s in &run.steps {
            eprintln!(
                "  {} {:.3} {:.4} {:.4}  true {:.4}",
                s.step,
                s.t_s,
                s.norm_mm,
                s.norm_deg,
                Vector3::new(
                    s.true_error.unwrap()[0],
                    s.true_error.unwrap()[1],
                    s.true_error.unwrap()[2]
                )
                .norm()
            );
        }
    }
}
