//! `m2v bag recover`: copy every message of every intact chunk of a damaged
//! (truncated, or partly corrupt) MCAP into a new, valid bag.

use crate::error::BagError;
use crate::read::{Records, channel_info, check_magic, chunk_records, decompress_chunk};
use crate::{BagSummary, BagWriter, ChannelId, WriteConfig};
use mcap::records::{Record, op};
use std::collections::{BTreeMap, HashMap};
use std::io::{Seek, Write};
use std::path::{Path, PathBuf};

/// What recovery found and copied.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RecoverReport {
    /// Messages copied.
    pub messages: u64,
    /// Per topic: messages copied.
    pub per_topic: BTreeMap<String, u64>,
    /// Chunks whose messages were copied.
    pub chunks_ok: u64,
    /// Chunks skipped: (file offset, why).
    pub chunks_bad: Vec<(u64, String)>,
    /// Where the readable records end, when the file breaks off or turns to garbage.
    pub stopped_at: Option<(u64, String)>,
    /// Messages whose channel was never declared in the readable part.
    pub orphaned: u64,
}

/// Reads `data` (the damaged file's bytes, `name` for messages) as far as it is
/// readable and writes every message of every intact chunk to `out`.
/// `out` is not finished: the caller does that.
pub fn recover<W: Write + Seek>(
    data: &[u8],
    name: &str,
    out: &mut BagWriter<W>,
) -> Result<RecoverReport, BagError> {
    check_magic(data, name)?;
    let mut c = Copier {
        data,
        name,
        out,
        schemas: BTreeMap::new(),
        channels: HashMap::new(),
        report: RecoverReport::default(),
    };
    // 1. An intact summary (its CRC checked) declares every schema and channel: messages
    //    of intact chunks keep their channel even when it was declared in a damaged one.
    if let Some(declarations) = summary_declarations(data, name) {
        for rec in declarations {
            c.handle(rec)?;
        }
    }
    // 2. Walk the records; after a damaged one, resynchronise on the next intact chunk
    //    instead of stopping (a damaged length would otherwise hide the chunks after it).
    c.walk()?;
    c.report.per_topic = c.out.counts().into_iter().collect();
    Ok(c.report)
}

/// A schema record's name, encoding and text.
type Schema = (String, String, String);

/// The copy in progress: the declarations read so far and the output bag.
struct Copier<'a, W: Write + Seek> {
    data: &'a [u8],
    name: &'a str,
    out: &'a mut BagWriter<W>,
    schemas: BTreeMap<u16, Schema>,
    /// Input channel id -> output channel.
    channels: HashMap<u16, ChannelId>,
    report: RecoverReport,
}

/// What to do after a damaged record.
enum After {
    /// Go on at this offset (the next intact chunk).
    Resume(usize),
    /// Nothing intact follows.
    Stop,
}

