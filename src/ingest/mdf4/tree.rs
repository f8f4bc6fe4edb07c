//! The block tree of an MDF4 file as brakeval uses it: the header (HD, with its comment and the
//! file history), and the data groups (DG) with their channel groups (CG), channels (CN),
//! conversions (CC) and sources (SI). Read by [`read`] with the checks of [`super::blocks`].

use std::collections::{HashMap, HashSet};
use std::sync::Arc;

use super::blocks::{
    identification, link_name, short, Block, Fault, Identification, ListWalk, Reader, Source,
};
use super::conversion::Conversion;
use super::xml;

/// Where a channel's or a group's values came from (an SI block).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SourceInfo {
    /// `si_tx_name`: the ECU, bus or tool.
    pub name: String,
    /// `si_tx_path`.
    pub path: String,
    /// `si_type`: 0 other, 1 ECU, 2 bus, 3 I/O, 4 tool, 5 user.
    pub source_type: u8,
    /// `si_bus_type`: 0 none, 1 other, 2 CAN, 3 LIN, 4 MOST, 5 FlexRay, 6 K-Line, 7 Ethernet, 8 USB.
    pub bus_type: u8,
}

/// A channel (CN block).
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    /// Byte offset of the CN block.
    pub offset: u64,
    /// `cn_tx_name`.
    pub name: String,
    /// The unit: `cn_md_unit`, else the conversion's `cc_md_unit` (empty: none given).
    pub unit: String,
    /// `cn_md_comment`.
    pub comment: String,
    /// `cn_si_source`.
    pub source: Option<SourceInfo>,
    /// `cn_type`: 0 data, 1 variable length (VLSD), 2 master, 3 virtual master, 4 sync, 5 maximum
    /// length data, 6 virtual data.
    pub channel_type: u8,
    /// `cn_sync_type`: 0 none, 1 time, 2 angle, 3 distance, 4 index.
    pub sync_type: u8,
    /// `cn_data_type`: 0/1 unsigned LE/BE, 2/3 signed LE/BE, 4/5 float LE/BE, 6–16 strings,
    /// byte arrays and others.
    pub data_type: u8,
    /// `cn_bit_offset`, 0–7.
    pub bit_offset: u8,
    /// `cn_byte_offset`, from the start of the record's data (after the record ID).
    pub byte_offset: u32,
    /// `cn_bit_count`.
    pub bit_count: u32,
    /// `cn_flags`.
    pub flags: u32,
    /// `cn_inval_bit_pos`: the invalidation bit, counted from the first invalidation byte.
    pub inval_bit_pos: u32,
    /// `cn_cc_conversion` (`None`: identity); shared by the channels that name the same CC block.
    pub conversion: Option<Arc<Conversion>>,
    /// The channel has a composition (`cn_composition`: a structure or an array), which brakeval
    /// does not read.
    pub composed: bool,
}

impl Channel {
    /// `cn_flags` bit 0: every value of the channel is invalid.
    pub fn all_invalid(&self) -> bool {
        self.flags & 1 != 0
    }

    /// `cn_flags` bit 1: the invalidation bit is used.
    pub fn has_invalidation_bit(&self) -> bool {
        self.flags & 2 != 0
    }

    /// A master channel (real or virtual).
    pub fn is_master(&self) -> bool {
        matches!(self.channel_type, 2 | 3)
    }
}

/// A channel group (CG block): channels sampled together, one record per sample.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelGroup {
    /// Byte offset of the CG block.
    pub offset: u64,
    /// `cg_record_id`: the ID of its records in an unsorted data group.
    pub record_id: u64,
    /// `cg_cycle_count`: how many records (samples) it has.
    pub cycle_count: u64,
    /// `cg_flags`: bit 0 variable-length signal data (VLSD), bit 3 remote master.
    pub flags: u16,
    /// `cg_data_bytes`: the record's data bytes (after the record ID).
    pub data_bytes: u32,
    /// `cg_inval_bytes`: the invalidation bytes after the data bytes.
    pub inval_bytes: u32,
    /// `cg_tx_acq_name` (empty: none given).
    pub acq_name: String,
    /// `cg_si_acq_source`.
    pub source: Option<SourceInfo>,
    /// `cg_md_comment`.
    pub comment: String,
    /// The channels, in the order of the CN list.
    pub channels: Vec<Channel>,
}

