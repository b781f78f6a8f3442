//! Recovery of a recording cut short by a crash (`orion-sim recover`).
//!
//! A recorder killed mid-write leaves an MCAP file without its summary section and footer,
//! often with a last record only partly written. Readers that go through the summary (the
//! Python `make_reader`, rosbags, Foxglove) then refuse the whole file. [`recover`] reads the
//! data section record by record by its framing (magic, then opcode u8, length u64 LE, body),
//! stops at the first record that is cut short or does not parse, and rewrites everything
//! before it (schemas and channels with their ids, messages with their sequence numbers and
//! times, metadata, attachments) into a fresh file with chunk indexes, statistics, summary
//! and footer. Index and summary records of the input are not copied: the writer rebuilds them.
//!
//! A chunk is taken whole or not at all: its records are decompressed and checked (CRC, known
//! schema and channel ids) before the first of them is written, so a chunk that is damaged
//! inside ends the recovery just before it.

use std::borrow::Cow;
use std::collections::HashMap;
use std::fs::File;
use std::io::{BufReader, BufWriter, Read};
use std::path::{Path, PathBuf};

use mcap::records::{op, Channel, MessageHeader, Record};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::{Attachment, Compression, WriteOptions, Writer, MAGIC};

use super::recorder::RecorderOptions;
use crate::error::{InputError, InputResult};

/// Chunks that claim more uncompressed bytes than this are treated as damaged rather than
/// decompressed (a bound on memory for hostile input; the recorder's chunks are 512 KiB).
pub use crate::limits::MAX_MCAP_CHUNK_BYTES as MAX_CHUNK_BYTES;

/// The bytes of an opcode and a record length.
const FRAME: u64 = 9;

/// What [`recover`] kept and dropped.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Recovery {
    /// The file written.
    pub output: PathBuf,
    /// Size of the input.
    pub input_bytes: u64,
    /// Input bytes up to the end of the last record read (all of them when `complete`).
    pub kept_bytes: u64,
    /// Input bytes after the last record read: the torn or damaged tail (0 when `complete`).
    pub dropped_bytes: u64,
    /// The input's data section ended properly (a DataEnd or Footer record): nothing was lost.
    pub complete: bool,
    /// Why reading stopped early (a torn or malformed record, with its byte offset).
    pub stop: Option<String>,
    pub messages: u64,
    pub schemas: usize,
    pub channels: usize,
    pub metadata: usize,
    pub attachments: usize,
    /// Complete chunks read from the input.
    pub chunks: usize,
    /// Smallest and largest message log time (ns).
    pub time_span: Option<(u64, u64)>,
}

impl std::fmt::Display for Recovery {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "recovered {} messages on {} channels ({} schemas, {} metadata, {} attachments, {} chunks read)",
            self.messages, self.channels, self.schemas, self.metadata, self.attachments, self.chunks
        )?;
        match self.time_span {
            Some((a, b)) => write!(
                f,
                ", log time {:.3} s to {:.3} s ({:.3} s)",
                a as f64 * 1e-9,
                b as f64 * 1e-9,
                (b - a) as f64 * 1e-9
            )?,
            None => write!(f, ", no messages")?,
        }
        write!(f, " into {}; ", self.output.display())?;
        if self.complete {
            write!(f, "dropped 0 bytes (the input was complete; summary rebuilt)")
        } else {
            write!(f, "dropped {} bytes of tail", self.dropped_bytes)?;
            match &self.stop {
                Some(why) => write!(f, " ({why})"),
                None => write!(f, " (the input ends between records, without its summary)"),
            }
        }
    }
}

/// `FILE.recovered.mcap` next to `FILE.mcap` (any other name gets `.recovered.mcap` added).
pub fn default_output(input: &Path) -> PathBuf {
    let name = input.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "recording".into());
    let stem = name.strip_suffix(".mcap").filter(|s| !s.is_empty()).unwrap_or(&name);
    input.with_file_name(format!("{stem}.recovered.mcap"))
}

