//! Split bags: a rosbag2 directory whose `metadata.yaml` lists several storage files
//! (`ros2 bag record --max-bag-size` / `--max-bag-duration`, `m2v bag record` with the
//! same flags) read as one bag. [`BagSet`] holds one parsed [`Bag`] per file and
//! merges their messages in log-time order (ties: file order, then order within
//! the file). Each file numbers its channels itself; the set gives every
//! `(topic, type, encoding)` one channel, so a topic has the same
//! [`ChannelInfo`] (and id) in every file.

use crate::Qos;
use crate::error::BagError;
use crate::heap::ByKey;
use crate::metadata::BagMetadata;
use crate::read::{Bag, ChannelInfo, Messages, RawMessage, TopicInfo};
use std::cell::RefCell;
use std::cmp::Reverse;
use std::collections::{BTreeMap, BinaryHeap};
use std::sync::Arc;

type ChannelKey = (String, String, String);

fn key(ch: &ChannelInfo) -> ChannelKey {
    (
        ch.topic.clone(),
        ch.type_name.clone(),
        ch.message_encoding.clone(),
    )
}

/// One or more MCAP files read as one bag, in log-time order across files.
#[derive(Debug)]
pub struct BagSet<'a> {
    parts: Vec<Bag<'a>>,
    /// The header's profile of the first file (`ros2` for rosbag2 bags).
    pub profile: String,
    /// The header's library string of the first file.
    pub library: String,
    /// The `rosbag2` metadata record of the first file that has one.
    pub rosbag2: Option<BagMetadata>,
    /// Whether every file ends with a footer and the closing magic.
    pub complete: bool,
    channels: RefCell<Channels>,
}

#[derive(Debug, Default)]
struct Channels {
    /// The set's channels by id.
    by_id: BTreeMap<u16, Arc<ChannelInfo>>,
    by_key: BTreeMap<ChannelKey, u16>,
    /// Per file: the file's channel id -> the set's channel.
    local: Vec<BTreeMap<u16, Arc<ChannelInfo>>>,
}

impl Channels {
    /// The set's channel for `ch` of file `part`, adding it if new: it keeps its own id
    /// when that id is free, and takes the smallest free one otherwise.
    fn global(&mut self, part: usize, ch: &Arc<ChannelInfo>) -> Arc<ChannelInfo> {
        if let Some(g) = self.local[part].get(&ch.id) {
            return g.clone();
        }
        let g = match self.by_key.get(&key(ch)) {
            Some(id) => self.by_id[id].clone(),
            None => {
                let id = if self.by_id.contains_key(&ch.id) {
                    (0..=u16::MAX)
                        .find(|i| !self.by_id.contains_key(i))
                        .unwrap_or(ch.id)
                } else {
                    ch.id
                };
                let g = Arc::new(ChannelInfo {
                    id,
                    ..(**ch).clone()
                });
                self.by_id.insert(id, g.clone());
                self.by_key.insert(key(ch), id);
                g
            }
        };
        self.local[part].insert(ch.id, g.clone());
        g
    }
}

impl<'a> BagSet<'a> {
    /// The set of `parts`, in the order of the storage files (at least one).
    pub fn new(parts: Vec<Bag<'a>>) -> Result<Self, BagError> {
        let first = parts.first().ok_or_else(|| BagError::Usage {
            detail: "a bag needs at least one storage file".into(),
        })?;
        let mut set = Self {
            profile: first.profile.clone(),
            library: first.library.clone(),
            rosbag2: parts.iter().find_map(|p| p.rosbag2.clone()),
            complete: parts.iter().all(|p| p.complete),
            channels: RefCell::new(Channels {
                local: vec![BTreeMap::new(); parts.len()],
                ..Default::default()
            }),
            parts,
        };
        set.sync_channels();
        // a topic must keep its type across files
        let ch = set.channels.get_mut();
        let mut by_topic: BTreeMap<&str, &ChannelInfo> = BTreeMap::new();
        for c in ch.by_id.values() {
            if let Some(prev) = by_topic.insert(&c.topic, c)
                && prev.type_name != c.type_name
            {
                return Err(BagError::Format {
                    path: set.parts[0].name().to_owned(),
                    offset: 0,
                    detail: format!(
                        "topic {} carries {} in one storage file and {} in another",
                        c.topic, prev.type_name, c.type_name
                    ),
                });
            }
        }
        Ok(set)
    }

    fn sync_channels(&self) {
        let mut ch = self.channels.borrow_mut();
        for (i, p) in self.parts.iter().enumerate() {
            for c in p.channels() {
                ch.global(i, &c);
            }
        }
    }

    /// The storage files, in order.
    pub fn parts(&self) -> &[Bag<'a>] {
        &self.parts
    }

    /// The first file's name, used in errors.
    pub fn name(&self) -> &str {
        self.parts[0].name()
    }

    /// Channels known so far, one per topic and type over all files.
    pub fn channels(&self) -> Vec<Arc<ChannelInfo>> {
        self.sync_channels();
        self.channels.borrow().by_id.values().cloned().collect()
    }

    /// Chunk compression formats and how many chunks use each, over all files.
    pub fn compression(&self) -> BTreeMap<String, u64> {
        let mut out = BTreeMap::new();
        for p in &self.parts {
            for (c, n) in p.compression() {
                *out.entry(c.clone()).or_default() += n;
            }
        }
        out
    }