impl ChannelGroup {
    /// A group of variable-length signal data (the values of a VLSD channel of another group).
    pub fn is_vlsd(&self) -> bool {
        self.flags & 1 != 0
    }

    /// A group whose master channel lies in another group (MDF 4.2 remote master).
    pub fn has_remote_master(&self) -> bool {
        self.flags & 8 != 0
    }

    /// Bytes of one record after its record ID.
    pub fn record_bytes(&self) -> u64 {
        self.data_bytes as u64 + self.inval_bytes as u64
    }

    /// The master channel: the first master that is a time master, else the first master.
    pub fn master(&self) -> Option<&Channel> {
        self.channels
            .iter()
            .find(|c| c.is_master() && c.sync_type == 1)
            .or_else(|| self.channels.iter().find(|c| c.is_master()))
    }

    /// Its name for messages: the acquisition name, else its source's name, else its place.
    pub fn label(&self, dg: usize, cg: usize) -> String {
        if !self.acq_name.is_empty() {
            return format!("\"{}\"", self.acq_name);
        }
        match &self.source {
            Some(s) if !s.name.is_empty() => format!("\"{}\" (source)", s.name),
            _ => format!("#{dg}.{cg} (data group {dg}, channel group {cg})"),
        }
    }

    /// The names a mapping's `group` may give: the acquisition name and the source's name.
    pub fn names(&self) -> Vec<&str> {
        let mut names = Vec::new();
        if !self.acq_name.is_empty() {
            names.push(self.acq_name.as_str());
        }
        if let Some(s) = &self.source {
            if !s.name.is_empty() {
                names.push(s.name.as_str());
            }
        }
        names
    }
}

/// A data group (DG block): one block of data holding the records of its channel groups.
#[derive(Debug, Clone, PartialEq)]
pub struct DataGroup {
    /// Byte offset of the DG block.
    pub offset: u64,
    /// `dg_rec_id_size`: 0 (sorted: one channel group), 1, 2, 4 or 8 bytes of record ID.
    pub record_id_bytes: u8,
    /// `dg_data`: the first data block (DT, DZ, DL, HL), 0 when there is no data.
    pub data: u64,
    /// The channel groups, in the order of the CG list.
    pub channel_groups: Vec<ChannelGroup>,
}

/// One entry of the file history (FH block).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct History {
    /// `fh_time_ns`: when, ns since 1970-01-01 UTC.
    pub time_ns: u64,
    /// `<tool_id>` of its comment.
    pub tool_id: String,
    /// `<tool_vendor>`.
    pub tool_vendor: String,
    /// `<tool_version>`.
    pub tool_version: String,
    /// `<user_name>`.
    pub user_name: String,
    /// `<TX>`: what was done.
    pub text: String,
}

/// The file header (HD block).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Header {
    /// `hd_start_time_ns`: start of the recording, ns since 1970-01-01 UTC (or local time when
    /// `time_flags` bit 0 says so).
    pub start_time_ns: u64,
    /// `hd_tz_offset_min`, `hd_dst_offset_min`: the local time zone, minutes.
    pub tz_offset_min: i16,
    /// See `tz_offset_min`.
    pub dst_offset_min: i16,
    /// `hd_time_flags`: bit 0 local time, bit 1 the offsets are valid.
    pub time_flags: u8,
    /// The comment's text (`<TX>` of `<HDcomment>`).
    pub comment: String,
    /// The comment's `<common_properties>`: author, department, project, subject, ...
    pub properties: Vec<(String, String)>,
    /// The file history, oldest first.
    pub history: Vec<History>,
}

/// A whole MDF4 file's structure.
#[derive(Debug, Clone, PartialEq)]
pub struct MdfFile {
    /// The ID block.
    pub id: Identification,
    /// The HD block.
    pub header: Header,
    /// The data groups, in the order of the DG list.
    pub data_groups: Vec<DataGroup>,
}

/// Caches of blocks that several others may share, and the blocks of every list walked.
#[derive(Default)]
struct Shared {
    conversions: HashMap<u64, Arc<Conversion>>,
    sources: HashMap<u64, SourceInfo>,
    in_lists: HashSet<u64>,
}

/// Properties of the header's comment kept as the run's tags.
const MAX_PROPERTIES: usize = 256;

