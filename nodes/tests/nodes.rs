//! The node binaries as processes on real DDS (loopback): bad input is counted and
//! dropped while the node keeps running, a missing camera is reported, a node killed and
//! restarted mid-stream recovers, and a bad start (parameters, arguments, a model that
//! does not fit) is refused with a message naming the cause.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use m2v_ros::qos::TopicQos;
use m2v_ros::typed::{Incoming, TypedPublisher, subscribe};
use m2v_ros::{DdsConfig, transport};
use motion2vec_msgs::builtin_interfaces::Time;
use motion2vec_msgs::motion2vec::{Embedding, Segment};
use motion2vec_msgs::sensor_msgs::Image;
use motion2vec_msgs::std_msgs::Header;
use motion2vec_msgs::topics;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn model_dir() -> PathBuf {
    Path::new(
        &std::env::var("CARGO_MANIFEST_DIR")
            .unwrap_or_else(|_| env!("CARGO_MANIFEST_DIR").to_owned()),
    )
    .join("../models/suturing-quick")
}

/// A node process, killed when dropped; its stderr goes to a file.
struct NodeProc {
    child: Child,
    log: PathBuf,
}

impl Drop for NodeProc {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl NodeProc {
    fn start(bin: &str, args: &[&str], domain: u16, log: PathBuf) -> Self {
        let err = std::fs::File::create(&log).unwrap();
        let child = Command::new(bin)
            .arg("--ros-args")
            .args(args)
            .env("ROS_DOMAIN_ID", domain.to_string())
            .stdout(Stdio::null())
            .stderr(err)
            .spawn()
            .unwrap();
        Self { child, log }
    }

