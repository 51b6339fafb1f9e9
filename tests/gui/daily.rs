//! An engineer's day on a workstation without a desktop portal: a new
//! project saved under a name through the workbench's own file dialog, an
//! ISO 9283 run, its results exported, the project reopened and the run
//! opened again from the tree, and the record browser's rename, delete and
//! restore.

use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use poselab::app::command::Command;
use poselab::app::file_dialog::FilePurpose;
use poselab::app::recent::RecentProjects;
use poselab::app::tabs::Tab;
use poselab::app::Workbench;
use poselab::project::{CalibrationRecord, MeasurementRun, Project, RecordKind};
use poselab::sim::rig::PoseMeterKind;

use crate::common::{manifest, snapshot, with_fonts};

fn harness(wb: Workbench) -> Harness<'static, Workbench> {
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 820.0))
        .with_pixels_per_point(1.0)
        .with_context_setup(with_fonts)
        .build_ui_state(|ui, wb: &mut Workbench| wb.ui(ui), wb);
    h.run_steps(3);
    h.state_mut().panels.stripe.finish_jobs_blocking();
    h.run();
    h
}

/// Points the open file dialog at `dir`, types `name` and presses its
/// button (`verb`: "Save" or "Open").
fn choose_in_dialog(h: &mut Harness<'static, Workbench>, dir: &std::path::Path, name: &str) {
    let dialog = h
        .state_mut()
        .file_dialog
        .as_mut()
        .expect("a file dialog is open");
    dialog.dir = dir.to_path_buf();
    dialog.refresh();
    dialog.name = name.to_string();
    h.run();
}

#[test]
fn a_new_project_is_saved_through_the_in_app_dialog() {
    // Inside the package so that the folder shown is the same everywhere.
    let dir = manifest("target/snapshot-projects/daily-save");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("older runs")).unwrap();
    std::fs::write(dir.join("existing.ron"), "not read").unwrap();
    std::fs::write(dir.join("notes.txt"), "not listed").unwrap();

    let mut wb = Workbench::new(Project::default(), None, RecentProjects::in_memory());
    wb.project.name = "Line 3 acceptance".into();
    assert!(wb.title().starts_with('*'), "{}", wb.title());
    let mut h = harness(wb);
    // Save on a project without a file asks for one.
    h.state_mut().command(Command::Save);
    h.run();
    assert_eq!(
        h.state().file_dialog.as_ref().map(|d| d.purpose),
        Some(FilePurpose::SaveProjectAs)
    );
    choose_in_dialog(&mut h, &dir, "line3");
    let listing = h.state().file_dialog.as_ref().unwrap().listing();
    assert_eq!(listing, ["older runs/", "existing.ron"]);
    snapshot(&mut h, "file_dialog_save");
    h.get_by_label("Save").click();
    h.run();
    let path = dir.join("line3.ron");
    assert!(h.state().file_dialog.is_none());
    assert_eq!(Project::load(&path).unwrap().name, "Line 3 acceptance");
    assert_eq!(h.state().project_path.as_deref(), Some(path.as_path()));
    assert!(!h.state().title().starts_with('*'));

    // Save as onto an existing file asks first; "Keep it" writes nothing.
    h.state_mut().command(Command::SaveAsDialog);
    h.run();
    choose_in_dialog(&mut h, &dir, "existing.ron");
    h.get_by_label("Save").click();
    h.run();
    h.get_by_label("Keep it").click();
    h.run();
    assert_eq!(
        std::fs::read_to_string(dir.join("existing.ron")).unwrap(),
        "not read"
    );
    h.get_by_label("Cancel").click();
    h.run();
    assert!(h.state().file_dialog.is_none());
}