    /// Number of chunks over all files.
    pub fn chunk_count(&self) -> usize {
        self.parts.iter().map(Bag::chunk_count).sum()
    }

    /// First and last log time over all files (ns), if any messages.
    pub fn time_range_ns(&self) -> Option<(u64, u64)> {
        let ranges: Vec<(u64, u64)> = self.parts.iter().filter_map(Bag::time_range_ns).collect();
        let start = ranges.iter().map(|r| r.0).min()?;
        let end = ranges.iter().map(|r| r.1).max()?;
        Some((start, end))
    }

    /// Topics with their types and message counts summed over the files.
    pub fn topics(&self) -> Vec<TopicInfo> {
        let mut out: BTreeMap<u16, TopicInfo> = BTreeMap::new();
        for (i, p) in self.parts.iter().enumerate() {
            let local = p.topics();
            let chans = p.channels();
            let mut ch = self.channels.borrow_mut();
            for t in local {
                let Some(c) = chans
                    .iter()
                    .find(|c| c.topic == t.topic && c.type_name == t.type_name)
                else {
                    continue;
                };
                let g = ch.global(i, c);
                out.entry(g.id)
                    .and_modify(|e| e.count += t.count)
                    .or_insert(t);
            }
        }
        out.into_values().collect()
    }

    /// Offered QoS of a topic, from the first file that declares it.
    pub fn qos(&self, topic: &str) -> Option<Vec<Qos>> {
        self.channels()
            .into_iter()
            .find(|c| c.topic == topic)
            .map(|c| c.qos.clone())
    }

    /// Every message of every file, in log-time order (ties in file order).
    pub fn messages(&self) -> SetMessages<'_, 'a> {
        SetMessages {
            set: self,
            iters: self.parts.iter().map(Bag::messages).collect(),
            heap: BinaryHeap::new(),
            primed: false,
            failed: false,
            error: None,
        }
    }
}

/// The next message of one file in the k-way merge, keyed by (log time, file index).
type Head<'a> = Reverse<ByKey<(u64, usize), RawMessage<'a>>>;

/// The messages of a [`BagSet`]: a k-way merge of the files' [`Messages`], each
/// message carrying the set's channel.
pub struct SetMessages<'b, 'a> {
    set: &'b BagSet<'a>,
    iters: Vec<Messages<'b, 'a>>,
    heap: BinaryHeap<Head<'a>>,
    primed: bool,
    failed: bool,
    error: Option<BagError>,
}

impl std::fmt::Debug for SetMessages<'_, '_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SetMessages")
            .field("files", &self.iters.len())
            .field("pending", &self.heap.len())
            .finish()
    }
}

impl<'a> SetMessages<'_, 'a> {
    /// Pulls the next message of file `i` into the heap.
    fn pull(&mut self, i: usize) -> Result<(), BagError> {
        if let Some(m) = self.iters[i].next() {
            let mut m = m?;
            m.channel = self.set.channels.borrow_mut().global(i, &m.channel);
            self.heap.push(Reverse(ByKey((m.log_time_ns, i), m)));
        }
        Ok(())
    }
}

impl<'a> Iterator for SetMessages<'_, 'a> {
    type Item = Result<RawMessage<'a>, BagError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.failed {
            return None;
        }
        if !self.primed {
            self.primed = true;
            for i in 0..self.iters.len() {
                if let Err(e) = self.pull(i) {
                    self.failed = true;
                    return Some(Err(e));
                }
            }
        }
        let Some(Reverse(ByKey((_, i), m))) = self.heap.pop() else {
            self.failed = true;
            return self.error.take().map(Err);
        };
        if self.error.is_none()
            && let Err(e) = self.pull(i)
        {
            // this message is good; the error comes next, and ends the walk
            self.error = Some(e);
            self.heap.clear();
        }
        Some(Ok(m))
    }
}

/// The `.mcap` storage files in `dir`, in split order: `NAME_2.mcap` before
/// `NAME_10.mcap` (by the number after the last `_`, then by name). For a directory
/// that lost its metadata.yaml.
pub fn storage_files_in(dir: &std::path::Path) -> Result<Vec<std::path::PathBuf>, BagError> {
    let io = |e| BagError::Io {
        path: dir.display().to_string(),
        source: e,
    };
    let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(dir)
        .map_err(io)?
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.is_file() && p.extension().is_some_and(|e| e == "mcap"))
        .collect();
    let order = |p: &std::path::PathBuf| {
        let stem = p
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        match stem.rsplit_once('_') {
            Some((base, n)) if n.parse::<u64>().is_ok() => {
                (base.to_owned(), n.parse::<u64>().unwrap_or(0), stem)
            }
            _ => (stem.clone(), 0, stem),
        }
    };
    files.sort_by_key(order);
    Ok(files)
}

#[cfg(test)]
mod tests {
    #[test]
    fn storage_files_sort_by_split_number() {
        let dir = std::env::temp_dir().join(format!("m2v-split-order-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for n in ["b_10.mcap", "b_2.mcap", "b_0.mcap", "notes.txt"] {
            std::fs::write(dir.join(n), b"").unwrap();
        }
        let names: Vec<String> = super::storage_files_in(&dir)
            .unwrap()
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["b_0.mcap", "b_2.mcap", "b_10.mcap"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