/// Rebuilds `input` (an MCAP file, possibly cut short) into `output`, which is written through
/// a temporary file beside it and renamed into place at the end. Bad input (a missing file,
/// not an MCAP file, an output that cannot be written) is an [`InputError`].
pub fn recover(input: &Path, output: &Path) -> InputResult<Recovery> {
    let meta = std::fs::metadata(input).map_err(|e| InputError::new(input, format!("cannot read: {e}")))?;
    if meta.is_dir() {
        return Err(InputError::new(input, "is a folder; an MCAP file (.mcap) is expected"));
    }
    let input_bytes = meta.len();
    let mut src = BufReader::with_capacity(
        1 << 20,
        File::open(input).map_err(|e| InputError::new(input, format!("cannot read: {e}")))?,
    );
    let mut magic = [0u8; 8];
    let got = read_up_to(&mut src, &mut magic).map_err(|e| InputError::new(input, format!("cannot read: {e}")))?;
    if got < magic.len() || magic[..] != *MAGIC {
        return Err(InputError::new(input, "not an MCAP file (it does not start with the MCAP magic bytes)"));
    }

    if output.is_dir() {
        return Err(InputError::new(output, "is a folder; an output file path is expected"));
    }
    let same = match (std::fs::canonicalize(input), std::fs::canonicalize(output)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if same {
        return Err(InputError::new(output, "is the input file; recover into another file"));
    }
    let out_name = output.file_name().ok_or_else(|| InputError::new(output, "not a file path"))?;
    let tmp = output.with_file_name(format!(".{}.recovering-{}", out_name.to_string_lossy(), std::process::id()));
    let file = File::create(&tmp).map_err(|e| InputError::new(output, format!("cannot write here: {e}")))?;

    let result = Salvage::run(&mut src, input, input_bytes, file, output);
    match result {
        Ok(mut r) => {
            std::fs::rename(&tmp, output).map_err(|e| {
                let _ = std::fs::remove_file(&tmp);
                InputError::new(output, format!("cannot write: {e}"))
            })?;
            r.output = output.to_path_buf();
            Ok(r)
        }
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// Reads until `buf` is full or the input ends; returns the bytes read.
fn read_up_to(r: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

/// One thing to write, checked against the schemas and channels known so far.
enum Action<'a> {
    Schema {
        id: u16,
        name: String,
        encoding: String,
        data: Cow<'a, [u8]>,
    },
    Channel(Channel),
    Message {
        header: MessageHeader,
        data: Cow<'a, [u8]>,
    },
    /// A repeated schema or channel record, identical to the first.
    Nothing,
}

/// Why a record ends the recovery: the input is damaged there, or the output failed.
enum Fault {
    Bad(String),
    Write(mcap::McapError),
}

impl From<String> for Fault {
    fn from(why: String) -> Self {
        Fault::Bad(why)
    }
}

impl From<&str> for Fault {
    fn from(why: &str) -> Self {
        Fault::Bad(why.to_string())
    }
}

impl From<mcap::McapError> for Fault {
    fn from(e: mcap::McapError) -> Self {
        Fault::Write(e)
    }
}

/// How the record loop goes on.
enum Flow {
    Next,
    /// The data section ended properly.
    End,
}

type SchemaContent = (String, String, Vec<u8>);

/// The state of a recovery: the writer, the ids seen, the counts.
struct Salvage {
    writer: Writer<BufWriter<File>>,
    schemas: HashMap<u16, SchemaContent>,
    channels: HashMap<u16, Channel>,
    report: Recovery,
}

impl Salvage {
    fn run(
        src: &mut BufReader<File>,
        input: &Path,
        input_bytes: u64,
        file: File,
        output: &Path,
    ) -> InputResult<Recovery> {
        let read_err = |e: std::io::Error| InputError::new(input, format!("cannot read: {e}"));
        let write_err = |e: mcap::McapError| InputError::new(output, format!("cannot write: {e}"));
        let mut pos = MAGIC.len() as u64;
        let mut body = Vec::new();
        // The first record should be the Header, whose profile and library the copy keeps.
        let first = next_frame(src, input_bytes, pos, &mut body).map_err(read_err)?;
        let (profile, library) = match &first {
            Ok(Some(op::HEADER)) => match mcap::parse_record(op::HEADER, &body) {
                Ok(Record::Header(h)) => (h.profile, h.library),
                _ => (String::new(), String::new()),
            },
            _ => (String::new(), String::new()),
        };
        let options = WriteOptions::new()
            .profile(profile)
            .library(if library.is_empty() { super::LIBRARY.to_string() } else { library })
            .compression(Some(Compression::Zstd))
            .compression_threads(0)
            .chunk_size(Some(RecorderOptions::default().chunk_size))
            .disable_seeking(true);
        let writer = options.create(BufWriter::new(file)).map_err(write_err)?;
        let mut s = Salvage {
            writer,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            report: Recovery { input_bytes, ..Default::default() },
        };
        let mut frame = first;
        let mut first_record = true;
        loop {
            let opcode = match frame {
                Ok(None) => break,
                Ok(Some(opcode)) => opcode,
                Err(why) => {
                    s.report.stop = Some(format!("torn record at byte {pos}: {why}"));
                    break;
                }
            };
            let flow = if first_record {
                if opcode == op::HEADER && matches!(mcap::parse_record(op::HEADER, &body), Ok(Record::Header(_))) {
                    Ok(Flow::Next)
                } else {
                    Err(Fault::Bad(format!("the first record is not a valid Header (opcode {opcode:#04x})")))
                }
            } else {
                s.record(opcode, &body)
            };
            first_record = false;
            match flow {
                Ok(Flow::Next) => pos += FRAME + body.len() as u64,
                Ok(Flow::End) => {
                    s.report.complete = true;
                    pos = input_bytes;
                    break;
                }
                Err(Fault::Bad(why)) => {
                    s.report.stop = Some(format!("malformed record at byte {pos}: {why}"));
                    break;
                }
                Err(Fault::Write(e)) => return Err(write_err(e)),
            }
            frame = next_frame(src, input_bytes, pos, &mut body).map_err(read_err)?;
        }
        s.report.kept_bytes = pos;
        s.report.dropped_bytes = input_bytes - pos;
        s.report.schemas = s.schemas.len();
        s.report.channels = s.channels.len();
        let Salvage { mut writer, report, .. } = s;
        writer.finish().map_err(write_err)?;
        let file = writer
            .into_inner()
            .into_inner()
            .map_err(|e| InputError::new(output, format!("cannot write: {}", e.error())))?;
        file.sync_all().map_err(|e| InputError::new(output, format!("cannot write: {e}")))?;
        Ok(report)
    }

    /// Handles one top-level record of the data section.
    fn record(&mut self, opcode: u8, body: &[u8]) -> Result<Flow, Fault> {
        match opcode {
            op::SCHEMA | op::CHANNEL | op::MESSAGE => {
                let rec = mcap::parse_record(opcode, body).map_err(|e| format!("{}: {e}", name_of(opcode)))?;
                let mut added = (Vec::new(), Vec::new());
                let action = self.check(rec, &mut added)?;
                self.apply(action)?;
            }
            op::CHUNK => {
                let records = decode_chunk(body).map_err(Fault::Bad)?;
                let mut added = (Vec::new(), Vec::new());
                let mut actions = Vec::with_capacity(records.len());
                for rec in records {
                    match self.check(rec, &mut added) {
                        Ok(a) => actions.push(a),
                        Err(e) => {
                            self.roll_back(added);
                            return Err(Fault::Bad(format!("chunk: {e}")));
                        }
                    }
                }
                for a in actions {
                    self.apply(a)?;
                }
                self.report.chunks += 1;
            }
            op::METADATA => {
                let Ok(Record::Metadata(m)) = mcap::parse_record(opcode, body) else {
                    return Err("Metadata record does not parse".into());
                };
                self.writer.write_metadata(&m)?;
                self.report.metadata += 1;
            }
            op::ATTACHMENT => {
                if !attachment_fits(body) {
                    return Err("Attachment record: its fields do not fit its length".into());
                }
                match mcap::parse_record(opcode, body) {
                    Ok(Record::Attachment { header, data, .. }) => {
                        let a = Attachment {
                            log_time: header.log_time,
                            create_time: header.create_time,
                            name: header.name,
                            media_type: header.media_type,
                            data,
                        };
                        self.writer.attach(&a)?;
                        self.report.attachments += 1;
                    }
                    Ok(_) => unreachable!("an attachment opcode parses as an attachment"),
                    Err(e) => return Err(Fault::Bad(format!("Attachment record: {e}"))),
                }
            }
            op::HEADER => return Err("a second Header record".into()),
            op::DATA_END | op::FOOTER => return Ok(Flow::End),
            // Indexes, statistics and summary offsets are rebuilt by the writer; records of
            // unknown (or private) opcodes are skipped, as the specification asks of readers.
            _ => {}
        }
        Ok(Flow::Next)
    }

    /// Checks a schema, channel or message against the ids known so far (schemas and channels
    /// are registered at once; `added` lists them so that a failed chunk can take them back).
    fn check<'a>(&mut self, rec: Record<'a>, added: &mut (Vec<u16>, Vec<u16>)) -> Result<Action<'a>, String> {
        match rec {
            Record::Schema { header, data } => {
                if header.id == 0 {
                    return Err(format!("schema `{}` has id 0, which is reserved", header.name));
                }
                let content = (header.name, header.encoding, data.to_vec());
                if let Some(known) = self.schemas.get(&header.id) {
                    return if *known == content {
                        Ok(Action::Nothing)
                    } else {
                        Err(format!("schema {} redefined differently", header.id))
                    };
                }
                self.schemas.insert(header.id, content.clone());
                added.0.push(header.id);
                Ok(Action::Schema { id: header.id, name: content.0, encoding: content.1, data })
            }
            Record::Channel(ch) => {
                if ch.schema_id != 0 && !self.schemas.contains_key(&ch.schema_id) {
                    return Err(format!(
                        "channel {} (`{}`) refers to unknown schema {}",
                        ch.id, ch.topic, ch.schema_id
                    ));
                }
                if let Some(known) = self.channels.get(&ch.id) {
                    return if *known == ch {
                        Ok(Action::Nothing)
                    } else {
                        Err(format!("channel {} redefined differently", ch.id))
                    };
                }
                self.channels.insert(ch.id, ch.clone());
                added.1.push(ch.id);
                Ok(Action::Channel(ch))
            }
            Record::Message { header, data } => {
                if !self.channels.contains_key(&header.channel_id) {
                    return Err(format!("a message on unknown channel {}", header.channel_id));
                }
                Ok(Action::Message { header, data })
            }
            other => Err(format!("{} record inside a chunk", name_of(other.opcode()))),
        }
    }

    fn roll_back(&mut self, added: (Vec<u16>, Vec<u16>)) {
        for id in added.0 {
            self.schemas.remove(&id);
        }
        for id in added.1 {
            self.channels.remove(&id);
        }
    }

    fn apply(&mut self, a: Action<'_>) -> Result<(), mcap::McapError> {
        match a {
            Action::Schema { id, name, encoding, data } => {
                self.writer.add_schema_with_id(id, &name, &encoding, &data)?;
            }
            Action::Channel(ch) => {
                self.writer.add_channel_with_id(ch.id, ch.schema_id, &ch.topic, &ch.message_encoding, &ch.metadata)?;
            }
            Action::Message { header, data } => {
                self.writer.write_to_known_channel(&header, &data)?;
                self.report.messages += 1;
                let t = header.log_time;
                self.report.time_span = Some(match self.report.time_span {
                    None => (t, t),
                    Some((a, b)) => (a.min(t), b.max(t)),
                });
            }
            Action::Nothing => {}
        }
        Ok(())
    }
}

/// Reads the next record's frame at `pos` into `body`: `Ok(Ok(Some(opcode)))`, `Ok(Ok(None))`
/// at the end of the file, `Ok(Err(why))` when the record is cut short.
fn next_frame(
    src: &mut impl Read,
    input_bytes: u64,
    pos: u64,
    body: &mut Vec<u8>,
) -> std::io::Result<Result<Option<u8>, String>> {
    let left = input_bytes.saturating_sub(pos);
    if left == 0 {
        return Ok(Ok(None));
    }
    let mut head = [0u8; FRAME as usize];
    let got = read_up_to(src, &mut head)?;
    if (got as u64) < FRAME {
        return Ok(Err(format!("{got} of the {FRAME} bytes of a record's opcode and length")));
    }
    let opcode = head[0];
    let len = u64::from_le_bytes(head[1..].try_into().expect("8 bytes"));
    let room = left - FRAME;
    if len > room {
        return Ok(Err(format!("{} of {len} bytes, {room} there", name_of(opcode))));
    }
    body.clear();
    body.resize(len as usize, 0);
    let got = read_up_to(src, body)?;
    if got < body.len() {
        // The file shrank while being read.
        return Ok(Err(format!("{} of {len} bytes, {got} there", name_of(opcode))));
    }
    Ok(Ok(Some(opcode)))
}

/// The records of a chunk (its body, without opcode and length), decompressed and with the
/// chunk's CRC checked, all parsed before any is returned.
fn decode_chunk(body: &[u8]) -> Result<Vec<Record<'static>>, String> {
    // compressed_size and uncompressed_size: the 8 + 8 bytes after the times (16 bytes).
    if body.len() < 32 {
        return Err("Chunk record shorter than a chunk header".into());
    }
    let uncompressed = u64::from_le_bytes(body[16..24].try_into().expect("8 bytes"));
    if uncompressed > MAX_CHUNK_BYTES {
        return Err(format!(
            "the chunk claims {uncompressed} uncompressed bytes, more than the {MAX_CHUNK_BYTES} recover reads"
        ));
    }
    let limit = (uncompressed as usize).max(body.len()).saturating_add(FRAME as usize);
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_skip_end_magic(true)
            .with_emit_chunks(false)
            .with_validate_chunk_crcs(true)
            .with_record_length_limit(limit),
    );
    let mut framed = Vec::with_capacity(body.len() + FRAME as usize);
    framed.push(op::CHUNK);
    framed.extend_from_slice(&(body.len() as u64).to_le_bytes());
    framed.extend_from_slice(body);
    let mut rest = &framed[..];
    let mut records = Vec::new();
    while let Some(event) = reader.next_event() {
        match event.map_err(|e| format!("chunk: {e}"))? {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
            }
            LinearReadEvent::Record { opcode, data } => match opcode {
                op::SCHEMA | op::CHANNEL | op::MESSAGE => {
                    let rec = mcap::parse_record(opcode, data)
                        .map_err(|e| format!("chunk: {} record: {e}", name_of(opcode)))?;
                    records.push(rec.into_owned());
                }
                _ => return Err(format!("chunk: a {} record inside a chunk", name_of(opcode))),
            },
        }
    }
    Ok(records)
}