impl<W: Write + Seek> Copier<'_, W> {
    /// Handles one schema / channel / message record (top level or inside a chunk).
    fn handle(&mut self, rec: Record<'_>) -> Result<(), BagError> {
        match rec {
            Record::Schema { header, data } => {
                let text = String::from_utf8_lossy(&data).into_owned();
                self.schemas
                    .insert(header.id, (header.name, header.encoding, text));
            }
            Record::Channel(ch) => {
                if self.channels.contains_key(&ch.id) {
                    // declared again (the summary repeats the data section's channels)
                    return Ok(());
                }
                let info = channel_info(&ch, &self.schemas, self.name);
                let id = self.out.add_topic_raw(
                    &info.topic,
                    &info.type_name,
                    &info.schema_text,
                    &info.qos,
                )?;
                self.channels.insert(ch.id, id);
            }
            Record::Message { header, data } => match self.channels.get(&header.channel_id) {
                Some(&id) => {
                    self.out
                        .write_raw(id, header.log_time, header.publish_time, &data)?;
                    self.report.messages += 1;
                }
                None => self.report.orphaned += 1,
            },
            _ => {}
        }
        Ok(())
    }

    /// A damaged record at `at` (`why`): resynchronises on the next intact chunk after
    /// the record before it (whose damaged length may be what sent the walk astray), or
    /// stops there.
    fn damaged(&mut self, at: u64, why: String, prev_start: usize) -> After {
        match resync(self.data, prev_start + 1, self.name) {
            Some(next) => {
                self.report
                    .chunks_bad
                    .push((at, format!("{why}; resynchronised at byte offset {next}")));
                After::Resume(next)
            }
            None => {
                self.report.stopped_at = Some((at, why));
                After::Stop
            }
        }
    }

    /// Walks the top-level records from the header to the footer (or as far as they
    /// are readable), copying what each intact chunk holds.
    fn walk(&mut self) -> Result<(), BagError> {
        let (data, name) = (self.data, self.name);
        let mut recs = Records { data, pos: 8 };
        // the start of the record before the current one
        let mut prev_start: usize;
        let mut this_start = 8usize;
        loop {
            prev_start = this_start;
            this_start = recs.pos;
            let r = match recs.next_record(name) {
                Ok(Some(r)) => r,
                Ok(None) => {
                    self.report.stopped_at =
                        Some((data.len() as u64, "the file ends without a footer".into()));
                    return Ok(());
                }
                Err(e) => match self.damaged(recs.pos as u64, e.to_string(), prev_start) {
                    After::Resume(next) => {
                        recs.pos = next;
                        continue;
                    }
                    After::Stop => return Ok(()),
                },
            };
            let garbage = match r.opcode {
                op::FOOTER => return Ok(()),
                op::SCHEMA | op::CHANNEL | op::MESSAGE => {
                    match mcap::parse_record(r.opcode, &data[r.body.clone()]) {
                        Ok(rec) => {
                            self.handle(rec)?;
                            None
                        }
                        Err(e) => Some(format!("garbage record: {e}")),
                    }
                }
                op::CHUNK => {
                    match chunk_at(data, name, r.offset as usize) {
                        Ok(list) => {
                            for rec in list {
                                self.handle(rec)?;
                            }
                            self.report.chunks_ok += 1;
                        }
                        Err(e) => {
                            self.report.chunks_bad.push((r.offset, e));
                            // its length may be what is damaged: look for the next chunk
                            recs.pos = resync(data, prev_start + 1, name).unwrap_or(data.len());
                        }
                    }
                    None
                }
                op::HEADER
                | op::MESSAGE_INDEX
                | op::CHUNK_INDEX
                | op::ATTACHMENT
                | op::ATTACHMENT_INDEX
                | op::STATISTICS
                | op::METADATA
                | op::METADATA_INDEX
                | op::SUMMARY_OFFSET
                | op::DATA_END => None,
                // opcodes 0x80.. are private records; anything else here is garbage
                other if other >= 0x80 => None,
                other => Some(format!("unknown record opcode 0x{other:02x}: garbage")),
            };
            if let Some(why) = garbage {
                match self.damaged(r.offset, why, prev_start) {
                    After::Resume(next) => recs.pos = next,
                    After::Stop => return Ok(()),
                }
            }
        }
    }
}

/// The records of the chunk at `offset` if it is intact (sizes, decompression, CRC).
fn chunk_at(data: &[u8], name: &str, offset: usize) -> Result<Vec<Record<'static>>, String> {
    let mut at = Records { data, pos: offset };
    let r = match at.next_record(name) {
        Ok(Some(r)) if r.opcode == op::CHUNK => r,
        Ok(_) => return Err("no chunk record here".into()),
        Err(e) => return Err(e.to_string()),
    };
    let Ok(Record::Chunk {
        header,
        data: cdata,
    }) = mcap::parse_record(r.opcode, &data[r.body])
    else {
        return Err("unreadable chunk header".into());
    };
    let buf = decompress_chunk(&header, &cdata)?;
    let recs = chunk_records(&buf)?;
    // the records borrow the decompressed buffer: own them
    Ok(recs.into_iter().map(Record::into_owned).collect())
}

/// The offset of the next intact chunk at or after `from`, if any.
fn resync(data: &[u8], from: usize, name: &str) -> Option<usize> {
    (from..data.len().saturating_sub(9))
        .filter(|&q| data[q] == op::CHUNK)
        .find(|&q| chunk_at(data, name, q).is_ok())
}

