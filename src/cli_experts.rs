//! What the `experts` command prints about each dataset.

/// The `experts` command's lines for one dataset: one per agent type, with
/// an imported file's own returns, violations and final x (ν is a trained
/// expert's only) and its trajectory counts.
pub fn dataset_lines(
    key: &str,
    cfg: &mmicrl_bench::experts::ExpertConfig,
    d: &mmicrl_bench::experts::ExpertData,
) -> Vec<String> {
    use mmicrl_bench::experts::{ExpertConfig, ExpertData};
    let env = cfg.env();
    let imported = matches!(cfg, ExpertConfig::Imported(_));
    let set = match d {
        ExpertData::Demos { set, .. } => Some(set),
        ExpertData::Grid(_) => None,
    };
    let count = |k: Option<usize>| {
        set.map_or(0, |s| match (k, &s.labels) {
            (Some(k), Some(l)) => l.iter().filter(|&&x| x == k).count(),
            _ => s.len(),
        })
    };
    if d.quality().is_empty() {
        let ret = set.map_or(0.0, |s| {
            s.trajectories.iter().map(|t| t.total_reward()).sum::<f64>() / s.len().max(1) as f64
        });
        return vec![format!(
            "{:<24} {:>5} {:>14.2} {:>11} {:>8} {:>9}  {key} (imported, {} trajectories, no agent_type labels)",
            env.label(),
            "-",
            ret,
            "-",
            "-",
            "-",
            count(None)
        )];
    }
    d.quality()
        .iter()
        .map(|q| {
            let x = q
                .mean_final_x
                .map(|x| format!("{x:.2}"))
                .unwrap_or_else(|| "-".into());
            let (nu, note) = if imported {
                (
                    "-".to_string(),
                    format!(" (imported, {} trajectories)", count(Some(q.agent_type))),
                )
            } else {
                (format!("{:.3}", q.nu), String::new())
            };
            format!(
                "{:<24} {:>5} {:>14.2} {:>10.0}% {:>8} {:>9}  {key}{note}",
                env.label(),
                q.agent_type,
                q.mean_return,
                100.0 * q.violation_rate,
                nu,
                x
            )
        })
        .collect()
}
