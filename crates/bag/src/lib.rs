//! MCAP bags in the rosbag2 layout that real ROS 2 tools read.
//!
//! Writing follows rosbag2's conventions exactly (see `../shared/DESIGN.md`,
//! "Bags"): profile `ros2`; one schema per type named `pkg/msg/Type` with
//! encoding `ros2msg` and the full definition text; message encoding `cdr`;
//! channel metadata `offered_qos_profiles` (the version-9 YAML, string enums); a
//! `rosbag2` metadata record whose `serialized_metadata` is the metadata.yaml
//! body with `version: 9`; chunked output with chunk and message indexes and the
//! summary. A bag is a bare `.mcap` file or a rosbag2 directory
//! (`dir/metadata.yaml` + `dir/dir.mcap`).
//!
//! Reading is sans-io over a byte slice ([`Bag::parse`]): the file's records are
//! walked once (chunks are not decompressed until their messages are needed),
//! every error names the file and the byte offset, and messages come out in
//! log-time order across channels.
//!
//! ```
//! use m2v_bag::{Bag, BagWriter, Qos, WriteConfig};
//! use motion2vec_msgs::std_msgs;
//!
//! let mut out = std::io::Cursor::new(Vec::new());
//! let mut w = BagWriter::new(&mut out, "mem.mcap", WriteConfig::default())?;
//! let ch = w.add_topic::<std_msgs::String>("/motion2vec/segment_name", &Qos::default())?;
//! w.write(ch, 1_000, &std_msgs::String { data: "PUSH-N-T".into() })?;
//! w.finish()?;
//! let bytes = out.into_inner();
//!
//! let bag = Bag::parse(&bytes, "mem.mcap")?;
//! let msgs: Vec<_> = bag.messages().collect::<Result<_, _>>()?;
//! assert_eq!(msgs[0].decode::<std_msgs::String>()?.data, "PUSH-N-T");
//! assert_eq!(bag.topics()[0].type_name, "std_msgs/msg/String");
//! # Ok::<(), m2v_bag::BagError>(())
//! ```

pub mod bench;
mod error;
mod file;
mod heap;
mod metadata;
mod qos;
mod read;
mod recover;
mod set;
mod write;

pub use error::BagError;
pub use file::BagFile;
pub use metadata::{BagMetadata, TopicMetadata};
pub use qos::{Durability, History, Qos, QosDuration, Reliability};
pub use read::{Bag, ChannelInfo, Messages, RawMessage, TopicInfo};
pub use recover::{RecoverReport, recover, recover_into, storage_files};
pub use set::{BagSet, SetMessages, storage_files_in};
pub use write::{
    BagSummary, BagWriter, ChannelId, Compression, FileOut, SplitLimits, WriteConfig, is_mcap_path,
};
