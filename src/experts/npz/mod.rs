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

mod npy;
pub use npy::*;
mod error;
pub use error::*;
mod npy_header;
use npy_header::*;
mod zip;
pub use zip::*;
mod archive;
pub use archive::*;
mod d4rl;
pub use d4rl::*;
mod d4rl_arrays;
use d4rl_arrays::*;
#[cfg(test)]
mod tests;