#[test]
fn a_run_is_exported_and_reopened_from_the_tree_next_week() {
    let dir = manifest("target/snapshot-projects/daily-run");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("week.ron");
    Project::load(&manifest("projects/demo.ron"))
        .unwrap()
        .save(&path)
        .unwrap();
    let mut wb = Workbench::open(Some(path.clone()), RecentProjects::in_memory());
    wb.panels.repeatability.pace_ms = 0;
    wb.panels.repeatability.cycles = 10;
    wb.panels.repeatability.meter = PoseMeterKind::PoseMeter;
    let mut h = harness(wb);
    h.state_mut().command(Command::ShowTab(Tab::Repeatability));
    h.run();
    h.get_by_label("Run on the virtual robot").click();
    h.step();
    h.step();
    {
        let wb = h.state_mut();
        let (panel, project) = (&mut wb.panels.repeatability, &mut wb.project);
        panel.finish_jobs_blocking(project);
    }
    // A fixed start time, so that the reopened run's snapshot is the same
    // on every machine.
    h.state_mut().project.runs.last_mut().unwrap().started = "2026-12-14T09:00:00Z".into();
    h.state_mut().command(Command::SaveQuietly);
    h.run();
    let measured = h
        .state()
        .panels
        .repeatability
        .outcome
        .as_ref()
        .unwrap()
        .results
        .clone();
    let run_id = h.state().project.runs.last().unwrap().id.clone();

    // Export the results table through the dialog.
    h.get_by_label("Export results CSV…").click();
    h.run();
    choose_in_dialog(&mut h, &dir, "results");
    h.get_by_label("Save").click();
    h.run();
    let csv = std::fs::read_to_string(dir.join("results.csv")).unwrap();
    assert_eq!(
        csv,
        poselab::formats::repeatability_report::report_csv(&measured.repeatability)
    );

    // Next week: the file is opened in a fresh workbench and the run
    // clicked in the tree shows the same results.
    let wb = Workbench::open(Some(path.clone()), RecentProjects::in_memory());
    assert!(wb.panels.repeatability.outcome.is_none());
    let mut h = harness(wb);
    assert!(
        h.state().project.record(&run_id).is_some(),
        "{run_id} was saved"
    );
    h.get_by_label(&format!("{run_id} — 50 samples")).click();
    h.run();
    let reopened = &h.state().panels.repeatability;
    assert_eq!(reopened.outcome.as_ref().unwrap().results, measured);
    assert!(reopened.stored.as_deref().unwrap().contains(&run_id));
    // Compared with a second run (here a copy): its column and bars.
    {
        let wb = h.state_mut();
        let mut copy = wb
            .project
            .runs
            .iter()
            .find(|r| r.id == run_id)
            .cloned()
            .unwrap();
        copy.id = "run-copy".into();
        copy.name = "copy".into();
        wb.project.runs.push(copy);
        wb.panels
            .repeatability
            .compare_with(&wb.project, Some("run-copy"))
            .unwrap();
        let (_, other) = wb.panels.repeatability.compare.as_ref().unwrap();
        assert_eq!(other.repeatability, measured.repeatability);
    }
    h.run();
    h.get_by_label("RP run-copy (µm)");
    snapshot(&mut h, "repeatability_stored");
}

#[test]
fn records_are_renamed_deleted_and_restored_until_saved() {
    let mut project = Project::default();
    project.runs.push(MeasurementRun::new(
        "run-1",
        "run-1",
        "2026-12-14T09:00:00Z",
    ));
    project.calibrations.push(CalibrationRecord {
        id: "cal-1".into(),
        name: "hand-eye".into(),
        kind: RecordKind::HandEyeCalibration,
        date: "2026-12-14".into(),
        settings: vec![("method".into(), "refined".into())],
        result: None,
        summary: vec![("e_m".into(), "0.012".into())],
        notes: String::new(),
    });
    let mut wb = Workbench::new(project, None, RecentProjects::in_memory());
    wb.command(Command::OpenRecord("cal-1".into()));
    let mut h = harness(wb);
    assert_eq!(h.state().panels.records.selected.as_deref(), Some("cal-1"));
    snapshot(&mut h, "project_record");
    h.get_by_label("Delete…").click();
    h.run();
    h.get_by_label("Delete").click();
    h.run();
    assert!(h.state().project.record("cal-1").is_none());
    assert!(h.state().has_unsaved_changes());
    h.get_by_label("Restore cal-1").click();
    h.run();
    assert!(h.state().project.record("cal-1").is_some());
    assert!(
        !h.state().has_unsaved_changes(),
        "restore undoes the delete"
    );
    // Renaming is an edit of the project like any other.
    h.state_mut()
        .project
        .rename_record("run-1", "after warm-up")
        .unwrap();
    h.run();
    h.get_by_label("run-1  after warm-up — 0 samples");
}

#[test]
fn help_shows_a_page_per_tab() {
    let wb = Workbench::open(
        Some(manifest("projects/demo.ron")),
        RecentProjects::in_memory(),
    );
    let mut h = harness(wb);
    h.state_mut()
        .command(Command::ShowHelp(Some(Tab::Repeatability)));
    h.run();
    h.get_by_label("What it measures");
    snapshot(&mut h, "help_repeatability");
    h.get_by_label("Quick start").click();
    h.run();
    assert_eq!(h.state().help.page, None);
}
