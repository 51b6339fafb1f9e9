//! Tests of the virtual laser-cross rig and the uncompensated error study
//! (`cargo test -- --nocapture` prints the tables).

use super::*;
use crate::pipeline::geometry::pose::pose_from_xyz_abc;
use crate::pipeline::lasercross::forward;

/// Travel stations 0, 5, ..., 70 mm.
fn travel() -> Vec<f64> {
    (0..=14).map(|k| 5.0 * k as f64).collect()
}

/// Angles −5, −4, ..., 5° with 0° first (the reference station).
fn angles() -> Vec<f64> {
    let mut a = vec![0.0];
    a.extend((-5..=5).filter(|&k| k != 0).map(|k| k as f64));
    a
}

/// Errors of the measured travel against the reference instrument over a
/// sweep, relative to the first station: (along the moved axis, worst
/// other component) in µm or ″.
fn sweep_errors(
    rig: &LaserCrossRig,
    stations: &[SweepStation],
    axis: StageAxis,
    rotation: bool,
) -> (f64, f64) {
    let scale = if rotation { 3600.0 } else { 1000.0 };
    let rows = calibration_table(rig, stations, axis, &CrossNoise::default()).unwrap();
    let (mut along, mut across) = (0.0f64, 0.0f64);
    for row in rows {
        along = along.max((row.error.value() * scale).abs());
        let values = if rotation {
            row.deviation.rotation_deg
        } else {
            row.deviation.translation_mm
        };
        for k in (0..3).filter(|&k| k != axis.index()) {
            across = across.max((values[k] * scale).abs());
        }
    }
    (along, across)
}

#[test]
fn an_error_free_virtual_rig_agrees_with_the_pipeline_model() {
    // Flat screens and truth = belief: the virtual rig's crosses are the
    // pipeline's forward model (the bow iteration does nothing at w = 0).
    let sim = VirtualLaserCrossRig::new(
        LaserCrossRig::default_rig(),
        &RigErrors::none(),
        CrossNoise::default(),
        1,
    )
    .unwrap();
    let g = sim.nominal.geometry().unwrap();
    let pose = pose_from_xyz_abc(Vector3::new(12.0, -7.0, 20.0), Vector3::new(1.5, -2.0, 3.0));
    let a = sim.screen_crosses(&pose).unwrap();
    let b = forward::screen_crosses(&g, &pose).unwrap();
    for i in 0..3 {
        assert!((a[i].center_mm[0] - b[i].center_mm[0]).abs() < 1e-12);
        assert!((a[i].center_mm[1] - b[i].center_mm[1]).abs() < 1e-12);
        assert!((a[i].h_tilt_rad - b[i].h_tilt_rad).abs() < 1e-14);
        assert!((a[i].v_tilt_rad - b[i].v_tilt_rad).abs() < 1e-14);
    }
}

#[test]
fn the_cameras_see_the_nominal_crosses_at_the_image_centre() {
    let sim = VirtualLaserCrossRig::new(
        LaserCrossRig::default_rig(),
        &RigErrors::none(),
        CrossNoise::default(),
        1,
    )
    .unwrap();
    let crosses = sim.image_crosses_exact(&Isometry3::identity()).unwrap();
    for c in crosses {
        assert!(
            (c.center_px[0] - 1223.5).abs() < 1e-9 && (c.center_px[1] - 1023.5).abs() < 1e-9,
            "{c:?}"
        );
        assert!(c.h_angle_deg.abs() < 1e-12 && c.v_angle_deg.abs() < 1e-12);
    }
    // A 2° turn about Z turns the q cross by 2° in its image.
    let turned = sim
        .image_crosses_exact(&pose_from_xyz_abc(
            Vector3::zeros(),
            Vector3::new(0.0, 0.0, 2.0),
        ))
        .unwrap();
    assert!(
        (turned[2].h_angle_deg - 2.0).abs() < 1e-9 && (turned[2].v_angle_deg - 2.0).abs() < 1e-9
    );
}

