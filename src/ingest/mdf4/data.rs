//! The records of a data group: its data blocks (DT; DZ, deflated or transposed and deflated; DL
//! lists of them; HL headers of DL lists), walked in order as one stream of records, and the
//! channels' values decoded from them column by column.
//!
//! Memory holds one piece of the stream at a time (a DT block is read in pieces of about
//! [`PIECE_BYTES`]; a DZ block is inflated whole, up to [`MAX_DZ_BYTES`]) and the decoded columns.
//! A sorted data group (one channel group, no record IDs) is decoded straight from each piece; an
//! unsorted one (record IDs of 1, 2, 4 or 8 bytes, several channel groups) has its records sorted
//! into a small buffer per channel group first. Records of variable-length signal data (VLSD
//! groups) are stepped over. A transposed DZ block of a sorted group that starts on a record
//! (asammdf's usual case) is decoded as it is: each channel from its own byte columns, put back
//! in record order a cache-sized tile at a time ([`decode_transposed`]), so the block is never
//! untransposed whole; any other transposed block is untransposed first.

use std::collections::HashSet;

use super::blocks::{link_name, BlockHeader, DataRanges, Fault, ListWalk, Reader, Source};
use super::tree::{Channel, ChannelGroup, DataGroup};

/// A DZ block may inflate to this many bytes at most (writers use a few MiB).
pub const MAX_DZ_BYTES: u64 = 32 << 20;
/// A record (of one channel group) may be this long at most.
pub const MAX_RECORD_BYTES: u64 = 16 << 20;
/// DT blocks are read in pieces of about this many bytes.
pub const PIECE_BYTES: u64 = 1 << 20;
/// Records of an unsorted group are decoded in batches of about this many bytes.
const BATCH_BYTES: usize = 1 << 20;

/// One data block of a data group's record stream.
#[derive(Debug, Clone)]
pub struct DataBlock {
    /// The block's header.
    pub header: BlockHeader,
    /// Where its bytes are: the data section of a DT, the compressed data of a DZ.
    pub data_offset: u64,
    /// How many bytes there are (compressed, for a DZ).
    pub data_len: u64,
    /// For a DZ: the inflated length, and the number of columns of the transposition (`None`:
    /// deflate only).
    pub zipped: Option<(u64, Option<u32>)>,
}

impl DataBlock {
    /// The bytes of the record stream it holds (inflated, for a DZ).
    pub fn stream_len(&self) -> u64 {
        self.zipped.map_or(self.data_len, |(org, _)| org)
    }
}

/// The data blocks of a data group, in stream order. `seen` holds every data block met so far in
/// the file: a block that two lists (or one list twice) name, or that overlaps another, is
/// refused, so that no data is read twice and a small file cannot make the reader go over the
/// same bytes without end.
pub fn data_blocks<S: Source>(
    reader: &mut Reader<S>,
    dg: &DataGroup,
    seen: &mut DataRanges,
) -> Result<Vec<DataBlock>, Fault> {
    let mut out = Vec::new();
    if dg.data == 0 {
        return Ok(out);
    }
    let from = format!(
        "the link dg_data of the DG block at byte offset {}",
        dg.offset
    );
    let first = reader.header(
        dg.data,
        &[
            b"DT", b"DZ", b"DL", b"HL", b"DV", b"DI", b"RD", b"RV", b"RI", b"SD",
        ],
        &from,
    )?;
    match &first.kind {
        b"DT" | b"DZ" => out.push(leaf(reader, first, seen)?),
        b"DL" => list(reader, first, &from, seen, &mut out)?,
        b"HL" => {
            seen.admit(&first)?;
            let dl_from = format!("the link hl_dl_first of {}", first.describe());
            if first.link(0) != 0 {
                let dl = reader.header(first.link(0), &[b"DL"], &dl_from)?;
                list(reader, dl, &dl_from, seen, &mut out)?;
            }
        }
        other => {
            return Err(format!(
                "{from} points to a {} block: column-oriented and reduction data (DV, DI, RD, RV, RI) and signal data as the records of a group are not read (brakeval reads DT, DZ, DL and HL); the file may be MDF 4.2 column storage",
                String::from_utf8_lossy(other)
            ))
        }
    }
    Ok(out)
}

/// A DL list (and the DLs after it) and its DT or DZ blocks.
fn list<S: Source>(
    reader: &mut Reader<S>,
    first: BlockHeader,
    from: &str,
    seen: &mut DataRanges,
    out: &mut Vec<DataBlock>,
) -> Result<(), Fault> {
    let mut walk = ListWalk::new("DL list");
    let mut in_list = HashSet::new();
    walk.visit(first.offset, from, &mut in_list)?;
    let mut dl = first;
    loop {
        seen.admit(&dl)?;
        for (i, &link) in dl.links.iter().enumerate().skip(1) {
            if link == 0 {
                continue;
            }
            let from = format!("the link {} of {}", link_name(dl.kind, i), dl.describe());
            let block = reader.header(link, &[b"DT", b"DZ"], &from)?;
            out.push(leaf(reader, block, seen)?);
        }
        let next = dl.link(0);
        if next == 0 {
            return Ok(());
        }
        let from = format!("the link dl_dl_next of {}", dl.describe());
        walk.visit(next, &from, &mut in_list)?;
        dl = reader.header(next, &[b"DL"], &from)?;
    }
}