/// Whether an Attachment body holds its fields within its length (`parse_record` assumes so).
fn attachment_fits(body: &[u8]) -> bool {
    let u32_at = |at: usize| body.get(at..at + 4).map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")) as u64);
    let mut at: u64 = 16; // log time, create time
    for _ in 0..2 {
        // name, media type: u32 length + bytes
        let Some(n) = u32_at(at as usize) else { return false };
        at += 4 + n;
        if at > body.len() as u64 {
            return false;
        }
    }
    let Some(len) = body.get(at as usize..at as usize + 8) else { return false };
    let data_len = u64::from_le_bytes(len.try_into().expect("8 bytes"));
    at + 8 <= body.len() as u64 && data_len.checked_add(4).is_some_and(|d| d <= body.len() as u64 - (at + 8))
}

fn name_of(opcode: u8) -> String {
    let name = match opcode {
        op::HEADER => "Header",
        op::FOOTER => "Footer",
        op::SCHEMA => "Schema",
        op::CHANNEL => "Channel",
        op::MESSAGE => "Message",
        op::CHUNK => "Chunk",
        op::MESSAGE_INDEX => "Message Index",
        op::CHUNK_INDEX => "Chunk Index",
        op::ATTACHMENT => "Attachment",
        op::ATTACHMENT_INDEX => "Attachment Index",
        op::STATISTICS => "Statistics",
        op::METADATA => "Metadata",
        op::METADATA_INDEX => "Metadata Index",
        op::SUMMARY_OFFSET => "Summary Offset",
        op::DATA_END => "Data End",
        _ => return format!("record with opcode {opcode:#04x}"),
    };
    name.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_output_sits_next_to_the_input() {
        assert_eq!(default_output(Path::new("/a/b/run.mcap")), Path::new("/a/b/run.recovered.mcap"));
        assert_eq!(default_output(Path::new("run.bin")), Path::new("run.bin.recovered.mcap"));
    }

    #[test]
    fn attachment_framing_is_checked_before_parsing() {
        assert!(!attachment_fits(&[0u8; 10]));
        let mut ok = vec![0u8; 16];
        ok.extend_from_slice(&1u32.to_le_bytes());
        ok.push(b'a');
        ok.extend_from_slice(&0u32.to_le_bytes());
        ok.extend_from_slice(&3u64.to_le_bytes());
        ok.extend_from_slice(b"xyz");
        ok.extend_from_slice(&0u32.to_le_bytes());
        assert!(attachment_fits(&ok));
        assert!(!attachment_fits(&ok[..ok.len() - 1]));
    }
}