#[test]
fn the_bowed_screen_moves_oblique_hits_only() {
    // A perpendicular beam meets a bowed screen where it meets the flat
    // one; a beam at angle φ lands w · tan φ further along.
    let mut errors = RigErrors::none();
    errors.screen_bow_mm = [0.0, 0.0, 0.05];
    let sim = VirtualLaserCrossRig::new(
        LaserCrossRig::default_rig(),
        &errors,
        CrossNoise::default(),
        1,
    )
    .unwrap();
    let shifted = pose_from_xyz_abc(Vector3::new(30.0, 0.0, 0.0), Vector3::zeros());
    let c = sim.screen_crosses(&shifted).unwrap();
    assert!((c[2].center_mm[0] - 30.0).abs() < 1e-12);
    let turned = pose_from_xyz_abc(Vector3::zeros(), Vector3::new(0.0, 5.0, 0.0));
    let c = sim.screen_crosses(&turned).unwrap();
    let flat = 300.0 * 5f64.to_radians().tan();
    let [ha, _] = sim.truth.screens[2].half_extent_mm;
    let w = 0.05 * (flat / ha).powi(2);
    // Second-order agreement (the sag changes along the shift).
    assert!(
        (c[2].center_mm[0] - (flat + w * 5f64.to_radians().tan())).abs() < 1e-4,
        "{:?}",
        c[2]
    );
}

#[test]
fn uncompensated_errors_are_about_the_seeds_raw_errors() {
    // The seed's tables: ±80 µm over 0–70 mm and ±40″ over ±5° before
    // compensation. The typical errors must land in that neighbourhood
    // (within a factor of about two), measured with the believed rig
    // against the interferometer and the theodolite.
    let mut sim = VirtualLaserCrossRig::typical(5).unwrap();
    let rig = sim.nominal.clone();
    println!("uncompensated error, typical rig errors, with cross noise:");
    println!(
        "{:>10} {:>12} {:>16} {:>16}",
        "move", "range", "along (max |e|)", "other axes (max)"
    );
    let mut along_t = Vec::new();
    let mut along_r = Vec::new();
    for axis in StageAxis::ALL {
        let stations = sim.translation_sweep(axis, &travel()).unwrap();
        let (a, o) = sweep_errors(&rig, &stations, axis, false);
        println!(
            "{:>10} {:>12} {:>13.1} µm {:>13.1} µm",
            ["X", "Y", "Z"][axis.index()],
            "0–70 mm",
            a,
            o
        );
        along_t.push(a);
    }
    for axis in StageAxis::ALL {
        let stations = sim.rotation_sweep(axis, &angles()).unwrap();
        let (a, o) = sweep_errors(&rig, &stations, axis, true);
        println!(
            "{:>10} {:>12} {:>15.1} ″ {:>15.1} ″",
            ["α", "θ", "γ"][axis.index()],
            "±5°",
            a,
            o
        );
        along_r.push(a);
    }
    for a in along_t {
        assert!((30.0..160.0).contains(&a), "translation error {a} µm");
    }
    for a in along_r {
        assert!((20.0..80.0).contains(&a), "rotation error {a}″");
    }
}

#[test]
fn without_systematic_errors_only_the_noise_floor_remains() {
    // RigErrors::none(): the sweep errors are cross noise (≈ 0.9 µm,
    // 0.6″ 1 sigma, see the inverse tests) plus the instruments (uniform
    // ±0.5 µm / ±0.5″: 0.29 sigma each reading, two readings). Over 14
    // stations the max stays below 4 sigma ≈ 4 µm / 3″.
    let mut sim = VirtualLaserCrossRig::new(
        LaserCrossRig::default_rig(),
        &RigErrors::none(),
        CrossNoise::default(),
        9,
    )
    .unwrap();
    let rig = sim.nominal.clone();
    let stations = sim.translation_sweep(StageAxis::X, &travel()).unwrap();
    let (a, _) = sweep_errors(&rig, &stations, StageAxis::X, false);
    let stations = sim.rotation_sweep(StageAxis::Z, &angles()).unwrap();
    let (r, _) = sweep_errors(&rig, &stations, StageAxis::Z, true);
    println!("error-free rig, noise only: X travel max {a:.2} µm, γ max {r:.2}″");
    assert!(a < 4.0, "{a}");
    assert!(r < 3.0, "{r}");
}