/// A DT or DZ block, checked.
fn leaf<S: Source>(
    reader: &mut Reader<S>,
    header: BlockHeader,
    seen: &mut DataRanges,
) -> Result<DataBlock, Fault> {
    seen.admit(&header)?;
    if &header.kind == b"DT" {
        return Ok(DataBlock {
            data_offset: header.data_offset(),
            data_len: header.data_len(),
            zipped: None,
            header,
        });
    }
    // DZ: original block type (2), zip type, reserved, zip parameter (u32), original length
    // (u64), compressed length (u64), then the compressed bytes.
    let describe = header.describe();
    if header.data_len() < 24 {
        return Err(format!(
            "{describe} is too short for a DZ block's fields ({} bytes); the file is damaged",
            header.length
        ));
    }
    let mut fields = [0u8; 24];
    reader.read_exact_at(header.data_offset(), &mut fields, &describe)?;
    let org_type = [fields[0], fields[1]];
    let zip_type = fields[2];
    let zip_parameter = u32::from_le_bytes(fields[4..8].try_into().expect("4 bytes"));
    let org_len = u64::from_le_bytes(fields[8..16].try_into().expect("8 bytes"));
    let zipped_len = u64::from_le_bytes(fields[16..24].try_into().expect("8 bytes"));
    if &org_type != b"DT" {
        return Err(format!(
            "{describe} holds a compressed {} block where the records of a data group (a DT block) belong; the file is damaged",
            String::from_utf8_lossy(&org_type)
        ));
    }
    // Deflate adds a few bytes per 64 KiB to what it cannot compress, no more. (Saturating: an
    // inflated length near 2^64 is refused below, by the DZ limit.)
    if zipped_len > org_len.saturating_add(org_len / 64).saturating_add(4096) {
        return Err(format!("{describe} claims {zipped_len} compressed bytes for {org_len} inflated ones; the file is damaged"));
    }
    if zipped_len > header.data_len() - 24 {
        return Err(format!(
            "{describe} claims {zipped_len} compressed bytes, but the block holds only {}; the file is damaged",
            header.data_len() - 24
        ));
    }
    if org_len > MAX_DZ_BYTES {
        return Err(format!(
            "{describe} claims to inflate to {org_len} bytes, more than brakeval accepts for one DZ block ({} MiB); the file is damaged",
            MAX_DZ_BYTES >> 20
        ));
    }
    let transposed = match zip_type {
        0 => None,
        1 if zip_parameter > 0 => Some(zip_parameter),
        1 => return Err(format!("{describe} is transposed over 0 columns (dz_zip_parameter 0); the file is damaged")),
        t => return Err(format!("{describe} uses compression {t}; brakeval reads 0 (deflate) and 1 (transposition and deflate)")),
    };
    Ok(DataBlock {
        data_offset: header.data_offset() + 24,
        data_len: zipped_len,
        zipped: Some((org_len, transposed)),
        header,
    })
}

/// The buffers a data group's blocks are read in, kept from block to block: the pages of fresh
/// ones cost more than the inflating, and so does zeroing them again for every block.
#[derive(Default)]
struct Inflating {
    /// A DZ block's compressed bytes.
    zipped: Vec<u8>,
    /// What it inflates to. Its length is kept between blocks (only the bytes a block inflates to
    /// are read), so that growing it zeroes only the new bytes.
    inflated: Vec<u8>,
    /// Records put back in order, for transposed blocks that cannot be decoded as they are; a
    /// piece of a DT block.
    records: Vec<u8>,
}

/// Inflate a DZ block: to exactly the length it states, never more. The bytes as the block holds
/// them (still transposed, for a transposed block).
fn inflate<'b, S: Source>(
    reader: &Reader<S>,
    block: &DataBlock,
    zipped: &mut Vec<u8>,
    out: &'b mut Vec<u8>,
) -> Result<&'b [u8], Fault> {
    let describe = block.header.describe();
    let Some((org_len, _)) = block.zipped else {
        return Err(format!("{describe} is not a DZ block"));
    };
    zipped.resize(block.data_len as usize, 0);
    reader.read_exact_at(block.data_offset, zipped, &describe)?;
    // One byte more than the block states, to tell a block that inflates to more. Room is given
    // as the output grows, from what the compressed data can plausibly expand to, whatever the
    // block claims.
    let most = org_len as usize + 1;
    let mut room = most.min(block.data_len.saturating_mul(64).saturating_add(4096) as usize);
    let mut inflater = flate2::Decompress::new(true);
    let ended = loop {
        if out.len() < room {
            out.resize(room, 0);
        }
        let (read, written) = (inflater.total_in() as usize, inflater.total_out() as usize);
        let status = inflater
            .decompress(
                &zipped[read..],
                &mut out[written..room],
                flate2::FlushDecompress::Finish,
            )
            .map_err(|e| format!("{describe}: deflate failed: {e}; the block is damaged"))?;
        let full = inflater.total_out() as usize == room;
        match status {
            flate2::Status::StreamEnd => break true,
            _ if full && room < most => room = room.saturating_mul(2).min(most),
            _ => break false,
        }
    };
    let len = inflater.total_out();
    if len > org_len {
        return Err(format!(
            "{describe} inflates to more than the {org_len} bytes it states; the block is damaged"
        ));
    }
    if len < org_len {
        return Err(format!(
            "{describe} inflates to {len} bytes, but states {org_len}; the block is damaged"
        ));
    }
    if !ended {
        return Err(format!("{describe}: deflate failed: the compressed data ends before its stream does; the block is damaged"));
    }
    Ok(&out[..len as usize])
}

/// Undo the transposition of a DZ block: the first `rows × columns` bytes were written column by
/// column (`rows` = length / columns); the bytes after them are as they were.
pub fn untranspose(bytes: &[u8], columns: usize) -> Vec<u8> {
    let mut out = Vec::new();
    untranspose_into(bytes, columns, &mut out);
    out
}

/// [`untranspose`] into `out`, whose room is kept.
fn untranspose_into(bytes: &[u8], columns: usize, out: &mut Vec<u8>) {
    let rows = bytes.len() / columns.max(1);
    let whole = rows * columns;
    if rows <= 1 {
        out.clear();
        out.extend_from_slice(bytes);
        return;
    }
    // Every byte is written below: what the buffer held is not zeroed again.
    out.resize(bytes.len(), 0);
    // In tiles of rows, so that the records written stay in the cache while every column's bytes
    // for them are put in (column by column over the whole block, each write would miss it).
    const TILE_ROWS: usize = 256;
    for first in (0..rows).step_by(TILE_ROWS) {
        let last = (first + TILE_ROWS).min(rows);
        let tile = &mut out[first * columns..last * columns];
        for c in 0..columns {
            let column = &bytes[c * rows + first..c * rows + last];
            for (record, &b) in tile.chunks_exact_mut(columns).zip(column) {
                record[c] = b;
            }
        }
    }
    out[whole..].copy_from_slice(&bytes[whole..]);
}

