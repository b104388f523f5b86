//! Writing bags: [`BagWriter`] over any `Write + Seek`, bare files and rosbag2 directories.

use crate::Qos;
use crate::error::BagError;
use crate::metadata::BagMetadata;
use motion2vec_msgs::RosMessage;
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// Chunk compression.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Compression {
    /// zstd, single-threaded (faster than multi-threaded on 2 cores).
    #[default]
    Zstd,
    /// lz4 frames.
    Lz4,
    /// Uncompressed chunks.
    None,
}

impl std::str::FromStr for Compression {
    type Err = BagError;
    fn from_str(s: &str) -> Result<Self, BagError> {
        match s {
            "zstd" => Ok(Self::Zstd),
            "lz4" => Ok(Self::Lz4),
            "none" => Ok(Self::None),
            _ => Err(BagError::Usage {
                detail: format!("unknown compression {s:?} (expected zstd, lz4 or none)"),
            }),
        }
    }
}

/// How a bag is written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WriteConfig {
    /// Chunk compression.
    pub compression: Compression,
    /// Target uncompressed chunk size in bytes.
    pub chunk_size_bytes: u64,
    /// Close the open chunk at least this often, so a crash loses at most this much.
    pub flush_interval: Option<Duration>,
    /// When a directory bag starts its next storage file (none: one file).
    pub split: SplitLimits,
}

/// When a directory bag starts a new storage file, as rosbag2's `--max-bag-size` and
/// `--max-bag-duration` do: before a message is written, if the current file already
/// holds `max_bytes` (the bytes written to it so far: the open chunk is counted when
/// it is closed, so a file can pass the limit by up to one chunk), or if the message
/// is `max_duration_ns` or more after the file's first message. A split bag's files
/// are `NAME_0.mcap`, `NAME_1.mcap`, ..., each a complete MCAP with every channel, and
/// `metadata.yaml` lists them all.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SplitLimits {
    /// Start a new file once the current one holds this many bytes.
    pub max_bytes: Option<u64>,
    /// Start a new file for a message this long after the current file's first one.
    pub max_duration_ns: Option<u64>,
}

impl SplitLimits {
    /// Whether any limit is set.
    pub fn any(&self) -> bool {
        self.max_bytes.is_some() || self.max_duration_ns.is_some()
    }
}

/// A storage file as the writer sees it: buffered, and counting its size.
#[derive(Debug)]
pub struct FileOut {
    file: BufWriter<File>,
    pos: u64,
    size: Arc<AtomicU64>,
}

impl FileOut {
    fn create(path: &Path) -> Result<(Self, Arc<AtomicU64>), BagError> {
        let size = Arc::new(AtomicU64::new(0));
        let out = Self {
            file: BufWriter::with_capacity(1 << 20, create_new(path)?),
            pos: 0,
            size: size.clone(),
        };
        Ok((out, size))
    }
}

impl Write for FileOut {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.file.write(buf)?;
        self.pos += n as u64;
        self.size.fetch_max(self.pos, Ordering::Relaxed);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}

impl Seek for FileOut {
    fn seek(&mut self, to: std::io::SeekFrom) -> std::io::Result<u64> {
        self.pos = self.file.seek(to)?;
        Ok(self.pos)
    }
}

/// Opens storage file number `i` of a split bag: the writer, its path, its size counter.
type OpenNext<W> = Box<dyn FnMut(usize) -> Result<(W, PathBuf, Arc<AtomicU64>), BagError> + Send>;

/// The split state of a directory bag.
struct Splitter<W> {
    limits: SplitLimits,
    open: OpenNext<W>,
    /// Finished files: relative path and that file's own metadata.
    done: Vec<(String, BagMetadata)>,
}

impl Default for WriteConfig {
    fn default() -> Self {
        Self {
            compression: Compression::Zstd,
            chunk_size_bytes: 4 * 1024 * 1024,
            flush_interval: None,
            split: SplitLimits::default(),
        }
    }
}

/// A channel handle returned by [`BagWriter::add_topic`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ChannelId(pub u16);

#[derive(Debug)]
struct Topic {
    name: String,
    type_name: String,
    qos: Vec<Qos>,
    schema_id: u16,
    metadata: BTreeMap<String, String>,
    count: u64,
    /// Messages in the current storage file.
    file_count: u64,
    sequence: u32,
}

