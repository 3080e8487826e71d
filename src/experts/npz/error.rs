//! What can be wrong with an `.npz` archive or its arrays, and the file it was in.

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

pub(super) fn list(names: &[String]) -> String {
    if names.is_empty() {
        "no arrays".to_string()
    } else {
        names.join(", ")
    }
}

pub(super) fn shape_str(shape: &[usize]) -> String {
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
    pub(super) fn in_file(self, file: &str) -> NpzError {
        NpzError {
            file: file.to_string(),
            problem: self,
        }
    }
}
