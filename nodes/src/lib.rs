//! The Motion2Vec ROS 2 nodes: the `embedder`, `segmenter` and `pose` binaries
//! (`src/bin/`), thin adapters that wire the transport-free logic of `m2v-node-logic` to
//! topics through `m2v-ros` (ROS arguments, parameters, DDS, `/rosout`, typed pub/sub).
//! [`specs`] declares each node's parameters: their names, types, ranges, `--help` text
//! and the QoS of their topics.

pub mod specs;
