//! What can be wrong with an `.npz` archive or its arrays, and the file it was in.

/// A problem with an `.npz` archive or the arrays in it; [`NpzError`] adds the file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NpzProblem {
    /// The file could not be read; the I/O error's message.
    #[error("cannot read the file: {0}")]
    Io(String),
    /// The file has no bytes.
    #[error("the file is empty (expected a .npz archive written by numpy.savez or numpy.savez_compressed)")]
    Empty,
    /// The file is a bare `.npy` array rather than a zip of arrays.
    #[error("this is a single .npy array, not a .npz archive (expected the arrays saved together with numpy.savez(path, observations=..., actions=..., ...))")]
    SingleNpy,
    /// The file does not start with a zip signature.
    #[error("not a zip archive (expected a .npz archive written by numpy.savez or numpy.savez_compressed)")]
    NotZip,
    /// The archive uses zip64 records, which the reader does not handle.
    #[error("zip64 archives are not supported (expected a .npz under 2 GiB with fewer than 65535 arrays)")]
    Zip64,
    /// The archive's arrays would unpack to more than the size limit.
    #[error("the archive declares {declared} bytes of arrays, above the limit of {limit} (1 GiB; a .npz that unpacks to more is refused before anything is unpacked)")]
    TooLarge {
        /// Total uncompressed size the central directory declares, in bytes.
        declared: u64,
        /// The most the reader unpacks, in bytes.
        limit: u64,
    },
    /// The zip structure is damaged; what was found wrong.
    #[error("corrupt zip archive: {0}")]
    CorruptZip(String),
    /// An entry is encrypted.
    #[error("entry '{entry}' is encrypted (expected a plain .npz written by numpy)")]
    Encrypted {
        /// Name of the entry in the archive.
        entry: String,
    },
    /// An entry uses a compression method other than stored or deflate.
    #[error("entry '{entry}' uses zip compression method {method} (expected 0, stored, or 8, deflate, as numpy writes)")]
    UnsupportedCompression {
        /// Name of the entry in the archive.
        entry: String,
        /// The zip compression method number the entry declares.
        method: u16,
    },
    /// An entry's unpacked bytes do not match its CRC-32.
    #[error("entry '{entry}' fails its CRC-32 check (the archive is corrupt)")]
    CrcMismatch {
        /// Name of the entry in the archive.
        entry: String,
    },
    /// An entry's name does not end in `.npy`.
    #[error("entry '{entry}' is not a .npy array (expected only name.npy entries, as numpy.savez writes)")]
    NotNpy {
        /// Name of the entry in the archive.
        entry: String,
    },
    /// Two entries unpack to the same array name.
    #[error("the archive holds array '{array}' twice")]
    Duplicate {
        /// The array name (the entry name without `.npy`).
        array: String,
    },
    /// An entry is not a well-formed `.npy` array.
    #[error("array '{array}': invalid .npy data: {problem}")]
    BadNpy {
        /// The array name.
        array: String,
        /// What is wrong with its header or data.
        problem: String,
    },
    /// An array's dtype is not one the reader decodes.
    #[error(
        "array '{array}' has unsupported dtype '{descr}' (supported: <f4, <f8, |b1, <i4, <i8, |u1)"
    )]
    UnsupportedDtype {
        /// The array name.
        array: String,
        /// The numpy dtype descriptor from its header, e.g. `<f2`.
        descr: String,
    },
    /// An array is stored big-endian.
    #[error("array '{array}' is big-endian ('{descr}'); expected little-endian (save arr.astype(arr.dtype.newbyteorder('<')))")]
    BigEndian {
        /// The array name.
        array: String,
        /// The numpy dtype descriptor from its header, e.g. `>f8`.
        descr: String,
    },
    /// An array is stored in column-major (Fortran) order.
    #[error(
        "array '{array}' is in Fortran order; expected C order (save np.ascontiguousarray(arr))"
    )]
    FortranOrder {
        /// The array name.
        array: String,
    },
    /// A required array is absent.
    #[error(
        "missing array '{array}' (expected {expected}); found: {}",
        list(found)
    )]
    Missing {
        /// The name of the missing array.
        array: String,
        /// What the array should hold (shape and meaning).
        expected: String,
        /// The array names the archive does hold.
        found: Vec<String>,
    },
    /// Neither `terminals` nor `timeouts` is present, so trajectories cannot be split.
    #[error("missing arrays 'terminals' and 'timeouts' (expected at least one boolean array [N] marking the last step of each trajectory); found: {}", list(found))]
    MissingFlags {
        /// The array names the archive does hold.
        found: Vec<String>,
    },
    /// An array name is not one the loader knows but is close to one that it does.
    #[error("unknown array '{array}': did you mean '{near}'? (expected observations, actions, rewards, terminals, timeouts, agent_type, source; other arrays are skipped with a warning)")]
    Unknown {
        /// The unknown array name.
        array: String,
        /// The known name it most resembles.
        near: String,
    },
    /// An array has the wrong number of dimensions or columns.
    #[error("array '{array}' has shape {} (expected {expected})", shape_str(shape))]
    WrongShape {
        /// The array name.
        array: String,
        /// Its shape as stored.
        shape: Vec<usize>,
        /// The shape the loader expects, in words.
        expected: String,
    },
    /// An array has a dtype of the wrong kind (float, bool or integer) for its role.
    #[error("array '{array}' has dtype '{descr}' (expected {expected})")]
    WrongKind {
        /// The array name.
        array: String,
        /// The numpy dtype descriptor from its header.
        descr: String,
        /// The kind of dtype the loader expects, in words.
        expected: String,
    },
    /// An array's row count differs from the reference array's.
    #[error("array '{array}' has {rows} rows but '{reference}' has {reference_rows} (expected one row per step)")]
    RowMismatch {
        /// The array name.
        array: String,
        /// Its number of rows.
        rows: usize,
        /// The array its rows are compared with.
        reference: String,
        /// The reference array's number of rows.
        reference_rows: usize,
    },
    /// `observations` has zero rows.
    #[error("array 'observations' has no rows (expected at least one step)")]
    NoSteps,
    /// An array holds a NaN, an infinity, or a value outside the range of `f32`.
    #[error("array '{array}' has a non-finite or out-of-f32-range value {value:e} at row {row}, column {col} (expected finite numbers)")]
    NonFinite {
        /// The array name.
        array: String,
        /// Row (step) of the offending value.
        row: usize,
        /// Column of the offending value.
        col: usize,
        /// The value as read.
        value: f64,
    },
    /// An array holds a value outside the allowed set, e.g. a negative agent type.
    #[error("array '{array}' has value {value} at row {row} (expected {expected})")]
    BadValue {
        /// The array name.
        array: String,
        /// Row (step) of the offending value.
        row: usize,
        /// The value as read, formatted.
        value: String,
        /// What values are allowed, in words.
        expected: String,
    },
    /// `agent_type` changes within one trajectory.
    #[error("array 'agent_type' changes from {from} to {to} at row {row}, inside the trajectory that starts at row {start} (expected one agent type per trajectory: end each trajectory with a terminal or timeout flag)")]
    TypeChanges {
        /// Row at which the type changes.
        row: usize,
        /// Row at which the trajectory starts.
        start: usize,
        /// The agent type the trajectory starts with.
        from: usize,
        /// The agent type at `row`.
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
    /// The file path, or a label such as an artifact key.
    pub file: String,
    /// What is wrong with it.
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
