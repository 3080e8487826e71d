//! The batch scripts of a submission folder, rendered as text.
//!
//! - `experts.sbatch` makes every expert dataset of the spec once, into
//!   `experts.db`.
//! - `runs.sbatch` is the array: task K copies the datasets (`experts
//!   --from`) into its shard's store and runs its share of the plan there
//!   under `srun` (so that `scancel --signal` and `--signal=USR1@120` reach
//!   it). `--requeue` lets Slurm put a preempted task back in the queue, and
//!   a task stopped by the USR1 warning before its time limit (exit 138)
//!   requeues itself; either way it continues from its checkpoints.
//!   `--open-mode=append` keeps every attempt's log.
//! - `merge.sbatch` merges every shard into `merged.db`, renders the report
//!   and prints `status`, which names the runs missing or failed.

use super::{Layout, SlurmOptions};

/// The batch scripts' stages, in submission order.
pub const STAGES: [&str; 3] = ["experts", "runs", "merge"];

/// Seconds of warning before the time limit (`--signal=USR1@S`): enough to
/// finish the cancel check of an iteration and write the store.
pub const WARNING_SECONDS: u32 = 120;

/// Bash single-quoting.
pub fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

fn header(stage: &str, l: &Layout, experiment: &str, o: &SlurmOptions) -> String {
    let mut h = vec![
        "#!/bin/bash".to_string(),
        format!("#SBATCH --job-name=mmicrl-{experiment}-{stage}"),
        "#SBATCH --ntasks=1".to_string(),
        format!(
            "#SBATCH --cpus-per-task={}",
            if stage == "merge" { 1 } else { o.cpus_per_task }
        ),
        "#SBATCH --open-mode=append".to_string(),
    ];
    let log = l.dir.join("logs").join(match stage {
        "runs" => "runs-%A_%a.out".to_string(),
        s => format!("{s}-%j.out"),
    });
    h.push(format!("#SBATCH --output={}", log.display()));
    if stage != "merge" {
        h.push("#SBATCH --requeue".to_string());
    }
    if stage == "runs" {
        let limit = o.array_limit.map(|m| format!("%{m}")).unwrap_or_default();
        h.push(format!("#SBATCH --array=1-{}{limit}", o.tasks));
        h.push(format!("#SBATCH --signal=USR1@{WARNING_SECONDS}"));
    }
    let opt = |name: &str, v: &Option<String>| v.as_ref().map(|v| format!("#SBATCH --{name}={v}"));
    h.extend(opt("partition", &o.partition_name));
    h.extend(opt("time", &o.time));
    h.extend(opt("mem", &o.mem));
    h.extend(opt("account", &o.account));
    h.extend(opt("qos", &o.qos));
    h.extend(o.sbatch_args.iter().map(|a| format!("#SBATCH {a}")));
    h.join("\n") + "\n"
}

/// The script of `stage` (one of [`STAGES`]).
pub fn render(stage: &str, l: &Layout, experiment: &str, o: &SlurmOptions) -> String {
    let d = quote(&l.dir.display().to_string());
    let common = format!(
        "set -uo pipefail\nD={d}\nB=\"$D/bin/mmicrl-bench\"\nexport MMICRL_LOG=\"${{MMICRL_LOG:-info}}\"\n"
    );
    let body = match stage {
        "experts" => format!(
            "# Every expert dataset of the spec, made once for all the array's tasks.\n\
             echo \"$(date -Is) experts on $(hostname), attempt ${{SLURM_RESTART_COUNT:-0}}\"\n\
             exec \"$B\" --db \"$D/experts.db\" experts \"$D/spec.yaml\" --jobs {c}\n",
            c = o.cpus_per_task
        ),
        "runs" => format!(
            "# Array task K runs share {balance}:K/{n} of the plan into its own store.\n\
             K=\"$SLURM_ARRAY_TASK_ID\"\n\
             S=\"$D/shards/$K.db\"\n\
             echo \"$(date -Is) share $K/{n} on $(hostname), attempt ${{SLURM_RESTART_COUNT:-0}}\"\n\
             \"$B\" --db \"$S\" experts \"$D/spec.yaml\" --from \"$D/experts.db\" --jobs 1 >/dev/null || exit $?\n\
             srun --ntasks=1 --cpus-per-task={c} \"$B\" --db \"$S\" run \"$D/spec.yaml\" --partition {balance}:$K/{n} --jobs {c}\n\
             rc=$?\n\
             echo \"$(date -Is) share $K/{n}: run exited $rc\"\n\
             if [ \"$rc\" -eq 138 ]; then\n\
             \x20   # Stopped by the USR1 warning before the time limit: continue in a new allocation.\n\
             \x20   scontrol requeue \"${{SLURM_ARRAY_JOB_ID}}_${{SLURM_ARRAY_TASK_ID}}\"\n\
             fi\n\
             exit \"$rc\"\n",
            balance = o.balance,
            n = o.tasks,
            c = o.cpus_per_task
        ),
        _ => "# Every shard into merged.db, the report, and what is missing or failed.\n\
             # Merge jobs of several submissions take turns (flock).\n\
             exec 9>\"$D/merge.lock\"\n\
             flock 9\n\
             shards=()\n\
             for f in \"$D\"/shards/*.db; do [ -e \"$f\" ] && shards+=(\"$f\"); done\n\
             if [ \"${#shards[@]}\" -gt 0 ]; then \"$B\" --db \"$D/merged.db\" merge \"${shards[@]}\" || exit $?; fi\n\
             \"$B\" --db \"$D/merged.db\" report \"$D/spec.yaml\" --out \"$D/report\" || exit $?\n\
             exec \"$B\" status \"$D\"\n"
            .to_string(),
    };
    format!("{}{common}{body}", header(stage, l, experiment, o))
}

