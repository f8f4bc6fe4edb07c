//! MCAP logs with JSON messages (`json` encoding, `jsonschema` schemas), as Foxglove and ROS 2
//! bridges write them.
//!
//! The file is read record by record, front to back, so that every error names its byte offset
//! and memory holds one chunk at a time; the `mcap` crate parses each record, and chunks are
//! decompressed (zstd, lz4) and CRC-checked here, in one reused buffer. Only the fields brakeval maps are pulled out of each JSON message; the rest is
//! skipped without being built.

use std::collections::{BTreeMap, HashMap};
use std::io::Read;

use mcap::records::{op, Record};
use serde::de::{DeserializeSeed, Deserializer, IgnoredAny, MapAccess, Visitor};

use super::timebase;
use super::IngestOptions;
use crate::error::{Error, Result};
use crate::run::{Quantity, Run, Signal, Source, SurfaceMu, Wheel};

/// The MCAP magic bytes at both ends of a file.
pub const MAGIC_PREFIX: &[u8] = b"\x89MCAP0\r\n";
/// The metadata record that carries a run's metadata.
pub const RUN_METADATA: &str = "brakeval.run";

/// Default topic of each canonical signal (DESIGN §3); the field is the canonical name.
pub fn default_topic(signal: Signal) -> &'static str {
    match signal {
        Signal::VehicleSpeed | Signal::AccelX | Signal::YawRate | Signal::Distance => "/vehicle",
        Signal::WheelSpeed(_) => "/wheels",
        Signal::DrumSpeed(_) | Signal::DrumTorque(_) | Signal::MotorTorque(_) => "/bench/drums",
        Signal::BrakeTrigger | Signal::PedalForce | Signal::BrakePressure(_) => "/brake",
    }
}

/// A field wanted from a topic's messages: where its value goes.
#[derive(Debug)]
enum Slot {
    Time,
    Signal(usize),
}

/// The fields wanted from one topic, as a tree of JSON keys.
#[derive(Debug, Default)]
struct FieldTree {
    children: Vec<(String, FieldNode)>,
}

#[derive(Debug)]
enum FieldNode {
    Leaf(Slot),
    Branch(FieldTree),
}

impl FieldTree {
    fn insert(&mut self, path: &str, slot: Slot) {
        let mut parts = path.split('.');
        let first = parts.next().unwrap_or_default().to_string();
        let rest: Vec<&str> = parts.collect();
        if rest.is_empty() {
            self.children.push((first, FieldNode::Leaf(slot)));
            return;
        }
        let pos = self.children.iter().position(|(k, n)| k == &first && matches!(n, FieldNode::Branch(_)));
        let idx = pos.unwrap_or_else(|| {
            self.children.push((first, FieldNode::Branch(FieldTree::default())));
            self.children.len() - 1
        });
        if let FieldNode::Branch(tree) = &mut self.children[idx].1 {
            tree.insert(&rest.join("."), slot);
        }
    }
}

/// What is read from one topic.
#[derive(Debug)]
struct TopicPlan {
    topic: String,
    tree: FieldTree,
    /// (signal, factor to SI) per slot index.
    signals: Vec<(Signal, f64)>,
    time_to_s: f64,
    time_field: String,
}

#[derive(Debug, Default)]
struct TopicData {
    time_s: Vec<f64>,
    columns: Vec<Vec<f64>>,
    /// How many messages carried each field.
    seen: Vec<usize>,
    /// Messages that had no time field and were timed by their log time.
    timed_by_log_time: usize,
}

fn build_plans(options: &IngestOptions) -> Vec<TopicPlan> {
    let mapping = options.mapping.as_ref();
    let time_field = mapping.and_then(|m| m.time_field.clone()).unwrap_or_else(|| "time_s".to_string());
    let time_to_s = mapping.map_or(1.0, |m| m.time_to_s);
    let mut plans: Vec<TopicPlan> = Vec::new();
    for signal in Signal::all() {
        let mapped = mapping.and_then(|m| m.signal(signal));
        if mapped.is_some_and(|s| s.topic.is_none()) {
            continue; // mapped to a CSV column only
        }
        let topic = mapped.and_then(|s| s.topic.clone()).unwrap_or_else(|| default_topic(signal).to_string());
        let field = mapped.and_then(|s| s.field.clone()).unwrap_or_else(|| signal.canonical());
        let to_si = mapped.map_or(1.0, |s| s.to_si);
        let idx = plans.iter().position(|p| p.topic == topic).unwrap_or_else(|| {
            let mut tree = FieldTree::default();
            tree.insert(&time_field, Slot::Time);
            plans.push(TopicPlan { topic: topic.clone(), tree, signals: Vec::new(), time_to_s, time_field: time_field.clone() });
            plans.len() - 1
        });
        let plan = &mut plans[idx];
        plan.tree.insert(&field, Slot::Signal(plan.signals.len()));
        plan.signals.push((signal, to_si));
    }
    plans
}