/// How a channel's raw value lies in its record.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Layout {
    /// Unsigned integers of 8, 16, 32, 64 bits on byte boundaries; `true`: big-endian.
    U8,
    /// See [`Layout::U8`].
    U16(bool),
    /// See [`Layout::U8`].
    U32(bool),
    /// See [`Layout::U8`].
    U64(bool),
    /// Signed integers of 8, 16, 32, 64 bits on byte boundaries; `true`: big-endian.
    I8,
    /// See [`Layout::I8`].
    I16(bool),
    /// See [`Layout::I8`].
    I32(bool),
    /// See [`Layout::I8`].
    I64(bool),
    /// IEEE 754 half, single and double precision; `true`: big-endian.
    F16(bool),
    /// See [`Layout::F16`].
    F32(bool),
    /// See [`Layout::F16`].
    F64(bool),
    /// An integer of any bit offset and length (up to 64 bits): `bytes` bytes read as one number
    /// (little- or big-endian), shifted right by `bit_offset`, `bit_count` bits kept.
    Bits {
        /// The bytes are a big-endian number.
        big_endian: bool,
        /// Two's complement.
        signed: bool,
        /// 0–7.
        bit_offset: u32,
        /// 1–64.
        bit_count: u32,
        /// ⌈(bit_offset + bit_count) / 8⌉, at most 9.
        bytes: usize,
    },
    /// A virtual channel: the record's index.
    Index,
}

impl Layout {
    /// Bytes the value takes in the record.
    pub fn bytes(self) -> usize {
        match self {
            Layout::U8 | Layout::I8 => 1,
            Layout::U16(_) | Layout::I16(_) | Layout::F16(_) => 2,
            Layout::U32(_) | Layout::I32(_) | Layout::F32(_) => 4,
            Layout::U64(_) | Layout::I64(_) | Layout::F64(_) => 8,
            Layout::Bits { bytes, .. } => bytes,
            Layout::Index => 0,
        }
    }
}

/// What `cn_data_type` is, for messages.
pub fn data_type_name(data_type: u8) -> &'static str {
    match data_type {
        0 => "unsigned integer, little-endian",
        1 => "unsigned integer, big-endian",
        2 => "signed integer, little-endian",
        3 => "signed integer, big-endian",
        4 => "float, little-endian",
        5 => "float, big-endian",
        6 => "string (ISO-8859-1)",
        7 => "string (UTF-8)",
        8 => "string (UTF-16 LE)",
        9 => "string (UTF-16 BE)",
        10 => "byte array",
        11 => "MIME sample",
        12 => "MIME stream",
        13 => "CANopen date",
        14 => "CANopen time",
        15 => "complex number, little-endian",
        16 => "complex number, big-endian",
        _ => "unknown",
    }
}

/// Where and how one column is decoded from a record (without its record ID).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColumnSpec {
    /// Byte offset of the value in the record.
    pub start: usize,
    /// Its layout.
    pub layout: Layout,
    /// The invalidation bit: the byte of the record and the bit's mask.
    pub invalidation: Option<(usize, u8)>,
}

/// How `channel` of `group` is decoded, or why it cannot be.
pub fn column_spec(channel: &Channel, group: &ChannelGroup) -> Result<ColumnSpec, String> {
    let record = group.data_bytes as u64;
    let invalidation = if channel.has_invalidation_bit() && group.inval_bytes > 0 {
        let byte = record + (channel.inval_bit_pos / 8) as u64;
        if byte >= group.record_bytes() {
            return Err(format!(
                "its invalidation bit {} lies past the {} invalidation bytes of its record",
                channel.inval_bit_pos, group.inval_bytes
            ));
        }
        Some((byte as usize, 1u8 << (channel.inval_bit_pos % 8)))
    } else {
        None
    };
    if matches!(channel.channel_type, 3 | 6) {
        return Ok(ColumnSpec {
            start: 0,
            layout: Layout::Index,
            invalidation,
        });
    }
    if !matches!(channel.channel_type, 0 | 2 | 4 | 5) {
        return Err(format!(
            "it is a channel of type {} (cn_type; {}), whose values are not in the record",
            channel.channel_type,
            if channel.channel_type == 1 {
                "variable-length signal data"
            } else {
                "unknown"
            }
        ));
    }
    let (bits, bit_offset) = (channel.bit_count, channel.bit_offset as u32);
    if bit_offset > 7 {
        return Err(format!(
            "its bit offset is {bit_offset}; MDF4 allows 0 to 7; the file is damaged"
        ));
    }
    let big_endian = matches!(channel.data_type, 1 | 3 | 5);
    let layout = match channel.data_type {
        0..=3 => {
            if bits == 0 || bits > 64 {
                return Err(format!("it is an integer of {bits} bits; brakeval reads 1 to 64"));
            }
            let signed = channel.data_type >= 2;
            match (bit_offset, bits, signed) {
                (0, 8, false) => Layout::U8,
                (0, 16, false) => Layout::U16(big_endian),
                (0, 32, false) => Layout::U32(big_endian),
                (0, 64, false) => Layout::U64(big_endian),
                (0, 8, true) => Layout::I8,
                (0, 16, true) => Layout::I16(big_endian),
                (0, 32, true) => Layout::I32(big_endian),
                (0, 64, true) => Layout::I64(big_endian),
                _ => Layout::Bits { big_endian, signed, bit_offset, bit_count: bits, bytes: (bit_offset + bits).div_ceil(8) as usize },
            }
        }
        4 | 5 => match (bit_offset, bits) {
            (0, 16) => Layout::F16(big_endian),
            (0, 32) => Layout::F32(big_endian),
            (0, 64) => Layout::F64(big_endian),
            _ => return Err(format!("it is a float of {bits} bits at bit offset {bit_offset}; brakeval reads 16, 32 and 64-bit floats on byte boundaries")),
        },
        t => {
            return Err(format!(
                "its data type is {} (cn_data_type {t}), not a number brakeval reads (integers and floats)",
                data_type_name(t)
            ))
        }
    };
    let end = channel.byte_offset as u64 + layout.bytes() as u64;
    if end > record {
        return Err(format!(
            "its value (bytes {} to {end}) lies past the {record} data bytes of its group's record; the file is damaged",
            channel.byte_offset
        ));
    }
    Ok(ColumnSpec {
        start: channel.byte_offset as usize,
        layout,
        invalidation,
    })
}

/// The `W` bytes at byte `start` of each whole record of `stride` bytes, in record order.
fn fields<const W: usize>(
    records: &[u8],
    stride: usize,
    start: usize,
) -> impl Iterator<Item = [u8; W]> + '_ {
    // Checked once here, so that the records' slices below need no check of their own.
    assert!(start + W <= stride, "a field lies within its record");
    records.chunks_exact(stride).map(move |record| {
        let mut field = [0u8; W];
        field.copy_from_slice(&record[start..start + W]);
        field
    })
}

