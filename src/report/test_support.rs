//! A synthetic project for the report tests: a 5 × 30 ISO 9283 run with
//! known offsets and scatter, a hand-eye record with σ, complete metadata.

use std::f64::consts::FRAC_1_SQRT_2;

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::pipeline::iso9283::{point_accuracy, repeatability};
use crate::project::{
    CalibrationRecord, CalibrationResult, CertificateMeta, CommandedPose, DecisionRule,
    Environment, HandEyeResult, Iso9283Conditions, Iso9283PointResult, Iso9283Results, Laboratory,
    MeasurementRun, PoseResult, PoseSample, Project, RecordKind, ReferenceInstrument,
    SpecifiedQuantity, StatedUncertainty,
};

use super::build::{build_certificate, CertificateRequest};
use super::model::Certificate;

/// σ of the synthetic attained positions per axis (mm).
pub const SIGMA_MM: f64 = 0.008;

/// Complete certificate metadata with one reference instrument covering
/// the "pose meter".
pub fn complete_meta() -> CertificateMeta {
    CertificateMeta {
        customer: "ACME Drilling GmbH".into(),
        customer_address: "Hafenstraße 1, Hamburg".into(),
        operator: "J. Doe".into(),
        authoriser: "A. Smith, head of laboratory".into(),
        robot_under_test: "ABB IRB 2600 serial 4711".into(),
        item_condition: "installed, no visible damage".into(),
        laboratory: Laboratory {
            name: "poselab test laboratory".into(),
            address: "Messweg 2, Braunschweig".into(),
            site: "customer's hall 3".into(),
            certificate_prefix: "PLT".into(),
        },
        environment: Environment {
            temperature_c: Some(20.4),
            temperature_variation_k: Some(0.5),
            humidity_percent: Some(41.0),
        },
        reference_instruments: vec![ReferenceInstrument {
            kind: "pose meter".into(),
            model: "PM-1".into(),
            serial: "PM-0042".into(),
            calibrated_on: "2026-06-30".into(),
            certificate: "CAL-PM-2026-17".into(),
            uncertainty: "±1.5 µm, ±2″ (k = 2)".into(),
            calibration_due: "2027-06-30".into(),
            measures: vec!["pose meter".into()],
            stated: vec![
                StatedUncertainty {
                    expanded: 0.0015,
                    unit: "mm".into(),
                    coverage_factor: 2.0,
                    dof: None,
                },
                StatedUncertainty {
                    expanded: 0.000_556,
                    unit: "deg".into(),
                    coverage_factor: 2.0,
                    dof: None,
                },
            ],
            temperature_coefficient_per_k: Some(1e-6),
        }],
        decision_rule: Some(DecisionRule {
            quantity: SpecifiedQuantity::RpMax,
            limit: 0.04,
            guard_band: 0.0,
            source: "data sheet".into(),
        }),
        ..Default::default()
    }
}

/// A 5 × 30 ISO 9283 run: point k attained at its command + (0.03, −0.04, 0)
/// mm with σ [`SIGMA_MM`] per axis and 0.002° per angle.
pub fn iso_run(cycles: u32) -> MeasurementRun {
    let mut rng = ChaCha8Rng::seed_from_u64(9283);
    let noise = Normal::new(0.0, SIGMA_MM).unwrap();
    let angle = Normal::new(0.0, 0.002).unwrap();
    let mut run = MeasurementRun::new("run-1", "ISO 9283 ABB IRB 2600", "2026-12-02T10:00:00Z");
    run.conditions = Some(Iso9283Conditions {
        robot: "ABB IRB 2600".into(),
        measuring_system: "virtual pose meter (σ 0.75 µm, 1″)".into(),
        cycles,
        cube_edge_mm: 630.0,
        speed_mm_s: 1000.0,
        load_kg: 12.0,
        virtual_rig_seed: Some(1),
        mounting: Some("floor, rigid base".into()),
        warm_up: Some("none".into()),
    });
    for k in 0..5u32 {
        let c = Vector3::new(
            1000.0 + 100.0 * f64::from(k),
            -200.0 + 50.0 * f64::from(k),
            900.0,
        );
        run.commanded.push(CommandedPose {
            label: format!("P{}", k + 1),
            x_mm: c.x,
            y_mm: c.y,
            z_mm: c.z,
            a_deg: 180.0,
            b_deg: 0.0,
            c_deg: 90.0,
        });
    }
    let mut t = 0.0;
    for cycle in 1..=cycles {
        for (k, c) in run.commanded.clone().iter().enumerate() {
            t += 2.0;
            run.samples.push(PoseSample {
                point: k as u32 + 1,
                cycle,
                x_mm: c.x_mm + 0.03 + noise.sample(&mut rng),
                y_mm: c.y_mm - 0.04 + noise.sample(&mut rng),
                z_mm: c.z_mm + noise.sample(&mut rng),
                a_deg: crate::pipeline::iso9283::wrap_deg(c.a_deg + angle.sample(&mut rng)),
                b_deg: c.b_deg + angle.sample(&mut rng),
                c_deg: c.c_deg + angle.sample(&mut rng),
                t_s: t,
            });
        }
    }
    run.results = Some(results_of(&run));
    run
}