struct Reader<'a> {
    label: &'a str,
    plans: Vec<TopicPlan>,
    data: Vec<TopicData>,
    /// channel id → plan index (None: a topic brakeval does not read)
    channels: HashMap<u16, Option<usize>>,
    metadata: BTreeMap<String, String>,
    /// Every topic in the file, for messages.
    file_topics: std::collections::BTreeSet<String>,
    chunk_buf: Vec<u8>,
    slots: Vec<f64>,
    message_bytes: u64,
}

/// Where a record sits, for error messages.
#[derive(Clone, Copy)]
struct Place {
    offset: u64,
    /// Offset inside the decompressed chunk, when the record is inside one.
    in_chunk: Option<u64>,
}

impl Place {
    fn describe(&self) -> String {
        match self.in_chunk {
            None => format!("byte offset {}", self.offset),
            Some(inner) => format!("the chunk at byte offset {}, record at offset {inner} of its decompressed data", self.offset),
        }
    }
}

/// Read a run from an MCAP file of `len` bytes. The file is read front to back, one record at a
/// time, so memory holds the signals and one chunk, not the file.
pub fn read(file: impl Read, len: u64, label: &str, options: &IngestOptions) -> Result<Run> {
    let mut reader = Reader::new(label, options);
    reader.walk(file, len)?;
    reader.into_run(options)
}

/// Decompressed bytes of message payloads on the topics brakeval reads, for throughput figures.
pub fn message_bytes(file: impl Read, len: u64, label: &str) -> Result<u64> {
    let mut reader = Reader::new(label, &IngestOptions::default());
    reader.walk(file, len)?;
    Ok(reader.message_bytes)
}

fn read_u64(b: &[u8]) -> u64 {
    u64::from_le_bytes(b[..8].try_into().expect("8 bytes"))
}

impl<'a> Reader<'a> {
    fn new(label: &'a str, options: &IngestOptions) -> Self {
        let plans = build_plans(options);
        let data = plans
            .iter()
            .map(|p| TopicData { columns: vec![Vec::new(); p.signals.len()], seen: vec![0; p.signals.len()], ..Default::default() })
            .collect();
        Reader { label, plans, data, channels: HashMap::new(), metadata: BTreeMap::new(), file_topics: Default::default(), chunk_buf: Vec::new(), slots: Vec::new(), message_bytes: 0 }
    }

    fn err(&self, place: Place, message: impl std::fmt::Display) -> Error {
        Error::input(self.label, format!("at {}: {message}", place.describe()))
    }

