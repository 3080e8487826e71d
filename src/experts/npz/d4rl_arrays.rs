//! Checks and conversions of single D4RL arrays: shapes, finite floats, flags and integer labels.

use super::*;
use std::fmt;

pub(super) fn matrix_shape(
    a: &NpyArray,
    name: &str,
    expected: &str,
) -> Result<(usize, usize), NpzProblem> {
    match a.shape[..] {
        [n, d] if d > 0 || n == 0 => Ok((n, d)),
        _ => Err(NpzProblem::WrongShape {
            array: name.into(),
            shape: a.shape.clone(),
            expected: expected.into(),
        }),
    }
}

pub(super) fn vector_len(a: &NpyArray, name: &str, expected: &str) -> Result<usize, NpzProblem> {
    match a.shape[..] {
        [n] | [n, 1] => Ok(n),
        _ => Err(NpzProblem::WrongShape {
            array: name.into(),
            shape: a.shape.clone(),
            expected: expected.into(),
        }),
    }
}

pub(super) fn same_rows(name: &str, rows: usize, n: usize) -> Result<(), NpzProblem> {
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
pub(super) fn floats(
    a: &NpyArray,
    name: &str,
    expected: &str,
    width: usize,
) -> Result<Vec<f32>, NpzProblem> {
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

pub(super) fn non_finite(name: &str, i: usize, width: usize, value: f64) -> NpzProblem {
    let w = width.max(1);
    NpzProblem::NonFinite {
        array: name.into(),
        row: i / w,
        col: i % w,
        value,
    }
}

pub(super) fn flags(a: &NpyArray, name: &str) -> Result<Vec<bool>, NpzProblem> {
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

pub(super) fn integers(a: &NpyArray, name: &str) -> Result<Vec<usize>, NpzProblem> {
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
