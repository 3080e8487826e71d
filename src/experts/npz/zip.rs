//! A small zip reader and writer (stored and deflate entries, no zip64), with
//! the ceiling on inflated bytes that keeps a small file from unpacking to gigabytes.

use super::*;
use std::io::Read;

pub(super) const LOCAL_SIG: u32 = 0x0403_4b50;
pub(super) const CENTRAL_SIG: u32 = 0x0201_4b50;
pub(super) const EOCD_SIG: u32 = 0x0605_4b50;
pub(super) const ZIP64_LOCATOR_SIG: u32 = 0x0706_4b50;

pub(super) fn u16_at(b: &[u8], at: usize) -> Option<u16> {
    b.get(at..at + 2).map(|s| u16::from_le_bytes([s[0], s[1]]))
}
pub(super) fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    b.get(at..at + 4)
        .map(|s| u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
}

pub(super) fn crc32(data: &[u8]) -> u32 {
    let mut c = flate2::Crc::new();
    c.update(data);
    c.sum()
}

/// The most bytes an archive may inflate to (the entries read, summed): a
/// ceiling checked against the zip's declared sizes before anything is
/// inflated, so that a small file cannot unpack to gigabytes (a zip bomb).
/// 1 GiB holds a D4RL dataset of a million steps of Blocked Ant.
pub const MAX_INFLATED_BYTES: u64 = 1 << 30;

/// One central-directory entry, before its data is read.
pub(super) struct ZipEntry {
    pub(super) name: String,
    pub(super) method: u16,
    pub(super) crc: u32,
    pub(super) csize: u32,
    pub(super) size: u32,
    pub(super) offset: u32,
}

/// Reads every entry of a zip archive: (name, uncompressed bytes), in
/// central-directory order. Sizes and methods come from the central directory
/// (numpy's `savez` writes zip64 placeholders into the local headers).
pub fn read_zip(bytes: &[u8]) -> Result<Vec<(String, Vec<u8>)>, NpzProblem> {
    read_zip_where(bytes, &|_| true)
}

/// [`read_zip`], inflating only the entries `wanted` names (the others are
/// listed with no bytes). The declared sizes of the wanted entries must sum
/// to at most [`MAX_INFLATED_BYTES`], and each must inflate to exactly its
/// declared size.
pub fn read_zip_where(
    bytes: &[u8],
    wanted: &dyn Fn(&str) -> bool,
) -> Result<Vec<(String, Vec<u8>)>, NpzProblem> {
    let listed = central_directory(bytes)?;
    let declared: u64 = listed
        .iter()
        .filter(|e| wanted(&e.name))
        .map(|e| e.size as u64)
        .sum();
    if declared > MAX_INFLATED_BYTES {
        return Err(NpzProblem::TooLarge {
            declared,
            limit: MAX_INFLATED_BYTES,
        });
    }
    let mut entries = Vec::with_capacity(listed.len());
    for e in listed {
        let data = if wanted(&e.name) {
            entry_data(bytes, &e)?
        } else {
            Vec::new()
        };
        entries.push((e.name, data));
    }
    Ok(entries)
}

