//! Loading our URDF and rejecting malformed ones with errors that name the element.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use m2v_kinematics::{DAVINCI_URDF, DaVinci, KinError, Robot};

#[test]
fn every_joint_named_in_design_md_exists() {
    let dv = DaVinci::default_model().unwrap();
    let actuated: Vec<&str> = dv
        .robot
        .actuated_joints()
        .map(|j| j.name.as_str())
        .collect();
    for arm in ["PSM1", "PSM2"] {
        for j in [
            "outer_yaw",
            "outer_pitch",
            "outer_insertion",
            "outer_roll",
            "outer_wrist_pitch",
            "outer_wrist_yaw",
            "jaw",
        ] {
            let name = format!("{arm}_{j}");
            assert!(
                actuated.contains(&name.as_str()),
                "{name} missing from {actuated:?}"
            );
        }
    }
    assert_eq!(actuated.len(), 14);
    for frame in [
        "world",
        "ECM_tip",
        "camera_left_optical",
        "camera_right_optical",
        "PSM1_tool_tip_link",
    ] {
        assert!(dv.robot.links.iter().any(|l| l == frame), "{frame}");
    }
}

#[test]
fn dvrk_constants_are_measured_off_the_urdf() {
    let dv = DaVinci::default_model().unwrap();
    let g = dv.psm1.geometry;
    assert!(
        (g.shaft_offset_m - (-0.4318 + 0.4162)).abs() < 1e-12,
        "{g:?}"
    );
    assert!((g.wrist_a_m - 0.0091).abs() < 1e-12);
    assert!((g.tip_in_wrist_yaw.translation.vector.norm() - 0.0102).abs() < 1e-12);
    let (lo, hi) = dv.psm1.limits();
    assert_eq!((lo[2], hi[2]), (0.0, 0.24));
    assert!((hi[1] - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
}

#[test]
fn arms_sit_either_side_of_the_pad_and_the_camera_above() {
    let dv = DaVinci::default_model().unwrap();
    let world_from_psm1 = dv.robot.fixed_transform("world", "PSM1_base").unwrap();
    let world_from_psm2 = dv.robot.fixed_transform("world", "PSM2_base").unwrap();
    assert!(world_from_psm1.translation.x < 0.0 && world_from_psm2.translation.x > 0.0);
    let cam = dv.robot.fixed_transform("world", "ECM_tip").unwrap();
    assert!((cam.translation.z - 0.18).abs() < 1e-12);
    // the optical axis looks down at the pad
    let z = cam.rotation * nalgebra::Vector3::z();
    assert!((z.z + 1.0).abs() < 1e-12);
    // a moving joint between frames is refused
    assert!(
        dv.robot
            .fixed_transform("world", "PSM1_tool_tip_link")
            .is_err()
    );
}

fn err(xml: &str) -> String {
    Robot::from_urdf_str(xml, "bad.urdf")
        .unwrap_err()
        .to_string()
}

#[test]
fn missing_link_is_named() {
    let xml = r#"<robot name="r"><link name="a"/>
      <joint name="j1" type="fixed"><parent link="a"/><child link="ghost"/></joint></robot>"#;
    assert_eq!(err(xml), r#"joint "j1": child link "ghost" does not exist"#);
}

#[test]
fn cycles_and_two_parents_are_named() {
    let xml = r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
      <joint name="j1" type="fixed"><parent link="a"/><child link="b"/></joint>
      <joint name="j2" type="fixed"><parent link="b"/><child link="c"/></joint>
      <joint name="j3" type="fixed"><parent link="c"/><child link="b"/></joint></robot>"#;
    assert!(
        err(xml).contains(r#"link "b" is the child of more than one joint"#),
        "{}",
        err(xml)
    );
    let cyc = r#"<robot name="r"><link name="a"/><link name="b"/>
      <joint name="j1" type="fixed"><parent link="a"/><child link="b"/></joint>
      <joint name="j2" type="fixed"><parent link="b"/><child link="a"/></joint></robot>"#;
    assert!(err(cyc).contains("cycle"), "{}", err(cyc));
}

#[test]
fn unknown_joint_type_names_joint_and_line() {
    let xml = "<robot name=\"r\">\n<link name=\"a\"/>\n<link name=\"b\"/>\n<joint name=\"ball\" type=\"spherical\">\n<parent link=\"a\"/><child link=\"b\"/></joint></robot>";
    assert_eq!(
        err(xml),
        r#"bad.urdf:4: joint "ball": unsupported joint type "spherical" (expected revolute, continuous, prismatic or fixed)"#
    );
    let typo = xml.replace("spherical", "revolut");
    assert!(err(&typo).contains(r#"joint "ball": unsupported joint type "revolut""#));
}

#[test]
fn nan_values_name_the_element() {
    let xml = DAVINCI_URDF.replacen(
        r#"<origin xyz="-0.08 0.0 0.14""#,
        r#"<origin xyz="NaN 0.0 0.14""#,
        1,
    );
    let e = err(&xml);
    assert!(
        e.starts_with("bad.urdf:")
            && e.contains(r#"joint "PSM1_base_joint""#)
            && e.contains("not finite"),
        "{e}"
    );
    let inf = DAVINCI_URDF.replacen(r#"upper="0.24""#, r#"upper="inf""#, 1);
    assert!(err(&inf).contains("PSM1_outer_insertion"), "{}", err(&inf));
}

#[test]
fn broken_xml_is_a_parse_error_with_file() {
    let e = err("<robot name=\"r\"><link name=\"a\"></robot>");
    assert!(e.starts_with("bad.urdf: "), "{e}");
}

#[test]
fn a_non_psm_chain_is_refused_for_the_analytic_solver() {
    // lengthen the wrist so the DH model no longer matches
    let xml = DAVINCI_URDF.replace(r#"xyz="0.0091 0.0 0.0""#, r#"xyz="0.0091 0.001 0.0""#);
    let e = DaVinci::from_urdf_str(&xml, "x.urdf").unwrap_err();
    assert!(matches!(e, KinError::NotAPsm { .. }), "{e}");
}
