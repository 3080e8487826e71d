//! Reading and writing NumPy `.npz` archives, and importing expert
//! demonstrations stored in them in the D4RL layout.
//!
//! An `.npz` is a zip archive of `.npy` files (`name.npy`), written by
//! `np.savez` (stored entries) or `np.savez_compressed` (deflate). This module
//! has its own small zip reader and writer (local headers + central directory;
//! no zip64) over `flate2`'s raw deflate and CRC-32, and an NPY v1/v2/v3 parser.
//!
//! Supported dtypes: `<f4`, `<f8`, `|b1`, `<i4`, `<i8`, `|u1`, and 0-d unicode
//! strings `<U{n}` (only for the optional `source` array). Little-endian and C
//! order only; anything else is a clear error.

use super::demos::{DemoSet, DemoTrajectory};
use std::fmt;
use std::io::Read;
use std::path::Path;

/// The elements of an array, in C (row-major) order.
#[derive(Debug, Clone, PartialEq)]
pub enum NpyData {
    F32(Vec<f32>),
    F64(Vec<f64>),
    Bool(Vec<bool>),
    I32(Vec<i32>),
    I64(Vec<i64>),
    U8(Vec<u8>),
    /// A 0-d unicode string (`<U{n}`), as `np.array("text")` gives.
    Str(String),
}

/// One `.npy` array: its shape and elements.
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray {
    pub shape: Vec<usize>,
    pub data: NpyData,
}

/// A problem with an `.npz` archive or the arrays in it; [`NpzError`] adds the file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NpzProblem {
    #[error("cannot read the file: {0}")]
    Io(String),
    #[error("the file is empty (expected a .npz archive written by numpy.savez or numpy.savez_compressed)")]
    Empty,
    #[error("this is a single .npy array, not a .npz archive (expected the arrays saved together with numpy.savez(path, observations=..., actions=..., ...))")]
    SingleNpy,
    #[error("not a zip archive (expected a .npz archive written by numpy.savez or numpy.savez_compressed)")]
    NotZip,
    #[error("zip64 archives are not supported (expected a .npz under 2 GiB with fewer than 65535 arrays)")]
    Zip64,
    #[error("the archive declares {declared} bytes of arrays, above the limit of {limit} (1 GiB; a .npz that unpacks to more is refused before anything is unpacked)")]
    TooLarge { declared: u64, limit: u64 },
    #[error("corrupt zip archive: {0}")]
    CorruptZip(String),
    #[error("entry '{entry}' is encrypted (expected a plain .npz written by numpy)")]
    Encrypted { entry: String },
    #[error("entry '{entry}' uses zip compression method {method} (expected 0, stored, or 8, deflate, as numpy writes)")]
    UnsupportedCompression { entry: String, method: u16 },
    #[error("entry '{entry}' fails its CRC-32 check (the archive is corrupt)")]
    CrcMismatch { entry: String },
    #[error("entry '{entry}' is not a .npy array (expected only name.npy entries, as numpy.savez writes)")]
    NotNpy { entry: String },
    #[error("the archive holds array '{array}' twice")]
    Duplicate { array: String },
    #[error("array '{array}': invalid .npy data: {problem}")]
    BadNpy { array: String, problem: String },
    #[error(
        "array '{array}' has unsupported dtype '{descr}' (supported: <f4, <f8, |b1, <i4, <i8, |u1)"
    )]
    UnsupportedDtype { array: String, descr: String },
    #[error("array '{array}' is big-endian ('{descr}'); expected little-endian (save arr.astype(arr.dtype.newbyteorder('<')))")]
    BigEndian { array: String, descr: String },
    #[error(
        "array '{array}' is in Fortran order; expected C order (save np.ascontiguousarray(arr))"
    )]
    FortranOrder { array: String },
    #[error(
        "missing array '{array}' (expected {expected}); found: {}",
        list(found)
    )]
    Missing {
        array: String,
        expected: String,
        found: Vec<String>,
    },
    #[error("missing arrays 'terminals' and 'timeouts' (expected at least one boolean array [N] marking the last step of each trajectory); found: {}", list(found))]
    MissingFlags { found: Vec<String> },
    #[error("unknown array '{array}': did you mean '{near}'? (expected observations, actions, rewards, terminals, timeouts, agent_type, source; other arrays are skipped with a warning)")]
    Unknown { array: String, near: String },
    #[error("array '{array}' has shape {} (expected {expected})", shape_str(shape))]
    WrongShape {
        array: String,
        shape: Vec<usize>,
        expected: String,
    },
    #[error("array '{array}' has dtype '{descr}' (expected {expected})")]
    WrongKind {
        array: String,
        descr: String,
        expected: String,
    },
    #[error("array '{array}' has {rows} rows but '{reference}' has {reference_rows} (expected one row per step)")]
    RowMismatch {
        array: String,
        rows: usize,
        reference: String,
        reference_rows: usize,
    },
    #[error("array 'observations' has no rows (expected at least one step)")]
    NoSteps,
    #[error("array '{array}' has a non-finite or out-of-f32-range value {value:e} at row {row}, column {col} (expected finite numbers)")]
    NonFinite {
        array: String,
        row: usize,
        col: usize,
        value: f64,
    },
    #[error("array '{array}' has value {value} at row {row} (expected {expected})")]
    BadValue {
        array: String,
        row: usize,
        value: String,
        expected: String,
    },
    #[error("array 'agent_type' changes from {from} to {to} at row {row}, inside the trajectory that starts at row {start} (expected one agent type per trajectory: end each trajectory with a terminal or timeout flag)")]
    TypeChanges {
        row: usize,
        start: usize,
        from: usize,
        to: usize,
    },
}

fn list(names: &[String]) -> String {
    if names.is_empty() {
        "no arrays".to_string()
    } else {
        names.join(", ")
    }
}

fn shape_str(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => {
            let parts: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
            format!("({})", parts.join(", "))
        }
    }
}

/// An [`NpzProblem`] in a named file (a path, or a label such as an artifact key).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: {problem}")]
pub struct NpzError {
    pub file: String,
    pub problem: NpzProblem,
}

impl NpzProblem {
    fn in_file(self, file: &str) -> NpzError {
        NpzError {
            file: file.to_string(),
            problem: self,
        }
    }
}

// ---------------------------------------------------------------------------
// NPY arrays
// ---------------------------------------------------------------------------

const NPY_MAGIC: &[u8; 6] = b"\x93NUMPY";

impl NpyArray {
    pub fn new(shape: Vec<usize>, data: NpyData) -> Self {
        NpyArray { shape, data }
    }
    pub fn f32(shape: Vec<usize>, v: Vec<f32>) -> Self {
        Self::new(shape, NpyData::F32(v))
    }
    pub fn f64(shape: Vec<usize>, v: Vec<f64>) -> Self {
        Self::new(shape, NpyData::F64(v))
    }
    pub fn bool(shape: Vec<usize>, v: Vec<bool>) -> Self {
        Self::new(shape, NpyData::Bool(v))
    }
    pub fn i32(shape: Vec<usize>, v: Vec<i32>) -> Self {
        Self::new(shape, NpyData::I32(v))
    }
    pub fn i64(shape: Vec<usize>, v: Vec<i64>) -> Self {
        Self::new(shape, NpyData::I64(v))
    }
    pub fn u8(shape: Vec<usize>, v: Vec<u8>) -> Self {
        Self::new(shape, NpyData::U8(v))
    }
    /// A 0-d string array.
    pub fn string(s: &str) -> Self {
        Self::new(vec![], NpyData::Str(s.to_string()))
    }

    /// The NumPy dtype string, e.g. `<f4`.
    pub fn descr(&self) -> String {
        match &self.data {
            NpyData::F32(_) => "<f4".into(),
            NpyData::F64(_) => "<f8".into(),
            NpyData::Bool(_) => "|b1".into(),
            NpyData::I32(_) => "<i4".into(),
            NpyData::I64(_) => "<i8".into(),
            NpyData::U8(_) => "|u1".into(),
            NpyData::Str(s) => format!("<U{}", s.chars().count().max(1)),
        }
    }

    /// Number of elements (the product of the shape).
    pub fn n_elements(&self) -> usize {
        self.shape.iter().product()
    }

