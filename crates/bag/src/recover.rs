//! `m2v bag recover`: copy every message of every intact chunk of a damaged
//! (truncated, or partly corrupt) MCAP into a new, valid bag.

use crate::read::{Records, channel_info, check_magic, chunk_records, decompress_chunk};
use crate::{BagError, BagWriter, ChannelId};
use mcap::records::{Record, op};
use std::collections::{BTreeMap, HashMap};
use std::io::{Seek, Write};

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

    loop {
        let r = match recs.next_record(name) {
            Ok(Some(r)) => r,
            Ok(None) => {
                report.stopped_at =
                    Some((data.len() as u64, "the file ends without a footer".into()));
                break;
            }
            Err(e) => {
                report.stopped_at = Some((recs.pos as u64, e.to_string()));
                break;
            }
        };
        let body = &data[r.body.clone()];
        match r.opcode {
            op::FOOTER => break,
            op::SCHEMA | op::CHANNEL | op::MESSAGE => match mcap::parse_record(r.opcode, body) {
                Ok(rec) => handle(rec, &mut schemas, &mut report, out)?,
                Err(e) => {
                    report.stopped_at = Some((r.offset, format!("garbage record: {e}")));
                    break;
                }
            },
            op::CHUNK => {
                let Ok(Record::Chunk {
                    header,
                    data: cdata,
                }) = mcap::parse_record(r.opcode, body)
                else {
                    report
                        .chunks_bad
                        .push((r.offset, "unreadable chunk header".into()));
                    continue;
                };
                // check sizes, decompress and check the CRC before copying anything out of it
                let buf = decompress_chunk(&header, &cdata);
                let recs_in = buf
                    .as_deref()
                    .map_err(Clone::clone)
                    .and_then(|b| chunk_records(b));
                match recs_in {
                    Ok(list) => {
                        for rec in list {
                            handle(rec, &mut schemas, &mut report, out)?;
                        }
                        report.chunks_ok += 1;
                    }
                    Err(e) => report.chunks_bad.push((r.offset, e)),
                }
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
            | op::DATA_END => {}
            other => {
                // opcodes 0x80.. are private records; anything else here is garbage
                if other < 0x80 {
                    report.stopped_at = Some((
                        r.offset,
                        format!("unknown record opcode 0x{other:02x}: garbage"),
                    ));
                    break;
                }
            }
        }
    }
    report.per_topic = out.counts().into_iter().collect();
    Ok(report)
}
