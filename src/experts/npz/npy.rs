//! NPY arrays: their dtypes and shapes, and the `.npy` v1/v2/v3 codec.

use super::*;

/// The elements of an array, in C (row-major) order.
#[derive(Debug, Clone, PartialEq)]
pub enum NpyData {
    /// Little-endian 32-bit floats (`<f4`).
    F32(Vec<f32>),
    /// Little-endian 64-bit floats (`<f8`).
    F64(Vec<f64>),
    /// Booleans (`|b1`).
    Bool(Vec<bool>),
    /// Little-endian 32-bit signed integers (`<i4`).
    I32(Vec<i32>),
    /// Little-endian 64-bit signed integers (`<i8`).
    I64(Vec<i64>),
    /// Unsigned bytes (`|u1`).
    U8(Vec<u8>),
    /// A 0-d unicode string (`<U{n}`), as `np.array("text")` gives.
    Str(String),
}

/// One `.npy` array: its shape and elements.
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray {
    /// Length of each dimension, outermost first; empty for a 0-d array.
    pub shape: Vec<usize>,
    /// The elements, as many as the shape's product.
    pub data: NpyData,
}

pub(super) const NPY_MAGIC: &[u8; 6] = b"\x93NUMPY";

impl NpyArray {
    /// An array of `shape` holding `data`; the element count is not checked.
    pub fn new(shape: Vec<usize>, data: NpyData) -> Self {
        NpyArray { shape, data }
    }
    /// A `<f4` array.
    pub fn f32(shape: Vec<usize>, v: Vec<f32>) -> Self {
        Self::new(shape, NpyData::F32(v))
    }
    /// A `<f8` array.
    pub fn f64(shape: Vec<usize>, v: Vec<f64>) -> Self {
        Self::new(shape, NpyData::F64(v))
    }
    /// A `|b1` array.
    pub fn bool(shape: Vec<usize>, v: Vec<bool>) -> Self {
        Self::new(shape, NpyData::Bool(v))
    }
    /// A `<i4` array.
    pub fn i32(shape: Vec<usize>, v: Vec<i32>) -> Self {
        Self::new(shape, NpyData::I32(v))
    }
    /// A `<i8` array.
    pub fn i64(shape: Vec<usize>, v: Vec<i64>) -> Self {
        Self::new(shape, NpyData::I64(v))
    }
    /// A `|u1` array.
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

    pub(super) fn data_bytes_len(&self) -> usize {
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