    fn walk(&mut self, mut file: impl Read, len: u64) -> Result<()> {
        let io_err = |me: &Self, pos: u64, e: std::io::Error| me.err(Place { offset: pos, in_chunk: None }, format!("cannot read: {e}"));
        let mut magic = [0u8; 8];
        if len < 8 {
            return Err(self.err(Place { offset: 0, in_chunk: None }, "the file is shorter than the MCAP magic bytes"));
        }
        file.read_exact(&mut magic).map_err(|e| io_err(self, 0, e))?;
        // The data-section CRC covers every byte before the data-end record.
        let mut data_crc = crc32fast::Hasher::new();
        data_crc.update(&magic);
        let mut data_crc_done: Option<u32> = None;
        let mut body: Vec<u8> = Vec::new();
        let mut pos = MAGIC_PREFIX.len() as u64;
        let mut reserved = false;
        loop {
            let place = Place { offset: pos, in_chunk: None };
            if pos + 9 > len {
                return Err(self.err(
                    place,
                    format!("the file ends (at byte {len}) before a footer record: it is truncated, e.g. a recording that was not closed; re-export or recover it (mcap recover)"),
                ));
            }
            let mut head = [0u8; 9];
            file.read_exact(&mut head).map_err(|e| io_err(self, pos, e))?;
            let opcode = head[0];
            let body_len = read_u64(&head[1..]);
            let body_end = (pos + 9).checked_add(body_len).filter(|&e| e <= len).ok_or_else(|| {
                self.err(
                    place,
                    format!("a record (opcode {opcode:#04x}) claims {body_len} bytes but the file ends at byte {len}: the file is truncated or damaged"),
                )
            })?;
            body.clear();
            body.resize(body_len as usize, 0);
            file.read_exact(&mut body).map_err(|e| io_err(self, pos, e))?;
            if opcode == op::DATA_END {
                data_crc_done = Some(data_crc.clone().finalize());
            } else if data_crc_done.is_none() {
                data_crc.update(&head);
                data_crc.update(&body);
            }
            if opcode == op::FOOTER {
                let mut tail = Vec::new();
                file.read_to_end(&mut tail).map_err(|e| io_err(self, body_end, e))?;
                if tail != MAGIC_PREFIX {
                    return Err(self.err(
                        Place { offset: body_end, in_chunk: None },
                        "the footer is not followed by the closing magic bytes: the file is truncated or has trailing data",
                    ));
                }
                break;
            }
            self.record(opcode, &body, place, data_crc_done)?;
            pos = body_end;
            if !reserved && opcode == op::CHUNK && pos >= len.min(4 << 20) {
                // Size every column once from the messages per byte seen so far (with a margin):
                // growing them message by message would copy them and fragment the heap.
                reserved = true;
                let scale = len as f64 / pos as f64 * 1.1;
                for data in &mut self.data {
                    let estimate = (data.time_s.len() as f64 * scale) as usize;
                    data.time_s.reserve_exact(estimate);
                    data.columns.iter_mut().filter(|c| !c.is_empty()).for_each(|c| c.reserve_exact(estimate));
                }
            }
        }
        Ok(())
    }

    /// `data_crc` is the CRC of everything before the data-end record, once that record is reached.
    fn record(&mut self, opcode: u8, body: &[u8], place: Place, data_crc: Option<u32>) -> Result<()> {
        match opcode {
            op::MESSAGE => self.message(body, place),
            op::CHANNEL | op::METADATA => {
                let record = mcap::parse_record(opcode, body).map_err(|e| self.err(place, format!("cannot parse the record: {e}")))?;
                match record {
                    Record::Channel(channel) => self.channel(channel, place),
                    Record::Metadata(meta) => {
                        if meta.name == RUN_METADATA {
                            self.metadata.extend(meta.metadata);
                        }
                        Ok(())
                    }
                    _ => Ok(()),
                }
            }
            op::CHUNK => self.chunk(body, place),
            op::DATA_END => {
                let record = mcap::parse_record(opcode, body).map_err(|e| self.err(place, format!("cannot parse the data-end record: {e}")))?;
                if let (Record::DataEnd(end), Some(computed)) = (record, data_crc) {
                    // A stored CRC of 0 means "not computed".
                    if end.data_section_crc != 0 && computed != end.data_section_crc {
                        return Err(self.err(
                            place,
                            format!(
                                "data section CRC mismatch (stored {:08X}, computed {computed:08X}): the file is damaged",
                                end.data_section_crc
                            ),
                        ));
                    }
                }
                Ok(())
            }
            _ => Ok(()), // schemas, indexes, statistics, attachments: not needed to read the signals
        }
    }

    fn channel(&mut self, channel: mcap::records::Channel, place: Place) -> Result<()> {
        let plan = self.plans.iter().position(|p| p.topic == channel.topic);
        if plan.is_some() && channel.message_encoding != "json" {
            return Err(self.err(
                place,
                format!(
                    "topic {} has message encoding \"{}\"; brakeval reads json messages (as Foxglove writes them); convert the log, or map the signals to a json topic with --map",
                    channel.topic, channel.message_encoding
                ),
            ));
        }
        self.file_topics.insert(channel.topic.clone());
        self.channels.insert(channel.id, plan);
        Ok(())
    }