    /// Encodes the array as `.npy` (version 1.0, or 2.0 for very long headers),
    /// with the header padded to 64 bytes as numpy does.
    pub fn to_npy_bytes(&self) -> Vec<u8> {
        let dict = format!(
            "{{'descr': '{}', 'fortran_order': False, 'shape': {}, }}",
            self.descr(),
            shape_str(&self.shape)
        );
        // Prefix: magic (6) + version (2) + header length (2 in v1, 4 in v2).
        let (version, prefix) = if dict.len() + 1 + 10 <= 65535 {
            (1u8, 10usize)
        } else {
            (2u8, 12usize)
        };
        let unpadded = prefix + dict.len() + 1;
        let pad = (64 - unpadded % 64) % 64;
        let hlen = dict.len() + pad + 1;
        let mut out = Vec::with_capacity(prefix + hlen + self.data_bytes_len());
        out.extend_from_slice(NPY_MAGIC);
        out.push(version);
        out.push(0);
        if version == 1 {
            out.extend_from_slice(&(hlen as u16).to_le_bytes());
        } else {
            out.extend_from_slice(&(hlen as u32).to_le_bytes());
        }
        out.extend_from_slice(dict.as_bytes());
        out.extend(std::iter::repeat_n(b' ', pad));
        out.push(b'\n');
        match &self.data {
            NpyData::F32(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            NpyData::F64(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            NpyData::Bool(v) => out.extend(v.iter().map(|&b| b as u8)),
            NpyData::I32(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            NpyData::I64(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            NpyData::U8(v) => out.extend_from_slice(v),
            NpyData::Str(s) => {
                let n = s.chars().count().max(1);
                let mut k = 0;
                for c in s.chars() {
                    out.extend_from_slice(&(c as u32).to_le_bytes());
                    k += 1;
                }
                for _ in k..n {
                    out.extend_from_slice(&0u32.to_le_bytes());
                }
            }
        }
        out
    }

    fn data_bytes_len(&self) -> usize {
        match &self.data {
            NpyData::F32(v) => 4 * v.len(),
            NpyData::F64(v) => 8 * v.len(),
            NpyData::Bool(v) => v.len(),
            NpyData::I32(v) => 4 * v.len(),
            NpyData::I64(v) => 8 * v.len(),
            NpyData::U8(v) => v.len(),
            NpyData::Str(s) => 4 * s.chars().count().max(1),
        }
    }

    /// Parses `.npy` bytes; `name` is the array's name for error messages.
    pub fn from_npy_bytes(bytes: &[u8], name: &str) -> Result<NpyArray, NpzProblem> {
        let bad = |problem: String| NpzProblem::BadNpy {
            array: name.to_string(),
            problem,
        };
        if bytes.len() < 10 || &bytes[..6] != NPY_MAGIC {
            return Err(bad("missing the \\x93NUMPY magic".into()));
        }
        let (major, minor) = (bytes[6], bytes[7]);
        let (hlen, start): (usize, usize) = match major {
            1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
            2 | 3 if bytes.len() >= 12 => (
                u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
                12,
            ),
            _ => {
                return Err(bad(format!(
                    "unsupported .npy version {major}.{minor} (expected 1.0, 2.0 or 3.0)"
                )))
            }
        };
        let end = start
            .checked_add(hlen)
            .filter(|&e| e <= bytes.len())
            .ok_or_else(|| bad("the header runs past the end of the data".into()))?;
        let raw = &bytes[start..end];
        let header: String = if major == 3 {
            std::str::from_utf8(raw)
                .map_err(|_| bad("the header is not UTF-8".into()))?
                .to_string()
        } else {
            raw.iter().map(|&b| b as char).collect() // latin-1
        };
        let header = parse_header(&header).map_err(bad)?;
        let shape = header.shape;
        let n = shape
            .iter()
            .try_fold(1usize, |a, &d| a.checked_mul(d))
            .ok_or_else(|| bad(format!("shape {} is too large", shape_str(&shape))))?;
        let descr = header.descr;
        let d = descr.as_bytes();
        let unsupported = || NpzProblem::UnsupportedDtype {
            array: name.to_string(),
            descr: descr.clone(),
        };
        if d.len() < 3 {
            return Err(unsupported());
        }
        let (order, kind) = (d[0], d[1]);
        let Some(size) = descr.get(2..) else {
            return Err(unsupported());
        };
        let one_byte = size == "1";
        if !matches!(order, b'<' | b'>' | b'|' | b'=') {
            return Err(unsupported());
        }
        let supported = matches!(
            (kind, size),
            (b'f', "4") | (b'f', "8") | (b'b', "1") | (b'i', "4") | (b'i', "8") | (b'u', "1")
        ) || (kind == b'U' && size.parse::<usize>().is_ok());
        if !supported {
            return Err(unsupported());
        }
        if order == b'>' && !one_byte {
            return Err(NpzProblem::BigEndian {
                array: name.to_string(),
                descr: descr.clone(),
            });
        }
        if order != b'<' && !one_byte {
            return Err(unsupported());
        }
        if header.fortran_order && shape.len() >= 2 {
            return Err(NpzProblem::FortranOrder {
                array: name.to_string(),
            });
        }
        let item = size
            .parse::<usize>()
            .ok()
            .and_then(|k| k.checked_mul(if kind == b'U' { 4 } else { 1 }));
        let data = &bytes[end..];
        let want = item.and_then(|i| n.checked_mul(i));
        if want != Some(data.len()) {
            return Err(bad(format!(
                "expected {} data bytes for shape {} and dtype '{descr}', found {}",
                want.map_or("too many".to_string(), |w| w.to_string()),
                shape_str(&shape),
                data.len()
            )));
        }
        let data = match (kind, item.unwrap_or(0)) {
            (b'f', 4) => NpyData::F32(
                data.chunks_exact(4)
                    .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                    .collect(),
            ),
            (b'f', _) => NpyData::F64(
                data.chunks_exact(8)
                    .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
                    .collect(),
            ),
            (b'b', _) => NpyData::Bool(data.iter().map(|&b| b != 0).collect()),
            (b'i', 4) => NpyData::I32(
                data.chunks_exact(4)
                    .map(|c| i32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                    .collect(),
            ),
            (b'i', _) => NpyData::I64(
                data.chunks_exact(8)
                    .map(|c| i64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
                    .collect(),
            ),
            (b'u', _) => NpyData::U8(data.to_vec()),
            _ => {
                if !shape.is_empty() {
                    return Err(NpzProblem::WrongShape {
                        array: name.to_string(),
                        shape,
                        expected: "a 0-d string, as np.array(\"text\") gives".into(),
                    });
                }
                let mut s = String::new();
                for c in data.chunks_exact(4) {
                    let u = u32::from_le_bytes([c[0], c[1], c[2], c[3]]);
                    if u == 0 {
                        break;
                    }
                    s.push(char::from_u32(u).ok_or_else(|| {
                        bad(format!("invalid unicode code point {u:#x} in string"))
                    })?);
                }
                NpyData::Str(s)
            }
        };
        Ok(NpyArray { shape, data })
    }
}

struct Header {
    descr: String,
    fortran_order: bool,
    shape: Vec<usize>,
}

/// A Python literal, as far as NPY headers use them.
#[derive(Debug)]
enum PyVal {
    Str(String),
    Bool(bool),
    Int(u64),
    Seq(Vec<PyVal>),
    None,
}

struct Lexer<'a> {
    s: &'a [u8],
    i: usize,
}

impl Lexer<'_> {
    fn ws(&mut self) {
        while self.i < self.s.len() && (self.s[self.i] as char).is_ascii_whitespace() {
            self.i += 1;
        }
    }
    fn peek(&mut self) -> Option<u8> {
        self.ws();
        self.s.get(self.i).copied()
    }
    fn eat(&mut self, c: u8) -> bool {
        if self.peek() == Some(c) {
            self.i += 1;
            true
        } else {
            false
        }
    }
    fn expect(&mut self, c: u8) -> Result<(), String> {
        if self.eat(c) {
            Ok(())
        } else {
            Err(format!(
                "malformed header: expected '{}' at byte {}",
                c as char, self.i
            ))
        }
    }
    fn value(&mut self) -> Result<PyVal, String> {
        match self.peek() {
            Some(q @ (b'\'' | b'"')) => {
                self.i += 1;
                let mut out = Vec::new();
                loop {
                    match self.s.get(self.i) {
                        None => return Err("malformed header: unterminated string".into()),
                        Some(&b'\\') => {
                            if let Some(&c) = self.s.get(self.i + 1) {
                                out.push(c);
                            }
                            self.i += 2;
                        }
                        Some(&c) if c == q => {
                            self.i += 1;
                            break;
                        }
                        Some(&c) => {
                            out.push(c);
                            self.i += 1;
                        }
                    }
                }
                Ok(PyVal::Str(String::from_utf8_lossy(&out).into_owned()))
            }
            Some(open @ (b'(' | b'[')) => {
                self.i += 1;
                let close = if open == b'(' { b')' } else { b']' };
                let mut items = Vec::new();
                loop {
                    if self.eat(close) {
                        break;
                    }
                    items.push(self.value()?);
                    if !self.eat(b',') {
                        self.expect(close)?;
                        break;
                    }
                }
                Ok(PyVal::Seq(items))
            }
            Some(c) if c.is_ascii_digit() => {
                let st = self.i;
                while self.i < self.s.len() && self.s[self.i].is_ascii_digit() {
                    self.i += 1;
                }
                let txt = String::from_utf8_lossy(&self.s[st..self.i]).into_owned();
                if self.s.get(self.i) == Some(&b'L') {
                    self.i += 1; // Python 2 long suffix
                }
                txt.parse()
                    .map(PyVal::Int)
                    .map_err(|_| format!("malformed header: bad integer '{txt}'"))
            }
            Some(c) if c.is_ascii_alphabetic() => {
                let st = self.i;
                while self.i < self.s.len() && self.s[self.i].is_ascii_alphanumeric() {
                    self.i += 1;
                }
                match &self.s[st..self.i] {
                    b"True" => Ok(PyVal::Bool(true)),
                    b"False" => Ok(PyVal::Bool(false)),
                    b"None" => Ok(PyVal::None),
                    w => Err(format!(
                        "malformed header: unexpected '{}'",
                        String::from_utf8_lossy(w)
                    )),
                }
            }
            _ => Err(format!(
                "malformed header: unexpected input at byte {}",
                self.i
            )),
        }
    }
}

fn parse_header(text: &str) -> Result<Header, String> {
    let mut lx = Lexer {
        s: text.as_bytes(),
        i: 0,
    };
    lx.expect(b'{')?;
    let (mut descr, mut fortran, mut shape) = (None, None, None);
    loop {
        if lx.eat(b'}') {
            break;
        }
        let key = match lx.value()? {
            PyVal::Str(k) => k,
            _ => return Err("malformed header: dictionary keys must be strings".into()),
        };
        lx.expect(b':')?;
        let v = lx.value()?;
        match key.as_str() {
            "descr" => {
                descr = Some(match v {
                    PyVal::Str(s) => s,
                    _ => "a structured dtype".to_string(),
                })
            }
            "fortran_order" => match v {
                PyVal::Bool(b) => fortran = Some(b),
                _ => return Err("malformed header: 'fortran_order' is not True or False".into()),
            },
            "shape" => match v {
                PyVal::Seq(items) => {
                    let mut dims = Vec::with_capacity(items.len());
                    for it in items {
                        match it {
                            PyVal::Int(d) => dims.push(
                                usize::try_from(d)
                                    .map_err(|_| "shape dimension too large".to_string())?,
                            ),
                            _ => return Err("malformed header: 'shape' holds a non-integer".into()),
                        }
                    }
                    shape = Some(dims)
                }
                _ => return Err("malformed header: 'shape' is not a tuple".into()),
            },
            _ => {}
        }
        if !lx.eat(b',') {
            lx.expect(b'}')?;
            break;
        }
    }
    Ok(Header {
        descr: descr.ok_or("malformed header: no 'descr'")?,
        fortran_order: fortran.ok_or("malformed header: no 'fortran_order'")?,
        shape: shape.ok_or("malformed header: no 'shape'")?,
    })
}

// ---------------------------------------------------------------------------
// Zip archives
// ---------------------------------------------------------------------------

const LOCAL_SIG: u32 = 0x0403_4b50;
const CENTRAL_SIG: u32 = 0x0201_4b50;
const EOCD_SIG: u32 = 0x0605_4b50;
const ZIP64_LOCATOR_SIG: u32 = 0x0706_4b50;

fn u16_at(b: &[u8], at: usize) -> Option<u16> {
    b.get(at..at + 2).map(|s| u16::from_le_bytes([s[0], s[1]]))
}
fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    b.get(at..at + 4)
        .map(|s| u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
}

fn crc32(data: &[u8]) -> u32 {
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
struct ZipEntry {
    name: String,
    method: u16,
    crc: u32,
    csize: u32,
    size: u32,
    offset: u32,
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

fn central_directory(bytes: &[u8]) -> Result<Vec<ZipEntry>, NpzProblem> {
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
fn entry_data(bytes: &[u8], e: &ZipEntry) -> Result<Vec<u8>, NpzProblem> {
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

/// Writes arrays as an uncompressed `.npz` (as `np.savez` would; each stored as `name.npy`).
pub fn write_npz(arrays: &[(&str, NpyArray)]) -> Vec<u8> {
    let named: Vec<(String, Vec<u8>)> = arrays
        .iter()
        .map(|(n, a)| (format!("{n}.npy"), a.to_npy_bytes()))
        .collect();
    let refs: Vec<(&str, &[u8])> = named
        .iter()
        .map(|(n, b)| (n.as_str(), b.as_slice()))
        .collect();
    write_zip(&refs)
}

/// The raw `.npy` entries of an `.npz`, names without `.npy`, unparsed.
fn npz_entries(bytes: &[u8]) -> Result<Vec<(String, Vec<u8>)>, NpzProblem> {
    npz_entries_where(bytes, &|_| true)
}

/// [`npz_entries`], inflating only the entries `wanted` names.
fn npz_entries_where(
    bytes: &[u8],
    wanted: &dyn Fn(&str) -> bool,
) -> Result<Vec<(String, Vec<u8>)>, NpzProblem> {
    let mut out: Vec<(String, Vec<u8>)> = Vec::new();
    for (entry, data) in read_zip_where(bytes, wanted)? {
        let Some(name) = entry.strip_suffix(".npy") else {
            if entry.ends_with('/') {
                continue; // a directory entry
            }
            return Err(NpzProblem::NotNpy { entry });
        };
        if out.iter().any(|(n, _)| n == name) {
            return Err(NpzProblem::Duplicate {
                array: name.to_string(),
            });
        }
        out.push((name.to_string(), data));
    }
    Ok(out)
}

/// Parses every array of an `.npz` held in memory (names without `.npy`).
pub fn read_npz_bytes(bytes: &[u8]) -> Result<Vec<(String, NpyArray)>, NpzProblem> {
    npz_entries(bytes)?
        .into_iter()
        .map(|(n, d)| NpyArray::from_npy_bytes(&d, &n).map(|a| (n, a)))
        .collect()
}

/// Reads every array of an `.npz` file.
pub fn read_npz(path: &Path) -> Result<Vec<(String, NpyArray)>, NpzError> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| NpzProblem::Io(e.to_string()).in_file(&file))?;
    read_npz_bytes(&bytes).map_err(|p| p.in_file(&file))
}

// ---------------------------------------------------------------------------
// D4RL import
// ---------------------------------------------------------------------------

const OBS: &str = "float array [N, obs_dim]";
const ACT: &str = "float array [N, act_dim]";
const REW: &str = "float array [N]";
const FLAG: &str = "boolean array [N]";
const TYPE: &str = "integer array [N], constant within each trajectory";
const SOURCE: &str = "a string, as np.array(\"text\") gives";

/// Imports expert demonstrations from an `.npz` file in the D4RL layout.
///
/// Arrays (N steps, the observation before each action):
/// - `observations` float [N, obs_dim], `actions` float [N, act_dim]: required;
///   any float or integer dtype, converted to f32, finite.
/// - `terminals`, `timeouts` boolean [N] (or integers / floats that are 0 or 1):
///   at least one is required. A trajectory ends after every step where either
///   is true; `terminated` is true when `terminals` is. Steps after the last flag
///   form a final trajectory with `terminated = false`.
/// - `rewards` float [N]: optional; **absent rewards are read as zeros** (the
///   learners do not use them; expert returns then read as 0), and the set's
///   `source` says so.
/// - `agent_type` integer [N] ≥ 0: optional; the true type per step, which must
///   be constant within a trajectory. It becomes the set's `labels` (evaluation only).
/// - `source`: optional 0-d string, the set's `source`; by default `npz:<file>`.
/// - `next_observations`, `infos/*`, `metadata/*` are ignored. Any other
///   array is skipped unread, and [`read_demos`] lists it so that the caller
///   can warn; an array whose name is within two edits of a known one (such
///   as `agent_types` or `observation`) is an error instead, since a
///   misspelt label or flag array would otherwise vanish silently.
///
/// Per-step arrays may also have shape [N, 1].
pub fn import_npz(path: &Path) -> Result<DemoSet, NpzError> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| NpzProblem::Io(e.to_string()).in_file(&file))?;
    demos_from_npz_bytes(&bytes, &file)
}

/// [`import_npz`] from bytes in memory; `file` names them in errors and in the default source.
pub fn demos_from_npz_bytes(bytes: &[u8], file: &str) -> Result<DemoSet, NpzError> {
    read_demos(bytes, file).map(|r| r.set)
}

/// A demonstration set as read, with the arrays that were skipped.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadDemos {
    pub set: DemoSet,
    /// Arrays the layout does not know, skipped unread (the ignored D4RL
    /// extras, `next_observations`, `infos/*`, `metadata/*`, not among them).
    pub skipped: Vec<String>,
}

/// [`demos_from_npz_bytes`], also listing the arrays it skipped.
pub fn read_demos(bytes: &[u8], file: &str) -> Result<ReadDemos, NpzError> {
    demos_from_entries(bytes, file).map_err(|p| p.in_file(file))
}

/// The known array within two edits of `name` (case-insensitive), if any.
fn near_miss(name: &str) -> Option<&'static str> {
    let lower = name.to_ascii_lowercase();
    KNOWN
        .iter()
        .copied()
        .find(|k| edit_distance(&lower, k) <= 2)
}

/// Levenshtein distance over chars (a byte that is not UTF-8 reads as one
/// replacement char, one edit).
fn edit_distance(a: &str, b: &str) -> usize {
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, &ca) in a.iter().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, &cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != cb))
                .min(prev[j + 1] + 1)
                .min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// Encodes a demonstration set as an uncompressed D4RL-layout `.npz` (the