/// Decode one column from whole records of `stride` bytes, appending to `out`; `first_index` is
/// the index of the first record (for virtual channels).
pub fn decode(
    records: &[u8],
    stride: usize,
    spec: &ColumnSpec,
    first_index: u64,
    out: &mut Vec<f64>,
) {
    let stride = stride.max(1);
    let before = out.len();
    let s = spec.start;
    match spec.layout {
        Layout::U8 => out.extend(fields(records, stride, s).map(|[b]: [u8; 1]| b as f64)),
        Layout::I8 => out.extend(fields(records, stride, s).map(|[b]: [u8; 1]| b as i8 as f64)),
        Layout::U16(false) => {
            out.extend(fields(records, stride, s).map(|a| u16::from_le_bytes(a) as f64))
        }
        Layout::U16(true) => {
            out.extend(fields(records, stride, s).map(|a| u16::from_be_bytes(a) as f64))
        }
        Layout::I16(false) => {
            out.extend(fields(records, stride, s).map(|a| i16::from_le_bytes(a) as f64))
        }
        Layout::I16(true) => {
            out.extend(fields(records, stride, s).map(|a| i16::from_be_bytes(a) as f64))
        }
        Layout::U32(false) => {
            out.extend(fields(records, stride, s).map(|a| u32::from_le_bytes(a) as f64))
        }
        Layout::U32(true) => {
            out.extend(fields(records, stride, s).map(|a| u32::from_be_bytes(a) as f64))
        }
        Layout::I32(false) => {
            out.extend(fields(records, stride, s).map(|a| i32::from_le_bytes(a) as f64))
        }
        Layout::I32(true) => {
            out.extend(fields(records, stride, s).map(|a| i32::from_be_bytes(a) as f64))
        }
        Layout::U64(false) => {
            out.extend(fields(records, stride, s).map(|a| u64::from_le_bytes(a) as f64))
        }
        Layout::U64(true) => {
            out.extend(fields(records, stride, s).map(|a| u64::from_be_bytes(a) as f64))
        }
        Layout::I64(false) => {
            out.extend(fields(records, stride, s).map(|a| i64::from_le_bytes(a) as f64))
        }
        Layout::I64(true) => {
            out.extend(fields(records, stride, s).map(|a| i64::from_be_bytes(a) as f64))
        }
        Layout::F16(false) => {
            out.extend(fields(records, stride, s).map(|a| half_to_f64(u16::from_le_bytes(a))))
        }
        Layout::F16(true) => {
            out.extend(fields(records, stride, s).map(|a| half_to_f64(u16::from_be_bytes(a))))
        }
        Layout::F32(false) => {
            out.extend(fields(records, stride, s).map(|a| f32::from_le_bytes(a) as f64))
        }
        Layout::F32(true) => {
            out.extend(fields(records, stride, s).map(|a| f32::from_be_bytes(a) as f64))
        }
        Layout::F64(false) => out.extend(fields(records, stride, s).map(f64::from_le_bytes)),
        Layout::F64(true) => out.extend(fields(records, stride, s).map(f64::from_be_bytes)),
        Layout::Bits {
            big_endian,
            signed,
            bit_offset,
            bit_count,
            bytes,
        } => {
            let bits = Bits {
                big_endian,
                signed,
                bit_offset,
                bit_count,
            };
            match bytes {
                1 => bits.decode::<1>(records, stride, s, out),
                2 => bits.decode::<2>(records, stride, s, out),
                3 => bits.decode::<3>(records, stride, s, out),
                4 => bits.decode::<4>(records, stride, s, out),
                5 => bits.decode::<5>(records, stride, s, out),
                6 => bits.decode::<6>(records, stride, s, out),
                7 => bits.decode::<7>(records, stride, s, out),
                8 => bits.decode::<8>(records, stride, s, out),
                // ⌈(7 + 64) / 8⌉ at most.
                _ => bits.decode::<9>(records, stride, s, out),
            }
        }
        Layout::Index => {
            let n = records.len() / stride;
            out.extend((0..n as u64).map(|i| (first_index + i) as f64));
        }
    }
    if let Some((byte, mask)) = spec.invalidation {
        for (v, [flags]) in out[before..]
            .iter_mut()
            .zip(fields::<1>(records, stride, byte))
        {
            if flags & mask != 0 {
                *v = f64::NAN;
            }
        }
    }
}

/// Records put back in order a tile at a time by [`decode_transposed`]: a tile stays in the L1
/// cache between being written and being decoded.
const TILE_RECORDS: usize = 512;

/// Decode one column from the first `count` records of a transposed DZ block of `rows` records
/// (the first byte of each record, then the second byte of each, and so on), appending to `out`;
/// `first_index` is the index of the first record. Only the value's own byte columns (and its
/// invalidation byte's) are read: the block's records are never put back in order whole.
pub fn decode_transposed(
    bytes: &[u8],
    rows: usize,
    count: usize,
    spec: &ColumnSpec,
    first_index: u64,
    out: &mut Vec<f64>,
) {
    let before = out.len();
    let column = |c: usize| &bytes[c * rows..][..count];
    // The value alone, as the first bytes of records of its own width.
    let value = ColumnSpec {
        start: 0,
        invalidation: None,
        ..*spec
    };
    let mut tile = [0u8; TILE_RECORDS * 9];
    match spec.layout.bytes() {
        0 => out.extend((0..count as u64).map(|i| (first_index + i) as f64)),
        1 => decode(column(spec.start), 1, &value, first_index, out),
        width => {
            for first in (0..count).step_by(TILE_RECORDS) {
                let n = TILE_RECORDS.min(count - first);
                let tile = &mut tile[..n * width];
                match width {
                    2 => gather::<2>(bytes, rows, spec.start, first, tile),
                    3 => gather::<3>(bytes, rows, spec.start, first, tile),
                    4 => gather::<4>(bytes, rows, spec.start, first, tile),
                    5 => gather::<5>(bytes, rows, spec.start, first, tile),
                    6 => gather::<6>(bytes, rows, spec.start, first, tile),
                    7 => gather::<7>(bytes, rows, spec.start, first, tile),
                    8 => gather::<8>(bytes, rows, spec.start, first, tile),
                    _ => gather::<9>(bytes, rows, spec.start, first, tile),
                }
                decode(tile, width, &value, first_index + first as u64, out);
            }
        }
    }
    if let Some((byte, mask)) = spec.invalidation {
        for (v, &flags) in out[before..].iter_mut().zip(column(byte)) {
            if flags & mask != 0 {
                *v = f64::NAN;
            }
        }
    }
}