/// The ISO results of a run, as the session stores them.
pub fn results_of(run: &MeasurementRun) -> Iso9283Results {
    let points = crate::project::records::samples_by_point(&run.samples);
    let report = repeatability(&points).unwrap();
    Iso9283Results {
        points: report
            .points
            .iter()
            .zip(&run.commanded)
            .map(|(p, c)| Iso9283PointResult {
                point: p.point.clone(),
                n: p.n,
                rp_mm: p.rp_mm,
                rpa_deg: p.rp_abc_deg.x,
                rpb_deg: p.rp_abc_deg.y,
                rpc_deg: p.rp_abc_deg.z,
                ap_mm: Some(
                    point_accuracy(
                        p,
                        &Vector3::new(c.x_mm, c.y_mm, c.z_mm),
                        &Vector3::new(c.a_deg, c.b_deg, c.c_deg),
                    )
                    .unwrap()
                    .ap_mm,
                ),
            })
            .collect(),
        rp_max_mm: report.rp_max_mm,
    }
}

/// A hand-eye record with σ.
pub fn handeye_record() -> CalibrationRecord {
    let pose = |t: [f64; 3]| PoseResult {
        translation_mm: t,
        quaternion_wxyz: [FRAC_1_SQRT_2, 0.0, 0.0, FRAC_1_SQRT_2],
        sigma_mm: Some([0.004, 0.005, 0.006]),
        sigma_deg: Some([0.001, 0.0012, 0.0014]),
    };
    CalibrationRecord {
        id: "cal-1".into(),
        name: "hand-eye".into(),
        kind: RecordKind::HandEyeCalibration,
        date: "2026-12-03".into(),
        settings: vec![
            ("robot".into(), "ABB IRB 2600".into()),
            (
                "measuring system".into(),
                "virtual pose meter (σ 0.75 µm, 1″)".into(),
            ),
        ],
        result: Some(CalibrationResult::HandEye(HandEyeResult {
            method: "refined".into(),
            stations: 40,
            flange_from_target: pose([10.0, -5.0, 120.0]),
            meas_from_base: pose([2000.0, 300.0, -150.0]),
            e_m: 0.0123,
            rms_mm: 0.011,
            rms_deg: 0.0031,
        })),
        summary: Vec::new(),
        notes: String::new(),
    }
}

/// The project of the tests.
pub fn sample_project() -> Project {
    Project {
        runs: vec![iso_run(30)],
        calibrations: vec![handeye_record()],
        certificate: complete_meta(),
        ..Default::default()
    }
}

/// The request of the tests.
pub fn request(record: &str) -> CertificateRequest {
    CertificateRequest {
        record_id: record.into(),
        issued_on: "2026-12-10".into(),
        allow_expired_instruments: false,
    }
}

/// The ISO 9283 certificate of [`sample_project`].
pub fn sample_certificate() -> Certificate {
    build_certificate(&sample_project(), &request("run-1")).unwrap()
}
