//! Tests of the NPY codec, the zip reader and the D4RL layout.

use super::*;
use crate::experts::demos::DemoSet;
use std::path::Path;

const SMALL: &[u8] = include_bytes!("../../../tests/data/d4rl_small.npz");
const SMALL_COMPRESSED: &[u8] = include_bytes!("../../../tests/data/d4rl_small_compressed.npz");
const MISMATCH: &[u8] = include_bytes!("../../../tests/data/d4rl_mismatch.npz");
const FORTRAN: &[u8] = include_bytes!("../../../tests/data/d4rl_fortran.npz");
const BIG_ENDIAN: &[u8] = include_bytes!("../../../tests/data/d4rl_bigendian.npz");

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
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/d4rl_small_compressed.npz");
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
        e.contains(
            "'agent_type' changes from 1 to 2 at row 3, inside the trajectory that starts at row 2"
        ),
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
    assert!(
        e.contains(
            "missing arrays 'terminals' and 'timeouts' (expected at least one boolean array [N]"
        ),
        "{e}"
    );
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
        e.contains("'actions' has a non-finite or out-of-f32-range value 1e300 at row 2, column 0"),
        "{e}"
    );
    let e = err(&with(
        3,
        "rewards",
        NpyArray::f32(vec![3], vec![0.0, f32::INFINITY, 0.0]),
    ));
    assert!(
        e.contains("'rewards' has a non-finite or out-of-f32-range value inf at row 1, column 0"),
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