/// What a finished bag holds.
#[derive(Debug, Clone, PartialEq)]
pub struct BagSummary {
    /// The (last) MCAP file written.
    pub mcap_path: Option<PathBuf>,
    /// Every MCAP file written, in order (several for a split bag).
    pub mcap_paths: Vec<PathBuf>,
    /// The rosbag2 metadata (also written as metadata.yaml for directory bags).
    pub metadata: BagMetadata,
}

/// Writes a rosbag2-compatible MCAP.
pub struct BagWriter<W: Write + Seek> {
    inner: Option<mcap::Writer<W>>,
    name: String,
    topics: BTreeMap<u16, Topic>,
    by_name: HashMap<String, u16>,
    schemas: HashMap<String, u16>,
    /// Schema id -> (type name, text), to declare them again in the next file.
    schema_texts: BTreeMap<u16, (String, String)>,
    config: WriteConfig,
    last_flush: Instant,
    /// First and last log time in the current storage file.
    file_start_ns: Option<u64>,
    file_end_ns: u64,
    dir: Option<PathBuf>,
    mcap_path: Option<PathBuf>,
    mcap_paths: Vec<PathBuf>,
    /// Bytes written to the current storage file (files only).
    size: Option<Arc<AtomicU64>>,
    split: Option<Splitter<W>>,
    scratch: Vec<u8>,
}

impl<W: Write + Seek> std::fmt::Debug for BagWriter<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BagWriter")
            .field("name", &self.name)
            .field("topics", &self.topics)
            .finish_non_exhaustive()
    }
}

fn create_new(path: &Path) -> Result<File, BagError> {
    File::options()
        .write(true)
        .create_new(true)
        .open(path)
        .map_err(|e| {
            if e.kind() == std::io::ErrorKind::AlreadyExists {
                BagError::Exists {
                    path: path.display().to_string(),
                }
            } else {
                BagError::Io {
                    path: path.display().to_string(),
                    source: e,
                }
            }
        })
}

/// Whether `path` names a bare bag file (`*.mcap`) rather than a rosbag2 directory.
pub fn is_mcap_path(path: &Path) -> bool {
    path.extension().and_then(|e| e.to_str()) == Some("mcap")
}

impl BagWriter<FileOut> {
    /// Creates a bag at `path`, the one place that decides its form: a path ending in
    /// `.mcap` is a bare file ([`create_file`](Self::create_file)), anything else a rosbag2
    /// directory ([`create_dir`](Self::create_dir)). Never overwrites.
    pub fn create(path: &Path, config: WriteConfig) -> Result<Self, BagError> {
        if is_mcap_path(path) {
            Self::create_file(path, config)
        } else {
            Self::create_dir(path, config)
        }
    }

    /// Creates a bare `.mcap` file; never overwrites an existing one.
    pub fn create_file(path: &Path, config: WriteConfig) -> Result<Self, BagError> {
        if !is_mcap_path(path) {
            return Err(BagError::Usage {
                detail: format!("{}: a bare bag file must end in .mcap", path.display()),
            });
        }
        if config.split.any() {
            return Err(BagError::Usage {
                detail: format!(
                    "{}: only a directory bag can be split into several files (give a directory, not *.mcap)",
                    path.display()
                ),
            });
        }
        let (out, size) = FileOut::create(path)?;
        let mut w = Self::new(out, &path.display().to_string(), config)?;
        w.mcap_path = Some(path.to_owned());
        w.mcap_paths = vec![path.to_owned()];
        w.size = Some(size);
        Ok(w)
    }

