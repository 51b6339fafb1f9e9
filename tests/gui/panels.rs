//! Headless GUI tests (feature `snapshots`): the workbench rendered with
//! egui_kittest through wgpu on a software adapter, compared with the
//! PNGs in `tests/snapshots/` (a differing render fails; `UPDATE_SNAPSHOTS=1`
//! rewrites them). With `POSELAB_SCREENSHOTS=1` the same renders are also
//! written to `screenshots/` for the README.

use std::sync::Arc;

use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use poselab::app::camera_view::CameraView;
use poselab::app::command::Command;
use poselab::app::overlay::Shape;
use poselab::app::recent::RecentProjects;
use poselab::app::Workbench;
use poselab::pipeline::image::{BitDepth, GrayImage};
use poselab::project::Project;

use crate::common::{manifest, snapshot, with_fonts};

fn demo_workbench() -> Workbench {
    Workbench::open(
        Some(manifest("projects/demo.ron")),
        RecentProjects::in_memory(),
    )
}

fn workbench_harness(wb: Workbench, width: f32, height: f32) -> Harness<'static, Workbench> {
    let mut h = Harness::builder()
        .with_size(egui::vec2(width, height))
        .with_pixels_per_point(1.0)
        .with_context_setup(with_fonts)
        .build_ui_state(|ui, wb: &mut Workbench| wb.ui(ui), wb);
    // The first tab starts a measurement; its spinner repaints until it ends.
    h.run_steps(3);
    h.state_mut().panels.stripe.finish_jobs_blocking();
    h.run();
    h
}

/// A 64x48 8-bit test card: a gradient, a bright disk and single marked
/// pixels, so that sub-pixel overlay placement can be judged by eye.
fn test_card() -> GrayImage {
    let (w, h) = (64u32, 48u32);
    let mut data = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let (dx, dy) = (x as f64 - 40.0, y as f64 - 20.0);
            let disk = if dx * dx + dy * dy <= 64.0 { 200 } else { 0 };
            let ramp = (x * 60 / w) as u16;
            let marker = if (x, y) == (10, 10) || (x, y) == (11, 10) {
                255
            } else {
                0
            };
            data.push((ramp + disk).max(marker).min(255));
        }
    }
    GrayImage::from_vec(w, h, BitDepth::Eight, data).unwrap()
}

fn camera_with_overlays() -> CameraView {
    let mut view = CameraView::default();
    view.set_image(Arc::new(test_card()));
    let green = egui::Color32::from_rgb(60, 220, 90);
    let orange = egui::Color32::from_rgb(255, 160, 40);
    // A point marker exactly on pixel (10, 10): it must sit in its middle.
    view.overlays.point(10.0, 10.0, green);
    view.overlays.push(
        Shape::Ellipse {
            center: (40.0, 20.0),
            semi_major: 8.0,
            semi_minor: 8.0,
            angle_deg: 0.0,
        },
        orange,
        1.5,
    );
    view.overlays.push(
        Shape::Line {
            point: (40.0, 20.0),
            angle_deg: 30.0,
        },
        egui::Color32::LIGHT_BLUE,
        1.0,
    );
    view.overlays.push(
        Shape::Segment {
            a: (2.0, 40.0),
            b: (30.0, 40.0),
        },
        orange,
        2.0,
    );
    view.overlays.push(
        Shape::Label {
            x: 42.0,
            y: 30.0,
            text: "T1".into(),
        },
        green,
        1.0,
    );
    view
}

#[test]
fn shell_with_the_demo_project() {
    let mut h = workbench_harness(demo_workbench(), 1280.0, 760.0);
    h.get_by_label("Demo cell (virtual rig)");
    snapshot(&mut h, "shell_demo");
}

#[test]
fn shell_light_theme_with_the_project_tab() {
    let mut wb = demo_workbench();
    wb.dark_theme = false;
    let mut h = workbench_harness(wb, 1280.0, 760.0);
    h.get_by_label("Project").click();
    h.run();
    snapshot(&mut h, "shell_light_project");
}

#[test]
fn about_window_shows_the_version() {
    let mut wb = demo_workbench();
    wb.about_open = true;
    let mut h = workbench_harness(wb, 900.0, 600.0);
    h.get_by_label(&format!("poselab {}", poselab::VERSION));
    snapshot(&mut h, "about");
}

