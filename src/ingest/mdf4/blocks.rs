//! The block structure of an MDF4 file: the ID block, HD, the DG → CG → CN chains with their CC
//! conversions, TX/MD texts and SI sources, and the file history (FH).
//!
//! Blocks are read one at a time from a [`Source`] (a file, by seeking; or bytes in memory), never
//! the file whole. Every block is checked before it is used: its header lies in the file, its
//! length covers its links and stays inside the file, and none of its links points outside the
//! file. Lists (`*_next` chains) keep a set of the blocks visited, so a list that loops is an
//! error, not a hang. An error names the block type, its byte offset and what is wrong.

use std::collections::{HashMap, HashSet};

/// Where the blocks are read from. Reads are positional and take `&self`, so that the data
/// groups of one file can be decoded on several threads at once.
pub trait Source: Sync {
    /// The length of the file, bytes.
    fn file_len(&self) -> u64;
    /// Fill `buf` with the bytes at `offset`; the caller has checked that they lie in the file.
    fn read_at(&self, offset: u64, buf: &mut [u8]) -> std::io::Result<()>;
}

/// A file read block by block, each at its offset (no shared seek position).
pub struct FileSource {
    file: std::fs::File,
    len: u64,
}

impl FileSource {
    /// A file of `len` bytes.
    pub fn new(file: std::fs::File, len: u64) -> Self {
        FileSource { file, len }
    }
}

impl Source for FileSource {
    fn file_len(&self) -> u64 {
        self.len
    }

    #[cfg(unix)]
    fn read_at(&self, offset: u64, buf: &mut [u8]) -> std::io::Result<()> {
        std::os::unix::fs::FileExt::read_exact_at(&self.file, buf, offset)
    }

    #[cfg(windows)]
    fn read_at(&self, mut offset: u64, mut buf: &mut [u8]) -> std::io::Result<()> {
        while !buf.is_empty() {
            match std::os::windows::fs::FileExt::seek_read(&self.file, buf, offset) {
                Ok(0) => return Err(std::io::ErrorKind::UnexpectedEof.into()),
                Ok(n) => {
                    buf = &mut std::mem::take(&mut buf)[n..];
                    offset += n as u64;
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }
}

/// Bytes held in memory (the fuzz targets, logs that do not come from a file).
pub struct SliceSource<'a>(pub &'a [u8]);

impl Source for SliceSource<'_> {
    fn file_len(&self) -> u64 {
        self.0.len() as u64
    }

    fn read_at(&self, offset: u64, buf: &mut [u8]) -> std::io::Result<()> {
        let start = usize::try_from(offset).map_err(|_| std::io::ErrorKind::UnexpectedEof)?;
        let bytes = self
            .0
            .get(start..start + buf.len())
            .ok_or(std::io::ErrorKind::UnexpectedEof)?;
        buf.copy_from_slice(bytes);
        Ok(())
    }
}

/// The ID block's length; the HD block follows it.
pub const ID_BLOCK_BYTES: u64 = 64;
/// A block header: `##XX`, 4 reserved bytes, the block length (u64) and the link count (u64).
pub const HEADER_BYTES: u64 = 24;
/// A block brakeval reads whole (all but data blocks, which are read in pieces) may be this long:
/// far above any channel, conversion or comment block real loggers write.
pub const MAX_META_BLOCK_BYTES: u64 = 16 << 20;

/// A block's header, checked against the file.
#[derive(Debug, Clone)]
pub struct BlockHeader {
    /// The two letters after `##` (`DG`, `CN`, ...).
    pub kind: [u8; 2],
    /// Byte offset of the block in the file.
    pub offset: u64,
    /// The block's length, header included.
    pub length: u64,
    /// The links, each 0 (none) or inside the file.
    pub links: Vec<u64>,
}

impl BlockHeader {
    /// `DG`, `CN`, ...
    pub fn kind_str(&self) -> String {
        String::from_utf8_lossy(&self.kind).into_owned()
    }

    /// Where the block's data section (after its links) starts.
    pub fn data_offset(&self) -> u64 {
        self.offset + HEADER_BYTES + 8 * self.links.len() as u64
    }

