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
            terms.push((key, v.trim().to_string()));
        }
        if terms.is_empty() {
            return Err(err("it is empty".into()));
        }
        Ok(Filter { terms })
    }

    pub fn matches(&self, r: &PlannedRun) -> bool {
        self.terms.iter().all(|(k, p)| match k {
            Key::Env => glob(p, &r.env),
            Key::Method => glob(p, &r.method),
            Key::Seed => glob(p, &r.seed.to_string()),
            Key::Id => r.id.starts_with(p.as_str()),
        })
    }
}

/// True when any filter matches (no filters: everything).
pub fn any_matches(filters: &[Filter], r: &PlannedRun) -> bool {
    filters.is_empty() || filters.iter().any(|f| f.matches(r))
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
    }
}
