//! libtorch links, computes and trains: a least-squares fit by gradient descent.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use tch::{Device, Kind, Tensor, nn, nn::Module, nn::OptimizerConfig};

#[test]
fn tensor_arithmetic_matches_hand_computation() {
    let a = Tensor::from_slice(&[1.0f32, 2.0, 3.0, 4.0]).reshape([2, 2]);
    let b = a.matmul(&a);
    let got: Vec<f32> = b.reshape([4]).try_into().unwrap();
    assert_eq!(got, vec![7.0, 10.0, 15.0, 22.0]);
}

#[test]
fn a_linear_model_learns_y_equals_3x_minus_1() {
    tch::manual_seed(0);
    let vs = nn::VarStore::new(Device::Cpu);
    let lin = nn::linear(vs.root(), 1, 1, Default::default());
    let mut opt = nn::Sgd::default().build(&vs, 0.1).unwrap();
    let x = Tensor::linspace(-1.0, 1.0, 64, (Kind::Float, Device::Cpu)).reshape([64, 1]);
    let y = &x * 3.0 - 1.0;
    for _ in 0..300 {
        let loss = lin.forward(&x).mse_loss(&y, tch::Reduction::Mean);
        opt.backward_step(&loss);
    }
    let w = f64::try_from(&lin.ws.reshape([1])).unwrap();
    let b = f64::try_from(lin.bs.as_ref().unwrap().reshape([1])).unwrap();
    assert!(
        (w - 3.0).abs() < 1e-3 && (b + 1.0).abs() < 1e-3,
        "w={w} b={b}"
    );
}

#[test]
fn cuda_is_available_when_expected() {
    // M2V_EXPECT_CUDA: set on a GPU machine after `M2V_CUDA=1 scripts/setup.sh`.
    let info = m2v_model::runtime_info();
    assert_eq!(info.cuda, info.cuda_devices > 0, "{info:?}");
    assert!(info.threads >= 1, "{info:?}");
    let cuda_build = std::env::var("LIBTORCH").is_ok_and(|l| l.contains("venv-torch-cuda"));
    if std::env::var_os("M2V_EXPECT_CUDA").is_some() {
        assert!(info.cuda && info.cuda_devices > 0, "{info:?}");
    } else if !cuda_build {
        // scripts/setup.sh's CPU libtorch links no libtorch_cuda: it must not see a GPU
        assert!(!info.cuda, "a CPU-only libtorch reports CUDA: {info:?}");
    }
}
