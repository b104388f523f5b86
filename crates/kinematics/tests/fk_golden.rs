//! Our FK agrees with yourdfpy (golden/make_fk_expected.py) on 1000 random configurations.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use m2v_kinematics::{ARM_JOINTS, DaVinci, Isometry3};
use nalgebra::{Matrix3, Rotation3, Translation3, UnitQuaternion};
use serde_json::Value;

fn pose(v: &Value) -> Isometry3<f64> {
    let a: Vec<f64> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let r = Matrix3::new(a[0], a[1], a[2], a[4], a[5], a[6], a[8], a[9], a[10]);
    Isometry3::from_parts(
        Translation3::new(a[3], a[7], a[11]),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r)),
    )
}

#[test]
fn fk_matches_yourdfpy_to_1e_9() {
    let path = &format!(
        "{}/tests/golden/fk_expected.json",
        std::env::var("CARGO_MANIFEST_DIR")
            .unwrap_or_else(|_| env!("CARGO_MANIFEST_DIR").to_owned())
    );
    let data: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let dv = DaVinci::default_model().unwrap();
    let cases = data["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 1000);
    let (mut worst_m, mut worst_rad) = (0.0f64, 0.0f64);
    for case in cases {
        for arm in ["PSM1", "PSM2"] {
            let psm = dv.arm(arm).unwrap();
            let q: Vec<f64> = ARM_JOINTS
                .iter()
                .map(|j| case["joints"][format!("{arm}_{j}")].as_f64().unwrap())
                .collect();
            let ours = psm.chain.tip_in_base(&q).unwrap();
            let world = dv
                .robot
                .fixed_transform("world", &format!("{arm}_base"))
                .unwrap()
                * ours;
            for (mine, key) in [(ours, "tip_in_base"), (world, "tip_in_world")] {
                let theirs = pose(&case[format!("{arm}_{key}")]);
                worst_m = worst_m.max((mine.translation.vector - theirs.translation.vector).norm());
                worst_rad = worst_rad.max(mine.rotation.angle_to(&theirs.rotation));
            }
        }
    }
    eprintln!(
        "FK vs yourdfpy over 1000 configurations x 2 arms: worst {worst_m:e} m, {worst_rad:e} rad"
    );
    assert!(
        worst_m < 1e-9 && worst_rad < 1e-9,
        "{worst_m} m, {worst_rad} rad"
    );
}
