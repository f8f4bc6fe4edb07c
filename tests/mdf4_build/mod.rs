//! A tiny MDF4 byte builder for the tests: files laid out by hand, so that they can hold what
//! asammdf does not write (unsorted records, bit fields, invalidation bits) and what no writer
//! should (links outside the file, loops, DZ blocks that lie about their size).
#![allow(dead_code)]

/// A channel as a CN block gives it.
#[derive(Debug, Clone)]
pub struct Cn {
    pub name: String,
    pub unit: String,
    pub channel_type: u8,
    pub sync_type: u8,
    pub data_type: u8,
    pub bit_offset: u8,
    pub byte_offset: u32,
    pub bit_count: u32,
    pub flags: u32,
    pub inval_bit_pos: u32,
    /// (cc_type, cc_val).
    pub conversion: Option<(u8, Vec<f64>)>,
}

impl Cn {
    /// A float64 little-endian time master at byte 0, unit s.
    pub fn time() -> Cn {
        Cn {
            name: "time".into(),
            unit: "s".into(),
            channel_type: 2,
            sync_type: 1,
            ..Cn::data("", "", 4, 0, 64)
        }
    }

    /// A data channel of `data_type` at `byte_offset`, `bit_count` bits.
    pub fn data(name: &str, unit: &str, data_type: u8, byte_offset: u32, bit_count: u32) -> Cn {
        Cn {
            name: name.into(),
            unit: unit.into(),
            channel_type: 0,
            sync_type: 0,
            data_type,
            bit_offset: 0,
            byte_offset,
            bit_count,
            flags: 0,
            inval_bit_pos: 0,
            conversion: None,
        }
    }
}

/// A channel group.
#[derive(Debug, Clone)]
pub struct Cg {
    pub acq_name: String,
    pub record_id: u64,
    pub cycle_count: u64,
    pub data_bytes: u32,
    pub inval_bytes: u32,
    pub flags: u16,
    pub channels: Vec<Cn>,
}

/// The data of a data group.
#[derive(Debug, Clone)]
pub enum Data {
    None,
    Dt(Vec<u8>),
    /// A DZ block of `bytes` (deflated; transposed over `columns` first when given), stating
    /// `claim` as its original length (`None`: the truth).
    Dz {
        bytes: Vec<u8>,
        columns: Option<u32>,
        claim: Option<u64>,
    },
    /// A DL list of blocks (DT or DZ).
    Dl(Vec<Data>),
    /// An HL block over a DL list.
    Hl(Vec<Data>),
}

/// A data group.
#[derive(Debug, Clone)]
pub struct Dg {
    pub record_id_bytes: u8,
    pub groups: Vec<Cg>,
    pub data: Data,
}

/// Where the blocks were put.
#[derive(Debug, Clone, Default)]
pub struct Offsets {
    pub hd: u64,
    pub dg: Vec<u64>,
    /// Per data group, its channel groups.
    pub cg: Vec<Vec<u64>>,
    /// Per data group, per channel group, its channels.
    pub cn: Vec<Vec<Vec<u64>>>,
    /// Per data group, its data blocks (DT, DZ, DL, HL), in the order written.
    pub data: Vec<Vec<u64>>,
}

/// The bytes being built.
pub struct Builder {
    pub bytes: Vec<u8>,
}

impl Builder {
    /// The ID block of `version` ("4.10") and room for the HD block.
    pub fn new(version: &str) -> Builder {
        let mut bytes = Vec::new();
        bytes.extend_from_slice(b"MDF     ");
        let mut v = version.as_bytes().to_vec();
        v.resize(8, b' ');
        bytes.extend_from_slice(&v);
        bytes.extend_from_slice(b"test    ");
        bytes.extend_from_slice(&[0; 4]);
        let number: u16 = version.replace('.', "").parse().unwrap_or(410);
        bytes.extend_from_slice(&number.to_le_bytes());
        bytes.resize(64, 0);
        Builder { bytes }
    }

    /// Append a block (8-byte aligned); its offset.
    pub fn block(&mut self, id: &[u8; 2], links: &[u64], data: &[u8]) -> u64 {
        while self.bytes.len() % 8 != 0 {
            self.bytes.push(0);
        }
        let at = self.bytes.len() as u64;
        self.bytes.extend_from_slice(b"##");
        self.bytes.extend_from_slice(id);
        self.bytes.extend_from_slice(&[0; 4]);
        let length = 24 + 8 * links.len() as u64 + data.len() as u64;
        self.bytes.extend_from_slice(&length.to_le_bytes());
        self.bytes
            .extend_from_slice(&(links.len() as u64).to_le_bytes());
        for l in links {
            self.bytes.extend_from_slice(&l.to_le_bytes());
        }
        self.bytes.extend_from_slice(data);
        at
    }