/// File history entries whose comments are read (the first is the file's writer).
const HISTORY_READ: usize = 16;

fn from(block: &Block, link: usize) -> String {
    format!(
        "the link {} of {}",
        link_name(block.header.kind, link),
        block.header.describe()
    )
}

/// Read the ID block, the header and every DG, CG, CN, CC and SI block.
pub fn read<S: Source>(reader: &mut Reader<S>) -> Result<MdfFile, Fault> {
    let id = identification(reader)?;
    let hd = reader.block(
        64,
        &[b"HD"],
        "the file header (HD block), which follows the ID block",
    )?;
    hd.need(14, "the header's start time")?;
    let mut header = Header {
        start_time_ns: hd.u64(0),
        tz_offset_min: hd.i16(8),
        dst_offset_min: hd.i16(10),
        time_flags: hd.u8(12),
        ..Default::default()
    };
    let (comment, is_md) = reader.xml(hd.header.link(5), &from(&hd, 5))?;
    // Metadata for the run's tags: kept short, and no more than a few hundred entries.
    if is_md {
        header.comment = short(xml::element_text(&comment, "TX").unwrap_or_default());
        header.properties = xml::properties(&comment)
            .into_iter()
            .take(MAX_PROPERTIES)
            .map(|(k, v)| (short(k), short(v)))
            .collect();
    } else {
        header.comment = short(comment.trim().to_string());
    }
    let mut shared = Shared::default();
    header.history = history(reader, &hd, &mut shared.in_lists)?;

    let mut data_groups = Vec::new();
    let mut walk = ListWalk::new("DG list");
    let (mut next, mut came_from) = (hd.header.link(0), from(&hd, 0));
    while next != 0 {
        walk.visit(next, &came_from, &mut shared.in_lists)?;
        let dg = reader.block(next, &[b"DG"], &came_from)?;
        dg.need(1, "the record ID size")?;
        let record_id_bytes = dg.u8(0);
        if !matches!(record_id_bytes, 0 | 1 | 2 | 4 | 8) {
            return Err(format!(
                "{}: its record ID size is {record_id_bytes} bytes; MDF4 allows 0, 1, 2, 4 or 8; the file is damaged",
                dg.header.describe()
            ));
        }
        let channel_groups = channel_groups(reader, &dg, &mut shared)?;
        data_groups.push(DataGroup {
            offset: next,
            record_id_bytes,
            data: dg.header.link(2),
            channel_groups,
        });
        came_from = from(&dg, 0);
        next = dg.header.link(0);
    }
    Ok(MdfFile {
        id,
        header,
        data_groups,
    })
}

fn history<S: Source>(
    reader: &mut Reader<S>,
    hd: &Block,
    in_lists: &mut HashSet<u64>,
) -> Result<Vec<History>, Fault> {
    let mut out = Vec::new();
    let mut walk = ListWalk::new("FH list (file history)");
    let (mut next, mut came_from) = (hd.header.link(1), from(hd, 1));
    while next != 0 {
        walk.visit(next, &came_from, in_lists)?;
        let fh = reader.block(next, &[b"FH"], &came_from)?;
        let (comment, _) = if out.len() < HISTORY_READ {
            reader.xml(fh.header.link(1), &from(&fh, 1))?
        } else {
            Default::default()
        };
        let field = |tag: &str| short(xml::element_text(&comment, tag).unwrap_or_default());
        out.push(History {
            time_ns: fh.u64(0),
            tool_id: field("tool_id"),
            tool_vendor: field("tool_vendor"),
            tool_version: field("tool_version"),
            user_name: field("user_name"),
            text: field("TX"),
        });
        came_from = from(&fh, 0);
        next = fh.header.link(0);
    }
    Ok(out)
}

