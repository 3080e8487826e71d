//! `.npz` archives: NPY arrays stored as `name.npy` entries of a zip.

use super::*;
use std::path::Path;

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
pub(super) fn npz_entries(bytes: &[u8]) -> Result<Vec<(String, Vec<u8>)>, NpzProblem> {
    npz_entries_where(bytes, &|_| true)
}

/// [`npz_entries`], inflating only the entries `wanted` names.
pub(super) fn npz_entries_where(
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