/// Put the `W`-byte values at byte `start` of records `first..` of a transposed block of `rows`
/// records back in order, into `tile` (`W` bytes a record, as many records as it holds).
fn gather<const W: usize>(bytes: &[u8], rows: usize, start: usize, first: usize, tile: &mut [u8]) {
    let n = tile.len() / W;
    let columns: [&[u8]; W] = std::array::from_fn(|k| &bytes[(start + k) * rows + first..][..n]);
    // Eight records at a time: eight bytes of each byte column, as words, are an 8 × 8 matrix of
    // bytes; transposed, word j is record j's value (its first eight bytes, little-endian).
    let low = W.min(8);
    let mut records = tile.chunks_exact_mut(8 * W);
    for (eight, block) in (&mut records).enumerate() {
        let r = eight * 8;
        let mut words = [0u64; 8];
        for (word, column) in words.iter_mut().zip(&columns[..low]) {
            *word = u64::from_le_bytes(column[r..r + 8].try_into().expect("8 bytes"));
        }
        transpose_8x8(&mut words);
        for (j, (record, word)) in block.chunks_exact_mut(W).zip(words).enumerate() {
            record[..low].copy_from_slice(&word.to_le_bytes()[..low]);
            if W > 8 {
                record[8] = columns[8][r + j];
            }
        }
    }
    // The last records, fewer than eight, byte by byte.
    let done = n - n % 8;
    for (j, record) in records.into_remainder().chunks_exact_mut(W).enumerate() {
        for (k, b) in record.iter_mut().enumerate() {
            *b = columns[k][done + j];
        }
    }
}

/// Transpose the 8 × 8 matrix of bytes whose row k is `words[k]` (byte j of it: column j): byte j
/// of word k and byte k of word j change places. Blocks of 4 × 4, 2 × 2 and single bytes are
/// swapped across the diagonal in three steps of masks and shifts.
fn transpose_8x8(words: &mut [u64; 8]) {
    for (shift, mask, pairs) in [
        (
            8,
            0x00FF_00FF_00FF_00FFu64,
            [(0, 1), (2, 3), (4, 5), (6, 7)],
        ),
        (16, 0x0000_FFFF_0000_FFFF, [(0, 2), (1, 3), (4, 6), (5, 7)]),
        (32, 0x0000_0000_FFFF_FFFF, [(0, 4), (1, 5), (2, 6), (3, 7)]),
    ] {
        for (a, b) in pairs {
            let swap = ((words[a] >> shift) ^ words[b]) & mask;
            words[b] ^= swap;
            words[a] ^= swap << shift;
        }
    }
}

/// An integer of any bit offset and length: [`Layout::Bits`] but its byte count.
struct Bits {
    big_endian: bool,
    signed: bool,
    bit_offset: u32,
    bit_count: u32,
}

impl Bits {
    /// Decode it from the `W` bytes at `start` of each record of `stride` bytes.
    fn decode<const W: usize>(
        &self,
        records: &[u8],
        stride: usize,
        start: usize,
        out: &mut Vec<f64>,
    ) {
        let Bits {
            big_endian,
            signed,
            bit_offset,
            bit_count,
        } = *self;
        let mask: u128 = (1u128 << bit_count) - 1;
        out.extend(fields::<W>(records, stride, start).map(|b| {
            let raw = if big_endian {
                b.iter().fold(0u128, |acc, &x| (acc << 8) | x as u128)
            } else {
                b.iter().rev().fold(0u128, |acc, &x| (acc << 8) | x as u128)
            };
            let v = ((raw >> bit_offset) & mask) as u64;
            if signed && bit_count < 64 && (v >> (bit_count - 1)) & 1 == 1 {
                (v as i64 - (1i64 << bit_count)) as f64
            } else if signed {
                v as i64 as f64
            } else {
                v as f64
            }
        }));
    }
}

/// An IEEE 754 half-precision number.
fn half_to_f64(h: u16) -> f64 {
    let sign = if h >> 15 == 1 { -1.0 } else { 1.0 };
    let exponent = ((h >> 10) & 0x1f) as i32;
    let fraction = (h & 0x3ff) as f64;
    match exponent {
        0 => sign * fraction * 2f64.powi(-24),
        31 if fraction == 0.0 => sign * f64::INFINITY,
        31 => f64::NAN,
        e => sign * (1.0 + fraction / 1024.0) * 2f64.powi(e - 15),
    }
}

/// One channel group of a data group, as the stream is decoded.
#[derive(Debug)]
pub struct GroupData {
    /// `cg_record_id`.
    pub record_id: u64,
    /// Bytes of its record after the record ID.
    pub record_bytes: usize,
    /// Variable-length signal data: each record is a u32 length and that many bytes.
    pub vlsd: bool,
    /// `cg_cycle_count`.
    pub cycle_count: u64,
    /// The columns to decode.
    pub specs: Vec<ColumnSpec>,
    /// The decoded columns, one per spec.
    pub columns: Vec<Vec<f64>>,
    /// Records met so far.
    pub records: u64,
    /// Records after the `cycle_count`-th, not decoded.
    pub extra_records: u64,
    /// Records waiting to be decoded (unsorted groups).
    batch: Vec<u8>,
}

impl GroupData {
    /// A channel group and the columns to decode from it.
    pub fn new(group: &ChannelGroup, specs: Vec<ColumnSpec>) -> Self {
        GroupData {
            record_id: group.record_id,
            record_bytes: group.record_bytes() as usize,
            vlsd: group.is_vlsd(),
            cycle_count: group.cycle_count,
            columns: vec![Vec::new(); specs.len()],
            specs,
            records: 0,
            extra_records: 0,
            batch: Vec::new(),
        }
    }

    /// Decode `n` whole records.
    fn decode_records(&mut self, records: &[u8]) {
        let stride = self.record_bytes.max(1);
        let n = (records.len() / stride) as u64;
        let first = self.records;
        for (spec, column) in self.specs.iter().zip(self.columns.iter_mut()) {
            decode(records, stride, spec, first, column);
        }
        self.records += n;
    }

