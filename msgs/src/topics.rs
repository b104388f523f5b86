//! The topic contract of the suite (DESIGN.md's table): names and frame ids, in one place.

/// Left endoscope camera (capture1), sensor_msgs/Image.
pub const LEFT_IMAGE: &str = "/stereo/left/image_raw";
/// Right endoscope camera (capture2), sensor_msgs/Image.
pub const RIGHT_IMAGE: &str = "/stereo/right/image_raw";
/// image_transport's `compressed` topic of a raw image topic: `compressed(LEFT_IMAGE)`
/// is `/stereo/left/image_raw/compressed` (sensor_msgs/CompressedImage).
pub fn compressed(base: &str) -> String {
    format!("{}/compressed", base.trim_end_matches('/'))
}
/// The embedder's output, motion2vec_msgs/Embedding.
pub const EMBEDDING: &str = "/motion2vec/embedding";
/// The segmenter's output, motion2vec_msgs/Segment.
pub const SEGMENT: &str = "/motion2vec/segment";
/// The segment name, std_msgs/String (for users without motion2vec_msgs).
pub const SEGMENT_NAME: &str = "/motion2vec/segment_name";
/// Ground-truth gestures replayed from JIGSAWS, motion2vec_msgs/Segment.
pub const GESTURE: &str = "/jigsaws/gesture";
/// All joints of urdf/, sensor_msgs/JointState.
pub const JOINT_STATES: &str = "/joint_states";
/// Frame id of the left camera's images.
pub const LEFT_OPTICAL_FRAME: &str = "camera_left_optical";
/// Frame id of the right camera's images.
pub const RIGHT_OPTICAL_FRAME: &str = "camera_right_optical";
/// Frame of the arm poses (the endoscope tip).
pub const ECM_FRAME: &str = "ECM_tip";

/// A PSM's topic: `psm("PSM1", "servo_cp")` is `/PSM1/servo_cp`.
pub fn psm(arm: &str, leaf: &str) -> String {
    format!("/{arm}/{leaf}")
}