    fn chunk(&mut self, body: &[u8], place: Place) -> Result<()> {
        let record = mcap::parse_record(op::CHUNK, body).map_err(|e| self.err(place, format!("cannot parse the chunk: {e}")))?;
        let Record::Chunk { header, data } = record else { return Ok(()) };
        const LIMIT: u64 = 1 << 32;
        if header.uncompressed_size > LIMIT {
            return Err(self.err(place, format!("the chunk claims {} uncompressed bytes, more than brakeval accepts (4 GiB)", header.uncompressed_size)));
        }
        let mut buf = std::mem::take(&mut self.chunk_buf);
        buf.clear();
        match header.compression.as_str() {
            "" => buf.extend_from_slice(&data),
            "zstd" => {
                buf.reserve(header.uncompressed_size as usize);
                let mut decoder = zstd::stream::read::Decoder::with_buffer(&data[..])
                    .map_err(|e| self.err(place, format!("cannot start zstd decompression: {e}")))?;
                std::io::Read::read_to_end(&mut decoder, &mut buf)
                    .map_err(|e| self.err(place, format!("zstd decompression failed: {e}; the chunk is damaged")))?;
            }
            "lz4" => {
                buf.reserve(header.uncompressed_size as usize);
                let mut decoder = lz4::Decoder::new(&data[..]).map_err(|e| self.err(place, format!("cannot start lz4 decompression: {e}")))?;
                std::io::Read::read_to_end(&mut decoder, &mut buf)
                    .map_err(|e| self.err(place, format!("lz4 decompression failed: {e}; the chunk is damaged")))?;
            }
            other => {
                return Err(self.err(place, format!("chunk compression \"{other}\" is not supported (brakeval reads none, zstd and lz4)")));
            }
        }
        if buf.len() as u64 != header.uncompressed_size {
            return Err(self.err(
                place,
                format!("the chunk decompresses to {} bytes but its header says {}: the chunk is damaged", buf.len(), header.uncompressed_size),
            ));
        }
        if header.uncompressed_crc != 0 {
            let computed = crc32fast::hash(&buf);
            if computed != header.uncompressed_crc {
                return Err(self.err(
                    place,
                    format!("chunk CRC mismatch (stored {:08X}, computed {computed:08X}): the chunk is damaged", header.uncompressed_crc),
                ));
            }
        }
        let result = self.chunk_records(&buf, place.offset);
        self.chunk_buf = buf;
        result
    }

    fn chunk_records(&mut self, buf: &[u8], chunk_offset: u64) -> Result<()> {
        let len = buf.len() as u64;
        let mut pos = 0u64;
        while pos < len {
            let place = Place { offset: chunk_offset, in_chunk: Some(pos) };
            if pos + 9 > len {
                return Err(self.err(place, "the chunk ends inside a record header: the chunk is damaged"));
            }
            let opcode = buf[pos as usize];
            let body_len = read_u64(&buf[pos as usize + 1..]);
            let body_end = (pos + 9)
                .checked_add(body_len)
                .filter(|&e| e <= len)
                .ok_or_else(|| self.err(place, format!("a record (opcode {opcode:#04x}) runs past the end of its chunk: the chunk is damaged")))?;
            let body = &buf[pos as usize + 9..body_end as usize];
            match opcode {
                op::MESSAGE | op::CHANNEL => self.record(opcode, body, place, None)?,
                _ => {}
            }
            pos = body_end;
        }
        Ok(())
    }

    fn message(&mut self, body: &[u8], place: Place) -> Result<()> {
        // Message: channel_id u16, sequence u32, log_time u64, publish_time u64, then the payload.
        if body.len() < 22 {
            return Err(self.err(place, "a message record is shorter than its 22-byte header: the file is damaged"));
        }
        let channel_id = u16::from_le_bytes([body[0], body[1]]);
        let log_time_ns = read_u64(&body[6..]);
        let payload = &body[22..];
        let plan_idx = match self.channels.get(&channel_id) {
            Some(Some(i)) => *i,
            Some(None) => return Ok(()),
            None => return Err(self.err(place, format!("a message refers to channel {channel_id}, which no channel record defines before it"))),
        };
        self.message_bytes += payload.len() as u64;
        let plan = &self.plans[plan_idx];
        self.slots.clear();
        self.slots.resize(plan.signals.len() + 1, f64::NAN);
        let mut de = serde_json::Deserializer::from_slice(payload);
        let seed = TreeSeed { tree: &plan.tree, slots: &mut self.slots };
        if let Err(e) = seed.deserialize(&mut de) {
            return Err(self.err(place, format!("message on {} is not the JSON object expected: {e}", plan.topic)));
        }
        let data = &mut self.data[plan_idx];
        let time_s = if self.slots[0].is_finite() {
            self.slots[0] * plan.time_to_s
        } else {
            data.timed_by_log_time += 1;
            log_time_ns as f64 * 1e-9
        };
        data.time_s.push(time_s);
        let count = data.time_s.len();
        for (i, column) in data.columns.iter_mut().enumerate() {
            let v = self.slots[i + 1];
            if v.is_nan() {
                // A field the topic never carried takes no memory; one it carried gets a gap.
                if data.seen[i] > 0 {
                    column.push(f64::NAN);
                }
                continue;
            }
            if data.seen[i] == 0 {
                column.reserve_exact(data.time_s.capacity());
                column.resize(count - 1, f64::NAN);
            }
            data.seen[i] += 1;
            column.push(v * plan.signals[i].1);
        }
        Ok(())
    }