    /// Decode the first `count` records of a transposed block of `rows` records.
    fn decode_transposed(&mut self, bytes: &[u8], rows: usize, count: usize) {
        let first = self.records;
        for (spec, column) in self.specs.iter().zip(self.columns.iter_mut()) {
            decode_transposed(bytes, rows, count, spec, first, column);
        }
        self.records += count as u64;
    }

    fn flush(&mut self) {
        if !self.batch.is_empty() {
            let batch = std::mem::take(&mut self.batch);
            self.decode_records(&batch);
            self.batch = batch;
            self.batch.clear();
        }
    }
}

/// What the stream walk says besides the columns.
#[derive(Debug, Default)]
pub struct StreamReport {
    /// Bytes after the last record each group states (padding), not read as records.
    pub trailing_bytes: u64,
    /// VLSD records stepped over.
    pub vlsd_records: u64,
}

/// The decoded samples may take at most this many bytes; checked as the columns grow.
pub struct Budget {
    /// The limit, bytes.
    pub limit_bytes: u64,
}

/// Records of `group` the blocks can give: those its CG block states, or as many as the blocks'
/// bytes can hold, whichever is fewer (records after the stated count are not decoded).
fn most_records(group: &GroupData, stream_bytes: u64, id_bytes: usize) -> u64 {
    group
        .cycle_count
        .min(stream_bytes / (id_bytes + group.record_bytes).max(1) as u64)
}

/// The most bytes of samples that decoding `blocks` into `groups` can give, whatever the
/// records hold: the columns never grow past it.
pub fn most_sample_bytes(dg: &DataGroup, blocks: &[DataBlock], groups: &[GroupData]) -> u64 {
    let stream_bytes = blocks
        .iter()
        .map(DataBlock::stream_len)
        .fold(0u64, u64::saturating_add);
    groups
        .iter()
        .map(|g| {
            most_records(g, stream_bytes, dg.record_id_bytes as usize)
                .saturating_mul(g.specs.len() as u64)
                .saturating_mul(8)
        })
        .fold(0, u64::saturating_add)
}

/// Decode the records of data group `dg`, held by `blocks` (its [`data_blocks`]), into `groups`
/// (one per channel group of the DG, in order). `taken_bytes` counts the samples decoded so far in
/// the file, against `budget`. Reads only: data groups may be decoded on several threads at once.
/// `Err` names the data block and the byte offset.
pub fn decode_records<S: Source>(
    reader: &Reader<S>,
    dg: &DataGroup,
    blocks: &[DataBlock],
    groups: &mut [GroupData],
    budget: &Budget,
    taken_bytes: &mut u64,
) -> Result<StreamReport, Fault> {
    let id_bytes = dg.record_id_bytes as usize;
    let dg_describe = format!("the DG block at byte offset {}", dg.offset);
    if id_bytes == 0 && groups.len() > 1 {
        return Err(format!(
            "{dg_describe} has {} channel groups but no record IDs (dg_rec_id_size 0), so its records cannot be told apart; the file is damaged",
            groups.len()
        ));
    }
    for g in groups.iter() {
        if g.record_bytes as u64 > MAX_RECORD_BYTES {
            return Err(format!(
                "a channel group of {dg_describe} claims records of {} bytes, more than brakeval accepts ({} MiB); the file is damaged",
                g.record_bytes,
                MAX_RECORD_BYTES >> 20
            ));
        }
        if id_bytes == 0 && g.record_bytes == 0 && g.cycle_count > 0 {
            return Err(format!("a channel group of {dg_describe} claims {} records of 0 bytes; the file is damaged", g.cycle_count));
        }
    }
    // Room for the columns, when what the blocks can hold says it is not a claim beyond the budget.
    let reserve = most_sample_bytes(dg, blocks, groups);
    if taken_bytes.saturating_add(reserve) <= budget.limit_bytes / 2 {
        let stream_bytes = blocks
            .iter()
            .map(DataBlock::stream_len)
            .fold(0u64, u64::saturating_add);
        for g in groups.iter_mut() {
            let n = most_records(g, stream_bytes, id_bytes) as usize;
            g.columns.iter_mut().for_each(|c| c.reserve_exact(n));
        }
    }
    let mut walk = Stream {
        id_bytes,
        groups,
        carry: Vec::new(),
        stream_offset: 0,
        report: StreamReport::default(),
        done: false,
    };
    let mut last: Option<String> = None;
    let mut inflating = Inflating::default();
    for block in blocks {
        let describe = block.header.describe();
        if walk.done {
            walk.report.trailing_bytes += block.stream_len();
            continue;
        }
        let at = |walk: &Stream, e: String| {
            format!(
                "{describe} (at byte {} of the records of {dg_describe}): {e}",
                walk.stream_offset
            )
        };
        match block.zipped {
            Some((_, transposed)) => {
                let bytes = inflate(
                    reader,
                    block,
                    &mut inflating.zipped,
                    &mut inflating.inflated,
                )?;
                match transposed {
                    Some(columns) if walk.takes_transposed(columns as usize) => walk
                        .feed_transposed(bytes, columns as usize)
                        .map_err(|e| at(&walk, e))?,
                    Some(columns) => {
                        untranspose_into(bytes, columns as usize, &mut inflating.records);
                        walk.feed(&inflating.records).map_err(|e| at(&walk, e))?;
                    }
                    None => walk.feed(bytes).map_err(|e| at(&walk, e))?,
                }
            }
            None => {
                let mut offset = 0u64;
                let piece = PIECE_BYTES.max(walk.groups[0].record_bytes as u64);
                let buf = &mut inflating.records;
                while offset < block.data_len && !walk.done {
                    let n = piece.min(block.data_len - offset);
                    buf.resize(n as usize, 0);
                    reader.read_exact_at(block.data_offset + offset, buf, &describe)?;
                    walk.feed(buf).map_err(|e| at(&walk, e))?;
                    offset += n;
                }
                if walk.done {
                    walk.report.trailing_bytes += block.data_len - offset;
                }
            }
        }
        walk.flush_all();
        let samples: u64 = walk
            .groups
            .iter()
            .map(|g| g.columns.iter().map(|c| c.capacity() as u64).sum::<u64>())
            .sum();
        if taken_bytes.saturating_add(samples * 8) > budget.limit_bytes {
            return Err(format!(
                "{describe}: the records decode to more than {} MiB of samples, more than a file of this size may (--memory-limit): it expands like a decompression bomb; raise --memory-limit if it is a real log",
                budget.limit_bytes >> 20
            ));
        }
        last = Some(describe);
    }
    walk.flush_all();
    if !walk.carry.is_empty() && !walk.done {
        let block = last.unwrap_or_else(|| dg_describe.clone());
        let pending = walk.pending_record().unwrap_or(walk.carry.len());
        return Err(format!(
            "the records of {dg_describe} end inside a record: {block}, the last data block, leaves {} bytes of a record of {pending} bytes (at byte {} of the records); a record is longer than its data block, or the block is truncated",
            walk.carry.len(),
            walk.stream_offset
        ));
    }
    walk.report.trailing_bytes += walk.carry.len() as u64;
    for g in walk.groups.iter() {
        if g.records < g.cycle_count && !g.vlsd {
            return Err(format!(
                "a channel group of {dg_describe} states {} records (cg_cycle_count), but its data blocks hold {}; the file is truncated or damaged",
                g.cycle_count, g.records
            ));
        }
    }
    let samples: u64 = walk
        .groups
        .iter()
        .map(|g| g.columns.iter().map(|c| c.len() as u64).sum::<u64>())
        .sum();
    *taken_bytes += samples * 8;
    Ok(walk.report)
}

