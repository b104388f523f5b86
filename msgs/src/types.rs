//! The message structs, one module per ROS package.

use crate::message::{MsgError, RosMessage};

macro_rules! ros_message {
    ($t:ty, $pkg:literal, $name:literal, $def:expr, [$($dep:path),* $(,)?]) => {
        impl RosMessage for $t {
            const PACKAGE: &'static str = $pkg;
            const NAME: &'static str = $name;
            const TYPE_NAME: &'static str = concat!($pkg, "/msg/", $name);
            const DEFINITION: &'static str = $def;
            const DEPENDENCIES: &'static [(&'static str, &'static str)] = &[
                $((<$dep as Short>::SHORT, <$dep as RosMessage>::DEFINITION)),*
            ];
        }
        impl Short for $t {
            const SHORT: &'static str = concat!($pkg, "/", $name);
        }
    };
}

/// `pkg/Type`, the form used after `MSG:` in schema text.
trait Short {
    const SHORT: &'static str;
}

/// `builtin_interfaces`.
pub mod builtin_interfaces {
    use super::*;
    use serde::{Deserialize, Serialize};

    /// `builtin_interfaces/msg/Time`: seconds and nanoseconds since the epoch (or since start for bags).
    #[derive(
        Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
    )]
    pub struct Time {
        /// Whole seconds.
        pub sec: i32,
        /// Nanoseconds within the second, `0..1_000_000_000`.
        pub nanosec: u32,
    }

    impl Time {
        /// From nanoseconds; saturates beyond the year 2038 (`i32` seconds).
        pub fn from_nanos(stamp_ns: u64) -> Self {
            let sec = (stamp_ns / 1_000_000_000).min(i32::MAX as u64) as i32;
            Self {
                sec,
                nanosec: (stamp_ns % 1_000_000_000) as u32,
            }
        }
        /// To nanoseconds; negative times clamp to 0.
        pub fn to_nanos(self) -> u64 {
            if self.sec < 0 {
                return 0;
            }
            self.sec as u64 * 1_000_000_000 + u64::from(self.nanosec)
        }
    }

    ros_message!(
        Time,
        "builtin_interfaces",
        "Time",
        include_str!("../defs/builtin_interfaces/Time.msg"),
        []
    );
}

/// `std_msgs`.
pub mod std_msgs {
    use super::*;
    use serde::{Deserialize, Serialize};

    pub use super::builtin_interfaces::Time;

    /// `std_msgs/msg/Header`.
    #[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
    pub struct Header {
        /// When the data was acquired.
        pub stamp: Time,
        /// The coordinate frame of the data.
        pub frame_id: std::string::String,
    }
    ros_message!(
        Header,
        "std_msgs",
        "Header",
        include_str!("../defs/std_msgs/Header.msg"),
        [builtin_interfaces::Time]
    );

    /// `std_msgs/msg/String`.
    #[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
    pub struct String {
        /// The text.
        pub data: std::string::String,
    }
    ros_message!(
        String,
        "std_msgs",
        "String",
        include_str!("../defs/std_msgs/String.msg"),
        []
    );
}

/// `rosgraph_msgs`.
pub mod rosgraph_msgs {
    use super::*;
    use serde::{Deserialize, Serialize};

    /// `rosgraph_msgs/msg/Clock`: the simulated time `m2v bag play --clock` publishes on `/clock`.
    #[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
    pub struct Clock {
        /// The current time.
        pub clock: builtin_interfaces::Time,
    }
    ros_message!(
        Clock,
        "rosgraph_msgs",
        "Clock",
        include_str!("../defs/rosgraph_msgs/Clock.msg"),
        [builtin_interfaces::Time]
    );
}

/// `sensor_msgs`.
pub mod sensor_msgs {
    use super::*;
    use crate::std_msgs::Header;
    use serde::{Deserialize, Serialize};

    /// `sensor_msgs/msg/Image`.
    #[derive(Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
    pub struct Image {
        /// Acquisition time and camera frame.
        pub header: Header,
        /// Rows.
        pub height: u32,
        /// Columns.
        pub width: u32,
        /// Pixel encoding: `rgb8`, `bgr8`, `mono8`, ...
        pub encoding: String,
        /// 1 if the data is big-endian.
        pub is_bigendian: u8,
        /// Row length in bytes.
        pub step: u32,
        /// `step * height` bytes.
        #[serde(with = "serde_bytes")]
        pub data: Vec<u8>,
    }

