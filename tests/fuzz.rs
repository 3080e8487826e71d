//! Property-based fuzzing (proptest) of the parsers that take user input:
//! the spec parser with plan expansion, the `.npz` reader, and the `--only`
//! and `--partition` parsers. Whatever the input, they return a value or an
//! error that names what was wrong; they never panic (nor abort on an
//! allocation: the resource limits apply before anything is sized).
//!
//! Each target runs for `MMICRL_FUZZ_SECONDS` (default 20) from the seed
//! `MMICRL_FUZZ_SEED` (default fixed, so that `make test` is repeatable);
//! `make fuzz` runs them longer from a fresh seed. Inputs that once failed are
//! kept below as regressions and run first.

use mmicrl_bench::experts::npz;
use mmicrl_bench::plan::{self, filter};
use mmicrl_bench::spec::Spec;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestError, TestRng, TestRunner};
use std::path::Path;
use std::time::{Duration, Instant};

fn budget() -> Duration {
    let s = std::env::var("MMICRL_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
        .unwrap_or(20.0);
    Duration::from_secs_f64(s)
}

fn seed() -> u64 {
    std::env::var("MMICRL_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20231210)
}

/// Runs `check` on inputs drawn from `strategy` in batches until the time
/// budget is spent; panics with the shrunk input on a failure. Prints the
/// number of executions and the rate.
fn fuzz<S: Strategy>(name: &str, strategy: S, check: impl Fn(S::Value) -> Result<(), TestCaseError>)
where
    S::Value: std::fmt::Debug,
{
    let start = Instant::now();
    let mut executions = 0u64;
    let mut batch = 0u64;
    while start.elapsed() < budget() || batch == 0 {
        let mut bytes = [0u8; 32];
        bytes[..8].copy_from_slice(&seed().to_le_bytes());
        bytes[8..16].copy_from_slice(&batch.to_le_bytes());
        let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &bytes);
        let config = Config {
            cases: 256,
            failure_persistence: None,
            max_shrink_iters: 2000,
            ..Config::default()
        };
        let mut runner = TestRunner::new_with_rng(config, rng);
        match runner.run(&strategy, &check) {
            Ok(()) => {}
            Err(TestError::Fail(why, input)) => {
                panic!("fuzz {name}: {why}\nminimal failing input: {input:?}")
            }
            Err(e) => panic!("fuzz {name}: {e}"),
        }
        executions += 256;
        batch += 1;
    }
    let secs = start.elapsed().as_secs_f64();
    eprintln!(
        "fuzz {name}: {executions} executions in {secs:.1} s ({:.0}/s)",
        executions as f64 / secs
    );
}

// ----- spec parser + plan expansion -----

/// Valid specs with holes for numbers: the fuzzer fills them (with small,
/// huge and boundary values) and then mutates the text.
const TEMPLATES: [&str; 4] = [
    "name: f\nseeds: [#, #]\nexpert_rollouts: #\neval_episodes: #\nenvironments:\n  - gridworld: {name: m, size: [#, #], start: [#, #], goal: [#, #], unsafe: [[[#, #]], [[#, #]]], horizon: #}\nmethods:\n  - {method: b2cl, hidden: [#, #], iterations: #, epochs: #, sample_rollouts: #}\n",
    "name: f\nseeds: [#]\nprofile: quick\nenvironments:\n  - gridworld: {setting: #, expert_gamma: 0.#}\nmethods: [mmicrl, {method: meicrl, label: v, lr: 0.#, gamma: 0.#}]\noverrides:\n  mmicrl: {density_hidden: [#, #], density_blocks: #, n_probings: #}\n",
    "name: f\nseeds: [#]\nenvironments:\n  - mujoco: {task: blocked-half-cheetah, horizon: #, expert_envs: #, expert_rollout: #, expert_steps: #}\nmethods:\n  - {method: mmicrl, forward_envs: #, forward_rollout: #, identifier_batch: #, classifier_hidden: [#]}\n",
    "name: f\nseeds: [#]\nenvironments:\n  - gridworld: {name: c, size: [#, #], start: [0, 0], goal: [#, #], unsafe: [[]]}\nmethods: [b2cl]\n",
];

fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        (0u64..12).prop_map(|n| n.to_string()),
        (0u64..200_000).prop_map(|n| n.to_string()),
        any::<u64>().prop_map(|n| n.to_string()),
        Just("18446744073709551616".to_string()),
        Just("-1".to_string()),
        Just("1e309".to_string()),
        Just("~".to_string()),
        Just("[]".to_string()),
    ]
}