pub(super) fn central_directory(bytes: &[u8]) -> Result<Vec<ZipEntry>, NpzProblem> {
    if bytes.is_empty() {
        return Err(NpzProblem::Empty);
    }
    if bytes.starts_with(NPY_MAGIC) {
        return Err(NpzProblem::SingleNpy);
    }
    if bytes.len() < 22 || !(bytes.starts_with(b"PK\x03\x04") || bytes.starts_with(b"PK\x05\x06")) {
        return Err(NpzProblem::NotZip);
    }
    let corrupt = |m: &str| NpzProblem::CorruptZip(m.to_string());
    let lowest = bytes.len().saturating_sub(22 + 65535);
    let eocd = (lowest..=bytes.len() - 22)
        .rev()
        .find(|&p| u32_at(bytes, p) == Some(EOCD_SIG))
        .ok_or_else(|| corrupt("no end-of-central-directory record (truncated file?)"))?;
    let field16 = |o: usize| u16_at(bytes, eocd + o).unwrap_or(0);
    let field32 = |o: usize| u32_at(bytes, eocd + o).unwrap_or(0);
    let (disk, cd_disk, n_entries, cd_size, cd_offset) = (
        field16(4),
        field16(6),
        field16(10),
        field32(12),
        field32(16),
    );
    if n_entries == 0xFFFF
        || cd_size == 0xFFFF_FFFF
        || cd_offset == 0xFFFF_FFFF
        || (eocd >= 20 && u32_at(bytes, eocd - 20) == Some(ZIP64_LOCATOR_SIG))
    {
        return Err(NpzProblem::Zip64);
    }
    if disk != 0 || cd_disk != 0 {
        return Err(corrupt("multi-part archives are not supported"));
    }
    // Each entry takes at least 46 bytes: a count the file cannot hold is corrupt.
    if n_entries as usize * 46 > bytes.len() {
        return Err(corrupt(
            "the central directory lists more entries than the file can hold",
        ));
    }
    let mut entries = Vec::with_capacity(n_entries as usize);
    let mut p = cd_offset as usize;
    for _ in 0..n_entries {
        if u32_at(bytes, p) != Some(CENTRAL_SIG) {
            return Err(corrupt("bad central directory entry"));
        }
        let g16 = |o: usize| u16_at(bytes, p + o).unwrap_or(0);
        let g32 = |o: usize| u32_at(bytes, p + o).unwrap_or(0);
        let (flags, method, crc) = (g16(8), g16(10), g32(16));
        let (csize, size, name_len, extra_len, comment_len, offset) = (
            g32(20),
            g32(24),
            g16(28) as usize,
            g16(30) as usize,
            g16(32) as usize,
            g32(42),
        );
        let name_bytes = bytes
            .get(p + 46..p + 46 + name_len)
            .ok_or_else(|| corrupt("central directory runs past the end of the file"))?;
        let name = String::from_utf8_lossy(name_bytes).into_owned();
        p += 46 + name_len + extra_len + comment_len;
        if csize == 0xFFFF_FFFF || size == 0xFFFF_FFFF || offset == 0xFFFF_FFFF {
            return Err(NpzProblem::Zip64);
        }
        if flags & 1 != 0 {
            return Err(NpzProblem::Encrypted { entry: name });
        }
        if method != 0 && method != 8 {
            return Err(NpzProblem::UnsupportedCompression {
                entry: name,
                method,
            });
        }
        entries.push(ZipEntry {
            name,
            method,
            crc,
            csize,
            size,
            offset,
        });
    }
    // The entry count and the directory's size must agree: a count that is
    // too small would silently leave arrays out.
    if p != cd_offset as usize + cd_size as usize || field16(8) != n_entries {
        return Err(corrupt(
            "the central directory's size or entry count disagrees with its entries",
        ));
    }
    Ok(entries)
}

/// An entry's bytes: stored, or inflated to no more than its declared size.
pub(super) fn entry_data(bytes: &[u8], e: &ZipEntry) -> Result<Vec<u8>, NpzProblem> {
    let corrupt = |m: &str| NpzProblem::CorruptZip(m.to_string());
    let name = &e.name;
    let lo = e.offset as usize;
    if u32_at(bytes, lo) != Some(LOCAL_SIG) {
        return Err(corrupt(&format!("bad local header for entry '{name}'")));
    }
    let start = lo
        + 30
        + u16_at(bytes, lo + 26).unwrap_or(0) as usize
        + u16_at(bytes, lo + 28).unwrap_or(0) as usize;
    let raw = bytes
        .get(start..start + e.csize as usize)
        .ok_or_else(|| corrupt(&format!("entry '{name}' runs past the end of the file")))?;
    let data = if e.method == 0 {
        raw.to_vec()
    } else {
        // Deflate expands at most 1032:1; never reserve more than that.
        let cap = (e.size as usize).min(raw.len().saturating_mul(1032) + 64);
        let mut out = Vec::with_capacity(cap);
        flate2::read::DeflateDecoder::new(raw)
            .take(e.size as u64 + 1)
            .read_to_end(&mut out)
            .map_err(|err| corrupt(&format!("entry '{name}' does not inflate: {err}")))?;
        out
    };
    if data.len() != e.size as usize {
        return Err(corrupt(&format!(
            "entry '{name}' has {} bytes, its header says {}",
            data.len(),
            e.size
        )));
    }
    if crc32(&data) != e.crc {
        return Err(NpzProblem::CrcMismatch {
            entry: name.clone(),
        });
    }
    Ok(data)
}

