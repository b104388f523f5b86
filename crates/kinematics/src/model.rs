//! Loading and checking a URDF: the link/joint tree, fixed transforms between frames.

use crate::KinError;
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::HashMap;

/// How a joint moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis, within limits.
    Revolute,
    /// Rotation about the axis, unlimited.
    Continuous,
    /// Translation along the axis, within limits.
    Prismatic,
    /// No motion.
    Fixed,
}

/// A joint as the URDF declares it.
#[derive(Debug, Clone, PartialEq)]
pub struct JointModel {
    /// Joint name.
    pub name: String,
    /// How it moves.
    pub kind: JointKind,
    /// Parent link.
    pub parent: String,
    /// Child link.
    pub child: String,
    /// `parent_from_joint`: the joint frame in the parent link frame at q = 0.
    pub origin: Isometry3<f64>,
    /// Unit axis in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// Lower limit (rad or m); `-inf` when unlimited.
    pub lower: f64,
    /// Upper limit (rad or m); `+inf` when unlimited.
    pub upper: f64,
    /// `(joint, multiplier, offset)` when this joint mimics another.
    pub mimic: Option<(String, f64, f64)>,
}

impl JointModel {
    /// `parent_from_child` at joint value `q`.
    #[inline]
    pub fn transform(&self, q: f64) -> Isometry3<f64> {
        match self.kind {
            JointKind::Fixed => self.origin,
            JointKind::Prismatic => self.origin * Translation3::from(self.axis.into_inner() * q),
            JointKind::Revolute | JointKind::Continuous => {
                self.origin * UnitQuaternion::from_axis_angle(&self.axis, q)
            }
        }
    }

    /// Whether the joint moves.
    pub fn is_active(&self) -> bool {
        self.kind != JointKind::Fixed
    }

    /// Clamps a value into the limits.
    pub fn clamp(&self, q: f64) -> f64 {
        q.clamp(self.lower, self.upper)
    }
}

/// A robot model: links, joints, and the tree they form.
#[derive(Debug, Clone)]
pub struct Robot {
    /// The robot's name attribute.
    pub name: String,
    /// Every link name.
    pub links: Vec<String>,
    /// Every joint.
    pub joints: Vec<JointModel>,
    /// The link no joint has as child.
    pub root: String,
    parent_joint: HashMap<String, usize>,
}

/// Byte offset of each `<joint>`/`<link>` element, for error lines.
fn element_lines(xml: &str, source_name: &str) -> Result<HashMap<(String, String), u32>, KinError> {
    let doc = roxmltree::Document::parse(xml).map_err(|e| KinError::Parse {
        source_name: source_name.to_owned(),
        detail: e.to_string(),
    })?;
    let mut lines = HashMap::new();
    for node in doc.descendants().filter(|n| n.is_element()) {
        let tag = node.tag_name().name();
        if tag != "joint" && tag != "link" {
            continue;
        }
        // <joint> inside <transmission> or <mimic joint=..> are not joint elements
        if node.parent_element().map(|p| p.tag_name().name()) != Some("robot") {
            continue;
        }
        let line = doc.text_pos_at(node.range().start).row;
        let name = node.attribute("name").unwrap_or("").to_owned();
        let element = |detail: String| KinError::Element {
            source_name: source_name.to_owned(),
            line,
            element: if tag == "joint" { "joint" } else { "link" },
            name: name.clone(),
            detail,
        };
        if name.is_empty() {
            return Err(element("has no name attribute".into()));
        }
        if tag == "joint" {
            let ty = node.attribute("type").unwrap_or("");
            if !matches!(ty, "revolute" | "continuous" | "prismatic" | "fixed") {
                return Err(element(format!(
                    "unsupported joint type {ty:?} (expected revolute, continuous, prismatic or fixed)"
                )));
            }
        }
        // every numeric attribute below this element must be finite
        for d in node.descendants().filter(|n| n.is_element()) {
            for attr in d.attributes() {
                if matches!(attr.name(), "name" | "link" | "joint" | "filename" | "type") {
                    continue;
                }
                for tok in attr.value().split_whitespace() {
                    if let Ok(v) = tok.parse::<f64>()
                        && !v.is_finite()
                    {
                        return Err(KinError::Element {
                            source_name: source_name.to_owned(),
                            line: doc.text_pos_at(d.range().start).row,
                            element: if tag == "joint" { "joint" } else { "link" },
                            name: name.clone(),
                            detail: format!(
                                "<{}> attribute {}=\"{}\" is not finite",
                                d.tag_name().name(),
                                attr.name(),
                                attr.value()
                            ),
                        });
                    }
                }
            }
        }
        if lines.insert((tag.to_owned(), name.clone()), line).is_some() {
            return Err(element("is declared twice".into()));
        }
    }
    Ok(lines)
}

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]),
    )
}

