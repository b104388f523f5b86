//! The pose node: `/motion2vec/embedding` -> `/PSM{1,2}/servo_cp`, `/PSM{1,2}/servo_jp`,
//! `/PSM{1,2}/jaw/servo_jp` and `/joint_states`. Thin: wiring only; the logic is
//! `m2v_node_logic::pose`.

use m2v_model::imitation::ARMS;
use m2v_node_logic::pose::PoseCore;
use m2v_nodes::specs::PoseParams;
use m2v_ros::setup::{Faults, NodeSetup, node_main};
use m2v_ros::transport::spawn_spinner;
use m2v_ros::typed::Incoming;
use motion2vec_msgs::geometry_msgs::PoseStamped;
use motion2vec_msgs::motion2vec::Embedding;
use motion2vec_msgs::sensor_msgs::JointState;
use motion2vec_msgs::topics;

const ABOUT: &str = "pose: decodes each embedding to both PSMs' tool-tip poses with the Motion2Vec \
pose network, solves the da Vinci IK (warm-started, within joint limits) and publishes the \
dVRK CRTK commands and /joint_states.";

fn main() -> std::process::ExitCode {
    node_main("pose", ABOUT, m2v_nodes::specs::pose(), serve)
}

async fn serve(mut s: NodeSetup) -> anyhow::Result<()> {
    let p = s.params.clone();
    let model_dir = m2v_ros::setup::model_dir(&p)?;
    let params = PoseParams::read(&p);
    let mut core = PoseCore::load(&model_dir, &params.surgeon, &params.frame_id)?;
    let in_topic = s.topic(topics::EMBEDDING);
    let spin = spawn_spinner(&mut s.node)?;
    let (tx, mut rx) = tokio::sync::mpsc::channel::<((), Incoming<Embedding>)>(256);
    let sub = s.subscribe::<Embedding, ()>(topics::EMBEDDING, (), tx)?;
    let mut cp = Vec::new();
    let mut jp = Vec::new();
    let mut jaw = Vec::new();
    for arm in ARMS {
        let t = topics::psm(arm, "servo_cp");
        cp.push(s.publisher::<PoseStamped>(&t)?);
        let t = topics::psm(arm, "servo_jp");
        jp.push(s.publisher::<JointState>(&t)?);
        let t = topics::psm(arm, "jaw/servo_jp");
        jaw.push(s.publisher::<JointState>(&t)?);
    }
    let js = s.publisher::<JointState>(topics::JOINT_STATES)?;
    s.log.info(&format!(
        "ready: pose network {:?} of {}, {in_topic} -> {}",
        if params.surgeon.is_empty() {
            "all"
        } else {
            &params.surgeon
        },
        model_dir.display(),
        m2v_node_logic::pose::out_topics().join(", ")
    ));
    let mut faults = Faults::default();
    let (mut received, mut published, mut unreached) = (0u64, 0u64, [0u64; 2]);
    let mut stop = std::pin::pin!(m2v_ros::runtime::shutdown_signal());
    loop {
        tokio::select! {
            _ = &mut stop => break,
            msg = rx.recv() => {
                let Some(((), incoming)) = msg else { break };
                let Some(e) = faults.delivered(&s.log, &in_topic, incoming).map(|d| d.msg) else {
                    continue;
                };
                received += 1;
                let o = match core.push(&e) {
                    Ok(o) => o,
                    Err(err) => {
                        faults.record(&s.log, "unusable embedding", &format!("{in_topic}: frame {}: {err}", e.frame_index));
                        continue;
                    }
                };
                let mut sent = Vec::new();
                for a in 0..2 {
                    if !o.reached[a] {
                        unreached[a] += 1;
                    }
                    sent.push(cp[a].publish(o.servo_cp[a].clone()));
                    sent.push(jp[a].publish(o.servo_jp[a].clone()));
                    sent.push(jaw[a].publish(o.jaw_servo_jp[a].clone()));
                }
                sent.push(js.publish(o.joint_states));
                for r in sent {
                    if let Err(err) = r {
                        s.log.warn(&err.to_string());
                    }
                }
                published += 1;
            }
        }
    }
    sub.abort();
    s.log.info(&format!(
        "stopping: {received} embeddings in, {published} poses out (IK unreached: PSM1 {}, PSM2 {}); malformed: {}",
        unreached[0],
        unreached[1],
        faults.summary()
    ));
    tokio::time::sleep(std::time::Duration::from_millis(300)).await;
    drop(spin);
    Ok(())
}