/// The schema and channel records of the summary section, when the footer, every
/// summary record and the summary CRC (when written) are intact.
fn summary_declarations(data: &[u8], name: &str) -> Option<Vec<Record<'static>>> {
    // footer: opcode 0x02, length 20, summary_start u64, summary_offset_start u64, crc u32
    const FOOTER_LEN: usize = 1 + 8 + 20;
    let n = data.len();
    if n < 8 + FOOTER_LEN + 8 || &data[n - 8..] != crate::read::MAGIC {
        return None;
    }
    let f = n - 8 - FOOTER_LEN;
    if data[f] != op::FOOTER {
        return None;
    }
    let Ok(Record::Footer(footer)) = mcap::parse_record(data[f], &data[f + 9..n - 8]) else {
        return None;
    };
    let start = usize::try_from(footer.summary_start).ok()?;
    if start == 0 || start >= f {
        return None;
    }
    // the CRC covers the summary section and the footer up to the CRC field
    if footer.summary_crc != 0 && crc32fast::hash(&data[start..n - 8 - 4]) != footer.summary_crc {
        return None;
    }
    let mut recs = Records {
        data: &data[..f],
        pos: start,
    };
    let mut out = Vec::new();
    while let Some(r) = recs.next_record(name).ok()? {
        if r.opcode == op::SCHEMA || r.opcode == op::CHANNEL {
            out.push(
                mcap::parse_record(r.opcode, &data[r.body.clone()])
                    .ok()?
                    .into_owned(),
            );
        }
    }
    Some(out)
}

/// The storage files of `input`: itself, or those of the directory.
pub fn storage_files(input: &Path) -> Result<Vec<PathBuf>, BagError> {
    if !input.is_dir() {
        return Ok(vec![input.to_owned()]);
    }
    let listed = std::fs::read_to_string(input.join("metadata.yaml"))
        .ok()
        .and_then(|t| crate::BagMetadata::from_file_yaml(&t).ok())
        .map(|md| {
            md.relative_file_paths
                .iter()
                .map(|r| input.join(r))
                .filter(|p| {
                    let there = p.is_file();
                    if !there {
                        log::warn!(
                            "{}: listed in metadata.yaml but missing: not recovered",
                            p.display()
                        );
                    }
                    there
                })
                .collect::<Vec<_>>()
        })
        .filter(|v| !v.is_empty());
    let files = match listed {
        Some(f) => f,
        None => crate::storage_files_in(input)?,
    };
    if files.is_empty() {
        return Err(BagError::Usage {
            detail: format!("{}: no .mcap file in the directory", input.display()),
        });
    }
    Ok(files)
}

/// Recovers each of `inputs` (the bytes of a file and its name), in order, into one new
/// bag at `output` (`*.mcap` for a bare file, otherwise a rosbag2 directory; an existing
/// one is refused). The output is ours until it holds something: a failed recovery, or
/// one that recovers no message, leaves nothing behind, so that a retry does not meet
/// "already exists".
pub fn recover_into(
    inputs: &[(Vec<u8>, String)],
    output: &Path,
) -> Result<(Vec<(String, RecoverReport)>, BagSummary), BagError> {
    if output.exists() {
        return Err(BagError::Usage {
            detail: format!(
                "{}: already exists (refusing to overwrite)",
                output.display()
            ),
        });
    }
    let remove_output = || {
        let _ = if output.is_dir() {
            std::fs::remove_dir_all(output)
        } else {
            std::fs::remove_file(output)
        };
    };
    let cfg = WriteConfig::default();
    let mut out = BagWriter::create(output, cfg)?;
    let mut reports = Vec::new();
    for (data, name) in inputs {
        match recover(data, name, &mut out) {
            Ok(r) => reports.push((name.clone(), r)),
            Err(e) => {
                drop(out);
                remove_output();
                return Err(e);
            }
        }
    }
    let summary = match out.finish() {
        Ok(s) => s,
        Err(e) => {
            remove_output();
            return Err(e);
        }
    };
    if reports.iter().all(|(_, r)| r.messages == 0) {
        remove_output();
        let why: Vec<String> = reports
            .iter()
            .map(|(name, r)| match &r.stopped_at {
                Some((offset, w)) => {
                    format!("{name}: readable records end at byte offset {offset}: {w}")
                }
                None => format!("{name}: no message in any intact chunk"),
            })
            .collect();
        return Err(BagError::Usage {
            detail: format!(
                "no message could be recovered ({}); nothing written",
                why.join("; ")
            ),
        });
    }
    Ok((reports, summary))
}