#[test]
fn camera_view_overlays_at_fit_and_32x() {
    let mut h = Harness::builder()
        .with_size(egui::vec2(640.0, 520.0))
        .with_pixels_per_point(1.0)
        .with_context_setup(with_fonts)
        .build_ui_state(|ui, v: &mut CameraView| v.ui(ui), camera_with_overlays());
    h.run();
    let fit_zoom = h.state().zoom().unwrap();
    assert!(
        (fit_zoom - 10.0).abs() < 0.5,
        "640 wide view over 64 px: about 10x, got {fit_zoom}"
    );
    snapshot(&mut h, "camera_fit");
    h.state_mut().look_at(10.0, 10.0, 32.0);
    h.run();
    assert_eq!(h.state().zoom(), Some(32.0));
    snapshot(&mut h, "camera_32x");
}

#[test]
fn closing_with_unsaved_changes_asks_to_save() {
    let mut wb = demo_workbench();
    wb.project.certificate.customer = "changed".into();
    assert!(wb.has_unsaved_changes());
    let mut h = workbench_harness(wb, 1000.0, 700.0);
    h.state_mut().command(Command::NewProject);
    h.run();
    h.get_by_label("Unsaved changes");
    h.get_by_label("Cancel").click();
    h.run();
    assert_eq!(
        h.state().project.certificate.customer,
        "changed",
        "cancel keeps the project"
    );
    assert!(h.query_by_label("Unsaved changes").is_none());
}

#[test]
fn save_writes_the_file_and_clears_unsaved_changes() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.ron");
    let mut wb = Workbench::new(
        Project::default(),
        Some(path.clone()),
        RecentProjects::in_memory(),
    );
    wb.project.name = "Saved one".into();
    let mut h = workbench_harness(wb, 1000.0, 700.0);
    h.state_mut().command(Command::Save);
    h.run();
    assert!(!h.state().has_unsaved_changes());
    assert_eq!(Project::load(&path).unwrap().name, "Saved one");
}

#[test]
fn corrupt_project_and_bad_images_are_reported_not_fatal() {
    let dir = tempfile::tempdir().unwrap();
    let corrupt = dir.path().join("corrupt.ron");
    std::fs::write(&corrupt, "Project(format: 1, name: ").unwrap();
    let before = std::fs::read(&corrupt).unwrap();
    let wb = Workbench::open(Some(corrupt.clone()), RecentProjects::in_memory());
    let status = wb.status.clone().unwrap();
    assert!(
        status.is_error && status.text.contains("corrupt.ron:1:"),
        "{status:?}"
    );
    assert_eq!(
        std::fs::read(&corrupt).unwrap(),
        before,
        "nothing overwritten"
    );

    let mut wb = demo_workbench();
    let garbage = dir.path().join("garbage.png");
    std::fs::write(&garbage, b"definitely not a png").unwrap();
    let ctx = egui::Context::default();
    wb.execute(Command::OpenImage(garbage), &ctx);
    wb.finish_job_blocking();
    let status = wb.status.clone().unwrap();
    assert!(
        status.is_error && status.text.contains("garbage.png"),
        "{status:?}"
    );
    assert!(wb.panels.camera.image().is_none());

    // A PNG that declares 0 x 0 pixels.
    let empty = dir.path().join("empty.png");
    let mut png = vec![0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a, 0, 0, 0, 13];
    png.extend_from_slice(b"IHDR\0\0\0\0\0\0\0\0\x08\0\0\0\0\0\0\0\0");
    std::fs::write(&empty, png).unwrap();
    wb.execute(Command::OpenImage(empty), &ctx);
    wb.finish_job_blocking();
    assert!(wb.status.clone().unwrap().is_error);
    assert!(wb.panels.camera.image().is_none());

    let good = dir.path().join("card.png");
    test_card().save_png(&good).unwrap();
    wb.execute(Command::OpenImage(good), &ctx);
    wb.finish_job_blocking();
    assert_eq!(wb.panels.camera.image().map(|i| i.width()), Some(64));
}

