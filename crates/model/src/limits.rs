//! The bounds every model file and parameter is checked against, in one place (no
//! imports: the loaders, the configuration, the policies and the errors all read them).

/// The largest look-ahead: one window minus the frame itself.
pub const MAX_LOOK_AHEAD: usize = 63;

/// The smallest input side a model may declare (pixels).
pub const MIN_INPUT_SIDE: u32 = 16;
/// The largest input side a model may declare (pixels): beyond, one frame's tensors
/// alone outgrow the memory of the machines this runs on.
pub const MAX_INPUT_SIDE: u32 = 4096;
/// The largest width (channels, units, embedding dimensions) of any layer.
pub const MAX_WIDTH: i64 = 65_536;