/// inverse of [`demos_from_npz_bytes`] for a valid set): `observations`,
/// `actions`, `rewards` (f32), `terminals`, `timeouts` (bool; each trajectory's
/// last step has exactly one of them set), `agent_type` (int64, when labels
/// exist) and `source` (a string).
pub fn demos_to_npz(set: &DemoSet) -> Vec<u8> {
    let n: usize = set.trajectories.iter().map(DemoTrajectory::len).sum();
    let mut obs = Vec::with_capacity(n * set.obs_dim);
    let mut act = Vec::with_capacity(n * set.act_dim);
    let mut rew = Vec::with_capacity(n);
    let mut term = Vec::with_capacity(n);
    let mut tout = Vec::with_capacity(n);
    let mut types = Vec::with_capacity(n);
    for (i, t) in set.trajectories.iter().enumerate() {
        obs.extend_from_slice(&t.obs);
        act.extend_from_slice(&t.actions);
        rew.extend_from_slice(&t.rewards);
        let len = t.len();
        for s in 0..len {
            let last = s + 1 == len;
            term.push(last && t.terminated);
            tout.push(last && !t.terminated);
        }
        if let Some(labels) = &set.labels {
            let l = labels
                .get(i)
                .map_or(-1, |&l| i64::try_from(l).unwrap_or(i64::MAX));
            types.extend(std::iter::repeat_n(l, len));
        }
    }
    let mut arrays = vec![
        ("observations", NpyArray::f32(vec![n, set.obs_dim], obs)),
        ("actions", NpyArray::f32(vec![n, set.act_dim], act)),
        ("rewards", NpyArray::f32(vec![n], rew)),
        ("terminals", NpyArray::bool(vec![n], term)),
        ("timeouts", NpyArray::bool(vec![n], tout)),
    ];
    if set.labels.is_some() {
        arrays.push(("agent_type", NpyArray::i64(vec![n], types)));
    }
    arrays.push(("source", NpyArray::string(&set.source)));
    write_npz(&arrays)
}