/// `submit.sh`: the submission `slurm --submit` makes, for a person to read or type.
pub fn submit_sh(l: &Layout) -> String {
    let d = quote(&l.dir.display().to_string());
    format!(
        "#!/bin/bash\n# What `mmicrl-bench slurm --submit` runs (it also records the job ids in slurm.json).\n\
         set -euo pipefail\nD={d}\n\
         e=$(sbatch --parsable \"$D/experts.sbatch\")\n\
         r=$(sbatch --parsable --dependency=afterok:${{e%%;*}} \"$D/runs.sbatch\")\n\
         m=$(sbatch --parsable --dependency=afterany:${{r%%;*}} \"$D/merge.sbatch\")\n\
         echo \"experts $e, runs $r, merge $m\"\n"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts() -> SlurmOptions {
        SlurmOptions {
            tasks: 6,
            balance: "cost".into(),
            cpus_per_task: 4,
            partition_name: Some("cpu".into()),
            time: Some("08:00:00".into()),
            mem: Some("8G".into()),
            account: None,
            qos: Some("normal".into()),
            array_limit: Some(3),
            sbatch_args: vec!["--constraint=avx2".into()],
        }
    }

    #[test]
    fn the_array_script_carries_every_option_and_the_preemption_settings() {
        let l = Layout {
            dir: "/shared/sweep it's".into(),
        };
        let s = render("runs", &l, "mujoco", &opts());
        for line in [
            "#SBATCH --array=1-6%3",
            "#SBATCH --cpus-per-task=4",
            "#SBATCH --requeue",
            "#SBATCH --open-mode=append",
            "#SBATCH --signal=USR1@120",
            "#SBATCH --partition=cpu",
            "#SBATCH --time=08:00:00",
            "#SBATCH --mem=8G",
            "#SBATCH --qos=normal",
            "#SBATCH --constraint=avx2",
            "#SBATCH --output=/shared/sweep it's/logs/runs-%A_%a.out",
            "D='/shared/sweep it'\\''s'",
            "--partition cost:$K/6 --jobs 4",
            "scontrol requeue",
        ] {
            assert!(s.contains(line), "missing `{line}` in\n{s}");
        }
        assert!(!s.contains("--account"), "{s}");
        let m = render("merge", &l, "mujoco", &opts());
        assert!(
            m.contains("#SBATCH --cpus-per-task=1") && !m.contains("--requeue"),
            "{m}"
        );
        assert!(
            m.contains("merge \"${shards[@]}\"") && m.contains("status \"$D\""),
            "{m}"
        );
        let e = render("experts", &l, "mujoco", &opts());
        assert!(e.contains("experts \"$D/spec.yaml\" --jobs 4"), "{e}");
    }

    #[test]
    fn bad_options_are_refused_with_the_expected_form() {
        let mut o = opts();
        o.sbatch_args = vec!["constraint=avx2".into()];
        assert!(o
            .check()
            .unwrap_err()
            .to_string()
            .contains("expected one sbatch option"));
        let mut o = opts();
        o.tasks = 0;
        assert!(o.check().is_err());
        assert!(opts().check().is_ok());
    }
}
