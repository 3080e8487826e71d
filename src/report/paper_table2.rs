//! The paper's own Table 2, quoted (`data/paper/table2.csv`): what the
//! authors report per (environment, method, type), for Table 2's
//! "paper (self-reported)" column group. These numbers are the paper's, not
//! this tool's; the report shows them beside the measured cells and never
//! lets them decide which measured cell is best.

use std::collections::BTreeMap;
use std::sync::OnceLock;

/// The quoted table, embedded at build time.
const QUOTED: &str = include_str!("../../data/paper/table2.csv");

/// One quoted cell: the paper gives the reward's mean only and the violation
/// rate's mean and std.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quoted {
    /// Average feasible cumulative reward.
    pub feasible_reward: f64,
    /// Violation rate in [0, 1].
    pub violation_mean: f64,
    /// Its std in [0, 1].
    pub violation_std: f64,
}

type Table = BTreeMap<(String, String, usize), Quoted>;

/// Parses the quoted table: `#` lines are its citation, then
/// env, method, agent_type, reward, violation mean and std in percent.
fn parse(text: &str) -> Result<Table, String> {
    let mut r = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let mut out = Table::new();
    for (i, rec) in r.records().enumerate() {
        let rec = rec.map_err(|e| format!("row {}: {e}", i + 1))?;
        let num = |j: usize| -> Result<f64, String> {
            rec.get(j)
                .and_then(|v| v.trim().parse().ok())
                .ok_or_else(|| format!("row {}: column {} is not a number", i + 1, j + 1))
        };
        let key = (rec[0].to_string(), rec[1].to_string(), num(2)? as usize);
        let cell = Quoted {
            feasible_reward: num(3)?,
            violation_mean: num(4)? / 100.0,
            violation_std: num(5)? / 100.0,
        };
        if out.insert(key, cell).is_some() {
            return Err(format!("row {}: a cell quoted twice", i + 1));
        }
    }
    Ok(out)
}

fn table() -> &'static Table {
    static T: OnceLock<Table> = OnceLock::new();
    // The file is embedded and its test parses it; should an edit break
    // it, the report loses the quoted group, not the measured one.
    T.get_or_init(|| {
        parse(QUOTED).unwrap_or_else(|e| {
            tracing::error!("data/paper/table2.csv: {e}; the quoted column group is left out");
            Table::new()
        })
    })
}

/// The paper's cell for an environment and method label, if it has one:
/// only the paper's own task names and method names match, so a variant
/// (a label of its own) is never shown the paper's number.
pub fn quoted(env: &str, method: &str, agent_type: usize) -> Option<Quoted> {
    table()
        .get(&(env.to_string(), method.to_string(), agent_type))
        .copied()
}

/// Whether the paper reports anything for an environment label.
pub fn has_env(env: &str) -> bool {
    table().keys().any(|(e, _, _)| e == env)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_cell_of_the_papers_table_is_quoted_once() {
        let t = parse(QUOTED).expect("parses");
        assert_eq!(t.len(), 4 * 5 * 2);
        for env in [
            "blocked-half-cheetah",
            "blocked-ant",
            "blocked-swimmer",
            "blocked-walker",
        ] {
            for m in ["b2cl", "meicrl", "infogail-icrl", "mmicrl-ld", "mmicrl"] {
                for k in 0..2 {
                    let q = t.get(&(env.into(), m.into(), k)).expect("quoted");
                    assert!(q.feasible_reward > 0.0, "{env} {m} {k}");
                    assert!((0.0..=1.0).contains(&q.violation_mean), "{env} {m} {k}");
                    assert!((0.0..=1.0).contains(&q.violation_std), "{env} {m} {k}");
                }
            }
        }
        // Spot checks against the paper's print.
        let hc = quoted("blocked-half-cheetah", "mmicrl", 0).unwrap();
        assert_eq!(hc.feasible_reward, 6120.0);
        let sw = quoted("blocked-swimmer", "b2cl", 1).unwrap();
        assert_eq!((sw.feasible_reward, sw.violation_mean), (0.74, 1.0));
        let ig = quoted("blocked-half-cheetah", "infogail-icrl", 1).unwrap();
        assert_eq!((ig.violation_mean, ig.violation_std), (0.93, 0.05));
        assert!(quoted("blocked-ant", "mmicrl-mislabel", 0).is_none());
        assert!(has_env("blocked-walker") && !has_env("blocked-point"));
    }

    #[test]
    fn a_malformed_or_repeated_row_is_refused_with_its_row() {
        let head = "env,method,agent_type,r,v,s\n";
        let e = parse(&format!("{head}a,b,0,x,1,2\n")).unwrap_err();
        assert!(e.contains("row 1") && e.contains("column 4"), "{e}");
        let e = parse(&format!("{head}a,b,0,1,1,2\na,b,0,3,1,2\n")).unwrap_err();
        assert!(e.contains("row 2") && e.contains("twice"), "{e}");
    }
}