    /// Set link `i` of the block at `block`.
    pub fn patch_link(&mut self, block: u64, i: usize, value: u64) {
        patch_link(&mut self.bytes, block, i, value);
    }

    fn text(&mut self, text: &str) -> u64 {
        if text.is_empty() {
            return 0;
        }
        let mut data = text.as_bytes().to_vec();
        data.push(0);
        self.block(b"TX", &[], &data)
    }

    fn data(&mut self, data: &Data, written: &mut Vec<u64>) -> u64 {
        match data {
            Data::None => 0,
            Data::Dt(bytes) => {
                let at = self.block(b"DT", &[], bytes);
                written.push(at);
                at
            }
            Data::Dz {
                bytes,
                columns,
                claim,
            } => {
                let at = self.block(b"DZ", &[], &dz_data(bytes, *columns, *claim));
                written.push(at);
                at
            }
            Data::Dl(parts) | Data::Hl(parts) => {
                let links: Vec<u64> = parts.iter().map(|p| self.data(p, written)).collect();
                let mut all = vec![0u64];
                all.extend(&links);
                let mut dl = vec![0u8, 0, 0, 0];
                dl.extend_from_slice(&(parts.len() as u32).to_le_bytes());
                let mut offset = 0u64;
                for p in parts {
                    dl.extend_from_slice(&offset.to_le_bytes());
                    offset += match p {
                        Data::Dt(b) => b.len() as u64,
                        Data::Dz { bytes, .. } => bytes.len() as u64,
                        _ => 0,
                    };
                }
                let at = self.block(b"DL", &all, &dl);
                written.push(at);
                if let Data::Hl(_) = data {
                    let hl = self.block(b"HL", &[at], &[0, 0, 0, 0, 0, 0, 0, 0]);
                    written.push(hl);
                    return hl;
                }
                at
            }
        }
    }

    fn cc(&mut self, cc_type: u8, values: &[f64]) -> u64 {
        let mut data = vec![cc_type, 0, 0, 0, 0, 0];
        data.extend_from_slice(&(values.len() as u16).to_le_bytes());
        data.extend_from_slice(&[0; 16]);
        for v in values {
            data.extend_from_slice(&v.to_le_bytes());
        }
        self.block(b"CC", &[0, 0, 0, 0], &data)
    }

    /// The whole file: every data group with its groups, channels and data.
    pub fn file(version: &str, dgs: &[Dg]) -> (Vec<u8>, Offsets) {
        let mut b = Builder::new(version);
        let hd = b.block(b"HD", &[0; 6], &[0; 32]);
        let mut offsets = Offsets {
            hd,
            ..Default::default()
        };
        let mut next_dg = 0u64;

        for dg in dgs.iter().rev() {
            let mut written = Vec::new();
            let data = b.data(&dg.data, &mut written);
            let mut next_cg = 0u64;
            let mut cgs = Vec::new();
            let mut cns_of = Vec::new();
            for cg in dg.groups.iter().rev() {
                let mut next_cn = 0u64;
                let mut cns = Vec::new();
                for cn in cg.channels.iter().rev() {
                    let name = b.text(&cn.name);
                    let unit = b.text(&cn.unit);
                    let cc = match &cn.conversion {
                        Some((t, v)) => b.cc(*t, v),
                        None => 0,
                    };
                    let mut data = vec![cn.channel_type, cn.sync_type, cn.data_type, cn.bit_offset];
                    data.extend_from_slice(&cn.byte_offset.to_le_bytes());
                    data.extend_from_slice(&cn.bit_count.to_le_bytes());
                    data.extend_from_slice(&cn.flags.to_le_bytes());
                    data.extend_from_slice(&cn.inval_bit_pos.to_le_bytes());
                    data.extend_from_slice(&[0; 4]);
                    data.extend_from_slice(&[0; 48]);
                    next_cn = b.block(b"CN", &[next_cn, 0, name, 0, cc, 0, unit, 0], &data);
                    cns.push(next_cn);
                }
                cns.reverse();
                let acq = b.text(&cg.acq_name);
                let mut data = Vec::new();
                data.extend_from_slice(&cg.record_id.to_le_bytes());
                data.extend_from_slice(&cg.cycle_count.to_le_bytes());
                data.extend_from_slice(&cg.flags.to_le_bytes());
                data.extend_from_slice(&[0; 6]);
                data.extend_from_slice(&cg.data_bytes.to_le_bytes());
                data.extend_from_slice(&cg.inval_bytes.to_le_bytes());
                next_cg = b.block(b"CG", &[next_cg, next_cn, acq, 0, 0, 0], &data);
                cgs.push(next_cg);
                cns_of.push(cns);
            }
            cgs.reverse();
            cns_of.reverse();
            let mut data_bytes = vec![dg.record_id_bytes];
            data_bytes.extend_from_slice(&[0; 7]);
            next_dg = b.block(b"DG", &[next_dg, next_cg, data, 0], &data_bytes);
            offsets.dg.push(next_dg);
            offsets.cg.push(cgs);
            offsets.cn.push(cns_of);
            offsets.data.push(written);
        }
        // Written last to first.
        offsets.dg.reverse();
        offsets.cg.reverse();
        offsets.cn.reverse();
        offsets.data.reverse();
        b.patch_link(hd, 0, next_dg);
        (b.bytes, offsets)
    }
}