fn is_ignored(name: &str) -> bool {
    name == "next_observations" || name.starts_with("infos/") || name.starts_with("metadata/")
}

const KNOWN: [&str; 7] = [
    "observations",
    "actions",
    "rewards",
    "terminals",
    "timeouts",
    "agent_type",
    "source",
];

fn demos_from_entries(bytes: &[u8], file: &str) -> Result<ReadDemos, NpzProblem> {
    // Only the known arrays are inflated; the others are listed, unread.
    let entries = npz_entries_where(bytes, &|name| {
        name.strip_suffix(".npy")
            .is_some_and(|n| KNOWN.contains(&n))
    })?;
    let found: Vec<String> = entries.iter().map(|(n, _)| n.clone()).collect();
    let has = |name: &str| found.iter().any(|n| n == name);
    let missing = |array: &str, expected: &str| NpzProblem::Missing {
        array: array.to_string(),
        expected: expected.to_string(),
        found: found.clone(),
    };
    // Missing required arrays first (their message lists what the file holds), then strays.
    if !has("observations") {
        return Err(missing("observations", OBS));
    }
    if !has("actions") {
        return Err(missing("actions", ACT));
    }
    if !has("terminals") && !has("timeouts") {
        return Err(NpzProblem::MissingFlags {
            found: found.clone(),
        });
    }
    let skipped: Vec<String> = found
        .iter()
        .filter(|n| !KNOWN.contains(&n.as_str()) && !is_ignored(n))
        .cloned()
        .collect();
    if let Some((n, near)) = skipped.iter().find_map(|n| near_miss(n).map(|k| (n, k))) {
        return Err(NpzProblem::Unknown {
            array: n.clone(),
            near: near.to_string(),
        });
    }
    let get = |name: &str| -> Result<Option<NpyArray>, NpzProblem> {
        entries
            .iter()
            .find(|(n, _)| n == name)
            .map(|(n, d)| NpyArray::from_npy_bytes(d, n))
            .transpose()
    };

    let obs = get("observations")?.ok_or_else(|| missing("observations", OBS))?;
    let (n, obs_dim) = matrix_shape(&obs, "observations", OBS)?;
    if n == 0 {
        return Err(NpzProblem::NoSteps);
    }
    let obs = floats(&obs, "observations", OBS, obs_dim)?;
    let act = get("actions")?.ok_or_else(|| missing("actions", ACT))?;
    let (rows, act_dim) = matrix_shape(&act, "actions", ACT)?;
    same_rows("actions", rows, n)?;
    let act = floats(&act, "actions", ACT, act_dim)?;

    let mut source_note = "";
    let rewards = match get("rewards")? {
        Some(r) => {
            same_rows("rewards", vector_len(&r, "rewards", REW)?, n)?;
            floats(&r, "rewards", REW, 1)?
        }
        None => {
            source_note = " (no rewards array: rewards read as zero)";
            vec![0.0; n]
        }
    };
    let mut flag_arrays = Vec::new();
    for name in ["terminals", "timeouts"] {
        if let Some(a) = get(name)? {
            same_rows(name, vector_len(&a, name, FLAG)?, n)?;
            flag_arrays.push((name, flags(&a, name)?));
        }
    }
    if flag_arrays.is_empty() {
        return Err(NpzProblem::MissingFlags { found });
    }
    let term_at = |i: usize| {
        flag_arrays
            .iter()
            .any(|(name, f)| *name == "terminals" && f[i])
    };
    let end_at = |i: usize| flag_arrays.iter().any(|(_, f)| f[i]);
    let types = match get("agent_type")? {
        Some(a) => {
            same_rows("agent_type", vector_len(&a, "agent_type", TYPE)?, n)?;
            Some(integers(&a, "agent_type")?)
        }
        None => None,
    };
    let source = match get("source")? {
        Some(NpyArray {
            data: NpyData::Str(s),
            ..
        }) => s,
        Some(a) => {
            return Err(NpzProblem::WrongKind {
                array: "source".into(),
                descr: a.descr(),
                expected: SOURCE.into(),
            })
        }
        None => format!("npz:{file}{source_note}"),
    };

    let mut trajectories = Vec::new();
    let mut labels = Vec::new();
    let mut start = 0;
    for i in 0..n {
        if let Some(ty) = &types {
            if i > start && ty[i] != ty[start] {
                return Err(NpzProblem::TypeChanges {
                    row: i,
                    start,
                    from: ty[start],
                    to: ty[i],
                });
            }
        }
        let last = i + 1 == n;
        if end_at(i) || last {
            trajectories.push(DemoTrajectory {
                obs: obs[start * obs_dim..(i + 1) * obs_dim].to_vec(),
                actions: act[start * act_dim..(i + 1) * act_dim].to_vec(),
                rewards: rewards[start..=i].to_vec(),
                terminated: term_at(i),
            });
            if let Some(ty) = &types {
                labels.push(ty[start]);
            }
            start = i + 1;
        }
    }
    let set = DemoSet {
        obs_dim,
        act_dim,
        trajectories,
        labels: types.map(|_| labels),
        source,
    };
    Ok(ReadDemos { set, skipped })
}

