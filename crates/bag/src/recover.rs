//! `m2v bag recover`: copy every message of every intact chunk of a damaged
//! (truncated, or partly corrupt) MCAP into a new, valid bag.

use crate::read::{Records, channel_info, check_magic, chunk_records, decompress_chunk};
use crate::{BagError, BagSummary, BagWriter, ChannelId, WriteConfig};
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
    let mut report = RecoverReport::default();
    let mut schemas: BTreeMap<u16, (String, String, String)> = BTreeMap::new();
    let mut channels: HashMap<u16, ChannelId> = HashMap::new();
    let mut recs = Records { data, pos: 8 };

    // Handles one schema / channel / message record (top level or inside a chunk).
    let mut handle = |rec: Record<'_>,
                      schemas: &mut BTreeMap<u16, (String, String, String)>,
                      report: &mut RecoverReport,
                      out: &mut BagWriter<W>|
     -> Result<(), BagError> {
        match rec {
            Record::Schema { header, data } => {
                schemas.insert(
                    header.id,
                    (
                        header.name,
                        header.encoding,
                        String::from_utf8_lossy(&data).into_owned(),
                    ),
                );
            }
            Record::Channel(ch) => {
                if channels.contains_key(&ch.id) {
                    // declared again (the summary repeats the data section's channels)
                    return Ok(());
                }
                let info = channel_info(&ch, schemas, name);
                let id =
                    out.add_topic_raw(&info.topic, &info.type_name, &info.schema_text, &info.qos)?;
                channels.insert(ch.id, id);
            }
            Record::Message { header, data } => match channels.get(&header.channel_id) {
                Some(&id) => {
                    out.write_raw(id, header.log_time, header.publish_time, &data)?;
                    report.messages += 1;
                }
                None => report.orphaned += 1,
            },
            _ => {}
        }
        Ok(())
    };

    // Copies one chunk at `offset` if it is intact (sizes, decompression, CRC).
    let chunk_at = |offset: usize| -> Result<Vec<Record<'static>>, String> {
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
    };

    // 1. An intact summary (its CRC checked) declares every schema and channel: messages
    //    of intact chunks keep their channel even when it was declared in a damaged one.
    if let Some(declarations) = summary_declarations(data, name) {
        for rec in declarations {
            handle(rec, &mut schemas, &mut report, out)?;
        }
    }

    // 2. Walk the records; after a damaged one, resynchronise on the next intact chunk
    //    instead of stopping (a damaged length would otherwise hide the chunks after it).
    // the start of the record before the current one: a damaged length there is what
    // sends the walk astray, so resynchronisation searches from just after it
    let mut prev_start: usize;
    let mut this_start = 8usize;
    loop {
        prev_start = this_start;
        this_start = recs.pos;
        let r = match recs.next_record(name) {
            Ok(Some(r)) => r,
            Ok(None) => {
                report.stopped_at =
                    Some((data.len() as u64, "the file ends without a footer".into()));
                break;
            }
            Err(e) => {
                let at = recs.pos as u64;
                match resync(data, prev_start + 1, &chunk_at) {
                    Some(next) => {
                        report
                            .chunks_bad
                            .push((at, format!("{e}; resynchronised at byte offset {next}")));
                        recs.pos = next;
                        continue;
                    }
                    None => {
                        report.stopped_at = Some((at, e.to_string()));
                        break;
                    }
                }
            }
        };
        let body = &data[r.body.clone()];
        match r.opcode {
            op::FOOTER => break,
            op::SCHEMA | op::CHANNEL | op::MESSAGE => match mcap::parse_record(r.opcode, body) {
                Ok(rec) => handle(rec, &mut schemas, &mut report, out)?,
                Err(e) => match resync(data, prev_start + 1, &chunk_at) {
                    Some(next) => {
                        report.chunks_bad.push((
                            r.offset,
                            format!("garbage record: {e}; resynchronised at byte offset {next}"),
                        ));
                        recs.pos = next;
                    }
                    None => {
                        report.stopped_at = Some((r.offset, format!("garbage record: {e}")));
                        break;
                    }
                },
            },
            op::CHUNK => match chunk_at(r.offset as usize) {
                Ok(list) => {
                    for rec in list {
                        handle(rec, &mut schemas, &mut report, out)?;
                    }
                    report.chunks_ok += 1;
                }
                Err(e) => {
                    report.chunks_bad.push((r.offset, e));
                    // its length may be what is damaged: look for the next chunk from here
                    recs.pos = resync(data, prev_start + 1, &chunk_at).unwrap_or(data.len());
                }
            },
            op::HEADER
            | op::MESSAGE_INDEX
            | op::CHUNK_INDEX
            | op::ATTACHMENT
            | op::ATTACHMENT_INDEX
            | op::STATISTICS
            | op::METADATA
            | op::METADATA_INDEX
            | op::SUMMARY_OFFSET
            | op::DATA_END => {}
            other => {
                // opcodes 0x80.. are private records; anything else here is garbage
                if other < 0x80 {
                    match resync(data, prev_start + 1, &chunk_at) {
                        Some(next) => {
                            report.chunks_bad.push((r.offset, format!("unknown record opcode 0x{other:02x}: garbage; resynchronised at byte offset {next}")));
                            recs.pos = next;
                        }
                        None => {
                            report.stopped_at = Some((
                                r.offset,
                                format!("unknown record opcode 0x{other:02x}: garbage"),
                            ));
                            break;
                        }
                    }
                }
            }
        }
    }
    report.per_topic = out.counts().into_iter().collect();
    Ok(report)
}

/// The offset of the next intact chunk at or after `from`, if any.
fn resync(
    data: &[u8],
    from: usize,
    chunk_at: &dyn Fn(usize) -> Result<Vec<Record<'static>>, String>,
) -> Option<usize> {
    (from..data.len().saturating_sub(9))
        .filter(|&q| data[q] == op::CHUNK)
        .find(|&q| chunk_at(q).is_ok())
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
