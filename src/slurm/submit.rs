//! Submitting a folder's scripts with `sbatch`, and resubmitting the array
//! tasks that still have work; `squeue` says which tasks Slurm still holds.

use super::{Layout, Manifest, SlurmError, Submission};
use std::collections::BTreeMap;
use std::process::Command;

fn output(cmd: &mut Command) -> Result<String, SlurmError> {
    let shown = format!("{cmd:?}").replace('"', "");
    let o = cmd.output().map_err(|e| SlurmError::Command {
        command: shown.clone(),
        why: e.to_string(),
    })?;
    if !o.status.success() {
        return Err(SlurmError::Command {
            command: shown,
            why: String::from_utf8_lossy(&o.stderr).trim().to_string(),
        });
    }
    Ok(String::from_utf8_lossy(&o.stdout).trim().to_string())
}

/// `sbatch --parsable ARGS SCRIPT`: the job id (without the cluster name).
pub fn sbatch(args: &[String], script: &std::path::Path) -> Result<String, SlurmError> {
    let out = output(
        Command::new("sbatch")
            .arg("--parsable")
            .args(args)
            .arg(script),
    )?;
    let id = out.split(';').next().unwrap_or("").trim().to_string();
    if id.is_empty() || !id.bytes().all(|b| b.is_ascii_digit()) {
        return Err(SlurmError::Command {
            command: "sbatch --parsable".into(),
            why: format!("unexpected answer `{out}`"),
        });
    }
    Ok(id)
}

/// Submits the experts stage (unless `experts` is false), the array tasks
/// `tasks` after it (none: no array), and a merge job after them and after
/// `also_after` (job ids of tasks Slurm still holds, so that a requeued task
/// is in the merge); records the round in the manifest.
pub fn submit(
    layout: &Layout,
    m: &mut Manifest,
    tasks: &[usize],
    experts: bool,
    also_after: &[String],
) -> Result<Submission, SlurmError> {
    let experts_job = if experts {
        Some(sbatch(&[], &layout.script("experts"))?)
    } else {
        None
    };
    let mut args = Vec::new();
    if let Some(e) = &experts_job {
        args.push(format!("--dependency=afterok:{e}"));
    }
    if tasks.len() != m.options.tasks || !tasks.iter().copied().eq(1..=m.options.tasks) {
        let list: Vec<String> = tasks.iter().map(usize::to_string).collect();
        let limit = m
            .options
            .array_limit
            .map(|l| format!("%{l}"))
            .unwrap_or_default();
        args.push(format!("--array={}{limit}", list.join(",")));
    }
    let runs = if tasks.is_empty() {
        None
    } else {
        Some(sbatch(&args, &layout.script("runs"))?)
    };
    let after: Vec<String> = runs
        .iter()
        .cloned()
        .chain(also_after.iter().cloned())
        .collect();
    let dependency = if after.is_empty() {
        vec![]
    } else {
        vec![format!("--dependency=afterany:{}", after.join(":"))]
    };
    let merge = sbatch(&dependency, &layout.script("merge"))?;
    let s = Submission {
        experts: experts_job,
        runs,
        merge,
        tasks: tasks.to_vec(),
    };
    m.submissions.push(s.clone());
    layout.write_manifest(m)?;
    Ok(s)
}

/// The array tasks of the folder's submissions that Slurm still holds
/// (pending, running, requeued, completing...), with each one's job id
/// (`ARRAYJOB_TASK`).
pub fn live_tasks(m: &Manifest) -> Result<BTreeMap<usize, String>, SlurmError> {
    let ids: Vec<&str> = m
        .submissions
        .iter()
        .filter_map(|s| s.runs.as_deref())
        .collect();
    if ids.is_empty() {
        return Ok(BTreeMap::new());
    }
    // `%F` is the array's job id, `%K` the task's; -r lists each pending task on its own line.
    let out =
        output(Command::new("squeue").args(["-h", "-r", "-o", "%F %K", "-j", &ids.join(",")]));
    let out = match out {
        Ok(o) => o,
        // squeue refuses ids it no longer knows (all finished and purged).
        Err(SlurmError::Command { why, .. }) if why.contains("Invalid job id") => String::new(),
        Err(e) => return Err(e),
    };
    Ok(out
        .lines()
        .filter_map(|l| {
            let (job, task) = l.trim().split_once(' ')?;
            Some((
                task.trim().parse().ok()?,
                format!("{}_{}", job.trim(), task.trim()),
            ))
        })
        .collect())
}