fn matrix_shape(a: &NpyArray, name: &str, expected: &str) -> Result<(usize, usize), NpzProblem> {
    match a.shape[..] {
        [n, d] if d > 0 || n == 0 => Ok((n, d)),
        _ => Err(NpzProblem::WrongShape {
            array: name.into(),
            shape: a.shape.clone(),
            expected: expected.into(),
        }),
    }
}

fn vector_len(a: &NpyArray, name: &str, expected: &str) -> Result<usize, NpzProblem> {
    match a.shape[..] {
        [n] | [n, 1] => Ok(n),
        _ => Err(NpzProblem::WrongShape {
            array: name.into(),
            shape: a.shape.clone(),
            expected: expected.into(),
        }),
    }
}

fn same_rows(name: &str, rows: usize, n: usize) -> Result<(), NpzProblem> {
    if rows == n {
        Ok(())
    } else {
        Err(NpzProblem::RowMismatch {
            array: name.into(),
            rows,
            reference: "observations".into(),
            reference_rows: n,
        })
    }
}

/// Converts a numeric array to f32, rejecting non-finite values (and f64
/// values outside f32's range). `width` is the row length, for the error's row/column.
fn floats(a: &NpyArray, name: &str, expected: &str, width: usize) -> Result<Vec<f32>, NpzProblem> {
    let wide: Vec<f64> = match &a.data {
        NpyData::F32(v) => {
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(non_finite(name, i, width, v[i] as f64));
            }
            return Ok(v.clone());
        }
        NpyData::F64(v) => v.clone(),
        NpyData::I32(v) => v.iter().map(|&x| x as f64).collect(),
        NpyData::I64(v) => v.iter().map(|&x| x as f64).collect(),
        NpyData::U8(v) => v.iter().map(|&x| x as f64).collect(),
        NpyData::Bool(_) | NpyData::Str(_) => {
            return Err(NpzProblem::WrongKind {
                array: name.into(),
                descr: a.descr(),
                expected: expected.into(),
            })
        }
    };
    let mut out = Vec::with_capacity(wide.len());
    for (i, &x) in wide.iter().enumerate() {
        let y = x as f32;
        if !y.is_finite() {
            return Err(non_finite(name, i, width, x));
        }
        out.push(y);
    }
    Ok(out)
}

fn non_finite(name: &str, i: usize, width: usize, value: f64) -> NpzProblem {
    let w = width.max(1);
    NpzProblem::NonFinite {
        array: name.into(),
        row: i / w,
        col: i % w,
        value,
    }
}

fn flags(a: &NpyArray, name: &str) -> Result<Vec<bool>, NpzProblem> {
    let bad = |row: usize, value: String| NpzProblem::BadValue {
        array: name.into(),
        row,
        value,
        expected: "a boolean, or 0 or 1".into(),
    };
    fn check<T: Copy + PartialEq + fmt::Display>(
        v: &[T],
        zero: T,
        one: T,
        bad: impl Fn(usize, String) -> NpzProblem,
    ) -> Result<Vec<bool>, NpzProblem> {
        v.iter()
            .enumerate()
            .map(|(i, &x)| {
                if x == zero {
                    Ok(false)
                } else if x == one {
                    Ok(true)
                } else {
                    Err(bad(i, x.to_string()))
                }
            })
            .collect()
    }
    match &a.data {
        NpyData::Bool(v) => Ok(v.clone()),
        NpyData::U8(v) => check(v, 0, 1, bad),
        NpyData::I32(v) => check(v, 0, 1, bad),
        NpyData::I64(v) => check(v, 0, 1, bad),
        NpyData::F32(v) => check(v, 0.0, 1.0, bad),
        NpyData::F64(v) => check(v, 0.0, 1.0, bad),
        NpyData::Str(_) => Err(NpzProblem::WrongKind {
            array: name.into(),
            descr: a.descr(),
            expected: FLAG.into(),
        }),
    }
}

