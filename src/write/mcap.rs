//! A run as MCAP with JSON messages on the canonical topics (DESIGN §3), which Foxglove opens and
//! plots as is and which `metrics` reads without a mapping file.

use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::path::Path;

use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions};

use crate::error::Result;
use crate::ingest::mcap::{default_topic, RUN_METADATA};
use crate::run::{Quantity, Run, Signal};
use crate::write::csv::push_number;

/// Chunk compression of a written MCAP.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ChunkCompression {
    Zstd,
    Lz4,
    None,
}

#[derive(Debug, Clone, Copy)]
pub struct McapOptions {
    pub compression: ChunkCompression,
    pub chunk_size: u64,
}

impl Default for McapOptions {
    fn default() -> Self {
        McapOptions { compression: ChunkCompression::Zstd, chunk_size: 1 << 20 }
    }
}

/// The topics a run's signals go to, in a fixed order, each with its signals.
/// Exact trigger times are written as extra `/brake` messages between the sampled ones; a run
/// with several stops also needs its sampled `brake_trigger`, so that each edge rises from 0.
fn topics(run: &Run) -> Vec<(&'static str, Vec<Signal>)> {
    let mut out: Vec<(&'static str, Vec<Signal>)> = Vec::new();
    for &signal in run.signals.keys() {
        let topic = default_topic(signal);
        match out.iter_mut().find(|(t, _)| *t == topic) {
            Some((_, list)) => list.push(signal),
            None => out.push((topic, vec![signal])),
        }
    }
    if !run.trigger_events_s.is_empty() && !out.iter().any(|(t, _)| *t == "/brake") {
        out.push(("/brake", Vec::new()));
    }
    out
}

fn schema_json(name: &str, signals: &[Signal]) -> String {
    let mut props = String::from(r#""time_s":{"type":"number","description":"time, s"}"#);
    for s in signals {
        let ty = if s.quantity() == Quantity::Binary { "integer" } else { "number" };
        props.push_str(&format!(r#","{}":{{"type":"{ty}"}}"#, s.canonical()));
    }
    if name == "brakeval.Brake" && !signals.contains(&Signal::BrakeTrigger) {
        props.push_str(r#","brake_trigger":{"type":"integer"}"#);
    }
    format!(r#"{{"title":"{name}","type":"object","properties":{{{props}}},"required":["time_s"]}}"#)
}

fn schema_name(topic: &str) -> &'static str {
    match topic {
        "/vehicle" => "brakeval.Vehicle",
        "/wheels" => "brakeval.Wheels",
        "/bench/drums" => "brakeval.Drums",
        _ => "brakeval.Brake",
    }
}

/// The run's metadata as the `brakeval.run` record.
fn metadata(run: &Run) -> BTreeMap<String, String> {
    let mut m = run.meta.tags.clone();
    if let Some(source) = run.meta.source {
        m.insert("source".into(), source.name().into());
    }
    if let Some(mu) = run.meta.mu {
        match mu.uniform_value() {
            Some(k) => {
                m.insert("mu".into(), k.to_string());
            }
            None => {
                for w in crate::run::Wheel::ALL {
                    m.insert(format!("mu_{w}"), mu.0[w.index()].to_string());
                }
            }
        }
    }
    if let Some(c) = &run.meta.condition {
        m.insert("condition".into(), c.clone());
    }
    m
}

pub fn write(run: &Run, path: &Path, options: McapOptions) -> Result<()> {
    super::atomic_write(path, |w| {
        let mut seekable = std::io::Cursor::new(Vec::new());
        write_to(run, &mut seekable, options).map_err(std::io::Error::other)?;
        w.write_all(seekable.get_ref())
    })
}

pub fn write_to<W: Write + Seek>(run: &Run, w: W, options: McapOptions) -> std::result::Result<(), mcap::McapError> {
    let compression = match options.compression {
        ChunkCompression::Zstd => Some(Compression::Zstd),
        ChunkCompression::Lz4 => Some(Compression::Lz4),
        ChunkCompression::None => None,
    };
    let mut writer = WriteOptions::new()
        .compression(compression)
        .chunk_size(Some(options.chunk_size))
        .profile("")
        .library(concat!("brakeval ", env!("CARGO_PKG_VERSION")))
        .create(w)?;
    let plan = topics(run);
    let mut channels = Vec::new();
    for (topic, signals) in &plan {
        let name = schema_name(topic);
        let schema = writer.add_schema(name, "jsonschema", schema_json(name, signals).as_bytes())?;
        channels.push(writer.add_channel(schema, topic, "json", &BTreeMap::new())?);
    }
    // Extra channels: the ABS state on /abs, anything else on /sim.
    let mut extra_plan: Vec<(&'static str, Vec<&String>)> = Vec::new();
    for name in run.extra.keys() {
        let topic = if name.starts_with("abs_") { "/abs" } else { "/sim" };
        match extra_plan.iter_mut().find(|(t, _)| *t == topic) {
            Some((_, list)) => list.push(name),
            None => extra_plan.push((topic, vec![name])),
        }
    }
    let mut extra_channels = Vec::new();
    for (topic, names) in &extra_plan {
        let mut props = String::from(r#""time_s":{"type":"number"}"#);
        for n in names {
            props.push_str(&format!(r#","{n}":{{"type":"number"}}"#));
        }
        let title = if *topic == "/abs" { "brakeval.Abs" } else { "brakeval.Sim" };
        let schema_text = format!(r#"{{"title":"{title}","type":"object","properties":{{{props}}},"required":["time_s"]}}"#);
        let schema = writer.add_schema(title, "jsonschema", schema_text.as_bytes())?;
        extra_channels.push(writer.add_channel(schema, topic, "json", &BTreeMap::new())?);
    }
    writer.write_metadata(&Metadata { name: RUN_METADATA.into(), metadata: metadata(run) })?;

    let brake_channel = plan.iter().position(|(t, _)| *t == "/brake").map(|i| channels[i]);
    let mut events = run.trigger_events_s.iter().copied().peekable();
    let mut sequence = 0u32;
    let mut text = String::with_capacity(512);
    let mut emit = |writer: &mut mcap::Writer<W>, channel: u16, t: f64, text: &str| {
        sequence += 1;
        let ns = (t * 1e9).round().max(0.0) as u64;
        let header = MessageHeader { channel_id: channel, sequence, log_time: ns, publish_time: ns };
        writer.write_to_known_channel(&header, text.as_bytes())
    };
    for (i, &t) in run.time_s.iter().enumerate() {
        // A trigger edge between samples gets a /brake message of its own, at its own time.
        while let (Some(e), Some(channel)) = (events.peek().copied(), brake_channel) {
            if e > t {
                break;
            }
            events.next();
            if e < t {
                text.clear();
                text.push_str(r#"{"time_s":"#);
                push_number(&mut text, e);
                text.push_str(r#","brake_trigger":1}"#);
                emit(&mut writer, channel, e, &text)?;
            }
        }
        for ((_, signals), &channel) in plan.iter().zip(&channels) {
            if signals.is_empty() {
                continue;
            }
            text.clear();
            text.push_str(r#"{"time_s":"#);
            push_number(&mut text, t);
            for s in signals {
                let v = run.signals[s][i];
                text.push_str(",\"");
                text.push_str(&s.canonical());
                text.push_str("\":");
                if !v.is_finite() {
                    text.push_str("null");
                } else if s.quantity() == Quantity::Binary {
                    text.push_str(if v >= 0.5 { "1" } else { "0" });
                } else {
                    push_number(&mut text, v);
                }
            }
            text.push('}');
            emit(&mut writer, channel, t, &text)?;
        }
        for ((_, names), &channel) in extra_plan.iter().zip(&extra_channels) {
            text.clear();
            text.push_str(r#"{"time_s":"#);
            push_number(&mut text, t);
            for n in names {
                text.push_str(",\"");
                text.push_str(n);
                text.push_str("\":");
                let v = run.extra[*n][i];
                if v.is_finite() {
                    push_number(&mut text, v);
                } else {
                    text.push_str("null");
                }
            }
            text.push('}');
            emit(&mut writer, channel, t, &text)?;
        }
    }
    writer.finish()?;
    Ok(())
}