    /// The length of the data section.
    pub fn data_len(&self) -> u64 {
        self.length - HEADER_BYTES - 8 * self.links.len() as u64
    }

    /// Link `i`, or 0 when the block has fewer links.
    pub fn link(&self, i: usize) -> u64 {
        self.links.get(i).copied().unwrap_or(0)
    }

    /// "the CN block at byte offset 1234", for messages.
    pub fn describe(&self) -> String {
        format!(
            "the {} block at byte offset {}",
            self.kind_str(),
            self.offset
        )
    }
}

/// The name of link `i` of a block of `kind`, as the MDF 4 specification calls it.
pub fn link_name(kind: [u8; 2], i: usize) -> String {
    let names: &[&str] = match &kind {
        b"HD" => &[
            "hd_dg_first",
            "hd_fh_first",
            "hd_ch_first",
            "hd_at_first",
            "hd_ev_first",
            "hd_md_comment",
        ],
        b"DG" => &["dg_dg_next", "dg_cg_first", "dg_data", "dg_md_comment"],
        b"CG" => &[
            "cg_cg_next",
            "cg_cn_first",
            "cg_tx_acq_name",
            "cg_si_acq_source",
            "cg_sr_first",
            "cg_md_comment",
            "cg_cg_master",
        ],
        b"CN" => &[
            "cn_cn_next",
            "cn_composition",
            "cn_tx_name",
            "cn_si_source",
            "cn_cc_conversion",
            "cn_data",
            "cn_md_unit",
            "cn_md_comment",
        ],
        b"CC" => &["cc_tx_name", "cc_md_unit", "cc_md_comment", "cc_cc_inverse"],
        b"SI" => &["si_tx_name", "si_tx_path", "si_md_comment"],
        b"FH" => &["fh_fh_next", "fh_md_comment"],
        b"DL" => &["dl_dl_next"],
        b"HL" => &["hl_dl_first"],
        _ => &[],
    };
    match names.get(i) {
        Some(name) => (*name).to_string(),
        None => match &kind {
            b"CC" => format!("cc_ref[{}]", i - names.len()),
            b"DL" => format!("dl_data[{}]", i - names.len()),
            b"CN" => format!("cn_at_reference[{}]", i - names.len()),
            _ => format!("link {i}"),
        },
    }
}

/// An error about the file, without the file's name (the reader adds it).
pub type Fault = String;

/// A block's header and data section, read whole.
pub struct Block {
    /// The header.
    pub header: BlockHeader,
    /// The data section after the links.
    pub data: Vec<u8>,
}

impl Block {
    /// Little-endian numbers in the data section; a data section too short for a field reads
    /// as zeros there (the caller checks the length it needs first).
    pub fn u8(&self, at: usize) -> u8 {
        self.data.get(at).copied().unwrap_or(0)
    }

    /// See [`Block::u8`].
    pub fn u16(&self, at: usize) -> u16 {
        u16::from_le_bytes(self.array(at))
    }

    /// See [`Block::u8`].
    pub fn u32(&self, at: usize) -> u32 {
        u32::from_le_bytes(self.array(at))
    }

    /// See [`Block::u8`].
    pub fn u64(&self, at: usize) -> u64 {
        u64::from_le_bytes(self.array(at))
    }

    /// See [`Block::u8`].
    pub fn i16(&self, at: usize) -> i16 {
        i16::from_le_bytes(self.array(at))
    }

    /// See [`Block::u8`].
    pub fn f64(&self, at: usize) -> f64 {
        f64::from_le_bytes(self.array(at))
    }

    fn array<const N: usize>(&self, at: usize) -> [u8; N] {
        let mut out = [0u8; N];
        if let Some(bytes) = self.data.get(at..at + N) {
            out.copy_from_slice(bytes);
        }
        out
    }

    /// The data section must hold at least `n` bytes.
    pub fn need(&self, n: usize, what: &str) -> Result<(), Fault> {
        if self.data.len() < n {
            return Err(format!(
                "{} is too short: its data section has {} bytes, {what} needs {n}; the file is damaged",
                self.header.describe(),
                self.data.len()
            ));
        }
        Ok(())
    }
}

/// Reads blocks from a [`Source`], checking each; texts are read once per block.
pub struct Reader<S: Source> {
    /// Where the bytes come from.
    pub source: S,
    len: u64,
    texts: HashMap<u64, String>,
}

impl<S: Source> Reader<S> {
    /// A reader of `source`.
    pub fn new(source: S) -> Self {
        let len = source.file_len();
        Reader {
            source,
            len,
            texts: HashMap::new(),
        }
    }