    impl std::fmt::Debug for Image {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.debug_struct("Image")
                .field("header", &self.header)
                .field("height", &self.height)
                .field("width", &self.width)
                .field("encoding", &self.encoding)
                .field("is_bigendian", &self.is_bigendian)
                .field("step", &self.step)
                .field("data", &format_args!("[{} bytes]", self.data.len()))
                .finish()
        }
    }

    /// Bytes per pixel of the encodings the suite handles.
    pub fn bytes_per_pixel(encoding: &str) -> Option<u32> {
        match encoding {
            "rgb8" | "bgr8" => Some(3),
            "rgba8" | "bgra8" => Some(4),
            "mono8" => Some(1),
            "mono16" => Some(2),
            _ => None,
        }
    }

    impl Image {
        /// An image with tightly packed rows; checks that `data` has `width * height * bpp` bytes.
        pub fn packed(
            header: Header,
            width: u32,
            height: u32,
            encoding: &str,
            data: Vec<u8>,
        ) -> Result<Self, MsgError> {
            let img = Image {
                header,
                height,
                width,
                encoding: encoding.to_owned(),
                is_bigendian: 0,
                step: width.saturating_mul(bytes_per_pixel(encoding).unwrap_or(0)),
                data,
            };
            img.validate()?;
            Ok(img)
        }

        /// The pixels as packed rgb8 (`width * height * 3` bytes), from `rgb8`, `bgr8` or
        /// `mono8`, row padding (`step`) removed; other encodings are an error naming it.
        pub fn to_rgb8(&self) -> Result<Vec<u8>, MsgError> {
            self.validate()?;
            if self.width == 0 || self.height == 0 {
                return Err(MsgError::Field {
                    type_name: Self::TYPE_NAME,
                    field: "width",
                    detail: format!("empty image {}x{}", self.width, self.height),
                });
            }
            let (w, step) = (self.width as usize, self.step as usize);
            let mut out = Vec::with_capacity(w * self.height as usize * 3);
            for row in self.data.chunks_exact(step) {
                match self.encoding.as_str() {
                    "rgb8" => out.extend_from_slice(&row[..w * 3]),
                    "bgr8" => {
                        for p in row[..w * 3].chunks_exact(3) {
                            out.extend_from_slice(&[p[2], p[1], p[0]]);
                        }
                    }
                    "mono8" => {
                        for &v in &row[..w] {
                            out.extend_from_slice(&[v, v, v]);
                        }
                    }
                    e => {
                        return Err(MsgError::Field {
                            type_name: Self::TYPE_NAME,
                            field: "encoding",
                            detail: format!("{e:?}: only rgb8, bgr8 and mono8 can be embedded"),
                        });
                    }
                }
            }
            Ok(out)
        }

        /// Checks the encoding, `step` and the data length against each other.
        pub fn validate(&self) -> Result<(), MsgError> {
            let field = |field, detail| MsgError::Field {
                type_name: Self::TYPE_NAME,
                field,
                detail,
            };
            let bpp = bytes_per_pixel(&self.encoding).ok_or_else(|| {
                field(
                    "encoding",
                    format!("unsupported encoding {:?}", self.encoding),
                )
            })?;
            let min_step = u64::from(self.width) * u64::from(bpp);
            if u64::from(self.step) < min_step {
                return Err(field(
                    "step",
                    format!(
                        "{} is less than width {} x {bpp} bytes",
                        self.step, self.width
                    ),
                ));
            }
            let want = u64::from(self.step) * u64::from(self.height);
            if self.data.len() as u64 != want {
                return Err(field(
                    "data",
                    format!(
                        "{} bytes, expected step {} x height {} = {want}",
                        self.data.len(),
                        self.step,
                        self.height
                    ),
                ));
            }
            Ok(())
        }
    }
    ros_message!(
        Image,
        "sensor_msgs",
        "Image",
        include_str!("../defs/sensor_msgs/Image.msg"),
        [std_msgs::Header, builtin_interfaces::Time]
    );

    /// `sensor_msgs/msg/CompressedImage`: what image_transport's `compressed` plugin
    /// publishes on `<base>/compressed` (JPEG or PNG bytes; `format` names the codec,
    /// e.g. `rgb8; jpeg compressed bgr8`).
    #[derive(Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
    pub struct CompressedImage {
        /// Acquisition time and camera frame.
        pub header: Header,
        /// `ORIG_PIXFMT; CODEC compressed [PIXFMT]`, or a bare `jpeg` / `png`.
        pub format: String,
        /// The compressed image.
        #[serde(with = "serde_bytes")]
        pub data: Vec<u8>,
    }

    impl std::fmt::Debug for CompressedImage {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.debug_struct("CompressedImage")
                .field("header", &self.header)
                .field("format", &self.format)
                .field("data", &format_args!("[{} bytes]", self.data.len()))
                .finish()
        }
    }
    ros_message!(
        CompressedImage,
        "sensor_msgs",
        "CompressedImage",
        include_str!("../defs/sensor_msgs/CompressedImage.msg"),
        [std_msgs::Header, builtin_interfaces::Time]
    );

    /// `sensor_msgs/msg/JointState`.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct JointState {
        /// Stamp of the state.
        pub header: Header,
        /// Joint names.
        pub name: Vec<String>,
        /// Positions (rad or m).
        pub position: Vec<f64>,
        /// Velocities (rad/s or m/s), may be empty.
        pub velocity: Vec<f64>,
        /// Efforts (N m or N), may be empty.
        pub effort: Vec<f64>,
    }
    ros_message!(
        JointState,
        "sensor_msgs",
        "JointState",
        include_str!("../defs/sensor_msgs/JointState.msg"),
        [std_msgs::Header, builtin_interfaces::Time]
    );
}

