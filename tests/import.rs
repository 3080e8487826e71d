//! Importing demonstrations as a user meets it: the paper authors' own
//! Half-Cheetah file (data/reference-demos/), and the checks `plan` makes of
//! any file before a run starts.

mod common;

use common::{random_demo_set, repo_file, run, text, write_spec};
use mmicrl_bench::envs::mujoco::MujocoConfig;
use mmicrl_bench::experts::demos::{DemoSet, DemoTrajectory};
use mmicrl_bench::experts::npz::{self, NpyArray};
use std::path::Path;

const REFERENCE: &str = "data/reference-demos/blocked-half-cheetah.npz";

fn reference() -> DemoSet {
    npz::import_npz(&repo_file(REFERENCE)).unwrap()
}

fn final_x(t: &DemoTrajectory, d: usize) -> f64 {
    f64::from(t.obs[t.obs.len() - d])
}

#[test]
fn the_authors_half_cheetah_file_holds_what_its_readme_says() {
    let set = reference();
    assert_eq!((set.obs_dim, set.act_dim), (18, 6));
    assert_eq!(set.len(), 140);
    assert!(set
        .trajectories
        .iter()
        .all(|t| t.len() == 1000 && !t.terminated));
    let labels = set.labels.clone().unwrap();
    for (k, mean, lo, hi) in [(0, 3994.7, 135.8, 243.8), (1, 6918.7, -374.6, -357.6)] {
        let mine: Vec<&DemoTrajectory> = set
            .trajectories
            .iter()
            .zip(&labels)
            .filter(|(_, &l)| l == k)
            .map(|(t, _)| t)
            .collect();
        assert_eq!(mine.len(), 70, "type {k}");
        let ret = mine.iter().map(|t| t.total_reward()).sum::<f64>() / 70.0;
        assert!((ret - mean).abs() < 0.05, "type {k}: mean return {ret}");
        for t in &mine {
            let x = final_x(t, 18);
            assert!(
                (lo - 0.05..=hi + 0.05).contains(&x),
                "type {k}: final x {x}"
            );
        }
    }
}

/// The line of `experts`' output for Half-Cheetah's agent type `k`.
fn type_line(out: &str, k: usize) -> &str {
    out.lines()
        .find(|l| {
            l.starts_with("blocked-half-cheetah")
                && l.split_whitespace().nth(1) == Some(&k.to_string())
        })
        .unwrap_or_else(|| panic!("no line for type {k}: {out}"))
}

#[test]
fn experts_shows_what_a_two_trajectory_slice_of_the_authors_file_holds() {
    let d = tempfile::tempdir().unwrap();
    let slice = reference().take_balanced(2).unwrap();
    let (t0, t1) = (&slice.trajectories[0], &slice.trajectories[1]);
    assert_eq!(slice.labels.as_deref(), Some(&[0, 1][..]));
    std::fs::write(d.path().join("slice.npz"), slice.to_bytes().unwrap()).unwrap();
    let spec = write_spec(
        d.path(),
        "name: slice\nseeds: [1]\nexpert_rollouts: 2\nenvironments:\n  - mujoco: {task: blocked-half-cheetah, demos: slice.npz}\nmethods: [b2cl]\n",
    );
    let db = d.path().join("s.db");
    let o = run(&[
        "--db",
        db.to_str().unwrap(),
        "experts",
        spec.to_str().unwrap(),
    ]);
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    for (k, t) in [(0, t0), (1, t1)] {
        let line = type_line(&out, k);
        assert!(line.contains(&format!("{:.2}", t.total_reward())), "{line}");
        assert!(line.contains(&format!("{:.2}", final_x(t, 18))), "{line}");
        assert!(
            line.contains(" 0% ") && line.contains("(imported, 1 trajectories)"),
            "{line}"
        );
    }
}

fn write_arrays(dir: &Path, name: &str, extra: Vec<(&'static str, NpyArray)>) {
    let set = reference().take_balanced(2).unwrap();
    let bytes = set.to_bytes().unwrap();
    let mut arrays = npz::read_npz_bytes(&bytes).unwrap();
    arrays.extend(extra.into_iter().map(|(n, a)| (n.to_string(), a)));
    let named: Vec<(&str, NpyArray)> = arrays
        .iter()
        .map(|(n, a)| (n.as_str(), a.clone()))
        .collect();
    std::fs::write(dir.join(name), npz::write_npz(&named)).unwrap();
}

fn plan_of(dir: &Path, file: &str, task: &str, extra_keys: &str) -> std::process::Output {
    let spec = write_spec(
        dir,
        &format!("name: p\nseeds: [1]\nexpert_rollouts: 2\nenvironments:\n  - mujoco: {{task: {task}, demos: {file}{extra_keys}}}\nmethods: [b2cl]\n"),
    );
    let db = dir.join("p.db");
    run(&["--db", db.to_str().unwrap(), "plan", spec.to_str().unwrap()])
}

#[test]
fn plan_skips_arrays_the_layout_does_not_read_with_a_warning_that_lists_them() {
    let d = tempfile::tempdir().unwrap();
    write_arrays(
        d.path(),
        "extra.npz",
        vec![
            ("episode_starts", NpyArray::i64(vec![2], vec![0, 1000])),
            ("episode_files", NpyArray::string("scene-0.pkl")),
        ],
    );
    let o = plan_of(d.path(), "extra.npz", "blocked-half-cheetah", "");
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(
        out.contains("extra.npz: skipping array(s) the D4RL layout does not read: episode_starts, episode_files"),
        "{out}"
    );
    // A misspelt array the layout knows is an error, located at `demos:`.
    write_arrays(
        d.path(),
        "typo.npz",
        vec![("agent_types", NpyArray::i64(vec![2000], vec![0; 2000]))],
    );
    let o = plan_of(d.path(), "typo.npz", "blocked-half-cheetah", "");
    let out = text(&o);
    assert_eq!(o.status.code(), Some(2), "{out}");
    assert!(
        out.contains("spec.yaml:5:") && out.contains("did you mean 'agent_type'?"),
        "{out}"
    );
}

#[test]
fn plan_refuses_demonstrations_of_the_wrong_dims_with_exit_2() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(
        d.path().join("hc.npz"),
        reference().take_balanced(2).unwrap().to_bytes().unwrap(),
    )
    .unwrap();
    let o = plan_of(d.path(), "hc.npz", "blocked-swimmer", "");
    let out = text(&o);
    assert_eq!(o.status.code(), Some(2), "{out}");
    assert!(
        out.contains("spec.yaml:5:")
            && out.contains("obs_dim 18 and act_dim 6")
            && out.contains("observations [N, 10] and actions [N, 2]"),
        "{out}"
    );
}

