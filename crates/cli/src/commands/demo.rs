//! `m2v demo`: the README's main job. It grows into the online suite as the
//! parts land; today it reports, honestly, what runs.

use motion2vec_msgs::RosMessage;

/// Arguments of `m2v demo`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `m2v demo`.
pub fn run(_args: &Args) -> anyhow::Result<()> {
    let rt = m2v_learn::runtime_info();
    println!("Motion2Vec for ROS 2 - what runs today");
    println!(
        "  messages : {} types with CDR and schema text (golden-tested against rosbags)",
        motion2vec_msgs::known_types().len()
    );
    println!(
        "  libtorch : linked; {} threads; CUDA {}",
        rt.threads,
        if rt.cuda {
            format!("yes ({} devices)", rt.cuda_devices)
        } else {
            "no".to_owned()
        }
    );
    let seg = motion2vec_msgs::motion2vec::Segment {
        surgeme: "PUSH-N-T".into(),
        gesture: "G3".into(),
        label_index: 3,
        confidence: 1.0,
        ..Default::default()
    };
    println!(
        "  example  : a {} on /motion2vec/segment is {} bytes of CDR",
        motion2vec_msgs::motion2vec::Segment::TYPE_NAME,
        seg.encode_cdr()?.len()
    );
    println!("  not yet  : kinematics, JIGSAWS reader and generator, bags, nodes, training");
    Ok(())
}
