//! The `--only` filter language: comma-separated `key=pattern` terms that must
//! all match (AND); keys are `env`, `method`, `seed`, `id` (a prefix); patterns
//! may use `*`. Repeating `--only` ORs filters together.

use super::PlannedRun;

/// An `--only` filter: terms that must all match a run.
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

/// A filter that does not parse.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid filter `{filter}`: {why} (expected comma-separated key=pattern terms, keys env, method, seed, id; e.g. `env=gridworld-setting1,method=b2cl`)")]
pub struct FilterError {
    /// The filter as given.
    pub filter: String,
    /// What is wrong with it.
    pub why: String,
}

impl Filter {
    /// Parses one `--only` value.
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

    /// Whether every term matches the run.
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
/// (or N processes) can split a sweep and `merge` their stores afterwards.
/// As in cargo-nextest: `count:M/N` takes every N-th selected run in plan
/// order starting at the M-th (even shares of each environment and method,
/// but a share depends on the other filters); `hash:M/N` takes the runs whose
/// id falls in share M, which depends on the run alone, so adding runs to a
/// spec never moves an old run to another share. `cost:M/N` balances the
/// shares' estimated core-seconds (`plan::estimate`, the built-in rates) by
/// greedy bin-packing over the selected runs, longest first; like `count`,
/// a share depends on the whole selection.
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
    Cost,
}

/// A partition that does not parse.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid partition `{partition}`: {why} (expected count:M/N, hash:M/N or cost:M/N with 1 <= M <= N, e.g. `hash:2/3`)")]
pub struct PartitionError {
    /// The partition as given.
    pub partition: String,
    /// What is wrong with it.
    pub why: String,
}

impl Partition {
    /// Parses a `--partition` value, e.g. `hash:2/3`.
    pub fn parse(s: &str) -> Result<Partition, PartitionError> {
        let err = |why: &str| PartitionError {
            partition: s.to_string(),
            why: why.to_string(),
        };
        let (kind, rest) = s.trim().split_once(':').ok_or_else(|| err("no `:`"))?;
        let kind = match kind {
            "count" => PartitionKind::Count,
            "hash" => PartitionKind::Hash,
            "cost" => PartitionKind::Cost,
            _ => return Err(err("the kind is not `count`, `hash` or `cost`")),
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

    /// The number of shares (N).
    pub fn shares(&self) -> u64 {
        self.of
    }

    /// Whether the `index`-th selected run (0-based, plan order), with run
    /// id `id`, is in this share; `None` for `cost`, whose shares depend on
    /// every selected run's estimate (see [`select`]).
    pub fn selects(&self, index: usize, id: &str) -> Option<bool> {
        match self.kind {
            PartitionKind::Count => Some(index as u64 % self.of == self.share),
            PartitionKind::Hash => Some(id_hash(id) % self.of == self.share),
            PartitionKind::Cost => None,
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
    let chosen: Vec<&PlannedRun> = runs.iter().filter(|r| any_matches(filters, r)).collect();
    let Some(p) = partition else {
        return chosen;
    };
    if p.kind == PartitionKind::Cost {
        let rates = super::estimate::Rates::builtin();
        // A task the rates miss counts as one core-hour: still spread.
        let costs: Vec<(&str, f64)> = chosen
            .iter()
            .map(|r| {
                let c = super::estimate::core_seconds(&r.config, &rates).unwrap_or(3600.0);
                (r.id.as_str(), c)
            })
            .collect();
        let shares = super::estimate::pack(&costs, p.of as usize);
        return chosen
            .into_iter()
            .zip(shares)
            .filter(|(_, s)| *s as u64 == p.share)
            .map(|(r, _)| r)
            .collect();
    }
    chosen
        .into_iter()
        .enumerate()
        .filter(|(i, r)| p.selects(*i, &r.id) == Some(true))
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
                    if p.selects(i, id) == Some(true) {
                        seen[i] += 1;
                    }
                }
            }
            assert_eq!(seen, vec![1; ids.len()], "{kind}");
        }
        // count: round robin in order; hash: by the id's value (0xa0 = 160 = 3·53 + 1).
        let c = Partition::parse("count:2/3").unwrap();
        let yes = |p: &Partition, i, id| p.selects(i, id) == Some(true);
        assert!(yes(&c, 1, "x") && yes(&c, 4, "x") && !yes(&c, 2, "x"));
        let h = Partition::parse("hash:2/3").unwrap();
        assert!(yes(&h, 0, "00000000000000a0") && yes(&h, 9, "00000000000000a0"));
        assert!(!yes(&h, 0, "00000000000000a1"));
        assert!(yes(&Partition::parse("hash:1/1").unwrap(), 7, "anything"));
        assert_eq!(Partition::parse("cost:1/2").unwrap().selects(0, "x"), None);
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
            assert!(
                e.contains("expected count:M/N, hash:M/N or cost:M/N"),
                "{bad}: {e}"
            );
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
