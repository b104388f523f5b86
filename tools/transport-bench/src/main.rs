//! `m2v-transport-bench run --size WxH --rate HZ --seconds S --payload raw|compressed:BYTES`:
//! one publisher process (this one) and one subscriber process (itself, `sub`), the
//! left camera topic as ROS 2 names it, over the backend this binary was built with
//! (`--features dds`: RustDDS on loopback; `--no-default-features --features zenoh`:
//! Zenoh peers on 127.0.0.1, multicast off). The subscriber prints one JSON line:
//! received count, bytes, latency percentiles (publish stamp -> take).

use motion2vec_msgs::builtin_interfaces::Time;
use motion2vec_msgs::sensor_msgs::{CompressedImage, Image};
use motion2vec_msgs::std_msgs::Header;
use ros2_client::{Context, MessageTypeName, Name, NodeName, NodeOptions, QosProfile};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

#[cfg(feature = "zenoh")]
const BACKEND: &str = "zenoh";
#[cfg(not(feature = "zenoh"))]
const BACKEND: &str = "rustdds";

#[cfg(feature = "zenoh")]
fn context(listen: u16, connect: Option<u16>) -> Context {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"peer\"").unwrap();
    c.insert_json5("scouting/multicast/enabled", "false").unwrap();
    c.insert_json5("listen/endpoints", &format!("[\"tcp/127.0.0.1:{listen}\"]"))
        .unwrap();
    if let Some(p) = connect {
        c.insert_json5("connect/endpoints", &format!("[\"tcp/127.0.0.1:{p}\"]"))
            .unwrap();
    }
    Context::with_options(ros2_client::ContextOptions::new().zenoh_config(c)).unwrap()
}

#[cfg(not(feature = "zenoh"))]
fn context(_listen: u16, _connect: Option<u16>) -> Context {
    use std::net::{IpAddr, Ipv4Addr};
    let dp = ros2_client::dds::rustdds::DomainParticipantBuilder::new(77)
        .with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)])
        .build()
        .unwrap();
    Context::from_domain_participant(dp).unwrap()
}

struct Args {
    w: u32,
    h: u32,
    rate: f64,
    seconds: f64,
    compressed: Option<usize>,
}

fn parse(args: &[String]) -> Args {
    let mut a = Args { w: 1920, h: 1080, rate: 30.0, seconds: 10.0, compressed: None };
    let mut i = 0;
    while i + 1 < args.len() {
        let v = &args[i + 1];
        match args[i].as_str() {
            "--size" => {
                let (w, h) = v.split_once('x').unwrap();
                a.w = w.parse().unwrap();
                a.h = h.parse().unwrap();
            }
            "--rate" => a.rate = v.parse().unwrap(),
            "--seconds" => a.seconds = v.parse().unwrap(),
            "--payload" => {
                a.compressed = v.strip_prefix("compressed:").map(|b| b.parse().unwrap());
            }
            other => panic!("unknown flag {other}"),
        }
        i += 2;
    }
    a
}

#[cfg(feature = "zenoh")]
type Topic = ros2_client::Topic;
#[cfg(not(feature = "zenoh"))]
type Topic = ros2_client::dds::rustdds::Topic;

fn topic(node: &ros2_client::Node, compressed: bool) -> Topic {
    let (name, ty) = if compressed {
        ("image_raw/compressed", MessageTypeName::new("sensor_msgs", "CompressedImage"))
    } else {
        ("image_raw", MessageTypeName::new("sensor_msgs", "Image"))
    };
    let qos = QosProfile::default();
    let t = node.create_topic(&Name::new("/stereo/left", name).unwrap(), ty, &qos);
    #[cfg(not(feature = "zenoh"))]
    let t = t.unwrap();
    t
}