    /// Creates a rosbag2 directory bag `dir/` with `dir/<dir name>.mcap`; `metadata.yaml`
    /// is written by [`finish`](Self::finish). The directory must not exist (or be empty).
    /// With [`WriteConfig::split`] limits, the files are `dir/<dir name>_0.mcap`,
    /// `_1.mcap`, ... as rosbag2 names them.
    pub fn create_dir(dir: &Path, config: WriteConfig) -> Result<Self, BagError> {
        let pstr = dir.display().to_string();
        if dir.exists() {
            let empty = std::fs::read_dir(dir)
                .map_err(|e| BagError::Io {
                    path: pstr.clone(),
                    source: e,
                })?
                .next()
                .is_none();
            if !empty {
                return Err(BagError::Exists { path: pstr });
            }
        } else {
            std::fs::create_dir_all(dir).map_err(|e| BagError::Io {
                path: pstr.clone(),
                source: e,
            })?;
        }
        let stem = dir
            .file_name()
            .and_then(|n| n.to_str())
            .ok_or_else(|| BagError::Usage {
                detail: format!("{pstr}: not a usable directory name"),
            })?;
        if !config.split.any() {
            let file = dir.join(format!("{stem}.mcap"));
            let mut w = Self::create_file(&file, config)?;
            w.dir = Some(dir.to_owned());
            return Ok(w);
        }
        let (dir_owned, stem) = (dir.to_owned(), stem.to_owned());
        let mut open: OpenNext<FileOut> = Box::new(move |i| {
            let path = dir_owned.join(format!("{stem}_{i}.mcap"));
            let (out, size) = FileOut::create(&path)?;
            Ok((out, path, size))
        });
        let (out, path, size) = open(0)?;
        let mut w = Self::new(out, &path.display().to_string(), config)?;
        w.mcap_path = Some(path.clone());
        w.mcap_paths = vec![path];
        w.size = Some(size);
        w.dir = Some(dir.to_owned());
        w.split = Some(Splitter {
            limits: config.split,
            open,
            done: Vec::new(),
        });
        Ok(w)
    }
}

impl<W: Write + Seek> BagWriter<W> {
    /// A bag over any seekable writer; `name` is used in errors.
    pub fn new(out: W, name: &str, config: WriteConfig) -> Result<Self, BagError> {
        let inner = Self::mcap_writer(out, name, &config)?;
        Ok(Self {
            inner: Some(inner),
            name: name.to_owned(),
            topics: BTreeMap::new(),
            by_name: HashMap::new(),
            schemas: HashMap::new(),
            schema_texts: BTreeMap::new(),
            config,
            last_flush: Instant::now(),
            file_start_ns: None,
            file_end_ns: 0,
            dir: None,
            mcap_path: None,
            mcap_paths: Vec::new(),
            size: None,
            split: None,
            scratch: Vec::with_capacity(1024),
        })
    }