/// `geometry_msgs`.
pub mod geometry_msgs {
    use super::*;
    use crate::std_msgs::Header;
    use serde::{Deserialize, Serialize};

    /// `geometry_msgs/msg/Point`.
    #[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
    pub struct Point {
        /// x (m).
        pub x: f64,
        /// y (m).
        pub y: f64,
        /// z (m).
        pub z: f64,
    }
    ros_message!(
        Point,
        "geometry_msgs",
        "Point",
        include_str!("../defs/geometry_msgs/Point.msg"),
        []
    );

    /// `geometry_msgs/msg/Quaternion` (x, y, z, w; identity by default).
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    pub struct Quaternion {
        /// x.
        pub x: f64,
        /// y.
        pub y: f64,
        /// z.
        pub z: f64,
        /// w.
        pub w: f64,
    }
    impl Default for Quaternion {
        fn default() -> Self {
            Self {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            }
        }
    }
    ros_message!(
        Quaternion,
        "geometry_msgs",
        "Quaternion",
        include_str!("../defs/geometry_msgs/Quaternion.msg"),
        []
    );

    /// `geometry_msgs/msg/Pose`.
    #[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
    pub struct Pose {
        /// Position.
        pub position: Point,
        /// Orientation.
        pub orientation: Quaternion,
    }
    ros_message!(
        Pose,
        "geometry_msgs",
        "Pose",
        include_str!("../defs/geometry_msgs/Pose.msg"),
        [geometry_msgs::Point, geometry_msgs::Quaternion]
    );

    /// `geometry_msgs/msg/PoseStamped`.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct PoseStamped {
        /// Stamp and the frame the pose is expressed in.
        pub header: Header,
        /// The pose.
        pub pose: Pose,
    }
    ros_message!(
        PoseStamped,
        "geometry_msgs",
        "PoseStamped",
        include_str!("../defs/geometry_msgs/PoseStamped.msg"),
        [
            std_msgs::Header,
            builtin_interfaces::Time,
            geometry_msgs::Pose,
            geometry_msgs::Point,
            geometry_msgs::Quaternion
        ]
    );
}

/// `motion2vec_msgs` (defined in `msgs/msg/*.msg`).
pub mod motion2vec {
    use super::*;
    use crate::std_msgs::Header;
    use serde::{Deserialize, Serialize};

    /// `motion2vec_msgs/msg/Embedding`: see `msgs/msg/Embedding.msg`.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct Embedding {
        /// Stamp of the source frame.
        pub header: Header,
        /// Index of the source frame in the stream.
        pub frame_index: u64,
        /// Checkpoint id.
        pub model_id: String,
        /// Unit-norm embedding.
        pub vector: Vec<f32>,
    }
    ros_message!(
        Embedding,
        "motion2vec_msgs",
        "Embedding",
        include_str!("../msg/Embedding.msg"),
        [std_msgs::Header, builtin_interfaces::Time]
    );

    /// `motion2vec_msgs/msg/Segment`: see `msgs/msg/Segment.msg`.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct Segment {
        /// Stamp of the labelled frame.
        pub header: Header,
        /// Index of the labelled frame.
        pub frame_index: u64,
        /// Class index in the model's class list.
        pub label_index: i32,
        /// Surgeme name, e.g. `PUSH-N-T`.
        pub surgeme: String,
        /// JIGSAWS gesture code, e.g. `G3`.
        pub gesture: String,
        /// Probability of the label.
        pub confidence: f32,
        /// Per-class probabilities.
        pub probabilities: Vec<f32>,
        /// Future frames of context the label used.
        pub future_frames: u32,
    }
    ros_message!(
        Segment,
        "motion2vec_msgs",
        "Segment",
        include_str!("../msg/Segment.msg"),
        [std_msgs::Header, builtin_interfaces::Time]
    );
}