    fn text(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    fn wait_for(&self, pattern: &str, secs: u64) -> String {
        let t0 = Instant::now();
        loop {
            let t = self.text();
            if t.contains(pattern) {
                return t;
            }
            assert!(
                t0.elapsed() < Duration::from_secs(secs),
                "no {pattern:?} in the log after {secs} s:\n{t}"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// SIGINT, then the exit status.
    fn interrupt(&mut self) -> std::process::ExitStatus {
        Command::new("kill")
            .args(["-INT", &self.child.id().to_string()])
            .status()
            .unwrap();
        let t0 = Instant::now();
        loop {
            if let Some(st) = self.child.try_wait().unwrap() {
                return st;
            }
            assert!(
                t0.elapsed() < Duration::from_secs(15),
                "no exit after SIGINT"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

fn image(stamp_ns: u64, w: u32, h: u32, encoding: &str, len: usize, frame: &str) -> Image {
    Image {
        header: Header {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: frame.into(),
        },
        width: w,
        height: h,
        encoding: encoding.into(),
        is_bigendian: 0,
        step: w * motion2vec_msgs::sensor_msgs::bytes_per_pixel(encoding).unwrap_or(3),
        data: (0..len).map(|i| (i * 7 % 251) as u8).collect(),
    }
}

/// A node of this test on `domain` (loopback) with its spinner; call inside the runtime.
fn test_node(
    domain: u16,
    name: &str,
) -> (
    ros2_client::Context,
    ros2_client::Node,
    tokio::task::JoinHandle<()>,
) {
    let dds = DdsConfig {
        domain_id: domain,
        loopback_only: true,
    };
    let ctx = transport::context(&dds).unwrap();
    let mut n = transport::node(&ctx, name).unwrap();
    let spin = transport::spawn_spinner(&mut n).unwrap();
    (ctx, n, spin)
}

fn runtime() -> tokio::runtime::Runtime {
    m2v_ros::runtime::runtime().unwrap()
}

/// Receives what arrives on `rx` for `secs`.
async fn drain<M>(rx: &mut tokio::sync::mpsc::Receiver<((), Incoming<M>)>, secs: f64) -> Vec<M> {
    let mut out = Vec::new();
    let end = tokio::time::Instant::now() + Duration::from_secs_f64(secs);
    while let Ok(Some(((), Incoming::Msg(d)))) = tokio::time::timeout_at(end, rx.recv()).await {
        out.push(d.msg);
    }
    out
}

#[test]
fn the_embedder_drops_malformed_images_keeps_running_and_reports_a_missing_camera() {
    let domain = 81;
    let tmp = tempfile::tempdir().unwrap();
    let model = model_dir();
    let mut node = NodeProc::start(
        env!("CARGO_BIN_EXE_embedder"),
        &[
            "-p",
            &format!("model:={}", model.display()),
            "-p",
            "rate_hz:=1000",
            "-p",
            "missing_camera_s:=1.0",
        ],
        domain,
        tmp.path().join("embedder.log"),
    );
    node.wait_for("ready:", 60);
    let rt = runtime();
    rt.block_on(async {
        let (_ctx, mut n, _spin) = test_node(domain, "test_camera");
        let q = TopicQos::default();
        let left = TypedPublisher::<Image>::new(&mut n, topics::LEFT_IMAGE, &q).unwrap();
        let right = TypedPublisher::<Image>::new(&mut n, topics::RIGHT_IMAGE, &q).unwrap();
        let (tx, mut rx) = tokio::sync::mpsc::channel(64);
        let _sub = subscribe::<Embedding, ()>(&mut n, topics::EMBEDDING, &q, (), tx).unwrap();
        tokio::time::sleep(Duration::from_millis(1500)).await;
        let good = |k: u64| {
            let t = k * 333_333_333;
            (
                image(t, 160, 120, "rgb8", 160 * 120 * 3, "camera_left_optical"),
                image(t, 160, 120, "bgr8", 160 * 120 * 3, "camera_right_optical"),
            )
        };
        let mut k = 0u64;
        let send_pair = |l: Image, r: Image| {
            left.publish(l).unwrap();
            right.publish(r).unwrap();
        };
        for _ in 0..2 {
            let (l, r) = good(k);
            send_pair(l, r);
            k += 1;
        }
        let t = |k: u64| k * 333_333_333;
        // data length that does not fit, an encoding the model cannot take, zero and
        // absurd sizes, a step shorter than a row, and a pair of two sizes
        let bad = [
            image(t(k), 160, 120, "rgb8", 1000, "l"),
            image(t(k + 1), 160, 120, "yuv422", 160 * 120 * 2, "l"),
            image(t(k + 2), 0, 120, "rgb8", 0, "l"),
            image(t(k + 3), 100_000, 100_000, "rgb8", 0, "l"),
            Image {
                step: 10,
                ..image(t(k + 4), 160, 120, "rgb8", 10 * 120, "l")
            },
            image(t(k + 5), 80, 60, "rgb8", 80 * 60 * 3, "l"),
        ];
        for b in bad {
            let stamp = b.header.stamp.to_nanos();
            send_pair(b, image(stamp, 160, 120, "rgb8", 160 * 120 * 3, "r"));
            tokio::time::sleep(Duration::from_millis(30)).await;
        }
        k += 6;
        for _ in 0..3 {
            let (l, r) = good(k);
            send_pair(l, r);
            k += 1;
            tokio::time::sleep(Duration::from_millis(30)).await;
        }
        let got = drain(&mut rx, 8.0).await;
        assert_eq!(
            got.len(),
            5,
            "embeddings of the five good pairs only:\n{}",
            node.text()
        );
        assert!(
            got.iter()
                .all(|e| e.vector.len() == 32 && e.header.frame_id == "camera_left_optical")
        );
        let norm: f32 = got[0].vector.iter().map(|x| x * x).sum::<f32>().sqrt();
        assert!((norm - 1.0).abs() < 1e-4, "{norm}");
        // the right camera stops: reported, not treated as mono
        for _ in 0..12 {
            left.publish(good(k).0).unwrap();
            k += 1;
            tokio::time::sleep(Duration::from_millis(200)).await;
        }
        assert!(drain(&mut rx, 0.5).await.is_empty());
    });
    let log = node.wait_for("one camera is missing", 10);
    assert!(log.contains("no image on /stereo/right/image_raw"), "{log}");
    // its publisher is still on the graph: the message says it may be the transport
    assert!(log.contains("1 publisher(s) on the graph"), "{log}");
    for cause in [
        "bad step or data length",
        "unsupported encoding",
        "empty image",
        "absurd image size",
    ] {
        assert!(log.contains(cause), "{cause}:\n{log}");
    }
    assert!(log.contains("left and right sizes differ"), "{log}");
    let st = node.interrupt();
    assert!(st.success(), "{st}");
    let log = node.text();
    assert!(log.contains("stopping: received"), "{log}");
}

fn embedding(model_id: &str, stamp_ns: u64, frame: u64, dim: usize) -> Embedding {
    let mut v: Vec<f32> = (0..dim)
        .map(|i| ((i as u64 * 31 + frame * 17) % 13) as f32 - 6.0)
        .collect();
    let n = v.iter().map(|x| x * x).sum::<f32>().sqrt().max(1e-6);
    v.iter_mut().for_each(|x| *x /= n);
    Embedding {
        header: Header {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: "camera_left_optical".into(),
        },
        frame_index: frame,
        model_id: model_id.into(),
        vector: v,
    }
}

#[test]
fn the_segmenter_counts_bad_embeddings_and_recovers_when_restarted_mid_stream() {
    let domain = 82;
    let tmp = tempfile::tempdir().unwrap();
    let model = model_dir();
    let m = m2v_model::checkpoint::read_model(&model).unwrap();
    let id = m2v_node_logic::embedder::embed_model_id(&m);
    let args = [
        "-p".to_owned(),
        format!("model:={}", model.display()),
        "-p".into(),
        "flush_after_s:=0.5".into(),
    ];
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let bin = env!("CARGO_BIN_EXE_segmenter");
    let mut node = NodeProc::start(bin, &args, domain, tmp.path().join("seg1.log"));
    node.wait_for("ready:", 60);
    let rt = runtime();
    rt.block_on(async {
        let (_ctx, mut n, _spin) = test_node(domain, "test_embedder");
        let q = TopicQos::default();
        let publ = TypedPublisher::<Embedding>::new(&mut n, topics::EMBEDDING, &q).unwrap();
        let (tx, mut rx) = tokio::sync::mpsc::channel(256);
        let _sub = subscribe::<Segment, ()>(&mut n, topics::SEGMENT, &q, (), tx).unwrap();
        tokio::time::sleep(Duration::from_millis(1500)).await;
        let step = 333_333_333u64;
        for f in 0..10u64 {
            publ.publish(embedding(&id, f * step, f, 32)).unwrap();
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        // a short vector, a NaN, another model's embedding: counted and dropped
        publ.publish(embedding(&id, 10 * step, 10, 31)).unwrap();
        let mut nan = embedding(&id, 10 * step, 10, 32);
        nan.vector[3] = f32::NAN;
        publ.publish(nan).unwrap();
        publ.publish(embedding("0123456789abcdef", 10 * step, 10, 32))
            .unwrap();
        let first = drain(&mut rx, 3.0).await;
        assert_eq!(first.len(), 10, "{}", node.text());
        assert!(
            first
                .iter()
                .all(|s| s.probabilities.len() == 11 && !s.surgeme.is_empty())
        );

        // killed mid-stream (SIGKILL), restarted: the stream goes on
        let _ = node.child.kill();
        let _ = node.child.wait();
        let restarted = NodeProc::start(bin, &args, domain, tmp.path().join("seg2.log"));
        restarted.wait_for("ready:", 60);
        tokio::time::sleep(Duration::from_millis(1500)).await;
        for f in 10..20u64 {
            publ.publish(embedding(&id, f * step, f, 32)).unwrap();
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        // a stamp going backwards restarts the stream cleanly
        publ.publish(embedding(&id, 5 * step, 20, 32)).unwrap();
        let second = drain(&mut rx, 3.0).await;
        assert_eq!(second.len(), 11, "{}", restarted.text());
        let frames: Vec<u64> = second.iter().map(|s| s.frame_index).collect();
        assert_eq!(frames, (10..21).collect::<Vec<u64>>());
        let log = restarted.text();
        assert!(log.contains("stamp went backwards"), "{log}");
        node = restarted;
    });
    let log1 = std::fs::read_to_string(tmp.path().join("seg1.log")).unwrap();
    assert!(log1.contains("malformed embedding vector"), "{log1}");
    assert!(log1.contains("embedding from another model"), "{log1}");
    assert!(node.interrupt().success());
}

fn refused(bin: &str, args: &[&str], env: &[(&str, &str)]) -> String {
    let out = Command::new(bin)
        .args(args)
        .envs(env.iter().copied())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{args:?} should be refused");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn bad_starts_are_refused_with_their_cause() {
    let seg = env!("CARGO_BIN_EXE_segmenter");
    let e = refused(seg, &["--ros-args", "-p", "look_ahead:=64"], &[]);
    assert!(e.contains("look_ahead") && e.contains("0..=63"), "{e}");
    let e = refused(seg, &["--ros-args", "-p", "look_ahead:=two"], &[]);
    assert!(
        e.contains("expected a integer")
            || e.contains("expected an integer")
            || e.contains("integer"),
        "{e}"
    );
    let e = refused(seg, &["--look-ahead", "3"], &[]);
    assert!(
        e.contains("--look-ahead") && e.contains("--ros-args"),
        "{e}"
    );
    let e = refused(seg, &["--ros-args", "-p", "nope:=1"], &[]);
    assert!(e.contains("nope") && e.contains("look_ahead"), "{e}");
    let tmp = tempfile::tempdir().unwrap();
    let yaml = tmp.path().join("params.yaml");
    std::fs::write(&yaml, "segmenter:\n  ros__parameters:\n    look_ahed: 3\n").unwrap();
    let e = refused(
        seg,
        &["--ros-args", "--params-file", yaml.to_str().unwrap()],
        &[],
    );
    assert!(e.contains("params.yaml") && e.contains("look_ahed"), "{e}");
    let e = refused(seg, &[], &[("ROS_DOMAIN_ID", "999")]);
    assert!(e.contains("ROS_DOMAIN_ID"), "{e}");

    // a model without a pose part, a surgeon the model has no network for
    let m = tmp.path().join("no-pose");
    std::fs::create_dir(&m).unwrap();
    for f in std::fs::read_dir(model_dir()).unwrap() {
        let f = f.unwrap().path();
        std::fs::copy(&f, m.join(f.file_name().unwrap())).unwrap();
    }
    let toml = std::fs::read_to_string(m.join("model.toml")).unwrap();
    let mut keep = Vec::new();
    let mut in_pose = false;
    for l in toml.lines() {
        if l.starts_with('[') {
            in_pose = l.starts_with("[pose");
        }
        if !in_pose {
            keep.push(l);
        }
    }
    std::fs::write(m.join("model.toml"), keep.join("\n") + "\n").unwrap();
    let pose = env!("CARGO_BIN_EXE_pose");
    let arg = format!("model:={}", m.display());
    let e = refused(
        pose,
        &["--ros-args", "-p", &arg],
        &[("ROS_DOMAIN_ID", "83")],
    );
    assert!(e.contains("no [pose] part"), "{e}");
    let arg = format!("model:={}", model_dir().display());
    let e = refused(
        pose,
        &["--ros-args", "-p", &arg, "-p", "surgeon:=Z"],
        &[("ROS_DOMAIN_ID", "83")],
    );
    assert!(e.contains("no pose network \"Z\""), "{e}");

    // --help lists the parameters with their ranges
    let out = Command::new(seg).arg("--help").output().unwrap();
    assert!(out.status.success());
    let help = String::from_utf8_lossy(&out.stdout);
    assert!(help.contains("look_ahead = 0 [0..=63] (dynamic)"), "{help}");
    assert!(
        help.contains("qos_overrides./motion2vec/segment.publisher.reliability"),
        "{help}"
    );
}

/// `<node> --params-template` writes a parameters file of every declared parameter,
/// generated from the declarations: it reads back as the defaults, for every node.
#[test]
fn each_node_writes_its_params_file_template() {
    let tmp = tempfile::tempdir().unwrap();
    for (bin, name, specs) in [
        (
            env!("CARGO_BIN_EXE_embedder"),
            "/motion2vec/embedder",
            m2v_nodes::specs::embedder(),
        ),
        (
            env!("CARGO_BIN_EXE_segmenter"),
            "/motion2vec/segmenter",
            m2v_nodes::specs::segmenter(),
        ),
        (
            env!("CARGO_BIN_EXE_pose"),
            "/motion2vec/pose",
            m2v_nodes::specs::pose(),
        ),
    ] {
        let out = Command::new(bin).arg("--params-template").output().unwrap();
        assert!(
            out.status.success(),
            "{bin}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let file = tmp
            .path()
            .join(format!("{}.yaml", name.rsplit('/').next().unwrap()));
        std::fs::write(&file, &out.stdout).unwrap();
        let p =
            m2v_ros::params::Params::resolve(specs.clone(), std::slice::from_ref(&file), &[], name)
                .unwrap_or_else(|e| panic!("{name}: {e}"));
        let text = String::from_utf8_lossy(&out.stdout);
        for s in &specs {
            assert!(
                text.contains(&s.description),
                "{name}: {} undocumented",
                s.name
            );
        }
        assert_eq!(p, m2v_ros::params::Params::defaults(specs), "{name}");
    }
}

#[test]
fn the_sample_params_file_parses_for_every_node() {
    let file = Path::new(
        &std::env::var("CARGO_MANIFEST_DIR")
            .unwrap_or_else(|_| env!("CARGO_MANIFEST_DIR").to_owned()),
    )
    .join("../launch_scripts/suite_params.yaml");
    for (name, specs) in [
        ("/motion2vec/embedder", m2v_nodes::specs::embedder()),
        ("/motion2vec/segmenter", m2v_nodes::specs::segmenter()),
        ("/motion2vec/pose", m2v_nodes::specs::pose()),
    ] {
        let p =
            m2v_ros::params::Params::resolve(specs.clone(), std::slice::from_ref(&file), &[], name)
                .unwrap_or_else(|e| panic!("{name}: {e}"));
        // the file states the defaults, but that the replay asks RELIABLE images (the
        // embedder's image subscriptions default to BEST_EFFORT, for sensor-data cameras)
        let defaults = m2v_ros::params::Params::defaults(specs.clone());
        for s in &specs {
            let replay = name == "/motion2vec/embedder"
                && s.name.starts_with("qos_overrides./stereo/")
                && s.name.ends_with(".subscription.reliability");
            let want = if replay {
                m2v_ros::params::ParamValue::String("reliable".into())
            } else {
                defaults.get(&s.name).cloned().unwrap()
            };
            assert_eq!(p.get(&s.name), Some(&want), "{name}: {}", s.name);
        }
    }
}

#[test]
fn parameters_set_through_the_parameter_services_are_validated() {
    use ros2_client::parameters::{ParameterValue, raw};
    use ros2_client::rcl_interfaces::{SetParametersRequest, SetParametersResponse};
    use ros2_client::{Name, ServiceMapping, ServiceTypeName};
    let domain = 84;
    let tmp = tempfile::tempdir().unwrap();
    let arg = format!("model:={}", model_dir().display());
    let node = NodeProc::start(
        env!("CARGO_BIN_EXE_segmenter"),
        &["-p", &arg],
        domain,
        tmp.path().join("seg.log"),
    );
    node.wait_for("ready:", 60);
    let rt = runtime();
    let results = rt.block_on(async {
        let (_ctx, mut n, _spin) = test_node(domain, "test_param_client");
        let qos = ros2_client::QosProfile::publisher_default()
            .history(ros2_client::qos::History::KeepLast { depth: 1 });
        let client = n
            .create_client::<SetParametersRequest, SetParametersResponse>(
                ServiceMapping::Enhanced,
                &Name::new("/motion2vec/segmenter", "set_parameters").unwrap(),
                &ServiceTypeName::new("rcl_interfaces", "SetParameters"),
                qos.clone(),
                qos,
            )
            .unwrap();
        tokio::time::timeout(Duration::from_secs(20), client.wait_for_service(&n))
            .await
            .expect("the segmenter's set_parameters service");
        let mut out = Vec::new();
        for (name, value) in [
            ("look_ahead", ParameterValue::Integer(99)),
            ("max_gap_s", ParameterValue::Double(5.0)),
            ("look_ahead", ParameterValue::Integer(4)),
        ] {
            let req = SetParametersRequest {
                parameter: vec![raw::Parameter {
                    name: name.into(),
                    value: value.into(),
                }],
            };
            let resp =
                tokio::time::timeout(Duration::from_secs(10), client.async_call_service(req))
                    .await
                    .expect("a response")
                    .expect("the call");
            out.push(resp.results[0].clone());
        }
        out
    });
    assert!(
        !results[0].successful && results[0].reason.contains("0..=63"),
        "{:?}",
        results[0]
    );
    assert!(
        !results[1].successful && results[1].reason.contains("read-only"),
        "{:?}",
        results[1]
    );
    assert!(results[2].successful, "{:?}", results[2]);
    node.wait_for("look-ahead now 4 frames", 5);
}

#[test]
fn each_node_answers_the_build_id_of_its_sources() {
    for exe in [
        env!("CARGO_BIN_EXE_embedder"),
        env!("CARGO_BIN_EXE_segmenter"),
        env!("CARGO_BIN_EXE_pose"),
    ] {
        let out = std::process::Command::new(exe)
            .arg(m2v_home::BUILD_ID_FLAG)
            .output()
            .unwrap();
        assert!(out.status.success(), "{exe}");
        assert_eq!(
            String::from_utf8_lossy(&out.stdout).trim(),
            m2v_home::BUILD_ID,
            "{exe}"
        );
    }
}