/// One text edit: (position fraction, kind, a character or a length).
fn edits() -> impl Strategy<Value = Vec<(f64, u8, char)>> {
    let ch = prop_oneof![
        3 => proptest::sample::select(vec![
            ':', '[', ']', '{', '}', ',', '-', '\n', ' ', '#', '&', '*', '!', '\'', '"', '0', '9',
            'é', '\t',
        ]),
        1 => any::<char>(),
    ];
    proptest::collection::vec((0.0f64..1.0, 0u8..3, ch), 0..6)
}

fn spec_input() -> impl Strategy<Value = String> {
    let structured = (
        0usize..TEMPLATES.len(),
        proptest::collection::vec(number(), 40),
        edits(),
    )
        .prop_map(|(t, nums, edits)| {
            let mut it = nums.into_iter();
            let mut s: String = TEMPLATES[t]
                .split('#')
                .enumerate()
                .flat_map(|(i, part)| {
                    let hole = if i == 0 {
                        String::new()
                    } else {
                        it.next().unwrap_or_default()
                    };
                    [hole, part.to_string()]
                })
                .collect();
            for (at, kind, c) in edits {
                let chars: Vec<char> = s.chars().collect();
                let i = ((at * chars.len() as f64) as usize).min(chars.len());
                let mut v = chars;
                match kind {
                    0 => v.insert(i, c),
                    1 if i < v.len() => {
                        v.remove(i);
                    }
                    _ => {
                        let end = (i + (c as usize % 8)).min(v.len());
                        let dup: Vec<char> = v[i..end].to_vec();
                        v.splice(i..i, dup);
                    }
                }
                s = v.into_iter().collect();
            }
            s
        });
    prop_oneof![4 => structured, 1 => any::<String>()]
}

fn check_spec(text: String) -> Result<(), TestCaseError> {
    match Spec::parse(Path::new("fuzz.yaml"), text.clone()) {
        Err(e) => {
            let m = e.to_string();
            prop_assert!(
                m.contains("fuzz.yaml"),
                "a spec error must name the file: {m}"
            );
        }
        Ok(spec) => match plan::expand(&spec) {
            Err(e) => {
                let m = e.to_string();
                prop_assert!(
                    m.contains("fuzz.yaml"),
                    "a plan error must name the file: {m}"
                );
            }
            Ok(p) => {
                for r in &p.runs {
                    prop_assert_eq!(r.id.len(), 16);
                }
            }
        },
    }
    Ok(())
}

/// Inputs that once failed a property, run first.
const SPEC_REGRESSIONS: &[&str] = &[
    // `expert_rollout` × `expert_envs` overflowed before the limits were checked.
    "name: f\nseeds: [0]\nenvironments:\n  - mujoco: {task: blocked-half-cheetah, horizon: ~, expert_envs: 100000000000000000, expert_rollout: 185, expert_steps: 1000000000000000}\nmethods:\n  - {method: mmicrl, forward_envs: ~, forward_rollout: 1000000000000000000, identifier_batch: 0, classifier_hidden: [10000000000000000000]}\n",
    "name: f\nseeds: [0]\nenvironments:\n  - mujoco: {task: blocked-half-cheetah, expert_envs: 100000000000000000, expert_rollout: 185}\nmethods: [b2cl]\n",
    "name: f\nseeds: [1]\nenvironments:\n  - gridworld: {name: m, size: [100000, 100000], start: [0, 0], goal: [0, 1], unsafe: [[]]}\nmethods: [b2cl]\n",
    "name: f\nseeds: [1]\nenvironments:\n  - gridworld: {setting: 1}\nmethods: [{method: b2cl, hidden: [100000, 100000]}]\n",
    "name: f\nseeds: [1]\nenvironments:\n  - gridworld: {name: m, size: [18446744073709551615, 2], start: [0, 0], goal: [0, 1], unsafe: [[]]}\nmethods: [b2cl]\n",
];

#[test]
fn fuzz_spec_parser_and_plan_expansion() {
    for r in SPEC_REGRESSIONS {
        check_spec(r.to_string()).unwrap();
    }
    fuzz("spec+plan", spec_input(), check_spec);
}

// ----- .npz reader -----

fn fixtures() -> Vec<Vec<u8>> {
    ["d4rl_small.npz", "d4rl_small_compressed.npz"]
        .iter()
        .map(|f| {
            std::fs::read(
                Path::new(env!("CARGO_MANIFEST_DIR"))
                    .join("tests/data")
                    .join(f),
            )
            .expect("fixture")
        })
        .collect()
}

