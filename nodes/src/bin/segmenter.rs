//! The segmenter node: `/motion2vec/embedding` -> `/motion2vec/segment` and
//! `/motion2vec/segment_name`. Thin: wiring only; the logic is `m2v_node_logic::segmenter`.

use m2v_node_logic::segmenter::{SegmentCore, SegmenterModel};
use m2v_nodes::specs::SegmenterParams;
use m2v_ros::setup::{Faults, NodeSetup, node_main};
use m2v_ros::transport::spawn_spinner;
use m2v_ros::typed::{Incoming, TypedPublisher};
use motion2vec_msgs::motion2vec::{Embedding, Segment};
use motion2vec_msgs::std_msgs::String as RosString;
use motion2vec_msgs::topics;
use std::time::{Duration, Instant};

const ABOUT: &str = "segmenter: labels the embedding stream online with the Motion2Vec biLSTM \
(look_ahead frames of future context, 0 = causal) and publishes /motion2vec/segment and \
/motion2vec/segment_name.";

fn main() -> std::process::ExitCode {
    node_main("segmenter", ABOUT, m2v_nodes::specs::segmenter(), serve)
}

struct Outputs {
    segment: TypedPublisher<Segment>,
    name: TypedPublisher<RosString>,
    published: u64,
}

/// A `look_ahead` set through the parameter services (`ros2 param set`): flushes the
/// stream under the old value and continues with the new one. A value the model cannot
/// take (a forward, streaming segmenter labels causally only) is logged once and the
/// stream goes on as it was.
fn apply_look_ahead(
    s: &NodeSetup,
    start: &SegmenterParams,
    core: &mut SegmentCore,
    out: &mut Outputs,
    refused: &mut Option<i64>,
) -> anyhow::Result<()> {
    let l = start.with_current(|name| s.current(name)).look_ahead;
    if l as usize == core.look_ahead() || *refused == Some(l) {
        return Ok(());
    }
    match core.set_look_ahead(l as usize) {
        Ok(flushed) => {
            out.send(flushed, s);
            *refused = None;
            s.log
                .info(&format!("look-ahead now {l} frames (stream flushed)"));
        }
        Err(e) => {
            *refused = Some(l);
            s.log.warn(&format!(
                "look_ahead {l} refused ({e}): labelling goes on with look-ahead {}",
                core.look_ahead()
            ));
        }
    }
    Ok(())
}

impl Outputs {
    fn send(&mut self, segs: Vec<Segment>, s: &NodeSetup) {
        for seg in segs {
            let name = RosString {
                data: seg.surgeme.clone(),
            };
            if let Err(e) = self.segment.publish(seg) {
                s.log.warn(&e.to_string());
            }
            if let Err(e) = self.name.publish(name) {
                s.log.warn(&e.to_string());
            }
            self.published += 1;
        }
    }
}

async fn serve(mut s: NodeSetup) -> anyhow::Result<()> {
    let p = s.params.clone();
    let model_dir = m2v_ros::setup::model_dir(&p)?;
    let model = SegmenterModel::load(&model_dir)?;
    let params = SegmenterParams::read(&p);
    let mut core = SegmentCore::new(
        &model,
        params.look_ahead as usize,
        params.max_gap_s,
        params.check_model_id,
    )?;
    let flush_after = Duration::from_secs_f64(params.flush_after_s);
    let in_topic = s.topic(topics::EMBEDDING);
    let spin = spawn_spinner(&mut s.node)?;
    let (tx, mut rx) = tokio::sync::mpsc::channel::<((), Incoming<Embedding>)>(256);
    let sub = s.subscribe::<Embedding, ()>(topics::EMBEDDING, (), tx)?;
    let mut out = Outputs {
        segment: s.publisher(topics::SEGMENT)?,
        name: s.publisher(topics::SEGMENT_NAME)?,
        published: 0,
    };
    s.log.info(&format!(
        "ready: segmenter of {} (window {}, {} classes), look-ahead {} frames, {in_topic} -> {} + {}",
        model_dir.display(),
        model.seg.spec.window,
        model.classes.len(),
        core.look_ahead(),
        out.segment.topic(),
        out.name.topic()
    ));
    let mut faults = Faults::default();
    let mut refused: Option<i64> = None;
    let mut received = 0u64;
    let mut last_msg = Instant::now();
    let mut tick = tokio::time::interval(Duration::from_millis(50));
    let mut stop = std::pin::pin!(m2v_ros::runtime::shutdown_signal());
    loop {
        tokio::select! {
            _ = &mut stop => break,
            _ = tick.tick() => {
                apply_look_ahead(&s, &params, &mut core, &mut out, &mut refused)?;
                if core.waiting() > 0 && last_msg.elapsed() >= flush_after {
                    let flushed = core.flush_pending()?;
                    out.send(flushed, &s);
                }
            }
            msg = rx.recv() => {
                let Some(((), incoming)) = msg else { break };
                last_msg = Instant::now();
                let Some(e) = faults.delivered(&s.log, &in_topic, incoming).map(|d| d.msg) else {
                    continue;
                };
                received += 1;
                if let Err(f) = core.check(&e) {
                    faults.record(&s.log, f.cause(), &format!("{in_topic}: frame {}: {f}", e.frame_index));
                    continue;
                }
                // a look-ahead set through the parameter services applies from the next label on
                apply_look_ahead(&s, &params, &mut core, &mut out, &mut refused)?;
                match core.push(&e) {
                    Ok(pushed) => {
                        if let Some(why) = pushed.reset {
                            s.log.warn(&format!("{in_topic}: {why}: stream restarted"));
                        }
                        out.send(pushed.segments, &s);
                    }
                    Err(err) => faults.record(&s.log, "segmenter failure", &err.to_string()),
                }
            }
        }
    }
    let flushed = core.flush()?;
    out.send(flushed, &s);
    sub.abort();
    s.log.info(&format!(
        "stopping: {received} embeddings in, {} labels out, {} stream restarts; malformed: {}",
        out.published,
        core.resets(),
        faults.summary()
    ));
    // let reliable readers take the last labels before the writers go
    tokio::time::sleep(Duration::from_millis(300)).await;
    drop(spin);
    Ok(())
}