    fn into_run(self, options: &IngestOptions) -> Result<Run> {
        let mut run = Run::default();
        run.meta = run_meta(&self.metadata, self.label)?;
        let mut topics: Vec<(usize, TopicData)> = self.data.into_iter().enumerate().collect();
        for (i, data) in topics.iter_mut() {
            let plan = &self.plans[*i];
            if data.timed_by_log_time > 0 {
                run.ingest_notes.push(format!(
                    "{}: {} message(s) without a {} field timed by their log time",
                    plan.topic, data.timed_by_log_time, plan.time_field
                ));
            }
            // A field that stopped appearing is missing to the end.
            let count = data.time_s.len();
            for (column, &seen) in data.columns.iter_mut().zip(&data.seen) {
                if seen > 0 {
                    column.resize(count, f64::NAN);
                }
            }
            sort_topic(data, &plan.topic, self.label, options.repair_time, &mut run.ingest_notes)?;
        }
        let present = |s: Signal| {
            topics.iter().any(|(i, d)| self.plans[*i].signals.iter().zip(&d.seen).any(|((sig, _), &n)| *sig == s && n > 0))
        };
        // The time base is the topic of the reference speed: drums on a bench, else the vehicle.
        let bench = run.meta.source == Some(Source::Bench)
            || (run.meta.source.is_none() && Wheel::ALL.iter().any(|&w| present(Signal::DrumSpeed(w))));
        let mut base_candidates: Vec<Signal> = Vec::new();
        if bench {
            base_candidates.extend(Wheel::ALL.map(Signal::DrumSpeed));
        }
        base_candidates.push(Signal::VehicleSpeed);
        let base = base_candidates.into_iter().find(|&s| present(s)).ok_or_else(|| {
            let in_file: Vec<&str> = self.file_topics.iter().map(String::as_str).collect();
            let in_file = if in_file.is_empty() { "none".to_string() } else { in_file.join(", ") };
            let mapped = options.mapping.as_ref().and_then(|m| m.signal(Signal::VehicleSpeed).filter(|s| s.topic.is_some()).map(|s| (m, s)));
            let message = match mapped {
                Some((m, s)) => format!(
                    "no speed channel: the mapping file {} maps vehicle_speed_mps to topic {} field {}, but no message there carries that field; topics in the file: {in_file}",
                    m.path,
                    s.topic.as_deref().unwrap_or_default(),
                    s.field.clone().unwrap_or_else(|| Signal::VehicleSpeed.canonical()),
                ),
                None => format!(
                    "no speed channel: no message carries vehicle_speed_mps on /vehicle (or drum_speed_*_mps on /bench/drums); topics in the file: {in_file}. Map the log's own speed topic and field in a mapping file (--map FILE.toml)"
                ),
            };
            Error::input(self.label, message)
        })?;
        let base_topic = topics
            .iter()
            .position(|(i, d)| self.plans[*i].signals.iter().zip(&d.seen).any(|((sig, _), &n)| *sig == base && n > 0))
            .expect("present() found it");
        run.time_s = std::mem::take(&mut topics[base_topic].1.time_s);
        let base_plan = topics[base_topic].0;

        for (i, data) in topics.iter_mut() {
            let plan = &self.plans[*i];
            for (k, (signal, _)) in plan.signals.iter().enumerate() {
                if data.seen[k] == 0 {
                    continue;
                }
                let times: &[f64] = if *i == base_plan { &run.time_s } else { &data.time_s };
                let values = std::mem::take(&mut data.columns[k]);
                if *signal == Signal::BrakeTrigger {
                    // The /brake message where the trigger turns on marks the edge at its own time.
                    let mut last = 0.0;
                    for (t, &v) in times.iter().zip(&values) {
                        if v.is_nan() {
                            continue;
                        }
                        if v >= 0.5 && last < 0.5 {
                            run.trigger_events_s.push(*t);
                        }
                        last = v;
                    }
                }
                let resampled = if *i == base_plan && signal.quantity() != Quantity::Binary {
                    values // already on the time base; gaps are bridged by ingest's finish
                } else {
                    // Messages that lack the field are skipped on the way onto the time base.
                    if signal.quantity() == Quantity::Binary {
                        timebase::hold(times, &values, &run.time_s)
                    } else {
                        timebase::interpolate(times, &values, &run.time_s)
                    }
                };
                run.signals.insert(*signal, resampled);
            }
        }
        Ok(run)
    }
}

