//! Recovering a log that was cut short (SIGKILL, power loss, a full disk): its records are
//! read in file order up to the first one that is incomplete or damaged, and written again as
//! a complete MCAP file (with its summary and indexes).
//!
//! A run's writer closes a chunk every [`CHUNK_SIZE`](crate::CHUNK_SIZE) bytes of
//! uncompressed messages, so a cut loses at most the chunk being filled.

use std::borrow::Cow;
use std::collections::HashMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Record};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::LogError;

/// What [`recover`] read and wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct Recovered {
    /// The file written.
    pub path: PathBuf,
    /// Messages copied.
    pub messages: u64,
    /// Channels with at least one copied message or declared before the cut.
    pub channels: usize,
    /// Metadata records copied.
    pub metadata: usize,
    /// Log time of the first and last copied message (ns), if any.
    pub first_ns: Option<u64>,
    pub last_ns: Option<u64>,
    /// Whether the input's data section ended properly (it was not cut).
    pub complete: bool,
    /// Why reading stopped before the data section's end, if it did.
    pub stopped: Option<String>,
}

impl Recovered {
    /// Seconds between the first and last copied message.
    pub fn span_s(&self) -> f64 {
        match (self.first_ns, self.last_ns) {
            (Some(a), Some(b)) => b.saturating_sub(a) as f64 * 1e-9,
            _ => 0.0,
        }
    }
}

/// Rewrites `input` into `output` up to its last complete record. A complete input is copied
/// message for message. `input` must start with an MCAP header; `output` must be another
/// file (it is replaced).
pub fn recover(input: &Path, output: &Path) -> Result<Recovered, LogError> {
    let same = match (input.canonicalize(), output.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if same {
        return Err(LogError::RecoverIntoItself {
            path: input.to_path_buf(),
        });
    }
    let bytes = std::fs::read(input).map_err(|source| LogError::Io {
        path: input.to_path_buf(),
        source,
    })?;
    let mut records = Records::new(&bytes);
    let first = match records.next() {
        // Not even the header reads: this is not an MCAP file.
        Some(Err(source)) => {
            return Err(LogError::NotMcap {
                path: input.to_path_buf(),
                source,
            });
        }
        first => first,
    };

    let out_err = |source: mcap::McapError| LogError::Mcap {
        path: output.to_path_buf(),
        source,
    };
    let file = File::create(output).map_err(|source| LogError::Io {
        path: output.to_path_buf(),
        source,
    })?;
    let mut writer = crate::writer::write_options("recover ")
        .create(BufWriter::new(file))
        .map_err(out_err)?;

    let mut schemas: HashMap<u16, u16> = HashMap::new();
    let mut channels: HashMap<u16, u16> = HashMap::new();
    let mut done = Recovered {
        path: output.to_path_buf(),
        messages: 0,
        channels: 0,
        metadata: 0,
        first_ns: None,
        last_ns: None,
        complete: false,
        stopped: None,
    };
    for record in first.into_iter().chain(records) {
        let record = match record {
            Ok(r) => r,
            Err(e) => {
                done.stopped = Some(e.to_string());
                break;
            }
        };
        match record {
            Record::Schema { header, data } if !schemas.contains_key(&header.id) => {
                let id = writer
                    .add_schema(&header.name, &header.encoding, &data)
                    .map_err(out_err)?;
                schemas.insert(header.id, id);
            }
            Record::Channel(c) if !channels.contains_key(&c.id) => {
                // Schema 0: none. A channel whose schema was never seen is damage.
                let schema = match c.schema_id {
                    0 => Some(0),
                    s => schemas.get(&s).copied(),
                };
                let Some(schema) = schema else {
                    done.stopped = Some(format!(
                        "channel {} ({}) names schema {} which is not in the file",
                        c.id, c.topic, c.schema_id
                    ));
                    break;
                };
                let id = writer
                    .add_channel(schema, &c.topic, &c.message_encoding, &c.metadata)
                    .map_err(out_err)?;
                channels.insert(c.id, id);
            }
            Record::Message { header, data } => {
                let Some(&channel_id) = channels.get(&header.channel_id) else {
                    done.stopped = Some(format!(
                        "a message on channel {} which is not in the file",
                        header.channel_id
                    ));
                    break;
                };
                writer
                    .write_to_known_channel(
                        &MessageHeader {
                            channel_id,
                            ..header
                        },
                        &data,
                    )
                    .map_err(out_err)?;
                done.messages += 1;
                done.first_ns = Some(
                    done.first_ns
                        .map_or(header.log_time, |t| t.min(header.log_time)),
                );
                done.last_ns = Some(
                    done.last_ns
                        .map_or(header.log_time, |t| t.max(header.log_time)),
                );
            }
            Record::Metadata(m) => {
                writer.write_metadata(&m).map_err(out_err)?;
                done.metadata += 1;
            }
            Record::Attachment { header, data, .. } => {
                writer
                    .attach(&mcap::Attachment {
                        log_time: header.log_time,
                        create_time: header.create_time,
                        name: header.name,
                        media_type: header.media_type,
                        data: Cow::Borrowed(&data),
                    })
                    .map_err(out_err)?;
            }
            Record::DataEnd(_) => {
                done.complete = true;
                break;
            }
            // Indexes and the summary are rebuilt by the writer.
            _ => {}
        }
    }
    done.channels = channels.len();
    writer.finish().map_err(out_err)?;
    let mut file = writer.into_inner();
    let io_err = |source| LogError::Io {
        path: output.to_path_buf(),
        source,
    };
    std::io::Write::flush(&mut file).map_err(io_err)?;
    if file.get_ref().metadata().is_ok_and(|m| m.is_file()) {
        file.get_ref().sync_all().map_err(io_err)?;
    }
    Ok(done)
}

/// The file's records in order, chunks unpacked; a chunk yields nothing unless the whole of it
/// is there and its CRC holds, so no record of a damaged or cut chunk is copied.
struct Records<'a> {
    buf: &'a [u8],
    reader: LinearReader,
}

impl Iterator for Records<'_> {
    type Item = mcap::McapResult<Record<'static>>;

    fn next(&mut self) -> Option<Self::Item> {
        self.read()
    }
}

impl<'a> Records<'a> {
    fn new(buf: &'a [u8]) -> Records<'a> {
        Records {
            buf,
            reader: LinearReader::new_with_options(
                LinearReaderOptions::default()
                    .with_skip_end_magic(true)
                    .with_prevalidate_chunk_crcs(true),
            ),
        }
    }

    fn read(&mut self) -> Option<mcap::McapResult<Record<'static>>> {
        while let Some(event) = self.reader.next_event() {
            match event {
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    let len = need.min(self.buf.len());
                    self.reader.insert(len).copy_from_slice(&self.buf[..len]);
                    self.reader.notify_read(len);
                    self.buf = &self.buf[len..];
                }
                Ok(LinearReadEvent::Record { data, opcode }) => {
                    return Some(mcap::parse_record(opcode, data).map(Record::into_owned));
                }
                Err(e) => return Some(Err(e)),
            }
        }
        None
    }
}