/// Set link `i` of the block at `block` in `bytes`.
pub fn patch_link(bytes: &mut [u8], block: u64, i: usize, value: u64) {
    let at = block as usize + 24 + 8 * i;
    bytes[at..at + 8].copy_from_slice(&value.to_le_bytes());
}

/// The data section of a DZ block holding `bytes`.
pub fn dz_data(bytes: &[u8], columns: Option<u32>, claim: Option<u64>) -> Vec<u8> {
    use std::io::Write;
    let arranged = match columns {
        Some(c) => transpose(bytes, c as usize),
        None => bytes.to_vec(),
    };
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    z.write_all(&arranged).unwrap();
    let zipped = z.finish().unwrap();
    let mut data = b"DT".to_vec();
    data.push(if columns.is_some() { 1 } else { 0 });
    data.push(0);
    data.extend_from_slice(&columns.unwrap_or(0).to_le_bytes());
    data.extend_from_slice(&claim.unwrap_or(bytes.len() as u64).to_le_bytes());
    data.extend_from_slice(&(zipped.len() as u64).to_le_bytes());
    data.extend_from_slice(&zipped);
    data
}

/// Write the first whole rows of `bytes` column by column, the rest as it is.
pub fn transpose(bytes: &[u8], columns: usize) -> Vec<u8> {
    let rows = bytes.len() / columns;
    let mut out = Vec::with_capacity(bytes.len());
    for c in 0..columns {
        for r in 0..rows {
            out.push(bytes[r * columns + c]);
        }
    }
    out.extend_from_slice(&bytes[rows * columns..]);
    out
}

/// Records of f64 time and f64 values, little-endian, one row per time.
pub fn f64_records(rows: &[Vec<f64>]) -> Vec<u8> {
    rows.iter()
        .flat_map(|r| r.iter().flat_map(|v| v.to_le_bytes()))
        .collect()
}

/// A sorted data group of `rows` of f64 time and f64 channels (named, with units).
pub fn f64_group(
    acq_name: &str,
    channels: &[(&str, &str)],
    rows: &[Vec<f64>],
    data: impl FnOnce(Vec<u8>) -> Data,
) -> Dg {
    let mut cns = vec![Cn::time()];
    for (k, (name, unit)) in channels.iter().enumerate() {
        cns.push(Cn::data(name, unit, 4, 8 * (k as u32 + 1), 64));
    }
    Dg {
        record_id_bytes: 0,
        groups: vec![Cg {
            acq_name: acq_name.into(),
            record_id: 0,
            cycle_count: rows.len() as u64,
            data_bytes: 8 * (channels.len() as u32 + 1),
            inval_bytes: 0,
            flags: 0,
            channels: cns,
        }],
        data: data(f64_records(rows)),
    }
}

/// A road stop at 100 Hz: 20 m/s, braking at 5 m/s² from 0.5 s, to standstill, 3 s in all;
/// rows of (time, speed km/h).
pub fn stop_rows() -> Vec<Vec<f64>> {
    (0..=300)
        .map(|i| {
            let t = i as f64 / 100.0;
            let v = if t < 0.5 {
                20.0
            } else {
                (20.0 - 5.0 * (t - 0.5)).max(0.0)
            };
            vec![t, v * 3.6]
        })
        .collect()
}