/// Sort a topic's messages by time (files need not be in order across chunks); repeated
/// timestamps are an error unless repair was asked for.
fn sort_topic(data: &mut TopicData, topic: &str, label: &str, repair: bool, notes: &mut Vec<String>) -> Result<()> {
    let sorted = data.time_s.windows(2).all(|w| w[0] < w[1]);
    if sorted {
        return Ok(());
    }
    let mut order: Vec<usize> = (0..data.time_s.len()).collect();
    order.sort_by(|&a, &b| data.time_s[a].total_cmp(&data.time_s[b]));
    let mut keep: Vec<usize> = Vec::with_capacity(order.len());
    for &i in &order {
        if let Some(&prev) = keep.last() {
            if data.time_s[i] == data.time_s[prev] {
                if !repair {
                    return Err(Error::input(
                        label,
                        format!(
                            "topic {topic}: two messages carry the same time {} s; time must increase strictly. Fix the log, or pass --repair-time to keep the first",
                            data.time_s[i]
                        ),
                    ));
                }
                continue;
            }
        }
        keep.push(i);
    }
    let dropped = order.len() - keep.len();
    if dropped > 0 {
        notes.push(format!("{topic}: {dropped} message(s) with a repeated time dropped (--repair-time)"));
    }
    data.time_s = keep.iter().map(|&i| data.time_s[i]).collect();
    for column in data.columns.iter_mut().filter(|c| !c.is_empty()) {
        *column = keep.iter().map(|&i| column[i]).collect();
    }
    Ok(())
}

/// The `brakeval.run` metadata: source, mu (or mu_fl..mu_rr), condition; the rest as tags.
fn run_meta(map: &BTreeMap<String, String>, label: &str) -> Result<crate::run::RunMeta> {
    let mut meta = crate::run::RunMeta::default();
    let bad = |key: &str, value: &str, what: &str| {
        Error::input(label, format!("metadata {RUN_METADATA}: {key} = \"{value}\" {what}"))
    };
    let number = |key: &str, value: &str| -> Result<f64> {
        value
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|k| *k > 0.0 && *k <= 1.5)
            .ok_or_else(|| bad(key, value, "is not a friction coefficient in (0, 1.5]"))
    };
    let mut per_wheel: [Option<f64>; 4] = [None; 4];
    for (key, value) in map {
        match key.as_str() {
            "source" => meta.source = Some(Source::parse(value).ok_or_else(|| bad(key, value, "is neither road nor bench"))?),
            "mu" => meta.mu = Some(SurfaceMu::uniform(number(key, value)?)),
            "condition" => meta.condition = Some(value.clone()),
            k if k.starts_with("mu_") && Wheel::parse(&k[3..]).is_some() => {
                per_wheel[Wheel::parse(&k[3..]).unwrap().index()] = Some(number(key, value)?);
            }
            _ => {
                meta.tags.insert(key.clone(), value.clone());
            }
        }
    }
    if per_wheel.iter().all(Option::is_some) {
        meta.mu = Some(SurfaceMu(per_wheel.map(|m| m.unwrap())));
    } else if per_wheel.iter().any(Option::is_some) {
        return Err(Error::input(label, format!("metadata {RUN_METADATA}: give mu_fl, mu_fr, mu_rl and mu_rr together, or one mu")));
    }
    Ok(meta)
}