    /// The file's length, bytes.
    pub fn file_len(&self) -> u64 {
        self.len
    }

    /// Read `buf.len()` bytes at `offset`, which must lie in the file.
    pub fn read_exact_at(&self, offset: u64, buf: &mut [u8], what: &str) -> Result<(), Fault> {
        let end = offset
            .checked_add(buf.len() as u64)
            .filter(|&e| e <= self.len);
        if end.is_none() {
            return Err(format!(
                "{what}: bytes {offset} to {} lie past the end of the file ({} bytes); the file is truncated or damaged",
                offset.saturating_add(buf.len() as u64),
                self.len
            ));
        }
        self.source.read_at(offset, buf).map_err(|e| {
            format!(
                "{what}: cannot read {} bytes at byte offset {offset}: {e}",
                buf.len()
            )
        })
    }

    /// The header of the block at `offset`, which `from` (e.g. "the link dg_cg_first of the DG
    /// block at byte offset 4904") points to; it must be one of `kinds`.
    pub fn header(
        &mut self,
        offset: u64,
        kinds: &[&[u8; 2]],
        from: &str,
    ) -> Result<BlockHeader, Fault> {
        let want = kinds
            .iter()
            .map(|k| String::from_utf8_lossy(&k[..]).into_owned())
            .collect::<Vec<_>>()
            .join(" or ");
        if offset < ID_BLOCK_BYTES
            || offset
                .checked_add(HEADER_BYTES)
                .is_none_or(|e| e > self.len)
        {
            return Err(format!(
                "{from} points to byte offset {offset}, where no {want} block can be: outside the file ({} bytes){}",
                self.len,
                if offset < self.len { ", or too close to its end for a block header: the file is truncated" } else { "" }
            ));
        }
        let mut head = [0u8; HEADER_BYTES as usize];
        self.read_exact_at(
            offset,
            &mut head,
            &format!("the block header at byte offset {offset}"),
        )?;
        if &head[..2] != b"##" {
            return Err(format!(
                "{from} points to byte offset {offset}, but no block starts there (it reads {:?}, not \"##{want}\"); the file is damaged",
                String::from_utf8_lossy(&head[..4])
            ));
        }
        let kind = [head[2], head[3]];
        if !kinds.contains(&&kind) {
            return Err(format!(
                "{from} points to byte offset {offset}, which holds a {} block, not a {want} block; the file is damaged",
                String::from_utf8_lossy(&kind)
            ));
        }
        let length = u64::from_le_bytes(head[8..16].try_into().expect("8 bytes"));
        let link_count = u64::from_le_bytes(head[16..24].try_into().expect("8 bytes"));
        let describe = format!(
            "the {} block at byte offset {offset}",
            String::from_utf8_lossy(&kind)
        );
        let links_end = link_count
            .checked_mul(8)
            .and_then(|l| l.checked_add(HEADER_BYTES));
        match links_end {
            Some(needed) if needed <= length => {}
            _ => {
                return Err(format!(
                    "{describe} claims {link_count} links, more than its length of {length} bytes holds; the file is damaged"
                ))
            }
        }
        if offset.checked_add(length).is_none_or(|e| e > self.len) {
            return Err(format!(
                "{describe} claims {length} bytes, past the end of the file ({} bytes): the file is truncated or damaged",
                self.len
            ));
        }
        if link_count * 8 > MAX_META_BLOCK_BYTES {
            return Err(format!("{describe} claims {link_count} links, more than brakeval accepts; the file is damaged"));
        }
        let mut raw = vec![0u8; link_count as usize * 8];
        self.read_exact_at(offset + HEADER_BYTES, &mut raw, &describe)?;
        let links: Vec<u64> = raw
            .chunks_exact(8)
            .map(|c| u64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect();
        let header = BlockHeader {
            kind,
            offset,
            length,
            links,
        };
        for (i, &link) in header.links.iter().enumerate() {
            if link != 0
                && (link < ID_BLOCK_BYTES
                    || link.checked_add(HEADER_BYTES).is_none_or(|e| e > self.len))
            {
                return Err(format!(
                    "{}: its link {} points to byte offset {link}, outside the file ({} bytes); the file is truncated or damaged",
                    header.describe(),
                    link_name(kind, i),
                    self.len
                ));
            }
        }
        Ok(header)
    }

    /// The block at `offset` read whole (header, links and data section).
    pub fn block(&mut self, offset: u64, kinds: &[&[u8; 2]], from: &str) -> Result<Block, Fault> {
        let header = self.header(offset, kinds, from)?;
        let data_len = header.data_len();
        if data_len > MAX_META_BLOCK_BYTES {
            return Err(format!(
                "{} claims a data section of {data_len} bytes, more than brakeval accepts for such a block ({} MiB); the file is damaged",
                header.describe(),
                MAX_META_BLOCK_BYTES >> 20
            ));
        }
        let mut data = vec![0u8; data_len as usize];
        let what = header.describe();
        self.read_exact_at(header.data_offset(), &mut data, &what)?;
        Ok(Block { header, data })
    }

    /// The text of a TX or MD block (`link` 0: empty), cut to [`MAX_TEXT_BYTES`]. An MD block is
    /// XML: its first `<TX>` element's text, else all its text content.
    pub fn text(&mut self, link: u64, from: &str) -> Result<String, Fault> {
        if link == 0 {
            return Ok(String::new());
        }
        if let Some(text) = self.texts.get(&link) {
            return Ok(text.clone());
        }
        let block = self.block(link, &[b"TX", b"MD"], from)?;
        let raw = String::from_utf8_lossy(until_nul(&block.data)).into_owned();
        let text = short(if &block.header.kind == b"MD" {
            super::xml::main_text(&raw)
        } else {
            raw.trim().to_string()
        });
        self.texts.insert(link, text.clone());
        Ok(text)
    }

    /// The raw XML of an MD block, or the text of a TX block (`link` 0: empty).
    pub fn xml(&mut self, link: u64, from: &str) -> Result<(String, bool), Fault> {
        if link == 0 {
            return Ok((String::new(), false));
        }
        let block = self.block(link, &[b"TX", b"MD"], from)?;
        Ok((
            String::from_utf8_lossy(until_nul(&block.data)).into_owned(),
            &block.header.kind == b"MD",
        ))
    }
}

/// The bytes up to the first NUL.
fn until_nul(bytes: &[u8]) -> &[u8] {
    match bytes.iter().position(|&b| b == 0) {
        Some(i) => &bytes[..i],
        None => bytes,
    }
}

/// Walks a linked list of blocks, refusing one that loops back on itself or runs into a block of
/// another list (every DG, CG, CN, FH and DL block belongs to one list: a file whose lists share
/// blocks would have the reader go over them once per list that names them).
pub struct ListWalk {
    what: &'static str,
    visited: HashSet<u64>,
}

impl ListWalk {
    /// A walk of the list `what` (e.g. "DG list").
    pub fn new(what: &'static str) -> Self {
        ListWalk {
            what,
            visited: HashSet::new(),
        }
    }