/// The walk through one data group's record stream.
struct Stream<'g> {
    id_bytes: usize,
    groups: &'g mut [GroupData],
    /// The start of a record that the previous piece cut.
    carry: Vec<u8>,
    /// Bytes of the stream consumed so far.
    stream_offset: u64,
    report: StreamReport,
    /// A sorted group has all its records: the rest is padding.
    done: bool,
}

/// How long the record at the start of some bytes is.
enum Length {
    /// Its full length (record ID included).
    Known(usize),
    /// At least this many bytes are needed to tell.
    AtLeast(usize),
}

impl Stream<'_> {
    fn flush_all(&mut self) {
        self.groups.iter_mut().for_each(GroupData::flush);
    }

    /// The group whose records carry `id`.
    fn group_of(&self, id: u64) -> Result<usize, String> {
        self.groups.iter().position(|g| g.record_id == id).ok_or_else(|| {
            let ids: Vec<String> = self.groups.iter().map(|g| g.record_id.to_string()).collect();
            format!("a record has record ID {id}, which no channel group of the data group has (they have {}); the file is damaged", ids.join(", "))
        })
    }

    /// The length of the record at the start of `bytes`.
    fn length(&self, bytes: &[u8]) -> Result<Length, String> {
        if self.id_bytes == 0 {
            return Ok(Length::Known(self.groups[0].record_bytes));
        }
        if bytes.len() < self.id_bytes {
            return Ok(Length::AtLeast(self.id_bytes));
        }
        let mut id = [0u8; 8];
        id[..self.id_bytes].copy_from_slice(&bytes[..self.id_bytes]);
        let g = &self.groups[self.group_of(u64::from_le_bytes(id))?];
        if !g.vlsd {
            return Ok(Length::Known(self.id_bytes + g.record_bytes));
        }
        if bytes.len() < self.id_bytes + 4 {
            return Ok(Length::AtLeast(self.id_bytes + 4));
        }
        let mut len = [0u8; 4];
        len.copy_from_slice(&bytes[self.id_bytes..self.id_bytes + 4]);
        let len = u32::from_le_bytes(len) as u64;
        if len > MAX_RECORD_BYTES {
            return Err(format!("a variable-length record claims {len} bytes, more than brakeval accepts ({} MiB); the file is damaged", MAX_RECORD_BYTES >> 20));
        }
        Ok(Length::Known(self.id_bytes + 4 + len as usize))
    }

    /// The length of the record the carry starts, when known.
    fn pending_record(&self) -> Option<usize> {
        match self.length(&self.carry) {
            Ok(Length::Known(n)) => Some(n),
            _ => None,
        }
    }

    /// Whether a block transposed over `columns` bytes can be decoded as it is: records of one
    /// group, no record IDs, `columns` bytes each, the block starting with a record.
    fn takes_transposed(&self, columns: usize) -> bool {
        self.id_bytes == 0
            && self.carry.is_empty()
            && !self.done
            && columns == self.groups[0].record_bytes
    }

    /// A transposed block that [`Stream::takes_transposed`]: its whole records are decoded from
    /// their byte columns (not put back in order first), the bytes after them fed as they are.
    fn feed_transposed(&mut self, bytes: &[u8], columns: usize) -> Result<(), String> {
        let rows = bytes.len() / columns;
        let g = &mut self.groups[0];
        let count = (rows as u64).min(g.cycle_count.saturating_sub(g.records)) as usize;
        g.decode_transposed(bytes, rows, count);
        let used = count * columns;
        self.stream_offset += used as u64;
        if g.records >= g.cycle_count {
            self.done = true;
            self.report.trailing_bytes += (bytes.len() - used) as u64;
            return Ok(());
        }
        self.feed(&bytes[rows * columns..])
    }

    /// The next piece of the stream.
    fn feed(&mut self, piece: &[u8]) -> Result<(), String> {
        let mut at = 0usize;
        // First complete the record the previous piece cut.
        while !self.carry.is_empty() && !self.done {
            let want = match self.length(&self.carry)? {
                Length::Known(n) => n,
                Length::AtLeast(n) => n,
            };
            let take = want.saturating_sub(self.carry.len()).min(piece.len() - at);
            self.carry.extend_from_slice(&piece[at..at + take]);
            at += take;
            if self.carry.len() < want {
                return Ok(()); // the piece is used up
            }
            if let Length::Known(n) = self.length(&self.carry)? {
                if n == self.carry.len() {
                    let carry = std::mem::take(&mut self.carry);
                    let used = self.consume(&carry)?;
                    debug_assert_eq!(used, carry.len());
                }
            }
        }
        if self.done {
            self.report.trailing_bytes += (piece.len() - at) as u64;
            return Ok(());
        }
        let used = self.consume(&piece[at..])?;
        self.carry.extend_from_slice(&piece[at + used..]);
        Ok(())
    }

    /// Decode the whole records at the start of `bytes`; the number of bytes they take.
    fn consume(&mut self, bytes: &[u8]) -> Result<usize, String> {
        if self.id_bytes == 0 {
            let g = &mut self.groups[0];
            let stride = g.record_bytes.max(1);
            let whole = (bytes.len() / stride) as u64;
            let wanted = g.cycle_count.saturating_sub(g.records);
            let n = whole.min(wanted) as usize;
            g.decode_records(&bytes[..n * stride]);
            let used = n * stride;
            self.stream_offset += used as u64;
            if g.records >= g.cycle_count {
                self.done = true;
                self.report.trailing_bytes += (bytes.len() - used) as u64;
                return Ok(bytes.len());
            }
            return Ok(used);
        }
        let mut at = 0usize;
        loop {
            let n = match self.length(&bytes[at..])? {
                Length::Known(n) if at + n <= bytes.len() => n,
                _ => return Ok(at),
            };
            let mut id = [0u8; 8];
            id[..self.id_bytes].copy_from_slice(&bytes[at..at + self.id_bytes]);
            let gi = self.group_of(u64::from_le_bytes(id))?;
            let g = &mut self.groups[gi];
            if g.vlsd {
                self.report.vlsd_records += 1;
            } else if g.records + (g.batch.len() / g.record_bytes.max(1)) as u64 >= g.cycle_count {
                g.extra_records += 1;
            } else if g.specs.is_empty() {
                g.records += 1;
            } else {
                g.batch
                    .extend_from_slice(&bytes[at + self.id_bytes..at + n]);
                if g.batch.len() >= BATCH_BYTES {
                    g.flush();
                }
            }
            at += n;
            self.stream_offset += n as u64;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn untransposes_whole_rows_and_keeps_the_rest() {
        // Three records of 4 bytes and 2 bytes over: written column by column, then the rest.
        let original: Vec<u8> = (0..14).collect();
        let mut transposed = Vec::new();
        for c in 0..4 {
            for r in 0..3 {
                transposed.push(original[r * 4 + c]);
            }
        }
        transposed.extend_from_slice(&original[12..]);
        assert_eq!(untranspose(&transposed, 4), original);
        assert_eq!(untranspose(&original[..3], 4), &original[..3]);
    }

    #[test]
    fn decodes_transposed_blocks_as_their_records() {
        // Records of 23 bytes: values of every width at odd offsets, an invalidation byte last.
        let stride = 23;
        let rows = 37; // four tiles of eight records and five over
        let records: Vec<u8> = (0..rows * stride).map(|i| (i * 7 + i / 5) as u8).collect();
        let mut transposed = Vec::new();
        for c in 0..stride {
            transposed.extend((0..rows).map(|r| records[r * stride + c]));
        }
        transposed.extend_from_slice(&[1, 2, 3]); // bytes after the whole records
        let bits = |bit_offset: u32, bit_count: u32| Layout::Bits {
            big_endian: bit_offset % 2 == 1,
            signed: bit_count % 2 == 0,
            bit_offset,
            bit_count,
            bytes: (bit_offset + bit_count).div_ceil(8) as usize,
        };
        let layouts = [
            Layout::U8,
            Layout::I8,
            Layout::U16(true),
            Layout::I16(false),
            Layout::F16(false),
            Layout::U32(false),
            Layout::I32(true),
            Layout::F32(true),
            Layout::U64(true),
            Layout::I64(false),
            Layout::F64(false),
            Layout::F64(true),
            Layout::Index,
            bits(3, 5),
            bits(1, 20),
            bits(5, 50),
            bits(0, 64),
            bits(7, 64),
        ];
        for layout in layouts {
            for start in [0, 1, 5, 13, 22 - layout.bytes()] {
                let spec = ColumnSpec {
                    start,
                    layout,
                    invalidation: Some((22, 0b100)),
                };
                for count in [0, 1, 8, 30, rows] {
                    let mut want = vec![f64::INFINITY];
                    decode(&records[..count * stride], stride, &spec, 4, &mut want);
                    let mut got = vec![f64::INFINITY];
                    decode_transposed(&transposed, rows, count, &spec, 4, &mut got);
                    assert_eq!(
                        format!("{got:?}"),
                        format!("{want:?}"),
                        "{layout:?} at byte {start}, {count} records"
                    );
                }
            }
        }
    }

    #[test]
    fn transposes_8_by_8_bytes() {
        let mut words: [u64; 8] =
            std::array::from_fn(|k| u64::from_le_bytes(std::array::from_fn(|j| (k * 8 + j) as u8)));
        transpose_8x8(&mut words);
        for (j, word) in words.iter().enumerate() {
            assert_eq!(
                word.to_le_bytes(),
                std::array::from_fn(|k| (k * 8 + j) as u8)
            );
        }
    }

    #[test]
    fn decodes_bits_of_either_byte_order() {
        let spec = |big_endian, signed, bit_offset, bit_count| ColumnSpec {
            start: 1,
            layout: Layout::Bits {
                big_endian,
                signed,
                bit_offset,
                bit_count,
                bytes: (bit_offset + bit_count).div_ceil(8) as usize,
            },
            invalidation: None,
        };
        let one = |record: &[u8], s: ColumnSpec| {
            let mut out = Vec::new();
            decode(record, record.len(), &s, 0, &mut out);
            out[0]
        };
        // 12 bits at bit offset 4 of 0x..., little-endian: bytes 0xAB 0xCD → 0xCDAB >> 4 = 0xCDA.
        assert_eq!(
            one(&[0, 0xAB, 0xCD], spec(false, false, 4, 12)),
            0xCDA as f64
        );
        // Big-endian: 0xABCD >> 4 = 0xABC.
        assert_eq!(
            one(&[0, 0xAB, 0xCD], spec(true, false, 4, 12)),
            0xABC as f64
        );
        // Signed 12 bits 0xCDA is negative: 0xCDA - 4096.
        assert_eq!(
            one(&[0, 0xAB, 0xCD], spec(false, true, 4, 12)),
            (0xCDA - 4096) as f64
        );
        // 64 bits at bit offset 3 take 9 bytes.
        let mut record = vec![0u8; 10];
        let value: u64 = 0x8123_4567_89AB_CDEF;
        let wide = (value as u128) << 3;
        record[1..10].copy_from_slice(&wide.to_le_bytes()[..9]);
        assert_eq!(one(&record, spec(false, false, 3, 64)), value as f64);
        assert_eq!(one(&record, spec(false, true, 3, 64)), value as i64 as f64);
        assert_eq!(half_to_f64(0x3C00), 1.0);
        assert_eq!(half_to_f64(0xC000), -2.0);
        assert_eq!(half_to_f64(0x0001), 2f64.powi(-24));
    }
}