#[test]
fn repeatability_run_on_the_virtual_irb2600() {
    // Inside the package so that the path shown is the same on every machine.
    let dir = manifest("target/snapshot-projects");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("repeatability-run.ron");
    let _ = std::fs::remove_file(&path);
    let project = Project::load(&manifest("projects/demo.ron")).unwrap();
    project.save(&path).unwrap();
    let mut wb = Workbench::open(Some(path.clone()), RecentProjects::in_memory());
    wb.panels.repeatability.pace_ms = 0;
    let mut h = workbench_harness(wb, 1400.0, 1000.0);
    h.state_mut()
        .command(Command::ShowTab(poselab::app::tabs::Tab::Repeatability));
    h.run();
    snapshot(&mut h, "repeatability_plan");
    h.get_by_label("Run on the virtual robot").click();
    // One frame starts the run; the worker's progress repaints are not
    // waited for (their number depends on timing), the job is joined below.
    h.step();
    h.step();
    {
        let wb = h.state_mut();
        let (panel, project) = (&mut wb.panels.repeatability, &mut wb.project);
        panel.finish_jobs_blocking(project);
    }
    // The frame after the job saves the streamed samples.
    h.state_mut().command(Command::SaveQuietly);
    h.run();
    let wb = h.state();
    let outcome = wb
        .panels
        .repeatability
        .outcome
        .as_ref()
        .expect("run finished");
    assert_eq!(outcome.results.repeatability.points.len(), 5);
    assert_eq!(wb.project.runs.last().unwrap().samples.len(), 150);
    // The file has every sample: nothing lives only in memory.
    assert_eq!(
        Project::load(&path)
            .unwrap()
            .runs
            .last()
            .unwrap()
            .samples
            .len(),
        150
    );
    // The seed's IRB 2600 repeatability: tens of µm, like the data sheet's 0.04 mm.
    for p in &outcome.results.repeatability.points {
        assert!(
            p.rp_mm > 0.015 && p.rp_mm < 0.08,
            "{}: RP {} mm",
            p.point,
            p.rp_mm
        );
    }
    snapshot(&mut h, "repeatability_results");

    // Parity: `poselab iso9283-run` runs the same session with the same
    // settings (the panel's defaults: seed 1, 30 cycles, the largest cube,
    // the pose meter) and prints the same numbers, digit for digit.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_poselab"))
        .args([
            "iso9283-run",
            path.to_str().unwrap(),
            "--meter",
            "pose-meter",
        ])
        .args(["--robot", "ABB IRB 2600", "--seed", "1", "--cycles", "30"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let cli: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let wb = h.state();
    let outcome = wb.panels.repeatability.outcome.as_ref().unwrap();
    for (k, p) in outcome.results.repeatability.points.iter().enumerate() {
        let c = &cli["points"][k];
        assert_eq!(c["point"], p.point.as_str());
        assert_eq!(c["rp_mm"].as_f64().unwrap(), p.rp_mm, "{}", p.point);
        assert_eq!(
            c["rpa_deg"].as_f64().unwrap(),
            p.rp_abc_deg.x,
            "{}",
            p.point
        );
        assert_eq!(
            c["ap_mm"].as_f64().unwrap(),
            outcome.results.accuracy[k].ap_mm,
            "{}",
            p.point
        );
    }
    // The panel's record keeps the conditions, commands and results.
    let run = wb.project.runs.last().unwrap();
    let conditions = run.conditions.as_ref().unwrap();
    assert_eq!(conditions.cycles, 30);
    // The same instrument name in the panel's record and the subcommand's.
    assert_eq!(conditions.measuring_system, cli["meter"].as_str().unwrap());
    assert_eq!(run.commanded.len(), 5);
    let results = run.results.as_ref().expect("results stored in the record");
    assert_eq!(
        results.points[0].rp_mm,
        outcome.results.repeatability.points[0].rp_mm
    );
}

#[test]
fn laser_cross_panel_on_a_virtual_image() {
    let mut h = workbench_harness(demo_workbench(), 1400.0, 900.0);
    h.state_mut()
        .command(Command::ShowTab(poselab::app::tabs::Tab::LaserCross));
    // The panel starts its job on first sight; a spinner repaints until it ends.
    h.run_steps(3);
    h.state_mut().panels.stripe.finish_jobs_blocking();
    h.run();
    let panel = &h.state().panels.stripe;
    let outcome = panel.measurement.outcome.as_ref().expect("measured");
    let (r, t) = (outcome.result.as_ref().unwrap(), outcome.truth.unwrap());
    // Typical saturated cross at noise 3: centre error far below 0.01 px.
    assert!((r.geometry.center_x_px - t.center_x_px).abs() < 0.01);
    assert!((r.geometry.center_y_px - t.center_y_px).abs() < 0.01);
    snapshot(&mut h, "laser_cross");
}

#[test]
fn targets_panel_compares_all_methods() {
    let mut h = workbench_harness(demo_workbench(), 1400.0, 1000.0);
    h.state_mut()
        .command(Command::ShowTab(poselab::app::tabs::Tab::Targets));
    // The panel starts its job on first sight; a spinner repaints until it ends.
    h.run_steps(3);
    h.state_mut().panels.targets.finish_jobs_blocking();
    h.run();
    let outcome = h
        .state()
        .panels
        .targets
        .measurement
        .outcome
        .as_ref()
        .expect("located");
    assert_eq!(outcome.reports.len(), 6, "all methods");
    assert!(
        outcome.reports[0].targets.len() >= 25,
        "the demo frame has about 30 targets"
    );
    // The threshold is shown under the table's title; the demo frame's
    // background is quiet, so it is Otsu's own.
    let threshold = outcome.reports[0].threshold.expect("a detection threshold");
    let poselab::pipeline::targets::ThresholdUsed::Automatic(auto) = threshold else {
        panic!("Otsu by default: {threshold:?}");
    };
    assert!(
        !auto.raised() && auto.noise_sigma > 1.5 && auto.noise_sigma < 2.5,
        "{auto:?}"
    );
    h.get_by_label(&poselab::app::targets_panel::threshold_text(&threshold));
    snapshot(&mut h, "targets");
}

#[test]
fn repeatability_import_is_all_or_nothing() {
    use poselab::app::repeatability_panel::RepeatabilityPanel;
    let mut project = Project::default();
    let mut panel = RepeatabilityPanel::default();
    let mut rows = String::from("point,cycle,x,y,z,a,b,c\r\n");
    for cycle in 1..=5 {
        let d = cycle as f64 * 0.001;
        rows.push_str(&format!(
            "P1,{cycle},{},{},{},0,{},0\r\n",
            100.0 + d,
            200.0 - d,
            300.0,
            d
        ));
    }
    let bad = format!("{rows}P1,6,1,2,x,0,0,0\r\n");
    let e = panel.import_csv(&bad, "m.csv", &mut project).unwrap_err();
    assert!(e.contains("m.csv:7") && e.contains('z'), "{e}");
    assert!(
        project.runs.is_empty(),
        "nothing written from a rejected file"
    );
    panel.import_csv(&rows, "m.csv", &mut project).unwrap();
    assert_eq!(project.runs[0].samples.len(), 5);
    let p = &panel.outcome.as_ref().unwrap().results.repeatability.points[0];
    assert_eq!(p.n, 5);
    // Positions on a line with spacing √2 µm: l_j = √2·|c − 3| µm.
    let l_mean_um = 2f64.sqrt() * (2.0 + 1.0 + 0.0 + 1.0 + 2.0) / 5.0;
    assert!(
        (p.l_mean_mm * 1e3 - l_mean_um).abs() < 1e-9,
        "{}",
        p.l_mean_mm
    );
}

#[test]
fn a_panel_job_shows_in_the_status_bar_and_cancels_from_there() {
    let dir = manifest("target/snapshot-projects");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("status-bar-cancel.ron");
    let _ = std::fs::remove_file(&path);
    Project::load(&manifest("projects/demo.ron"))
        .unwrap()
        .save(&path)
        .unwrap();
    let mut wb = Workbench::open(Some(path), RecentProjects::in_memory());
    // Slow enough that the 150-move run is still going when Cancel is hit.
    wb.panels.repeatability.pace_ms = 200;
    let mut h = workbench_harness(wb, 1400.0, 1000.0);
    h.state_mut()
        .command(Command::ShowTab(poselab::app::tabs::Tab::Repeatability));
    h.run();
    assert!(h.query_by_label("idle").is_some());
    h.get_by_label("Run on the virtual robot").click();
    h.step();
    h.step();
    let status = h.state().panels.job_statuses();
    assert_eq!(status.len(), 1, "the run is listed for the status bar");
    assert!(status[0].name.starts_with("ISO 9283"), "{}", status[0].name);
    assert!(h.query_by_label("idle").is_none());
    // The status bar's button (the panel's own says "Cancel run").
    h.get_by_label("Cancel").click();
    h.step();
    assert!(h.state().panels.job_statuses()[0].cancel.is_cancelling());
    {
        let wb = h.state_mut();
        let (panel, project) = (&mut wb.panels.repeatability, &mut wb.project);
        panel.finish_jobs_blocking(project);
    }
    let panel = &h.state().panels.repeatability;
    assert!(panel.outcome.is_none());
    let message = panel.error.as_deref().unwrap_or_default();
    assert!(
        message.starts_with("Cancelled; the ")
            && message.ends_with(" poses measured are kept in run-1."),
        "{message}"
    );
    assert!(h.state().panels.job_statuses().is_empty());
    h.step();
    assert!(h.query_by_label("idle").is_some());
}