fn channel_groups<S: Source>(
    reader: &mut Reader<S>,
    dg: &Block,
    shared: &mut Shared,
) -> Result<Vec<ChannelGroup>, Fault> {
    let mut out = Vec::new();
    let mut walk = ListWalk::new("CG list");
    let (mut next, mut came_from) = (dg.header.link(1), from(dg, 1));
    while next != 0 {
        walk.visit(next, &came_from, &mut shared.in_lists)?;
        let cg = reader.block(next, &[b"CG"], &came_from)?;
        cg.need(32, "the record layout")?;
        let acq_name = reader.text(cg.header.link(2), &from(&cg, 2))?;
        let source = source(reader, cg.header.link(3), &from(&cg, 3), shared)?;
        let comment = reader.text(cg.header.link(5), &from(&cg, 5))?;
        let channels = channels(reader, &cg, shared)?;
        out.push(ChannelGroup {
            offset: next,
            record_id: cg.u64(0),
            cycle_count: cg.u64(8),
            flags: cg.u16(16),
            data_bytes: cg.u32(24),
            inval_bytes: cg.u32(28),
            acq_name,
            source,
            comment,
            channels,
        });
        came_from = from(&cg, 0);
        next = cg.header.link(0);
    }
    Ok(out)
}

fn channels<S: Source>(
    reader: &mut Reader<S>,
    cg: &Block,
    shared: &mut Shared,
) -> Result<Vec<Channel>, Fault> {
    let mut out = Vec::new();
    let mut walk = ListWalk::new("CN list");
    let (mut next, mut came_from) = (cg.header.link(1), from(cg, 1));
    while next != 0 {
        walk.visit(next, &came_from, &mut shared.in_lists)?;
        let cn = reader.block(next, &[b"CN"], &came_from)?;
        cn.need(24, "the channel's type and place in the record")?;
        let name = reader.text(cn.header.link(2), &from(&cn, 2))?;
        let source = source(reader, cn.header.link(3), &from(&cn, 3), shared)?;
        let conversion = conversion(reader, cn.header.link(4), &from(&cn, 4), shared)?;
        let mut unit = reader.text(cn.header.link(6), &from(&cn, 6))?;
        if unit.is_empty() {
            unit = conversion
                .as_ref()
                .map(|c| c.unit.clone())
                .unwrap_or_default();
        }
        let comment = reader.text(cn.header.link(7), &from(&cn, 7))?;
        out.push(Channel {
            offset: next,
            name,
            unit,
            comment,
            source,
            channel_type: cn.u8(0),
            sync_type: cn.u8(1),
            data_type: cn.u8(2),
            bit_offset: cn.u8(3),
            byte_offset: cn.u32(4),
            bit_count: cn.u32(8),
            flags: cn.u32(12),
            inval_bit_pos: cn.u32(16),
            conversion,
            composed: cn.header.link(1) != 0,
        });
        came_from = from(&cn, 0);
        next = cn.header.link(0);
    }
    Ok(out)
}

fn source<S: Source>(
    reader: &mut Reader<S>,
    link: u64,
    came_from: &str,
    shared: &mut Shared,
) -> Result<Option<SourceInfo>, Fault> {
    if link == 0 {
        return Ok(None);
    }
    if let Some(s) = shared.sources.get(&link) {
        return Ok(Some(s.clone()));
    }
    let si = reader.block(link, &[b"SI"], came_from)?;
    let info = SourceInfo {
        name: reader.text(si.header.link(0), &from(&si, 0))?,
        path: reader.text(si.header.link(1), &from(&si, 1))?,
        source_type: si.u8(0),
        bus_type: si.u8(1),
    };
    shared.sources.insert(link, info.clone());
    Ok(Some(info))
}

fn conversion<S: Source>(
    reader: &mut Reader<S>,
    link: u64,
    came_from: &str,
    shared: &mut Shared,
) -> Result<Option<Arc<Conversion>>, Fault> {
    if link == 0 {
        return Ok(None);
    }
    if let Some(c) = shared.conversions.get(&link) {
        return Ok(Some(c.clone()));
    }
    let cc = reader.block(link, &[b"CC"], came_from)?;
    cc.need(24, "the conversion's type and parameter count")?;
    let val_count = cc.u16(6) as usize;
    cc.need(24 + 8 * val_count, &format!("its {val_count} parameters"))?;
    let values = (0..val_count).map(|i| cc.f64(24 + 8 * i)).collect();
    let conversion = Arc::new(Conversion {
        offset: link,
        cc_type: cc.u8(0),
        values,
        unit: reader.text(cc.header.link(1), &from(&cc, 1))?,
        name: reader.text(cc.header.link(0), &from(&cc, 0))?,
    });
    shared.conversions.insert(link, conversion.clone());
    Ok(Some(conversion))
}