    fn mcap_writer(out: W, name: &str, config: &WriteConfig) -> Result<mcap::Writer<W>, BagError> {
        let compression = match config.compression {
            Compression::Zstd => Some(mcap::Compression::Zstd),
            Compression::Lz4 => Some(mcap::Compression::Lz4),
            Compression::None => None,
        };
        mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!(
                "motion2vec-ros2 m2v-bag ",
                env!("CARGO_PKG_VERSION")
            ))
            .compression(compression)
            .compression_threads(0)
            .chunk_size(Some(config.chunk_size_bytes))
            .create(out)
            .map_err(|e| BagError::Mcap {
                path: name.to_owned(),
                offset: 0,
                source: e,
            })
    }

    fn mcap_err(&self, e: mcap::McapError) -> BagError {
        BagError::Mcap {
            path: self.name.clone(),
            offset: 0,
            source: e,
        }
    }

    fn writer(&mut self) -> Result<&mut mcap::Writer<W>, BagError> {
        self.inner.as_mut().ok_or_else(|| BagError::Usage {
            detail: "the bag is already finished".into(),
        })
    }

    /// Adds a topic of a known message type.
    pub fn add_topic<M: RosMessage>(
        &mut self,
        topic: &str,
        qos: &Qos,
    ) -> Result<ChannelId, BagError> {
        self.add_topic_raw(
            topic,
            M::TYPE_NAME,
            &M::schema_text(),
            std::slice::from_ref(qos),
        )
    }

    /// Adds a topic given its type name and full ros2msg schema text. Adding the
    /// same topic again with the same type returns the existing channel.
    pub fn add_topic_raw(
        &mut self,
        topic: &str,
        type_name: &str,
        schema_text: &str,
        qos: &[Qos],
    ) -> Result<ChannelId, BagError> {
        if let Some(&id) = self.by_name.get(topic) {
            let t = &self.topics[&id];
            if t.type_name != type_name {
                return Err(BagError::Usage {
                    detail: format!(
                        "topic {topic} already carries {}, not {type_name}",
                        t.type_name
                    ),
                });
            }
            return Ok(ChannelId(id));
        }
        let schema_id = match self.schemas.get(type_name) {
            Some(&id) => id,
            None => {
                let id = self
                    .writer()?
                    .add_schema(type_name, "ros2msg", schema_text.as_bytes())
                    .map_err(|e| self.mcap_err(e))?;
                self.schemas.insert(type_name.to_owned(), id);
                self.schema_texts
                    .insert(id, (type_name.to_owned(), schema_text.to_owned()));
                id
            }
        };
        let mut meta = BTreeMap::new();
        meta.insert("offered_qos_profiles".to_owned(), Qos::to_yaml(qos));
        let id = self
            .writer()?
            .add_channel(schema_id, topic, "cdr", &meta)
            .map_err(|e| self.mcap_err(e))?;
        self.topics.insert(
            id,
            Topic {
                name: topic.to_owned(),
                type_name: type_name.to_owned(),
                qos: qos.to_vec(),
                schema_id,
                metadata: meta,
                count: 0,
                file_count: 0,
                sequence: 0,
            },
        );
        self.by_name.insert(topic.to_owned(), id);
        Ok(ChannelId(id))
    }

    /// Writes a typed message with `publish_time = log_time`.
    pub fn write<M: RosMessage>(
        &mut self,
        channel: ChannelId,
        log_time_ns: u64,
        msg: &M,
    ) -> Result<(), BagError> {
        let mut buf = std::mem::take(&mut self.scratch);
        let r = msg
            .encode_cdr_into(&mut buf)
            .map_err(|e| BagError::Usage {
                detail: format!("{}: {e}", self.name),
            })
            .and_then(|()| self.write_raw(channel, log_time_ns, log_time_ns, &buf));
        self.scratch = buf;
        r
    }

    /// Writes a CDR payload as it is.
    pub fn write_raw(
        &mut self,
        channel: ChannelId,
        log_time_ns: u64,
        publish_time_ns: u64,
        cdr: &[u8],
    ) -> Result<(), BagError> {
        if !self.topics.contains_key(&channel.0) {
            return Err(BagError::Usage {
                detail: format!("channel {} was not added", channel.0),
            });
        }
        if self.split_due(log_time_ns) {
            self.next_file()?;
        }
        let Some(topic) = self.topics.get_mut(&channel.0) else {
            unreachable!("checked above");
        };
        topic.count += 1;
        topic.file_count += 1;
        topic.sequence = topic.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: channel.0,
            sequence: topic.sequence,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        self.file_start_ns = Some(
            self.file_start_ns
                .map_or(log_time_ns, |s| s.min(log_time_ns)),
        );
        self.file_end_ns = self.file_end_ns.max(log_time_ns);
        let flush_due = self
            .config
            .flush_interval
            .is_some_and(|i| self.last_flush.elapsed() >= i);
        let name = self.name.clone();
        let w = self.writer()?;
        w.write_to_known_channel(&header, cdr)
            .map_err(|e| BagError::Mcap {
                path: name.clone(),
                offset: 0,
                source: e,
            })?;
        if flush_due {
            self.flush()?;
        }
        Ok(())
    }

    /// Closes the open chunk and flushes it to the writer, so that a crash from
    /// now on loses nothing written so far.
    pub fn flush(&mut self) -> Result<(), BagError> {
        let name = self.name.clone();
        self.writer()?.flush().map_err(|e| BagError::Mcap {
            path: name,
            offset: 0,
            source: e,
        })?;
        self.last_flush = Instant::now();
        Ok(())
    }

    /// Messages written so far per topic.
    pub fn counts(&self) -> Vec<(String, u64)> {
        self.topics
            .values()
            .map(|t| (t.name.clone(), t.count))
            .collect()
    }

    /// Whether the message about to be written at `log_time_ns` starts the next file.
    fn split_due(&self, log_time_ns: u64) -> bool {
        let Some(sp) = &self.split else {
            return false;
        };
        let Some(file_start) = self.file_start_ns else {
            return false; // every file gets at least one message
        };
        let by_time = sp
            .limits
            .max_duration_ns
            .is_some_and(|d| log_time_ns.saturating_sub(file_start) >= d);
        let by_size = sp.limits.max_bytes.is_some_and(|b| {
            self.size
                .as_ref()
                .is_some_and(|s| s.load(Ordering::Relaxed) >= b)
        });
        by_time || by_size
    }

    /// Finishes the current storage file and opens the next, declaring every schema and
    /// channel again under the same ids.
    fn next_file(&mut self) -> Result<(), BagError> {
        let index = self.mcap_paths.len();
        let Some(sp) = self.split.as_mut() else {
            return Ok(());
        };
        let (out, path, size) = (sp.open)(index)?;
        let md = self.file_metadata();
        let old = self.inner.take().ok_or_else(|| BagError::Usage {
            detail: "the bag is already finished".into(),
        })?;
        finish_mcap(old, &md, &self.name)?;
        let rel = self.file_name();
        if let Some(sp) = self.split.as_mut() {
            sp.done.push((rel, md));
        }
        self.name = path.display().to_string();
        let mut inner = Self::mcap_writer(out, &self.name, &self.config)?;
        for (id, (type_name, text)) in &self.schema_texts {
            inner
                .add_schema_with_id(*id, type_name, "ros2msg", text.as_bytes())
                .map_err(|e| self.mcap_err(e))?;
        }
        for (id, t) in &mut self.topics {
            inner
                .add_channel_with_id(*id, t.schema_id, &t.name, "cdr", &t.metadata)
                .map_err(|e| BagError::Mcap {
                    path: self.name.clone(),
                    offset: 0,
                    source: e,
                })?;
            t.file_count = 0;
        }
        self.inner = Some(inner);
        self.mcap_path = Some(path.clone());
        self.mcap_paths.push(path);
        self.size = Some(size);
        self.file_start_ns = None;
        self.file_end_ns = 0;
        self.last_flush = Instant::now();
        Ok(())
    }

    /// The current storage file's name, relative to the bag directory.
    fn file_name(&self) -> String {
        self.mcap_path
            .as_ref()
            .and_then(|p| p.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| self.name.clone())
    }

    /// The rosbag2 metadata of the current storage file alone.
    fn file_metadata(&self) -> BagMetadata {
        let start = self.file_start_ns.unwrap_or(0);
        BagMetadata::single_file(
            &self.file_name(),
            start,
            self.file_end_ns.max(start),
            self.topics.values().map(|t| {
                (
                    t.name.clone(),
                    t.type_name.clone(),
                    "cdr".to_owned(),
                    t.qos.clone(),
                    t.file_count,
                )
            }),
            "motion2vec".into(),
        )
    }

    /// The rosbag2 metadata for what was written so far, over every storage file.
    pub fn metadata(&self) -> BagMetadata {
        let current = (self.file_name(), self.file_metadata());
        match &self.split {
            Some(sp) if !sp.done.is_empty() => {
                let mut parts = sp.done.clone();
                parts.push(current);
                BagMetadata::merge(&parts).unwrap_or_else(|| self.file_metadata())
            }
            _ => current.1,
        }
    }

    /// Writes the `rosbag2` metadata record, the summary and the footer; for a
    /// directory bag also `metadata.yaml`.
    pub fn finish(mut self) -> Result<BagSummary, BagError> {
        let metadata = self.metadata();
        let file_md = self.file_metadata();
        let inner = self.inner.take().ok_or_else(|| BagError::Usage {
            detail: "the bag is already finished".into(),
        })?;
        finish_mcap(inner, &file_md, &self.name)?;
        if let Some(dir) = &self.dir {
            let path = dir.join("metadata.yaml");
            let text = metadata.to_file_yaml().map_err(|e| BagError::Metadata {
                path: path.display().to_string(),
                detail: e.to_string(),
            })?;
            let mut f = create_new(&path)?;
            f.write_all(text.as_bytes()).map_err(|e| BagError::Io {
                path: path.display().to_string(),
                source: e,
            })?;
        }
        Ok(BagSummary {
            mcap_path: self.mcap_path.clone(),
            mcap_paths: self.mcap_paths.clone(),
            metadata,
        })
    }
}

/// Writes the `rosbag2` metadata record `md`, the summary and the footer of one file.
fn finish_mcap<W: Write + Seek>(
    mut inner: mcap::Writer<W>,
    md: &BagMetadata,
    name: &str,
) -> Result<(), BagError> {
    let record = md.to_record_yaml().map_err(|e| BagError::Metadata {
        path: name.to_owned(),
        detail: e.to_string(),
    })?;
    let mcap_err = |e| BagError::Mcap {
        path: name.to_owned(),
        offset: 0,
        source: e,
    };
    let mut kv = BTreeMap::new();
    kv.insert("serialized_metadata".to_owned(), record);
    inner
        .write_metadata(&mcap::records::Metadata {
            name: "rosbag2".into(),
            metadata: kv,
        })
        .map_err(mcap_err)?;
    inner.finish().map_err(mcap_err)?;
    let mut out = inner.into_inner();
    out.flush().map_err(|e| BagError::Io {
        path: name.to_owned(),
        source: e,
    })
}