impl Robot {
    /// Parses and checks a URDF. `source_name` (a file name) is used in errors.
    pub fn from_urdf_str(xml: &str, source_name: &str) -> Result<Self, KinError> {
        let lines = element_lines(xml, source_name)?;
        let urdf = urdf_rs::read_from_string(xml).map_err(|e| KinError::Parse {
            source_name: source_name.to_owned(),
            detail: e.to_string(),
        })?;
        let line_of = |tag: &str, name: &str| {
            lines
                .get(&(tag.to_owned(), name.to_owned()))
                .copied()
                .unwrap_or(0)
        };
        let links: Vec<String> = urdf.links.iter().map(|l| l.name.clone()).collect();
        let mut joints = Vec::with_capacity(urdf.joints.len());
        for j in &urdf.joints {
            let kind = match j.joint_type {
                urdf_rs::JointType::Revolute => JointKind::Revolute,
                urdf_rs::JointType::Continuous => JointKind::Continuous,
                urdf_rs::JointType::Prismatic => JointKind::Prismatic,
                urdf_rs::JointType::Fixed => JointKind::Fixed,
                ref other => {
                    return Err(KinError::Element {
                        source_name: source_name.to_owned(),
                        line: line_of("joint", &j.name),
                        element: "joint",
                        name: j.name.clone(),
                        detail: format!("unsupported joint type {other:?}"),
                    });
                }
            };
            let axis = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
            let axis = Unit::try_new(axis, 1e-9).ok_or_else(|| KinError::Element {
                source_name: source_name.to_owned(),
                line: line_of("joint", &j.name),
                element: "joint",
                name: j.name.clone(),
                detail: "axis has zero length".into(),
            })?;
            let (lower, upper) = match kind {
                JointKind::Revolute | JointKind::Prismatic => (j.limit.lower, j.limit.upper),
                _ => (f64::NEG_INFINITY, f64::INFINITY),
            };
            if lower > upper {
                return Err(KinError::Element {
                    source_name: source_name.to_owned(),
                    line: line_of("joint", &j.name),
                    element: "joint",
                    name: j.name.clone(),
                    detail: format!("limit lower {lower} is above upper {upper}"),
                });
            }
            joints.push(JointModel {
                name: j.name.clone(),
                kind,
                parent: j.parent.link.clone(),
                child: j.child.link.clone(),
                origin: pose(&j.origin),
                axis,
                lower,
                upper,
                mimic: j.mimic.as_ref().map(|m| {
                    (
                        m.joint.clone(),
                        m.multiplier.unwrap_or(1.0),
                        m.offset.unwrap_or(0.0),
                    )
                }),
            });
        }
        Self::from_parts(urdf.name, links, joints)
    }

    /// Reads and checks a URDF file.
    pub fn from_urdf_file(path: &std::path::Path) -> Result<Self, KinError> {
        let name = path.display().to_string();
        let xml = std::fs::read_to_string(path).map_err(|e| KinError::Parse {
            source_name: name.clone(),
            detail: e.to_string(),
        })?;
        Self::from_urdf_str(&xml, &name)
    }

