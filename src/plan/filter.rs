//! The `--only` filter language: comma-separated `key=pattern` terms that must
//! all match (AND); keys are `env`, `method`, `seed`, `id` (a prefix); patterns
//! may use `*`. Repeating `--only` ORs filters together.

use super::PlannedRun;

#[derive(Debug, Clone, PartialEq)]
pub struct Filter {
    terms: Vec<(Key, String)>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Key {
    Env,
    Method,
    Seed,
    Id,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid filter `{filter}`: {why} (expected comma-separated key=pattern terms, keys env, method, seed, id; e.g. `env=gridworld-setting1,method=b2cl`)")]
pub struct FilterError {
    pub filter: String,
    pub why: String,
}

impl Filter {
    pub fn parse(s: &str) -> Result<Filter, FilterError> {
        let err = |why: String| FilterError {
            filter: s.to_string(),
            why,
        };
        let mut terms = Vec::new();
        for t in s.split(',').map(str::trim).filter(|t| !t.is_empty()) {
            let (k, v) = t
                .split_once('=')
                .ok_or_else(|| err(format!("term `{t}` has no `=`")))?;
            let key = match k.trim() {
                "env" => Key::Env,
                "method" => Key::Method,
                "seed" => Key::Seed,
                "id" => Key::Id,
                other => return Err(err(format!("unknown key `{other}`"))),
            };
            let v = v.trim();
            // A seed is a whole number: a pattern of anything else can match
            // no run, which is a mistyped filter, not an empty selection.
            if key == Key::Seed
                && (v.is_empty() || !v.bytes().all(|b| b.is_ascii_digit() || b == b'*'))
            {
                return Err(err(format!(
                    "seed pattern `{v}` is not a whole number (digits, with `*` globs)"
                )));
            }
            terms.push((key, v.to_string()));
        }
        if terms.is_empty() {
            return Err(err("it is empty".into()));
        }
        Ok(Filter { terms })
    }

    pub fn matches(&self, r: &PlannedRun) -> bool {
        self.matches_fields(&r.id, &r.env, &r.method, r.seed)
    }

    /// The same test on a run's fields, for runs read from a store.
    pub fn matches_fields(&self, id: &str, env: &str, method: &str, seed: u64) -> bool {
        self.terms.iter().all(|(k, p)| match k {
            Key::Env => glob(p, env),
            Key::Method => glob(p, method),
            Key::Seed => glob(p, &seed.to_string()),
            Key::Id => id.starts_with(p.as_str()),
        })
    }
}

/// True when any filter matches (no filters: everything).
pub fn any_matches(filters: &[Filter], r: &PlannedRun) -> bool {
    filters.is_empty() || filters.iter().any(|f| f.matches(r))
}

/// `--partition`: one of N shares of the selected runs, so that N machines
/// (or N sessions) can split a sweep and `merge` their stores afterwards.
/// As in cargo-nextest: `count:M/N` takes every N-th selected run in plan
/// order starting at the M-th (even shares of each environment and method,
/// but a share depends on the other filters); `hash:M/N` takes the runs whose
/// id falls in share M, which depends on the run alone, so adding runs to a
/// spec never moves an old run to another share.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Partition {
    kind: PartitionKind,
    /// 0-based share.
    share: u64,
    of: u64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum PartitionKind {
    Count,
    Hash,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid partition `{partition}`: {why} (expected count:M/N or hash:M/N with 1 <= M <= N, e.g. `hash:2/3`)")]
pub struct PartitionError {
    pub partition: String,
    pub why: String,
}

impl Partition {
    pub fn parse(s: &str) -> Result<Partition, PartitionError> {
        let err = |why: &str| PartitionError {
            partition: s.to_string(),
            why: why.to_string(),
        };
        let (kind, rest) = s.trim().split_once(':').ok_or_else(|| err("no `:`"))?;
        let kind = match kind {
            "count" => PartitionKind::Count,
            "hash" => PartitionKind::Hash,
            _ => return Err(err("the kind is neither `count` nor `hash`")),
        };
        let (m, n) = rest.split_once('/').ok_or_else(|| err("no `/`"))?;
        let m: u64 = m
            .trim()
            .parse()
            .map_err(|_| err("M is not a whole number"))?;
        let n: u64 = n
            .trim()
            .parse()
            .map_err(|_| err("N is not a whole number"))?;
        if n == 0 || m == 0 || m > n {
            return Err(err("M must be between 1 and N"));
        }
        Ok(Partition {
            kind,
            share: m - 1,
            of: n,
        })
    }

    /// Whether the `index`-th selected run (0-based, plan order), with run
    /// id `id`, is in this share.
    pub fn selects(&self, index: usize, id: &str) -> bool {
        match self.kind {
            PartitionKind::Count => index as u64 % self.of == self.share,
            PartitionKind::Hash => id_hash(id) % self.of == self.share,
        }
    }
}

/// A run id's share key: its leading 16 hex digits (the ids are hashes of
/// the resolved config) as a number; FNV-1a for an id that is not hex.
fn id_hash(id: &str) -> u64 {
    let head = &id[..id.len().min(16)];
    u64::from_str_radix(head, 16).unwrap_or_else(|_| {
        id.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
            (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
        })
    })
}

/// The runs that `--only` filters and an optional `--partition` select, in
/// plan order.
pub fn select<'a>(
    runs: &'a [PlannedRun],
    filters: &[Filter],
    partition: Option<Partition>,
) -> Vec<&'a PlannedRun> {
    runs.iter()
        .filter(|r| any_matches(filters, r))
        .enumerate()
        .filter(|(i, r)| partition.is_none_or(|p| p.selects(*i, &r.id)))
        .map(|(_, r)| r)
        .collect()
}