// ---- pulling the wanted numbers out of a JSON message without building it ----

struct TreeSeed<'t, 's> {
    tree: &'t FieldTree,
    slots: &'s mut Vec<f64>,
}

impl<'de> DeserializeSeed<'de> for TreeSeed<'_, '_> {
    type Value = ();
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> std::result::Result<(), D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for TreeSeed<'_, '_> {
    type Value = ();
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a JSON object")
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> std::result::Result<(), A::Error> {
        while let Some(found) = map.next_key_seed(KeySeed(self.tree))? {
            match found.map(|i| &self.tree.children[i].1) {
                Some(FieldNode::Leaf(slot)) => {
                    let v = map.next_value_seed(NumberSeed)?;
                    let idx = match slot {
                        Slot::Time => 0,
                        Slot::Signal(k) => k + 1,
                    };
                    self.slots[idx] = v;
                }
                Some(FieldNode::Branch(tree)) => {
                    map.next_value_seed(TreeSeed { tree, slots: &mut *self.slots })?;
                }
                None => {
                    map.next_value::<IgnoredAny>()?;
                }
            }
        }
        Ok(())
    }
}

/// Matches a key against a tree's children without allocating.
struct KeySeed<'t>(&'t FieldTree);

impl<'de> DeserializeSeed<'de> for KeySeed<'_> {
    type Value = Option<usize>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> std::result::Result<Option<usize>, D::Error> {
        d.deserialize_str(self)
    }
}

impl<'de> Visitor<'de> for KeySeed<'_> {
    type Value = Option<usize>;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a field name")
    }
    fn visit_str<E: serde::de::Error>(self, key: &str) -> std::result::Result<Option<usize>, E> {
        Ok(self.0.children.iter().position(|(k, _)| k == key))
    }
}

/// A number (or a boolean as 0/1; null as missing).
struct NumberSeed;

impl<'de> DeserializeSeed<'de> for NumberSeed {
    type Value = f64;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> std::result::Result<f64, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for NumberSeed {
    type Value = f64;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a number")
    }
    fn visit_f64<E>(self, v: f64) -> std::result::Result<f64, E> {
        Ok(v)
    }
    fn visit_i64<E>(self, v: i64) -> std::result::Result<f64, E> {
        Ok(v as f64)
    }
    fn visit_u64<E>(self, v: u64) -> std::result::Result<f64, E> {
        Ok(v as f64)
    }
    fn visit_bool<E>(self, v: bool) -> std::result::Result<f64, E> {
        Ok(if v { 1.0 } else { 0.0 })
    }
    fn visit_unit<E>(self) -> std::result::Result<f64, E> {
        Ok(f64::NAN)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn extract(json: &str, paths: &[&str]) -> Vec<f64> {
        let mut tree = FieldTree::default();
        tree.insert("time_s", Slot::Time);
        for (i, p) in paths.iter().enumerate() {
            tree.insert(p, Slot::Signal(i));
        }
        let mut slots = vec![f64::NAN; paths.len() + 1];
        let mut de = serde_json::Deserializer::from_slice(json.as_bytes());
        TreeSeed { tree: &tree, slots: &mut slots }.deserialize(&mut de).unwrap();
        slots
    }

    #[test]
    fn pulls_nested_fields_and_skips_the_rest() {
        let got = extract(
            r#"{"time_s": 1.5, "skip": {"a": [1, 2, {"b": "x"}]}, "twist": {"linear": {"x": 12.25}}, "on": true, "n": null}"#,
            &["twist.linear.x", "on", "n", "absent"],
        );
        assert_eq!(got[0], 1.5);
        assert_eq!(got[1], 12.25);
        assert_eq!(got[2], 1.0);
        assert!(got[3].is_nan() && got[4].is_nan());
    }

    #[test]
    fn a_string_where_a_number_belongs_is_an_error() {
        let mut tree = FieldTree::default();
        tree.insert("v", Slot::Signal(0));
        let mut slots = vec![f64::NAN; 2];
        let mut de = serde_json::Deserializer::from_slice(br#"{"v": "fast"}"#);
        assert!(TreeSeed { tree: &tree, slots: &mut slots }.deserialize(&mut de).is_err());
    }
}