fn integers(a: &NpyArray, name: &str) -> Result<Vec<usize>, NpzProblem> {
    let conv = |v: Vec<i64>| -> Result<Vec<usize>, NpzProblem> {
        v.into_iter()
            .enumerate()
            .map(|(i, x)| {
                usize::try_from(x).map_err(|_| NpzProblem::BadValue {
                    array: name.into(),
                    row: i,
                    value: x.to_string(),
                    expected: "an agent type ≥ 0".into(),
                })
            })
            .collect()
    };
    match &a.data {
        NpyData::I64(v) => conv(v.clone()),
        NpyData::I32(v) => conv(v.iter().map(|&x| x as i64).collect()),
        NpyData::U8(v) => conv(v.iter().map(|&x| x as i64).collect()),
        _ => Err(NpzProblem::WrongKind {
            array: name.into(),
            descr: a.descr(),
            expected: TYPE.into(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &[u8] = include_bytes!("../../tests/data/d4rl_small.npz");
    const SMALL_COMPRESSED: &[u8] = include_bytes!("../../tests/data/d4rl_small_compressed.npz");
    const MISMATCH: &[u8] = include_bytes!("../../tests/data/d4rl_mismatch.npz");
    const FORTRAN: &[u8] = include_bytes!("../../tests/data/d4rl_fortran.npz");
    const BIG_ENDIAN: &[u8] = include_bytes!("../../tests/data/d4rl_bigendian.npz");

    /// Replaces the first occurrence of `from` (same length as `to`) in `v`.
    fn replace_bytes(v: &[u8], from: &str, to: &str) -> Vec<u8> {
        assert_eq!(from.len(), to.len());
        let at = v
            .windows(from.len())
            .position(|w| w == from.as_bytes())
            .unwrap();
        let mut out = v.to_vec();
        out[at..at + to.len()].copy_from_slice(to.as_bytes());
        out
    }

    fn err(bytes: &[u8]) -> String {
        demos_from_npz_bytes(bytes, "demos.npz")
            .unwrap_err()
            .to_string()
    }

    /// The fixtures' content (tests/data/make_npz_fixtures.py).
    fn expected_obs(row: usize) -> Vec<f32> {
        (0..3).map(|j| (row * 3 + j) as f32 * 0.5 - 1.0).collect()
    }
    fn expected_act(row: usize) -> Vec<f32> {
        (0..2).map(|j| (row * 2 + j) as f32 * 0.25 - 2.0).collect()
    }

    fn check_small(set: &DemoSet) {
        assert_eq!((set.obs_dim, set.act_dim), (3, 2));
        let lens: Vec<usize> = set.trajectories.iter().map(|t| t.len()).collect();
        assert_eq!(lens, [4, 3, 2]);
        let term: Vec<bool> = set.trajectories.iter().map(|t| t.terminated).collect();
        assert_eq!(term, [true, false, false]);
        assert_eq!(set.labels.as_deref(), Some(&[0, 1, 0][..]));
        let starts = [0, 4, 7];
        for (t, &s) in set.trajectories.iter().zip(&starts) {
            for k in 0..t.len() {
                assert_eq!(t.obs_row(k), expected_obs(s + k).as_slice());
                assert_eq!(t.action_row(k), expected_act(s + k).as_slice());
                assert_eq!(t.rewards[k], (s + k) as f32 * 1.5 - 3.0);
            }
        }
        assert_eq!(
            set.trajectories[1].obs,
            [5.0, 5.5, 6.0, 6.5, 7.0, 7.5, 8.0, 8.5, 9.0]
        );
        assert_eq!(set.trajectories[2].actions, [1.5, 1.75, 2.0, 2.25]);
        assert_eq!(set.trajectories[0].total_reward(), -3.0);
        set.validate().unwrap();
    }

    #[test]
    fn reads_numpy_savez_fixture() {
        let set = demos_from_npz_bytes(SMALL, "d4rl_small.npz").unwrap();
        check_small(&set);
        assert_eq!(set.source, "npz:d4rl_small.npz");
        // The raw arrays too, next_observations included.
        let arrays = read_npz_bytes(SMALL).unwrap();
        let names: Vec<&str> = arrays.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "observations",
                "actions",
                "rewards",
                "terminals",
                "timeouts",
                "agent_type",
                "next_observations"
            ]
        );
        assert_eq!(
            arrays[5].1,
            NpyArray::i64(vec![9], vec![0, 0, 0, 0, 1, 1, 1, 0, 0])
        );
    }

    #[test]
    fn reads_numpy_savez_compressed_fixture_from_a_path() {
        let path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/d4rl_small_compressed.npz");
        let set = import_npz(&path).unwrap();
        check_small(&set);
        assert_eq!(set.source, "fixture d4rl_small");
        let arrays = read_npz(&path).unwrap();
        assert!(matches!(arrays[0].1.data, NpyData::F64(_)));
        assert!(matches!(arrays[5].1.data, NpyData::I32(_)));
    }

    #[test]
    fn demo_set_round_trips_exactly() {
        let mut set = demos_from_npz_bytes(SMALL, "x").unwrap();
        set.trajectories[0].rewards[1] = -0.0;
        set.trajectories[2].obs[0] = f32::MIN_POSITIVE / 3.0; // subnormal
        set.trajectories[1].terminated = true;
        set.source = "ppo-lagrangian ✓ 'quoted'".into();
        let bytes = set.to_bytes().unwrap();
        let back = DemoSet::from_bytes(&bytes).unwrap();
        assert_eq!(back, set);
        assert_eq!(
            back.trajectories[0].rewards[1].to_bits(),
            (-0.0f32).to_bits()
        );
        // Deterministic bytes, and no labels stays no labels.
        assert_eq!(set.to_bytes().unwrap(), bytes);
        set.labels = None;
        let back = DemoSet::from_bytes(&set.to_bytes().unwrap()).unwrap();
        assert_eq!(back, set);
        assert!(read_npz_bytes(&set.to_bytes().unwrap())
            .unwrap()
            .iter()
            .all(|(n, _)| n != "agent_type"));
    }

    #[test]
    fn our_npz_matches_numpys_layout() {
        // Re-encoding numpy's arrays gives numpy's .npy bytes exactly.
        let zip = read_zip(SMALL).unwrap();
        let arrays = read_npz_bytes(SMALL).unwrap();
        for ((_, raw), (_, a)) in zip.iter().zip(&arrays) {
            assert_eq!(&a.to_npy_bytes(), raw);
        }
        let zip = read_zip(SMALL_COMPRESSED).unwrap();
        let source = NpyArray::string("fixture d4rl_small").to_npy_bytes();
        assert!(zip
            .iter()
            .any(|(n, raw)| n == "source.npy" && *raw == source));
    }

    #[test]
    fn splits_at_terminals_and_timeouts_with_a_trailing_trajectory() {
        let n = 7;
        let obs: Vec<f32> = (0..n).map(|i| i as f32).collect();
        let mk = |term: Vec<bool>, tout: Option<Vec<bool>>| {
            let mut a = vec![
                ("observations", NpyArray::f32(vec![n, 1], obs.clone())),
                ("actions", NpyArray::f32(vec![n, 1], obs.clone())),
                ("terminals", NpyArray::bool(vec![n], term)),
            ];
            if let Some(t) = tout {
                a.push(("timeouts", NpyArray::bool(vec![n], t)));
            }
            demos_from_npz_bytes(&write_npz(&a), "s.npz").unwrap()
        };
        let (f, t) = (false, true);
        let set = mk(vec![f, t, f, f, f, t, f], Some(vec![f, f, f, t, f, f, f]));
        let got: Vec<(Vec<f32>, bool)> = set
            .trajectories
            .iter()
            .map(|t| (t.obs.clone(), t.terminated))
            .collect();
        assert_eq!(
            got,
            [
                (vec![0.0, 1.0], true),
                (vec![2.0, 3.0], false),
                (vec![4.0, 5.0], true),
                (vec![6.0], false),
            ]
        );
        assert!(set
            .trajectories
            .iter()
            .all(|t| t.rewards.iter().all(|&r| r == 0.0)));
        assert!(set.source.contains("no rewards"));
        assert_eq!(set.labels, None);
        // A last step flagged: no trailing trajectory; no flags at all: one trajectory.
        let set = mk(vec![f, f, t, f, f, f, t], None);
        assert_eq!(set.trajectories.len(), 2);
        assert!(set.trajectories[1].terminated);
        let set = mk(vec![f; 7], None);
        assert_eq!(set.trajectories.len(), 1);
        assert_eq!(set.trajectories[0].len(), 7);
        assert!(!set.trajectories[0].terminated);
    }

    fn base(n: usize) -> Vec<(&'static str, NpyArray)> {
        vec![
            ("observations", NpyArray::f32(vec![n, 2], vec![0.5; 2 * n])),
            ("actions", NpyArray::f32(vec![n, 1], vec![0.25; n])),
            ("terminals", NpyArray::bool(vec![n], vec![false; n])),
        ]
    }

    fn with(n: usize, name: &'static str, a: NpyArray) -> Vec<u8> {
        let mut arrays = base(n);
        arrays.retain(|(k, _)| *k != name);
        arrays.push((name, a));
        write_npz(&arrays)
    }

    #[test]
    fn agent_type_changing_mid_trajectory_is_an_error() {
        let mut arrays = base(4);
        arrays[2].1 = NpyArray::bool(vec![4], vec![false, true, false, false]);
        arrays.push(("agent_type", NpyArray::i64(vec![4], vec![0, 0, 1, 2])));
        let e = err(&write_npz(&arrays));
        assert!(
            e.contains("'agent_type' changes from 1 to 2 at row 3, inside the trajectory that starts at row 2"),
            "{e}"
        );
        // Changing at a boundary is fine.
        arrays[3].1 = NpyArray::i64(vec![4], vec![0, 0, 1, 1]);
        let set = demos_from_npz_bytes(&write_npz(&arrays), "x").unwrap();
        assert_eq!(set.labels, Some(vec![0, 1]));
        assert_eq!(set.n_types(), Some(2));
        // Negative and non-integer types.
        arrays[3].1 = NpyArray::i32(vec![4], vec![0, 0, -1, -1]);
        assert!(err(&write_npz(&arrays)).contains("'agent_type' has value -1 at row 2"));
        arrays[3].1 = NpyArray::f32(vec![4], vec![0.0; 4]);
        let e = err(&write_npz(&arrays));
        assert!(
            e.contains("'agent_type' has dtype '<f4' (expected integer array [N]"),
            "{e}"
        );
    }

    #[test]
    fn mismatched_rows_name_both_arrays() {
        let e = err(MISMATCH);
        assert_eq!(
            e,
            "demos.npz: array 'actions' has 8 rows but 'observations' has 9 (expected one row per step)"
        );
        let e = err(&with(
            5,
            "terminals",
            NpyArray::bool(vec![4], vec![false; 4]),
        ));
        assert!(
            e.contains("'terminals' has 4 rows but 'observations' has 5"),
            "{e}"
        );
        let e = err(&with(5, "rewards", NpyArray::f32(vec![6], vec![0.0; 6])));
        assert!(
            e.contains("'rewards' has 6 rows but 'observations' has 5"),
            "{e}"
        );
    }

    #[test]
    fn missing_arrays_list_what_was_found() {
        let bytes = write_npz(&[
            ("acts", NpyArray::f32(vec![2, 1], vec![0.0; 2])),
            ("obs", NpyArray::f32(vec![2, 1], vec![0.0; 2])),
        ]);
        assert_eq!(
            err(&bytes),
            "demos.npz: missing array 'observations' (expected float array [N, obs_dim]); found: acts, obs"
        );
        let mut arrays = base(3);
        arrays.remove(1);
        assert!(err(&write_npz(&arrays))
            .contains("missing array 'actions' (expected float array [N, act_dim]); found: observations, terminals"));
        let mut arrays = base(3);
        arrays.remove(2);
        let e = err(&write_npz(&arrays));
        assert!(e.contains("missing arrays 'terminals' and 'timeouts' (expected at least one boolean array [N]"), "{e}");
        assert!(err(&write_npz(&[])).contains("found: no arrays"));
    }

    #[test]
    fn wrong_shapes_and_kinds_say_the_expected_form() {
        let e = err(&with(
            3,
            "observations",
            NpyArray::f32(vec![3], vec![0.0; 3]),
        ));
        assert_eq!(
            e,
            "demos.npz: array 'observations' has shape (3,) (expected float array [N, obs_dim])"
        );
        let e = err(&with(
            3,
            "actions",
            NpyArray::f32(vec![3, 1, 1], vec![0.0; 3]),
        ));
        assert!(
            e.contains("'actions' has shape (3, 1, 1) (expected float array [N, act_dim])"),
            "{e}"
        );
        let e = err(&with(3, "actions", NpyArray::f32(vec![3, 0], vec![])));
        assert!(e.contains("'actions' has shape (3, 0)"), "{e}");
        let e = err(&with(
            3,
            "terminals",
            NpyArray::bool(vec![3, 2], vec![false; 6]),
        ));
        assert!(
            e.contains("'terminals' has shape (3, 2) (expected boolean array [N])"),
            "{e}"
        );
        let e = err(&with(
            3,
            "observations",
            NpyArray::bool(vec![3, 2], vec![false; 6]),
        ));
        assert!(
            e.contains("'observations' has dtype '|b1' (expected float array [N, obs_dim])"),
            "{e}"
        );
        let e = err(&with(0, "observations", NpyArray::f32(vec![0, 2], vec![])));
        assert!(e.contains("'observations' has no rows"), "{e}");
        let e = err(&with(
            3,
            "terminals",
            NpyArray::f32(vec![3], vec![0.0, 0.5, 1.0]),
        ));
        assert!(
            e.contains("'terminals' has value 0.5 at row 1 (expected a boolean, or 0 or 1)"),
            "{e}"
        );
        let e = err(&with(3, "source", NpyArray::u8(vec![1], vec![1])));
        assert!(
            e.contains("'source' has dtype '|u1' (expected a string"),
            "{e}"
        );
        let e = err(&with(3, "agent_types", NpyArray::i64(vec![3], vec![0; 3])));
        assert!(
            e.contains("unknown array 'agent_types': did you mean 'agent_type'?"),
            "{e}"
        );
        let e = err(&with(
            3,
            "Observation",
            NpyArray::f32(vec![3, 2], vec![0.0; 6]),
        ));
        assert!(e.contains("did you mean 'observations'?"), "{e}");
        // Shapes [N, 1] and integer / 0-1 dtypes are accepted and converted.
        let mut arrays = base(3);
        arrays.push(("rewards", NpyArray::i32(vec![3, 1], vec![1, 2, 3])));
        arrays.push(("timeouts", NpyArray::u8(vec![3], vec![0, 0, 1])));
        arrays[0].1 = NpyArray::f64(vec![3, 2], vec![1.5; 6]);
        let set = demos_from_npz_bytes(&write_npz(&arrays), "x").unwrap();
        assert_eq!(set.trajectories[0].rewards, [1.0, 2.0, 3.0]);
        assert_eq!(set.trajectories[0].obs, [1.5; 6]);
    }

    #[test]
    fn arrays_the_layout_does_not_know_are_skipped_and_listed() {
        // The authors' converted files carry `episode_starts` and
        // `episode_files`; they are listed, never inflated, and the set is
        // the one without them.
        let plain = demos_from_npz_bytes(&write_npz(&base(3)), "x").unwrap();
        let mut arrays = base(3);
        arrays.push(("episode_starts", NpyArray::i64(vec![1], vec![0])));
        arrays.push(("episode_files", NpyArray::string("a.pkl")));
        arrays.push(("next_observations", NpyArray::f32(vec![3, 2], vec![0.0; 6])));
        let read = read_demos(&write_npz(&arrays), "x").unwrap();
        assert_eq!(read.set, plain);
        assert_eq!(read.skipped, ["episode_starts", "episode_files"]);
        assert!(read_demos(&write_npz(&base(3)), "x")
            .unwrap()
            .skipped
            .is_empty());
    }

    #[test]
    fn near_misses_are_two_edits_from_a_known_name() {
        assert_eq!(near_miss("agent_types"), Some("agent_type"));
        assert_eq!(near_miss("TIMEOUT"), Some("timeouts"));
        assert_eq!(near_miss("reward"), Some("rewards"));
        assert_eq!(near_miss("episode_starts"), None);
        assert_eq!(near_miss("qpos"), None);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
    }

    #[test]
    fn non_finite_values_are_located() {
        let mut v = vec![0.5; 6];
        v[3] = f32::NAN;
        let e = err(&with(3, "observations", NpyArray::f32(vec![3, 2], v)));
        assert!(
            e.contains(
                "'observations' has a non-finite or out-of-f32-range value NaN at row 1, column 1"
            ),
            "{e}"
        );
        let e = err(&with(
            3,
            "actions",
            NpyArray::f64(vec![3, 1], vec![0.0, 0.0, 1e300]),
        ));
        assert!(
            e.contains(
                "'actions' has a non-finite or out-of-f32-range value 1e300 at row 2, column 0"
            ),
            "{e}"
        );
        let e = err(&with(
            3,
            "rewards",
            NpyArray::f32(vec![3], vec![0.0, f32::INFINITY, 0.0]),
        ));
        assert!(
            e.contains(
                "'rewards' has a non-finite or out-of-f32-range value inf at row 1, column 0"
            ),
            "{e}"
        );
    }

    #[test]
    fn file_level_errors() {
        assert_eq!(err(b""), "demos.npz: the file is empty (expected a .npz archive written by numpy.savez or numpy.savez_compressed)");
        assert!(err(b"observations,actions\n1,2\n")
            .contains("demos.npz: not a zip archive (expected a .npz"));
        let npy = NpyArray::f32(vec![1], vec![1.0]).to_npy_bytes();
        assert!(err(&npy).contains("a single .npy array, not a .npz archive"));
        // Truncated archive.
        assert!(err(&SMALL[..SMALL.len() - 30]).contains("corrupt zip archive"));
        // Flipped data byte: CRC.
        let mut b = write_npz(&base(2));
        b[100] ^= 0x40;
        assert!(err(&b).contains("fails its CRC-32 check"), "{}", err(&b));
        // zip64 marker in the end record.
        let mut b = write_npz(&base(2));
        let eocd = b.len() - 22;
        b[eocd + 16..eocd + 20].copy_from_slice(&[0xFF; 4]);
        assert!(err(&b).contains("zip64 archives are not supported"));
        // A non-.npy entry and a duplicate.
        let b = write_zip(&[("readme.txt", b"hi")]);
        assert!(err(&b).contains("entry 'readme.txt' is not a .npy array"));
        let one = NpyArray::f32(vec![1, 1], vec![1.0]).to_npy_bytes();
        let b = write_zip(&[("observations.npy", &one), ("observations.npy", &one)]);
        assert!(err(&b).contains("holds array 'observations' twice"));
        // Missing file.
        let e = import_npz(Path::new("/nonexistent/demos.npz")).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("/nonexistent/demos.npz: cannot read the file"),
            "{e}"
        );
    }

    #[test]
    fn dtype_and_layout_errors() {
        // Raw observations.npy bytes with valid actions and terminals beside them.
        let with_obs = |obs: &[u8]| {
            let act = NpyArray::f32(vec![2, 1], vec![0.0; 2]).to_npy_bytes();
            let term = NpyArray::bool(vec![2], vec![false; 2]).to_npy_bytes();
            write_zip(&[
                ("observations.npy", obs),
                ("actions.npy", &act),
                ("terminals.npy", &term),
            ])
        };
        let e = err(FORTRAN);
        assert_eq!(e, "demos.npz: array 'observations' is in Fortran order; expected C order (save np.ascontiguousarray(arr))");
        let e = err(BIG_ENDIAN);
        assert!(
            e.contains("array 'observations' is big-endian ('>f4'); expected little-endian"),
            "{e}"
        );
        let raw = |descr: &str, payload: &[u8]| {
            let mut npy = NpyArray::u8(vec![2], vec![0, 0]).to_npy_bytes();
            npy = replace_bytes(&npy, "|u1", descr);
            npy.truncate(npy.len() - 2);
            npy.extend_from_slice(payload);
            npy
        };
        let f2 = raw("<f2", &[0; 4]);
        let b = with_obs(&f2);
        assert_eq!(err(&b), "demos.npz: array 'observations' has unsupported dtype '<f2' (supported: <f4, <f8, |b1, <i4, <i8, |u1)");
        let short = raw("<i4", &[0; 4]);
        let b = with_obs(&short);
        assert!(err(&b).contains("array 'observations': invalid .npy data: expected 8 data bytes for shape (2,) and dtype '<i4', found 4"), "{}", err(&b));
        let b = with_obs(b"\x93NUMPY\x09\x00xx");
        assert!(err(&b).contains("unsupported .npy version 9.0"));
        // Python-2-era headers with long suffixes, and v2/v3 headers, parse.
        let mut v1 = NpyArray::i64(vec![2, 1], vec![7, 8]).to_npy_bytes();
        v1 = replace_bytes(&v1, "(2, 1), } ", "(2L, 1L),}");
        assert_eq!(
            NpyArray::from_npy_bytes(&v1, "x").unwrap().data,
            NpyData::I64(vec![7, 8])
        );
        for ver in [2u8, 3] {
            let v1 = NpyArray::f32(vec![1], vec![2.5]).to_npy_bytes();
            let hlen = u16::from_le_bytes([v1[8], v1[9]]) as usize;
            let mut v = b"\x93NUMPY".to_vec();
            v.extend_from_slice(&[ver, 0]);
            v.extend_from_slice(&(hlen as u32).to_le_bytes());
            v.extend_from_slice(&v1[10..]);
            assert_eq!(
                NpyArray::from_npy_bytes(&v, "x").unwrap(),
                NpyArray::f32(vec![1], vec![2.5])
            );
        }
    }

    #[test]
    fn corrupt_input_is_an_error_or_reads_as_the_original() {
        for bytes in [SMALL, SMALL_COMPRESSED] {
            let original = demos_from_npz_bytes(bytes, "x").unwrap();
            // Every truncation loses the end-of-central-directory record.
            for cut in 0..bytes.len() {
                assert!(
                    demos_from_npz_bytes(&bytes[..cut], "x").is_err(),
                    "cut at {cut}"
                );
            }
            // A flipped bit is caught (CRC, sizes, names, headers), or lies in
            // a field no reader uses (timestamps, versions): never other data.
            let mut errors = 0;
            for i in 0..bytes.len() {
                for bit in 0..8 {
                    let mut b = bytes.to_vec();
                    b[i] ^= 1 << bit;
                    match demos_from_npz_bytes(&b, "x") {
                        Err(_) => errors += 1,
                        Ok(set) => assert_eq!(set, original, "bit {bit} of byte {i}"),
                    }
                }
            }
            assert!(errors > bytes.len() * 4, "{errors} errors");
        }
        // Header bytes of a bare .npy, every byte set to every interesting value.
        let array = NpyArray::f32(vec![2, 1], vec![1.0, 2.0]);
        let npy = array.to_npy_bytes();
        let header_end = npy.len() - 8;
        for i in 0..header_end {
            for v in [0u8, b'(', b')', b'\'', b',', b'U', b'9', 0x80, 0xC3, 0xFF] {
                let mut b = npy.clone();
                b[i] = v;
                if let Ok(a) = NpyArray::from_npy_bytes(&b, "x") {
                    assert_eq!(a, array, "byte {i} set to {v:#x}");
                }
            }
        }
    }

    /// A one-entry archive whose entry is `data` deflated, declaring `declared` bytes.
    fn deflated_zip(data: &[u8], declared: u32) -> Vec<u8> {
        use flate2::write::DeflateEncoder;
        use std::io::Write;
        let mut enc = DeflateEncoder::new(Vec::new(), flate2::Compression::best());
        enc.write_all(data).unwrap();
        let packed = enc.finish().unwrap();
        let mut zip = write_zip(&[("observations.npy", &packed)]);
        let crc = crc32(data).to_le_bytes();
        let cd = zip.len() - 22 - (46 + "observations.npy".len());
        for (h, m) in [(0usize, 8usize), (cd, 10)] {
            zip[h + m..h + m + 2].copy_from_slice(&8u16.to_le_bytes());
            let c = if h == 0 { 14 } else { 16 };
            zip[h + c..h + c + 4].copy_from_slice(&crc);
            zip[h + c + 8..h + c + 12].copy_from_slice(&declared.to_le_bytes());
        }
        zip
    }

    #[test]
    fn a_zip_bomb_is_refused_before_it_is_inflated() {
        // 16 MiB of zeros deflate to a few KiB; declared as 2 GiB, the archive
        // is refused by its declared size, before any inflating.
        let zeros = vec![0u8; 16 << 20];
        let bomb = deflated_zip(&zeros, 2_000_000_000);
        assert!(bomb.len() < 64 << 10, "{}", bomb.len());
        let e = demos_from_npz_bytes(&bomb, "bomb.npz")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("bomb.npz: ")
                && e.contains("declares 2000000000 bytes")
                && e.contains("limit of 1073741824"),
            "{e}"
        );
        // Declared small but inflating to more: reading stops one byte past
        // the declared size, and the lie is an error.
        let liar = deflated_zip(&zeros, 1000);
        let e = read_zip(&liar).unwrap_err().to_string();
        assert!(e.contains("has 1001 bytes, its header says 1000"), "{e}");
        // Just under the ceiling it is the inflated size that is refused,
        // again without inflating more than the declared size.
        let under = deflated_zip(&zeros, MAX_INFLATED_BYTES as u32);
        assert!(matches!(read_zip(&under), Err(NpzProblem::CorruptZip(_))));
    }

    #[test]
    fn ignored_arrays_are_not_inflated() {
        // `next_observations` is ignored, so it is neither inflated nor counted.
        let mut arrays = base(3);
        arrays.push(("next_observations", NpyArray::f32(vec![3, 2], vec![0.5; 6])));
        let zip = write_npz(&arrays);
        let listed = read_zip_where(&zip, &|n| n != "next_observations.npy").unwrap();
        assert!(listed
            .iter()
            .any(|(n, d)| n == "next_observations.npy" && d.is_empty()));
        assert!(demos_from_npz_bytes(&zip, "x").is_ok());
    }

    #[test]
    fn inflates_deflate_entries() {
        // Build a deflate entry by hand from a stored archive's layout.
        use flate2::write::DeflateEncoder;
        use std::io::Write;
        let npy = NpyArray::f32(vec![2, 2], vec![1.0, 2.0, 3.0, 4.0]).to_npy_bytes();
        let mut enc = DeflateEncoder::new(Vec::new(), flate2::Compression::default());
        enc.write_all(&npy).unwrap();
        let packed = enc.finish().unwrap();
        let mut zip = write_zip(&[("a.npy", &packed)]);
        // Patch method (8), crc and uncompressed size in both headers.
        let crc = crc32(&npy).to_le_bytes();
        let size = (npy.len() as u32).to_le_bytes();
        let cd = zip.len() - 22 - (46 + 5);
        for (h, m) in [(0usize, 8usize), (cd, 10)] {
            zip[h + m..h + m + 2].copy_from_slice(&8u16.to_le_bytes());
            let c = if h == 0 { 14 } else { 16 };
            zip[h + c..h + c + 4].copy_from_slice(&crc);
            zip[h + c + 8..h + c + 12].copy_from_slice(&size);
        }
        let arrays = read_npz_bytes(&zip).unwrap();
        assert_eq!(
            arrays[0].1,
            NpyArray::f32(vec![2, 2], vec![1.0, 2.0, 3.0, 4.0])
        );
        // An unknown method.
        zip[cd + 10..cd + 12].copy_from_slice(&14u16.to_le_bytes());
        assert!(read_npz_bytes(&zip)
            .unwrap_err()
            .to_string()
            .contains("entry 'a.npy' uses zip compression method 14"));
    }
}