/// Two random-action Ant trajectories recorded with the contact forces left
/// at 0, as the reference's MuJoCo 2.x data has them.
fn ant_without_contact_forces(dir: &Path) {
    let mut cfg = MujocoConfig::new("blocked-ant").unwrap();
    cfg.contact_forces = false;
    let set = random_demo_set(cfg, 1, 30, true);
    std::fs::write(dir.join("ant.npz"), set.to_bytes().unwrap()).unwrap();
}

#[test]
fn plan_warns_when_the_file_leaves_constant_what_the_environment_fills() {
    let d = tempfile::tempdir().unwrap();
    ant_without_contact_forces(d.path());
    let o = plan_of(d.path(), "ant.npz", "blocked-ant", "");
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(
        out.contains("are constant in the file but vary in `blocked-ant`'s own steps")
            && out.contains("`contact_forces: false` in the environment entry matches the file"),
        "{out}"
    );
    let o = plan_of(
        d.path(),
        "ant.npz",
        "blocked-ant",
        ", contact_forces: false",
    );
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(!out.contains("constant in the file"), "{out}");
}

#[test]
fn demos_skip_takes_the_next_slice_of_each_type_and_plan_refuses_one_the_file_cannot_give() {
    let d = tempfile::tempdir().unwrap();
    // Two trajectories per type, in the order type 0, 1, 0, 1.
    let four = reference().take_balanced(4).unwrap();
    assert_eq!(four.labels.as_deref(), Some(&[0, 1, 0, 1][..]));
    std::fs::write(d.path().join("four.npz"), four.to_bytes().unwrap()).unwrap();
    let spec_of = |rollouts: usize, keys: &str| {
        write_spec(
            d.path(),
            &format!("name: k\nseeds: [1]\nexpert_rollouts: {rollouts}\nenvironments:\n  - mujoco: {{task: blocked-half-cheetah{keys}}}\nmethods: [b2cl]\n"),
        )
    };
    let db = d.path().join("k.db");
    let cli = |verb: &str, spec: &Path| {
        run(&["--db", db.to_str().unwrap(), verb, spec.to_str().unwrap()])
    };
    // The learners get each type's second trajectory: `experts` shows them.
    let o = cli("experts", &spec_of(2, ", demos: four.npz, demos_skip: 1"));
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    for (k, t) in [(0, &four.trajectories[2]), (1, &four.trajectories[3])] {
        let line = type_line(&out, k);
        assert!(line.contains(&format!("{:.2}", t.total_reward())), "{line}");
        assert!(line.contains("(imported, 1 trajectories)"), "{line}");
    }
    // Another slice is another dataset, so other run ids.
    let id = |o: std::process::Output| {
        text(&o)
            .lines()
            .find(|l| l.contains("b2cl"))
            .and_then(|l| l.split_whitespace().next().map(str::to_string))
            .unwrap_or_else(|| panic!("no run line: {}", text(&o)))
    };
    let skipped = id(cli("plan", &spec_of(2, ", demos: four.npz, demos_skip: 1")));
    let first = id(cli("plan", &spec_of(2, ", demos: four.npz")));
    let zero = id(cli("plan", &spec_of(2, ", demos: four.npz, demos_skip: 0")));
    assert_ne!(skipped, first);
    assert_eq!(zero, first, "a skip of 0 is the key left out");
    // Refused at plan time, exit 2, at the key's line.
    for (rollouts, keys, want) in [
        (
            2,
            ", demos: four.npz, demos_skip: 2",
            "leaves none of type 0, which has 2",
        ),
        (
            4,
            ", demos: four.npz, demos_skip: 1",
            "type 0 has only 1 of the 2 needed",
        ),
        (6, ", demos: four.npz", "type 0 has only 2 of the 3 needed"),
        (
            2,
            ", demos_skip: 1",
            "`demos_skip` passes over imported demonstrations, and this entry imports none",
        ),
    ] {
        let o = cli("plan", &spec_of(rollouts, keys));
        let out = text(&o);
        assert_eq!(o.status.code(), Some(2), "{want}: {out}");
        assert!(
            out.contains("spec.yaml:5:") && out.contains(want),
            "{want}: {out}"
        );
    }
}