fn sub(a: &Args) {
    let ctx = context(17611, None);
    #[allow(unused_mut)]
    let mut node = ctx
        .new_node(NodeName::new("/", "bench_sub").unwrap(), NodeOptions::new())
        .unwrap();
    let t = topic(&node, a.compressed.is_some());
    let mut lat = Vec::new();
    let mut bytes = 0usize;
    let deadline = Instant::now() + Duration::from_secs_f64(a.seconds + 25.0);
    let mut last = Instant::now();
    let mut started = false;
    let mut errors = 0u64;
    macro_rules! drain {
        ($m:ty, $len:expr) => {{
            let s = node.create_subscription::<$m>(&t, None).unwrap();
            eprintln!("sub: ready");
            while Instant::now() < deadline && (!started || last.elapsed() < Duration::from_secs(4)) {
                #[cfg(feature = "zenoh")]
                let taken = s.try_take();
                #[cfg(not(feature = "zenoh"))]
                let taken = s.take();
                match taken {
                    Ok(Some((m, _))) => {
                        let stamp = m.header.stamp.to_nanos();
                        lat.push(now_ns().saturating_sub(stamp) as f64 / 1e6);
                        bytes += $len(&m);
                        started = true;
                        last = Instant::now();
                    }
                    Err(e) => {
                        if errors == 0 {
                            eprintln!("sub: take failed: {e:?}");
                        }
                        errors += 1;
                    }
                    Ok(None) => std::thread::sleep(Duration::from_micros(500)),
                }
            }
        }};
    }
    if a.compressed.is_some() {
        drain!(CompressedImage, |m: &CompressedImage| m.data.len());
    } else {
        drain!(Image, |m: &Image| m.data.len());
    }
    lat.sort_by(f64::total_cmp);
    let q = |p: f64| lat.get(((lat.len().max(1) - 1) as f64 * p).round() as usize).copied();
    println!(
        "{}",
        serde_json::json!({"errors": errors, "received": lat.len(), "bytes": bytes, "p50_ms": q(0.5), "p99_ms": q(0.99), "max_ms": lat.last()})
    );
}

fn run(a: &Args, raw_args: &[String]) {
    let exe = std::env::current_exe().unwrap();
    let child = std::process::Command::new(exe)
        .arg("sub")
        .args(raw_args)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // the subscriber listens first; the publisher connects to it
    std::thread::sleep(Duration::from_millis(1500));
    let ctx = context(17610, Some(17611));
    #[allow(unused_mut)]
    let mut node = ctx
        .new_node(NodeName::new("/", "bench_pub").unwrap(), NodeOptions::new())
        .unwrap();
    let t = topic(&node, a.compressed.is_some());
    let (w, h) = (a.w, a.h);
    let raw: Vec<u8> = (0..(w * h * 3) as usize).map(|i| (i % 251) as u8).collect();
    let jpeg: Vec<u8> = (0..a.compressed.unwrap_or(0)).map(|i| (i % 253) as u8).collect();
    let header = || Header { stamp: Time::from_nanos(now_ns()), frame_id: "camera_left_optical".into() };
    let period = Duration::from_secs_f64(1.0 / a.rate);
    // discovery
    std::thread::sleep(Duration::from_secs(4));
    let mut sent = 0u64;
    let t0 = Instant::now();
    let mut next = t0;
    macro_rules! stream {
        ($m:ty, $make:expr) => {{
            let p = node.create_publisher::<$m>(&t, None).unwrap();
            std::thread::sleep(Duration::from_secs(2));
            while t0.elapsed().as_secs_f64() < a.seconds + 6.0 {
                if t0.elapsed().as_secs_f64() >= 6.0 {
                    if let Err(e) = p.publish($make()) { if sent < 3 { eprintln!("publish: {e:?}"); } }
                    sent += 1;
                }
                next += period;
                if let Some(d) = next.checked_duration_since(Instant::now()) {
                    std::thread::sleep(d);
                }
            }
        }};
    }
    if a.compressed.is_some() {
        stream!(CompressedImage, || CompressedImage { header: header(), format: "rgb8; jpeg compressed bgr8".into(), data: jpeg.clone() });
    } else {
        stream!(Image, || Image { header: header(), height: h, width: w, encoding: "rgb8".into(), is_bigendian: 0, step: w * 3, data: raw.clone() });
    }
    let out = child.wait_with_output().unwrap();
    let sub: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_default();
    println!(
        "{}",
        serde_json::json!({"backend": BACKEND, "size": format!("{w}x{h}"), "payload": a.compressed.map_or("raw".to_owned(), |b| format!("compressed {b} B")), "rate_hz": a.rate, "seconds": a.seconds, "sent": sent, "sub": sub})
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("run") => run(&parse(&args[1..]), &args[1..]),
        Some("sub") => sub(&parse(&args[1..])),
        _ => eprintln!("usage: m2v-transport-bench run [--size WxH] [--rate HZ] [--seconds S] [--payload raw|compressed:BYTES]"),
    }
}