    /// Admit the block at `offset`, reached from `from`; Err when it is in this list already, or
    /// in another (`in_lists`: every block of every list walked so far).
    pub fn visit(
        &mut self,
        offset: u64,
        from: &str,
        in_lists: &mut HashSet<u64>,
    ) -> Result<(), Fault> {
        if !self.visited.insert(offset) {
            return Err(format!(
                "the {} loops: {from} points back to byte offset {offset}, a block already in the list; the file is damaged",
                self.what
            ));
        }
        if !in_lists.insert(offset) {
            return Err(format!(
                "{from} points to byte offset {offset}, a block already in another list: a block of the {} cannot belong to two; the file is damaged",
                self.what
            ));
        }
        Ok(())
    }
}

/// The byte ranges of the data blocks met so far: data blocks may not overlap (nor be named
/// twice), so that no byte of the file is read as data more than once.
#[derive(Debug, Default)]
pub struct DataRanges {
    /// Start → end of each block.
    ranges: std::collections::BTreeMap<u64, u64>,
}

impl DataRanges {
    /// Admit the block `header`; Err when it overlaps one admitted before.
    pub fn admit(&mut self, header: &BlockHeader) -> Result<(), Fault> {
        let (start, end) = (header.offset, header.offset + header.length.max(1));
        let before = self
            .ranges
            .range(..=start)
            .next_back()
            .filter(|(_, &e)| e > start);
        let after = self.ranges.range(start..).next().filter(|(&s, _)| s < end);
        if let Some((&s, _)) = before.or(after) {
            let what = if s == start {
                "is named as data more than once (by two lists, or twice by one)".to_string()
            } else {
                format!("overlaps the data block at byte offset {s}")
            };
            return Err(format!("{} {what}; the file is damaged", header.describe()));
        }
        self.ranges.insert(start, end);
        Ok(())
    }
}

/// Texts of channels, groups, sources and conversions are kept up to this many bytes: a name or
/// unit is far shorter, and a file whose many blocks all name one long text cannot multiply it.
pub const MAX_TEXT_BYTES: usize = 1024;

/// `text` cut to at most [`MAX_TEXT_BYTES`] bytes, at a character boundary.
pub fn short(mut text: String) -> String {
    if text.len() > MAX_TEXT_BYTES {
        let mut end = MAX_TEXT_BYTES;
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        text.truncate(end);
    }
    text
}

/// The file's identification (the ID block).
#[derive(Debug, Clone, PartialEq)]
pub struct Identification {
    /// `4.10`, `4.20`, ...
    pub version_text: String,
    /// 410, 420, ...
    pub version: u16,
    /// The program that wrote the file (8 characters).
    pub program: String,
}

/// The first 8 bytes of an MDF file.
pub const MAGIC: &[u8; 8] = b"MDF     ";
/// The first 8 bytes of an MDF file its logger did not finalise.
pub const MAGIC_UNFINISHED: &[u8; 8] = b"UnFinMF ";

/// Read and check the ID block: MDF 4.x, finalised.
pub fn identification<S: Source>(reader: &mut Reader<S>) -> Result<Identification, Fault> {
    if reader.file_len() < ID_BLOCK_BYTES {
        return Err(format!(
            "the file ends at byte {} inside the 64-byte ID block: it is truncated",
            reader.file_len()
        ));
    }
    let mut id = [0u8; ID_BLOCK_BYTES as usize];
    reader.read_exact_at(0, &mut id, "the ID block at byte offset 0")?;
    let version_text = String::from_utf8_lossy(&id[8..16])
        .trim()
        .trim_end_matches('\0')
        .to_string();
    let program = String::from_utf8_lossy(&id[16..24])
        .trim()
        .trim_end_matches('\0')
        .to_string();
    let version = u16::from_le_bytes([id[28], id[29]]);
    if &id[..8] == MAGIC_UNFINISHED {
        return Err(format!(
            "the ID block at byte offset 0 says \"UnFinMF\": the logger did not finalise this MDF {version_text} file (it was not closed); finalise it with the logger's tool or asammdf (MDF(path).save(new_path)) and read the copy"
        ));
    }
    if &id[..8] != MAGIC {
        return Err(
            "the ID block at byte offset 0 does not begin with \"MDF     \": not an MDF file"
                .to_string(),
        );
    }
    let major = version_text
        .split('.')
        .next()
        .and_then(|m| m.trim().parse::<u32>().ok());
    match major {
        Some(4) => {}
        Some(m) if m < 4 => {
            return Err(format!(
                "the ID block at byte offset 0 gives MDF version {version_text}: MDF 3.x and older are not read (brakeval reads MDF 4.x, .mf4); convert the file to MDF 4 with the logger's tool or asammdf (MDF(path).convert(\"4.10\").save(new_path))"
            ))
        }
        _ => {
            return Err(format!(
                "the ID block at byte offset 0 gives MDF version {version_text:?}, which brakeval does not read (it reads MDF 4.00 to 4.2x)"
            ))
        }
    }
    Ok(Identification {
        version_text,
        version,
        program,
    })
}