#[test]
fn the_sweeps_report_the_instruments_readings() {
    let mut sim = VirtualLaserCrossRig::typical(2).unwrap();
    let stations = sim
        .translation_sweep(StageAxis::Y, &[0.0, 35.0, 70.0])
        .unwrap();
    for s in &stations {
        let actual = s.meas_from_fixture.translation.vector.y - STAGE_HOME_MM;
        assert!(matches!(s.reference_reading, StageTravel::TranslationMm(_)));
        assert!(matches!(s.commanded, StageTravel::TranslationMm(_)));
        assert!((s.reference_reading.value() - actual).abs() <= 0.5e-3 + 1e-12);
        assert!((actual - s.commanded.value()).abs() <= 1e-3 + 1e-12);
    }
    assert_eq!(StageAxis::try_from(1), Ok(StageAxis::Y));
    let bad = StageAxis::try_from(3);
    assert_eq!(bad, Err(BadStageAxis { axis: 3 }));
    assert!(bad.unwrap_err().to_string().contains("axis 3"));
    let stations = sim.rotation_sweep(StageAxis::X, &[0.0, 5.0]).unwrap();
    assert!(matches!(
        stations[1].reference_reading,
        StageTravel::RotationDeg(_)
    ));
    let (a, _, _) = stations[1].meas_from_fixture.rotation.euler_angles();
    assert!((stations[1].reference_reading.value() - a.to_degrees()).abs() <= 0.5 / 3600.0 + 1e-12);
    // A table over the stations of two stages is refused.
    let mut mixed = sim.translation_sweep(StageAxis::X, &[0.0, 5.0]).unwrap();
    mixed.push(stations[1].clone());
    let rig = sim.nominal.clone();
    assert!(matches!(
        calibration_table(&rig, &mixed, StageAxis::X, &CrossNoise::default()),
        Err(CalibrationTableError::MixedStages {
            station: 2,
            first: StageMove::Translation,
            found: StageMove::Rotation,
        })
    ));
}

