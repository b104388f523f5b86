//! Bags on disk: [`BagFile`] maps a bare `.mcap` or a rosbag2 directory (every storage
//! file `metadata.yaml` lists) and parses it as one [`BagSet`].

use crate::error::BagError;
use crate::metadata::BagMetadata;
use crate::read::Bag;
use crate::set::BagSet;
use std::path::{Path, PathBuf};

/// A bag on disk: a bare `.mcap` or a rosbag2 directory (one storage file or several,
/// as `metadata.yaml` lists them), mapped into memory.
#[derive(Debug)]
pub struct BagFile {
    /// The (first) MCAP file.
    pub mcap_path: PathBuf,
    /// Every storage file, in the order metadata.yaml lists them (one for a bare file).
    pub mcap_paths: Vec<PathBuf>,
    /// The directory's metadata.yaml, for a directory bag.
    pub metadata_yaml: Option<BagMetadata>,
    maps: Vec<memmap2::Mmap>,
}

/// Maps a file read-only. Bags are mapped rather than read so that large bags
/// cost no copy; a file truncated by another process while mapped would fault,
/// which is why a bag being recorded should be read only after it is finished.
#[allow(unsafe_code)]
fn map(path: &Path) -> Result<memmap2::Mmap, BagError> {
    let f = std::fs::File::open(path).map_err(|e| BagError::Io {
        path: path.display().to_string(),
        source: e,
    })?;
    // SAFETY: the map is read-only and private to this process; see the comment above
    // for the one hazard (concurrent truncation), which readers of finished bags avoid.
    unsafe { memmap2::Mmap::map(&f) }.map_err(|e| BagError::Io {
        path: path.display().to_string(),
        source: e,
    })
}

impl BagFile {
    /// Opens `path`: a `.mcap` file, or a directory with `metadata.yaml`.
    pub fn open(path: &Path) -> Result<Self, BagError> {
        let io = |p: &Path, e| BagError::Io {
            path: p.display().to_string(),
            source: e,
        };
        if path.is_dir() {
            let meta_path = path.join("metadata.yaml");
            let text = std::fs::read_to_string(&meta_path).map_err(|e| {
                let has_mcap = std::fs::read_dir(path).is_ok_and(|d| {
                    d.filter_map(Result::ok)
                        .any(|f| f.path().extension().is_some_and(|x| x == "mcap"))
                });
                if e.kind() == std::io::ErrorKind::NotFound && has_mcap {
                    BagError::Metadata {
                        path: meta_path.display().to_string(),
                        detail: format!(
                            "missing, but the directory holds .mcap files (a recording killed before it finished?): `m2v bag reindex {}` rebuilds it",
                            path.display()
                        ),
                    }
                } else {
                    io(&meta_path, e)
                }
            })?;
            let md = BagMetadata::from_file_yaml(&text).map_err(|e| BagError::Metadata {
                path: meta_path.display().to_string(),
                detail: e.to_string(),
            })?;
            if md.storage_identifier != "mcap" {
                return Err(BagError::Metadata {
                    path: meta_path.display().to_string(),
                    detail: format!(
                        "storage_identifier is {:?}; only mcap bags are supported",
                        md.storage_identifier
                    ),
                });
            }
            if md.relative_file_paths.is_empty() {
                return Err(BagError::Metadata {
                    path: meta_path.display().to_string(),
                    detail: "relative_file_paths is empty".into(),
                });
            }
            let mut mcap_paths = Vec::new();
            let mut maps = Vec::new();
            for rel in &md.relative_file_paths {
                let p = path.join(rel);
                if !p.is_file() {
                    return Err(BagError::Metadata {
                        path: meta_path.display().to_string(),
                        detail: format!(
                            "relative_file_paths names {rel}, which is not a file in {}",
                            path.display()
                        ),
                    });
                }
                maps.push(map(&p)?);
                mcap_paths.push(p);
            }
            Ok(Self {
                mcap_path: mcap_paths[0].clone(),
                mcap_paths,
                metadata_yaml: Some(md),
                maps,
            })
        } else {
            let bytes = map(path)?;
            Ok(Self {
                mcap_path: path.to_owned(),
                mcap_paths: vec![path.to_owned()],
                metadata_yaml: None,
                maps: vec![bytes],
            })
        }
    }

    /// The raw bytes of the (first) MCAP file.
    pub fn bytes(&self) -> &[u8] {
        &self.maps[0]
    }

    /// The size of every storage file together (bytes).
    pub fn size_bytes(&self) -> u64 {
        self.maps.iter().map(|m| m.len() as u64).sum()
    }

    /// Parses the bag, every storage file of it; for a directory bag, checks that
    /// metadata.yaml's types and QoS equal the channels' (rosbags drops every message
    /// otherwise).
    pub fn bag(&self) -> Result<BagSet<'_>, BagError> {
        let parts = self
            .maps
            .iter()
            .zip(&self.mcap_paths)
            .map(|(m, p)| Bag::parse(m, &p.display().to_string()))
            .collect::<Result<Vec<_>, _>>()?;
        let bag = BagSet::new(parts)?;
        if let Some(md) = &self.metadata_yaml {
            for t in &md.topics_with_message_count {
                let tm = &t.topic_metadata;
                let Some(ch) = bag.channels().into_iter().find(|c| c.topic == tm.name) else {
                    return Err(BagError::Metadata {
                        path: "metadata.yaml".into(),
                        detail: format!("topic {} is not in {}", tm.name, self.mcap_path.display()),
                    });
                };
                let yaml_qos = tm.qos().map_err(|detail| BagError::Metadata {
                    path: "metadata.yaml".into(),
                    detail,
                })?;
                let same = yaml_qos.len() == ch.qos.len()
                    && yaml_qos.iter().zip(&ch.qos).all(|(a, b)| a.same_meaning(b));
                if !same {
                    log::warn!(
                        "metadata.yaml: topic {}: QoS differ from the MCAP channel's: {:?} against {:?}",
                        tm.name,
                        yaml_qos,
                        ch.qos
                    );
                }
                if tm.type_name != ch.type_name {
                    return Err(BagError::Metadata {
                        path: "metadata.yaml".into(),
                        detail: format!(
                            "topic {}: type {} but the MCAP says {}",
                            tm.name, tm.type_name, ch.type_name
                        ),
                    });
                }
            }
        }
        Ok(bag)
    }
}
