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
    let dv = m2v_kinematics::DaVinci::default_model()?;
    let q = [0.2, -0.1, 0.12, 0.5, 0.3, -0.2];
    let sol = dv.psm1.ik(
        &dv.psm1.fk(&q),
        0.4,
        None,
        &m2v_kinematics::IkConfig::default(),
    )?;
    println!(
        "  da Vinci : {} actuated joints; PSM1 FK -> IK round trip {:.1e} m, {:.1e} rad ({:?})",
        dv.robot.actuated_joints().count(),
        sol.position_error_m,
        sol.orientation_error_rad,
        sol.method
    );
    println!("  not yet  : JIGSAWS reader and generator, bags, nodes, training");
    Ok(())
}