    /// Builds the tree from links and joints, checking that it is one tree.
    pub fn from_parts(
        name: String,
        links: Vec<String>,
        joints: Vec<JointModel>,
    ) -> Result<Self, KinError> {
        let known: std::collections::HashSet<&str> = links.iter().map(String::as_str).collect();
        let mut parent_joint = HashMap::new();
        for (i, j) in joints.iter().enumerate() {
            for (role, link) in [("parent", &j.parent), ("child", &j.child)] {
                if !known.contains(link.as_str()) {
                    return Err(KinError::MissingLink {
                        joint: j.name.clone(),
                        role,
                        link: link.clone(),
                    });
                }
            }
            if parent_joint.insert(j.child.clone(), i).is_some() {
                return Err(KinError::NotATree {
                    link: j.child.clone(),
                    detail: "is the child of more than one joint".into(),
                });
            }
            if let Some((m, _, _)) = &j.mimic
                && !joints.iter().any(|o| &o.name == m)
            {
                return Err(KinError::Unknown {
                    what: "mimicked joint",
                    name: m.clone(),
                });
            }
        }
        // walking up from every link must end at a root, without revisiting a link
        for start in &links {
            let mut seen = std::collections::HashSet::new();
            let mut link = start.as_str();
            while let Some(&j) = parent_joint.get(link) {
                if !seen.insert(link) {
                    return Err(KinError::NotATree {
                        link: link.to_owned(),
                        detail: "is on a cycle of joints".into(),
                    });
                }
                link = joints[j].parent.as_str();
            }
        }
        let roots: Vec<&String> = links
            .iter()
            .filter(|l| !parent_joint.contains_key(*l))
            .collect();
        let root = match roots.as_slice() {
            [r] => (*r).clone(),
            [] => {
                return Err(KinError::NotATree {
                    link: links.first().cloned().unwrap_or_default(),
                    detail: "no root link".into(),
                });
            }
            many => {
                return Err(KinError::NotATree {
                    link: many[1].clone(),
                    detail: format!(
                        "is a second root beside {:?} (the links are not connected)",
                        many[0]
                    ),
                });
            }
        };
        Ok(Self {
            name,
            links,
            joints,
            root,
            parent_joint,
        })
    }

    /// The joint of this name.
    pub fn joint(&self, name: &str) -> Result<&JointModel, KinError> {
        self.joints
            .iter()
            .find(|j| j.name == name)
            .ok_or_else(|| KinError::Unknown {
                what: "joint",
                name: name.to_owned(),
            })
    }

    /// Joints that move and mimic no other: what `/joint_states` carries.
    pub fn actuated_joints(&self) -> impl Iterator<Item = &JointModel> {
        self.joints
            .iter()
            .filter(|j| j.is_active() && j.mimic.is_none())
    }

    /// Joints from `base` down to `tip`, in order (base first).
    pub fn path(&self, base: &str, tip: &str) -> Result<Vec<&JointModel>, KinError> {
        for l in [base, tip] {
            if !self.links.iter().any(|x| x == l) {
                return Err(KinError::Unknown {
                    what: "link",
                    name: l.to_owned(),
                });
            }
        }
        let mut out = Vec::new();
        let mut link = tip;
        while link != base {
            let Some(&j) = self.parent_joint.get(link) else {
                return Err(KinError::NoChain {
                    base: base.to_owned(),
                    tip: tip.to_owned(),
                });
            };
            out.push(&self.joints[j]);
            link = &self.joints[j].parent;
        }
        out.reverse();
        Ok(out)
    }

    /// `a_from_b` for two frames joined (through the root) by fixed joints only,
    /// e.g. `transform("world", "PSM1_base")` is the PSM1 base in the world.
    pub fn fixed_transform(&self, a: &str, b: &str) -> Result<Isometry3<f64>, KinError> {
        let root_from = |link: &str| -> Result<Isometry3<f64>, KinError> {
            let mut t = Isometry3::identity();
            for j in self.path(&self.root, link)? {
                if j.is_active() {
                    return Err(KinError::NoChain {
                        base: self.root.clone(),
                        tip: format!("{link} (through moving joint {})", j.name),
                    });
                }
                t *= j.origin;
            }
            Ok(t)
        };
        Ok(root_from(a)?.inverse() * root_from(b)?)
    }
}
