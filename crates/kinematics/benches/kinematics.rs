//! FK and IK time per call (one thread). A dVRK servo loop runs at 1.5 kHz (667 us).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use criterion::{Criterion, criterion_group, criterion_main};
use m2v_kinematics::{DaVinci, IkConfig, Isometry3};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let dv = DaVinci::default_model().expect("built-in model");
    let cfg = IkConfig::default();
    let q = [0.3, -0.2, 0.15, 1.0, 0.4, -0.6];
    let target = dv.psm1.fk(&q);
    c.bench_function("fk_psm_tool_tip", |b| b.iter(|| dv.psm1.fk(black_box(&q))));
    c.bench_function("jacobian_psm", |b| {
        b.iter(|| dv.psm1.chain.jacobian_unchecked(black_box(&q)))
    });
    c.bench_function("ik_analytic_warm", |b| {
        b.iter(|| dv.psm1.ik(black_box(&target), 0.2, Some(&q), &cfg))
    });
    c.bench_function("ik_analytic_cold", |b| {
        b.iter(|| dv.psm1.ik(black_box(&target), 0.2, None, &cfg))
    });
    let far = Isometry3::translation(0.0, 0.0, -0.4) * target.rotation;
    c.bench_function("ik_unreachable_dls", |b| {
        b.iter(|| dv.psm1.ik(black_box(&far), 0.2, None, &cfg))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