/// `*` matches any run of characters; everything else literally.
fn glob(p: &str, s: &str) -> bool {
    let parts: Vec<&str> = p.split('*').collect();
    if parts.len() == 1 {
        return p == s;
    }
    let mut rest = s;
    for (i, part) in parts.iter().enumerate() {
        if i == 0 {
            let Some(r) = rest.strip_prefix(part) else {
                return false;
            };
            rest = r;
        } else if i == parts.len() - 1 {
            return rest.ends_with(part);
        } else if let Some(pos) = rest.find(part) {
            rest = &rest[pos + part.len()..];
        } else {
            return false;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn globs() {
        assert!(glob("gridworld-*", "gridworld-setting1"));
        assert!(glob("*1", "gridworld-setting1"));
        assert!(glob("*set*1", "gridworld-setting1"));
        assert!(!glob("*2", "gridworld-setting1"));
        assert!(glob("b2cl", "b2cl") && !glob("b2cl", "b2cl-fast"));
    }

    #[test]
    fn partitions_split_the_selection_into_disjoint_shares_that_cover_it() {
        let ids = [
            "00000000000000a0",
            "00000000000000a1",
            "00000000000000a2",
            "ffffffffffffffff",
            "zz-not-hex",
        ];
        for kind in ["count", "hash"] {
            let mut seen = vec![0; ids.len()];
            for m in 1..=3 {
                let p = Partition::parse(&format!("{kind}:{m}/3")).unwrap();
                for (i, id) in ids.iter().enumerate() {
                    if p.selects(i, id) {
                        seen[i] += 1;
                    }
                }
            }
            assert_eq!(seen, vec![1; ids.len()], "{kind}");
        }
        // count: round robin in order; hash: by the id's value (0xa0 = 160 = 3·53 + 1).
        let c = Partition::parse("count:2/3").unwrap();
        assert!(c.selects(1, "x") && c.selects(4, "x") && !c.selects(2, "x"));
        let h = Partition::parse("hash:2/3").unwrap();
        assert!(h.selects(0, "00000000000000a0") && h.selects(9, "00000000000000a0"));
        assert!(!h.selects(0, "00000000000000a1"));
        assert!(Partition::parse("hash:1/1").unwrap().selects(7, "anything"));
    }

    #[test]
    fn partition_errors_say_the_expected_form() {
        for bad in [
            "hash",
            "hash:1",
            "slice:1/2",
            "hash:0/2",
            "hash:3/2",
            "count:a/2",
            "hash:1/0",
        ] {
            let e = Partition::parse(bad).unwrap_err().to_string();
            assert!(e.contains("expected count:M/N or hash:M/N"), "{bad}: {e}");
        }
    }

    #[test]
    fn parse_errors_say_the_expected_form() {
        assert!(Filter::parse("env")
            .unwrap_err()
            .to_string()
            .contains("has no `=`"));
        assert!(Filter::parse("colour=red")
            .unwrap_err()
            .to_string()
            .contains("unknown key `colour`"));
        assert!(Filter::parse("env=a,method=b").is_ok());
        for bad in ["seed=abc", "seed=", "seed=1.5", "seed=-1", "seed=1 2"] {
            let e = Filter::parse(bad).unwrap_err().to_string();
            assert!(e.contains("is not a whole number"), "{bad}: {e}");
        }
        assert!(Filter::parse("seed=12*").is_ok() && Filter::parse("seed=*").is_ok());
    }
}
