//! Inverse kinematics: round trips, limits, warm starts, unreachable and bad targets.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use m2v_kinematics::{DaVinci, IkConfig, IkMethod, Isometry3, KinError, pose_error};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_q(rng: &mut ChaCha8Rng, lo: &[f64; 6], hi: &[f64; 6]) -> [f64; 6] {
    std::array::from_fn(|i| rng.random_range(lo[i]..=hi[i]))
}

#[test]
fn round_trip_converges_for_at_least_99_9_percent_of_10000_samples() {
    let dv = DaVinci::default_model().unwrap();
    let cfg = IkConfig::default();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (lo, hi) = dv.psm1.limits();
    let n = 10_000;
    let mut ok = 0;
    let (mut worst_m, mut worst_rad) = (0.0f64, 0.0f64);
    for i in 0..n {
        let psm = if i % 2 == 0 { &dv.psm1 } else { &dv.psm2 };
        let q = random_q(&mut rng, &lo, &hi);
        let target = psm.fk(&q);
        let sol = psm.ik(&target, 0.3, None, &cfg).unwrap();
        let (pe, oe) = pose_error(&psm.fk(&sol.joints), &target);
        for (j, v) in sol.joints.iter().enumerate() {
            assert!(*v >= lo[j] && *v <= hi[j], "joint {j} = {v} outside limits");
        }
        if pe <= 1e-4 && oe <= 0.1f64.to_radians() {
            ok += 1;
            worst_m = worst_m.max(pe);
            worst_rad = worst_rad.max(oe);
            assert!(sol.reached);
        }
    }
    let rate = ok as f64 / n as f64;
    eprintln!(
        "IK round trip: {ok}/{n} = {:.2} % within 0.1 mm / 0.1 deg (worst converged: {worst_m:e} m, {worst_rad:e} rad)",
        rate * 100.0
    );
    assert!(rate >= 0.999, "{rate}");
}

#[test]
fn warm_start_follows_the_previous_solution_along_a_trajectory() {
    let dv = DaVinci::default_model().unwrap();
    let cfg = IkConfig::default();
    // a smooth joint trajectory whose roll passes +-pi (where a cold start would flip)
    let mut prev = [0.1, 0.05, 0.1, 2.9, 0.2, -0.1];
    for k in 0..200 {
        let t = k as f64 / 200.0;
        let q = [
            0.1 + 0.3 * t,
            0.05 - 0.2 * t,
            0.1 + 0.05 * t,
            2.9 + 0.6 * t,
            0.2,
            -0.1 + 0.4 * t,
        ];
        let sol = dv.psm1.ik(&dv.psm1.fk(&q), 0.0, Some(&prev), &cfg).unwrap();
        for j in 0..6 {
            assert!(
                (sol.joints[j] - q[j]).abs() < 1e-7,
                "step {k} joint {j}: {} vs {}",
                sol.joints[j],
                q[j]
            );
        }
        prev = sol.joints;
    }
}

#[test]
fn unreachable_targets_are_clamped_and_flagged() {
    let dv = DaVinci::default_model().unwrap();
    let cfg = IkConfig::default();
    // 40 cm straight down: beyond the 24 cm insertion
    let far = Isometry3::translation(0.0, 0.0, -0.4) * dv.psm1.fk(&[0.0; 6]).rotation;
    let sol = dv.psm1.ik(&far, 2.0, None, &cfg).unwrap();
    assert!(!sol.reached && sol.jaw_clamped);
    assert_eq!(sol.method, IkMethod::DampedLeastSquares);
    let (lo, hi) = dv.psm1.limits();
    for j in 0..6 {
        assert!(sol.joints[j] >= lo[j] && sol.joints[j] <= hi[j]);
    }
    assert!(
        (sol.joints[2] - 0.24).abs() < 1e-6,
        "fully inserted: {:?}",
        sol.joints
    );
    assert!((sol.jaw - dv.psm1.jaw_limits.1).abs() < 1e-12);
    // the reported error is the true one, about 40 - 24 cm
    assert!(
        (sol.position_error_m - (0.4 - 0.24 + 0.0156 - 0.0193)).abs() < 0.01,
        "{sol:?}"
    );
}

#[test]
fn bad_targets_are_rejected() {
    let cfg = IkConfig::default();
    let e = m2v_kinematics::Psm::target([0.0, 0.0, -0.1], [0.0, 0.0, 0.0, 2.0], &cfg).unwrap_err();
    assert!(matches!(e, KinError::NotUnitQuaternion { .. }), "{e}");
    assert!(e.to_string().contains("norm 2"), "{e}");
    let e =
        m2v_kinematics::Psm::target([f64::NAN, 0.0, -0.1], [0.0, 0.0, 0.0, 1.0], &cfg).unwrap_err();
    assert!(
        matches!(
            e,
            KinError::NotFinite {
                what: "target position",
                ..
            }
        ),
        "{e}"
    );
    let e =
        m2v_kinematics::Psm::target([0.0, 0.0, -0.1], [0.0, f64::NAN, 0.0, 1.0], &cfg).unwrap_err();
    assert!(
        matches!(
            e,
            KinError::NotFinite {
                what: "target quaternion",
                ..
            }
        ),
        "{e}"
    );
    let dv = DaVinci::default_model().unwrap();
    let t = dv.psm1.fk(&[0.0; 6]);
    assert!(matches!(
        dv.psm1.ik(&t, f64::NAN, None, &cfg),
        Err(KinError::NotFinite {
            what: "jaw angle",
            ..
        })
    ));
    let e = dv
        .psm1
        .ik(&t, 0.0, Some(&[0.0, 0.0, 0.5, 0.0, 0.0, 0.0]), &cfg)
        .unwrap_err();
    assert!(matches!(e, KinError::OutOfLimit { .. }), "{e}");
}

#[test]
fn jacobian_matches_finite_differences() {
    let dv = DaVinci::default_model().unwrap();
    let q = [0.3, -0.2, 0.15, 1.0, 0.4, -0.6];
    let j = dv.psm1.chain.jacobian(&q).unwrap();
    let h = 1e-7;
    for c in 0..6 {
        let mut qp = q;
        qp[c] += h;
        let a = dv.psm1.fk(&q);
        let b = dv.psm1.fk(&qp);
        let dp = (b.translation.vector - a.translation.vector) / h;
        let dr = (b.rotation * a.rotation.inverse()).scaled_axis() / h;
        for r in 0..3 {
            assert!((j[(r, c)] - dp[r]).abs() < 1e-5, "lin {r},{c}");
            assert!((j[(r + 3, c)] - dr[r]).abs() < 1e-5, "ang {r},{c}");
        }
    }
}

#[test]
fn quaternions_from_slightly_non_orthonormal_matrices() {
    let r = nalgebra::Rotation3::from_euler_angles(0.3, -0.2, 1.1);
    let mut m = [0.0; 9];
    for i in 0..3 {
        for k in 0..3 {
            m[i * 3 + k] = r[(i, k)] * (1.0 + 1e-4 * ((i + k) as f64 - 2.0));
        }
    }
    let q = m2v_kinematics::quaternion_from_matrix(&m);
    assert!(q.angle_to(&nalgebra::UnitQuaternion::from_rotation_matrix(&r)) < 1e-3);
}