/// A fixture, then up to 8 edits: a byte set, a u32 overwritten with a
/// boundary value, a cut, an insertion.
fn npz_input() -> impl Strategy<Value = Vec<u8>> {
    let base = fixtures();
    let edit = (
        0.0f64..1.0,
        0u8..4,
        any::<u8>(),
        prop_oneof![
            Just(0u32),
            Just(1),
            Just(u32::MAX),
            Just(0x7FFF_FFFF),
            Just(0xFFFF),
            any::<u32>()
        ],
    );
    let mutated =
        (0usize..base.len(), proptest::collection::vec(edit, 1..8)).prop_map(move |(b, edits)| {
            let mut v = base[b].clone();
            for (at, kind, byte, word) in edits {
                let i = ((at * v.len() as f64) as usize).min(v.len().saturating_sub(1));
                match kind {
                    0 if !v.is_empty() => v[i] = byte,
                    1 if i + 4 <= v.len() => v[i..i + 4].copy_from_slice(&word.to_le_bytes()),
                    2 => v.truncate(i),
                    _ => v.insert(i.min(v.len()), byte),
                }
            }
            v
        });
    prop_oneof![6 => mutated, 1 => proptest::collection::vec(any::<u8>(), 0..512)]
}

fn check_npz(bytes: Vec<u8>) -> Result<(), TestCaseError> {
    match npz::demos_from_npz_bytes(&bytes, "fuzz.npz") {
        Err(e) => {
            let m = e.to_string();
            prop_assert!(m.starts_with("fuzz.npz: "), "{m}");
        }
        Ok(set) => {
            for t in &set.trajectories {
                prop_assert_eq!(t.obs.len(), t.len() * set.obs_dim);
                prop_assert_eq!(t.actions.len(), t.len() * set.act_dim);
            }
        }
    }
    let _ = npz::read_npz_bytes(&bytes);
    Ok(())
}

#[test]
fn fuzz_npz_reader() {
    for mut f in fixtures() {
        // A central directory that lists fewer entries than it holds.
        let n = f.len();
        f[n - 12] = f[n - 12].saturating_sub(1);
        assert!(npz::demos_from_npz_bytes(&f, "fuzz.npz").is_err());
        check_npz(f).unwrap();
    }
    fuzz("npz", npz_input(), check_npz);
}

// ----- --only and --partition -----

fn selection_input() -> impl Strategy<Value = String> {
    let piece = proptest::sample::select(vec![
        "env=",
        "method=",
        "seed=",
        "id=",
        "count:",
        "hash:",
        ",",
        "/",
        "*",
        "=",
        ":",
        " ",
        "0",
        "1",
        "3",
        "18446744073709551616",
        "gridworld-setting1",
        "b2cl",
        "é",
    ]);
    prop_oneof![
        4 => proptest::collection::vec(piece, 0..10).prop_map(|v| v.concat()),
        1 => any::<String>(),
    ]
}

fn check_selection(s: String) -> Result<(), TestCaseError> {
    match filter::Filter::parse(&s) {
        Ok(f) => {
            let _ = f.matches_fields("00ab", "gridworld-setting1", "b2cl", 3);
        }
        Err(e) => prop_assert!(e
            .to_string()
            .contains("expected comma-separated key=pattern")),
    }
    match filter::Partition::parse(&s) {
        Ok(p) => {
            for i in 0..8 {
                let _ = p.selects(i, "00000000000000a1");
                let _ = p.selects(i, "é");
            }
        }
        Err(e) => prop_assert!(e
            .to_string()
            .contains("expected count:M/N, hash:M/N or cost:M/N")),
    }
    Ok(())
}

#[test]
fn fuzz_only_and_partition_parsers() {
    // Shares of any valid partition cover every run exactly once.
    for n in 1..=12u64 {
        for kind in ["count", "hash"] {
            let parts: Vec<filter::Partition> = (1..=n)
                .map(|m| filter::Partition::parse(&format!("{kind}:{m}/{n}")).unwrap())
                .collect();
            for i in 0..40usize {
                let id = format!("{:016x}", (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
                assert_eq!(
                    parts
                        .iter()
                        .filter(|p| p.selects(i, &id) == Some(true))
                        .count(),
                    1
                );
            }
        }
    }
    fuzz("only+partition", selection_input(), check_selection);
}