/// Writes a zip archive of stored (uncompressed) entries with valid CRC-32s and
/// a fixed timestamp (1980-01-01), so equal input gives equal bytes. No zip64:
/// an entry over 4 GiB gets placeholder sizes, which [`read_zip`] rejects as zip64.
pub fn write_zip(entries: &[(&str, &[u8])]) -> Vec<u8> {
    let sat = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
    let mut out = Vec::new();
    let mut central = Vec::new();
    for (name, data) in entries {
        let offset = sat(out.len());
        let crc = crc32(data);
        let size = sat(data.len());
        let name_len = u16::try_from(name.len()).unwrap_or(u16::MAX);
        let name = &name.as_bytes()[..name_len as usize];
        // Local header.
        out.extend_from_slice(&LOCAL_SIG.to_le_bytes());
        out.extend_from_slice(&20u16.to_le_bytes()); // version needed
        out.extend_from_slice(&0u16.to_le_bytes()); // flags
        out.extend_from_slice(&0u16.to_le_bytes()); // stored
        out.extend_from_slice(&0u16.to_le_bytes()); // time
        out.extend_from_slice(&0x21u16.to_le_bytes()); // date: 1980-01-01
        out.extend_from_slice(&crc.to_le_bytes());
        out.extend_from_slice(&size.to_le_bytes());
        out.extend_from_slice(&size.to_le_bytes());
        out.extend_from_slice(&name_len.to_le_bytes());
        out.extend_from_slice(&0u16.to_le_bytes()); // extra length
        out.extend_from_slice(name);
        out.extend_from_slice(data);
        // Central directory entry.
        central.extend_from_slice(&CENTRAL_SIG.to_le_bytes());
        central.extend_from_slice(&20u16.to_le_bytes()); // version made by
        central.extend_from_slice(&20u16.to_le_bytes()); // version needed
        central.extend_from_slice(&0u16.to_le_bytes()); // flags
        central.extend_from_slice(&0u16.to_le_bytes()); // stored
        central.extend_from_slice(&0u16.to_le_bytes()); // time
        central.extend_from_slice(&0x21u16.to_le_bytes()); // date
        central.extend_from_slice(&crc.to_le_bytes());
        central.extend_from_slice(&size.to_le_bytes());
        central.extend_from_slice(&size.to_le_bytes());
        central.extend_from_slice(&name_len.to_le_bytes());
        central.extend_from_slice(&[0u8; 12]); // extra, comment, disk, internal attr, external attr
        central.extend_from_slice(&offset.to_le_bytes());
        central.extend_from_slice(name);
    }
    let cd_offset = sat(out.len());
    let cd_size = sat(central.len());
    let n = u16::try_from(entries.len()).unwrap_or(u16::MAX);
    out.extend_from_slice(&central);
    out.extend_from_slice(&EOCD_SIG.to_le_bytes());
    out.extend_from_slice(&[0u8; 4]); // disk numbers
    out.extend_from_slice(&n.to_le_bytes());
    out.extend_from_slice(&n.to_le_bytes());
    out.extend_from_slice(&cd_size.to_le_bytes());
    out.extend_from_slice(&cd_offset.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes()); // comment length
    out
}