#[test]
fn poses_off_the_screens_are_errors_naming_the_screen() {
    let sim = VirtualLaserCrossRig::typical(2).unwrap();
    let far = pose_from_xyz_abc(Vector3::new(0.0, 0.0, 58.0), Vector3::zeros());
    let err = sim.image_crosses_exact(&far).unwrap_err();
    assert!(
        matches!(
            err,
            LaserCrossError::CrossOffScreen {
                screen: ScreenId::P | ScreenId::K,
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn error_budget_by_source() {
    // Each systematic error of RigErrors::typical alone, noise-free: the
    // worst along-axis error over the three translation sweeps (µm) and the
    // three rotation sweeps (″), and the worst cross-axis error of each.
    // Without noise (crosses 1e-9 px, exact instruments) the sweeps are
    // deterministic, so each row is pinned to its budget at the printed
    // resolution (0.05 µm / 0.05″). The error-free rig gives zero but for
    // the rotary stage's wobble (1″ at ±5°, a real motion the reference
    // does not read), which is in every "r other".
    let typical = RigErrors::typical();
    let none = RigErrors::none();
    let sources: Vec<(&str, RigErrors)> = vec![
        (
            "beam axis tips",
            RigErrors {
                beam_axis_tilt_deg: typical.beam_axis_tilt_deg,
                ..none.clone()
            },
        ),
        (
            "fan rolls",
            RigErrors {
                fan_roll_deg: typical.fan_roll_deg,
                ..none.clone()
            },
        ),
        (
            "l_i errors",
            RigErrors {
                distance_error_mm: typical.distance_error_mm,
                ..none.clone()
            },
        ),
        (
            "screen rotations",
            RigErrors {
                screen_rotation_deg: typical.screen_rotation_deg,
                ..none.clone()
            },
        ),
        (
            "screen bow",
            RigErrors {
                screen_bow_mm: typical.screen_bow_mm,
                ..none.clone()
            },
        ),
        (
            "lens distortion",
            RigErrors {
                distortion: typical.distortion,
                ..none.clone()
            },
        ),
        (
            "grid scale",
            RigErrors {
                scale_error: typical.scale_error,
                ..none.clone()
            },
        ),
        ("all", typical.clone()),
        ("none", none.clone()),
    ];
    // [t along µm, t other µm, r along ″, r other ″] per source.
    let budget: [(&str, [f64; 4]); 9] = [
        ("beam axis tips", [21.6, 24.4, 0.3, 1.2]),
        ("fan rolls", [0.2, 0.1, 0.0, 1.1]),
        ("l_i errors", [0.0, 0.0, 46.0, 4.3]),
        ("screen rotations", [16.2, 17.3, 8.2, 11.5]),
        ("screen bow", [0.0, 0.0, 0.3, 1.4]),
        ("lens distortion", [43.0, 5.8, 6.2, 2.1]),
        ("grid scale", [22.8, 3.5, 5.8, 1.4]),
        ("all", [97.9, 33.8, 39.8, 12.4]),
        ("none", [0.0, 0.0, 0.0, 1.0]),
    ];
    println!(
        "{:>18} {:>10} {:>10} {:>10} {:>10}",
        "source", "t along", "t other", "r along", "r other"
    );
    let quiet = CrossNoise {
        center_sigma_px: 1e-9,
        tilt_sigma_deg: 1e-9,
    };
    let mut rows: Vec<[f64; 4]> = Vec::new();
    for ((name, errors), (budget_name, expected)) in sources.into_iter().zip(budget) {
        assert_eq!(name, budget_name);
        let mut sim =
            VirtualLaserCrossRig::new(LaserCrossRig::default_rig(), &errors, quiet, 1).unwrap();
        sim.interferometer_accuracy_mm = 0.0;
        sim.theodolite_accuracy_deg = 0.0;
        let rig = sim.nominal.clone();
        let (mut ta, mut to, mut ra, mut ro) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for axis in StageAxis::ALL {
            let s = sim.translation_sweep(axis, &travel()).unwrap();
            let (a, o) = sweep_errors(&rig, &s, axis, false);
            ta = ta.max(a);
            to = to.max(o);
            let s = sim.rotation_sweep(axis, &angles()).unwrap();
            let (a, o) = sweep_errors(&rig, &s, axis, true);
            ra = ra.max(a);
            ro = ro.max(o);
        }
        println!("{name:>18} {ta:>7.1} µm {to:>7.1} µm {ra:>8.1} ″ {ro:>8.1} ″");
        let got = [ta, to, ra, ro];
        for (g, e) in got.iter().zip(expected) {
            assert!(
                (g - e).abs() <= 0.05,
                "{name}: {got:?}, budget {expected:?}"
            );
        }
        rows.push(got);
    }
    // To first order the errors add, so no column of "all" exceeds the sum
    // of the single sources (they partly cancel: l_i alone gives 46″).
    for c in 0..4 {
        let sum: f64 = rows[..7].iter().map(|r| r[c]).sum();
        assert!(
            rows[7][c] <= sum + 0.05,
            "column {c}: {} > {sum}",
            rows[7][c]
        );
    }
    // With the default noise the same rig errors measure the same within
    // the noise floor of the noise-only test (4 µm, 3″ over the sweeps).
    let mut sim = VirtualLaserCrossRig::typical(5).unwrap();
    let rig = sim.nominal.clone();
    let (mut ta, mut ra) = (0.0f64, 0.0f64);
    for axis in StageAxis::ALL {
        let s = sim.translation_sweep(axis, &travel()).unwrap();
        ta = ta.max(sweep_errors(&rig, &s, axis, false).0);
        let s = sim.rotation_sweep(axis, &angles()).unwrap();
        ra = ra.max(sweep_errors(&rig, &s, axis, true).0);
    }
    assert!((ta - rows[7][0]).abs() < 4.0, "{ta} µm");
    assert!((ra - rows[7][2]).abs() < 3.0, "{ra}″");
}

/// The believed rig with every camera calibrated from an 8 mm dot grid at
/// 0.05 px dot noise, and the per-screen RMS residuals (µm).
fn with_calibrated_screens(sim: &mut VirtualLaserCrossRig) -> (LaserCrossRig, [f64; 3]) {
    let mut rig = sim.nominal.clone();
    let mut rms_um = [0.0; 3];
    for id in ScreenId::ALL {
        let dots = sim.dot_grid(id, 8.0, 0.05).unwrap();
        let camera = &sim.truth.screens[id.index()].image_from_screen;
        let cal = crate::pipeline::lasercross::screen_calibration::calibrate_screen(
            &dots,
            camera.width_px,
            camera.height_px,
            &Default::default(),
        )
        .unwrap();
        rms_um[id.index()] = cal.rms_um;
        rig.screens[id.index()].image_from_screen = cal.image_from_screen;
    }
    (rig, rms_um)
}

#[test]
fn calibrating_the_screens_removes_the_camera_errors() {
    // Dot grids of 8 mm pitch, 0.05 px dot noise, on each screen of the
    // typical rig; the fitted maps replace the believed cameras. What
    // remains of the raw error is the fixture's (beam tips, l_i) and the
    // screens' mounting, bow and grid print: the distortion share goes.
    let mut sim = VirtualLaserCrossRig::typical(8).unwrap();
    let (rig, rms_um) = with_calibrated_screens(&mut sim);
    for id in ScreenId::ALL {
        println!("screen {id}: RMS {:.2} µm", rms_um[id.index()]);
        // 0.05 px per coordinate at 20 px/mm: 2.5 µm, √2 per dot.
        assert!(rms_um[id.index()] < 4.5, "{}", rms_um[id.index()]);
    }
    let mut worst = 0.0f64;
    for axis in StageAxis::ALL {
        let stations = sim.translation_sweep(axis, &travel()).unwrap();
        worst = worst.max(sweep_errors(&rig, &stations, axis, false).0);
    }
    println!("after screen calibration: worst travel error {worst:.1} µm (beam tips and mounting remain)");
    assert!(worst < 60.0, "{worst}");
}

/// Translation sweeps (0–70 mm in 10 mm steps) and rotation sweeps
/// (±5° in 1° steps) about every axis, as calibration stations.
fn calibration_stations(
    sim: &mut VirtualLaserCrossRig,
) -> Vec<crate::pipeline::lasercross::rig_calibration::KnownPoseStation> {
    let mut out = Vec::new();
    for axis in StageAxis::ALL {
        let travel: Vec<f64> = (0..=7).map(|k| 10.0 * k as f64).collect();
        for s in sim.translation_sweep(axis, &travel).unwrap() {
            out.push(s.known_pose_station(axis));
        }
        for s in sim.rotation_sweep(axis, &angles()).unwrap() {
            out.push(s.known_pose_station(axis));
        }
    }
    out
}

#[test]
fn rig_constants_are_recovered_from_stage_moves() {
    // Fixture errors only (beam tips, fan rolls, l_i), cross noise, the
    // stages' wobble (≤ 2″) and the instruments' errors: l_i must come
    // back within a few reported sigma and the tips within 0.002° (the
    // 2″ stage yaw alone is 0.0006°).
    let typical = RigErrors::typical();
    let errors = RigErrors {
        beam_axis_tilt_deg: typical.beam_axis_tilt_deg,
        fan_roll_deg: typical.fan_roll_deg,
        distance_error_mm: typical.distance_error_mm,
        ..RigErrors::none()
    };
    let mut sim = VirtualLaserCrossRig::new(
        LaserCrossRig::default_rig(),
        &errors,
        CrossNoise::default(),
        21,
    )
    .unwrap();
    let stations = calibration_stations(&mut sim);
    let cal = crate::pipeline::lasercross::rig_calibration::calibrate_rig(
        &sim.nominal,
        &stations,
        &CrossNoise::default(),
    )
    .unwrap();
    println!(
        "rig calibration from {} stations (RMS {:.2} sigma, condition {:.1e}):",
        cal.stations, cal.rms_residual_sigma, cal.condition_number
    );
    for i in 0..3 {
        let truth_l = sim.truth.screens[i].distance_mm;
        let tip = sim.truth.beams[i].axis_tilt_deg;
        println!(
            "  l_{}: {:.4} ± {:.4} mm (true {:.4}); tips [{:.5}, {:.5}]° ± {:.2}″ (true [{:.5}, {:.5}])",
            ["x", "y", "z"][i],
            cal.distances_mm[i],
            cal.distance_sigma_mm[i],
            truth_l,
            cal.beam_axis_tilt_deg[i][0],
            cal.beam_axis_tilt_deg[i][1],
            cal.beam_axis_tilt_sigma_deg[i][0] * 3600.0,
            tip[0],
            tip[1]
        );
        assert!((cal.distances_mm[i] - truth_l).abs() < 0.05, "l {i}");
        for (j, true_tip) in tip.iter().enumerate() {
            assert!(
                (cal.beam_axis_tilt_deg[i][j] - true_tip).abs() < 0.002,
                "tip {i} {j}"
            );
        }
    }
    // The calibrated rig measures the ±5° sweeps to a few arc-seconds.
    let rig = cal.rig.clone();
    let mut worst = 0.0f64;
    for axis in StageAxis::ALL {
        let s = sim.rotation_sweep(axis, &angles()).unwrap();
        worst = worst.max(sweep_errors(&rig, &s, axis, true).0);
    }
    println!("  after calibration: worst rotation error {worst:.2}″ (before: ~35″)");
    assert!(worst < 5.0, "{worst}");
}

#[test]
fn screen_and_rig_calibration_together_are_printed() {
    // The typical rig, calibrated the physical way before any compensation
    // model: dot grids fix the cameras, stage moves fix l_i and the beams.
    // What is left (screen mounting and bow, the grid's own print, the
    // stages' wobble, noise) is what the compensation stage must remove.
    let mut sim = VirtualLaserCrossRig::typical(13).unwrap();
    let (rig, _) = with_calibrated_screens(&mut sim);
    let stations = calibration_stations(&mut sim);
    let cal = crate::pipeline::lasercross::rig_calibration::calibrate_rig(
        &rig,
        &stations,
        &CrossNoise::default(),
    )
    .unwrap();
    let rig = cal.rig;
    let (mut t, mut r) = (0.0f64, 0.0f64);
    println!("typical rig after screen + rig calibration (fresh sweeps):");
    for axis in StageAxis::ALL {
        let s = sim.translation_sweep(axis, &travel()).unwrap();
        let a = sweep_errors(&rig, &s, axis, false).0;
        let s = sim.rotation_sweep(axis, &angles()).unwrap();
        let b = sweep_errors(&rig, &s, axis, true).0;
        println!(
            "  {}: travel {a:.1} µm, rotation {b:.1}″",
            ["X", "Y", "Z"][axis.index()]
        );
        t = t.max(a);
        r = r.max(b);
    }
    // Before: 98 µm / 40″. The screen mounting (16 µm / 8″ in the error
    // budget) is not calibrated here, so ~20 µm / 10″ bound what remains.
    assert!(t < 30.0, "{t}");
    assert!(r < 15.0, "{r}");
}
