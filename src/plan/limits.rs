//! Resource limits checked at plan time, so that a small spec can never ask a
//! run for gigabytes (an allocation that fails aborts the whole process and
//! leaves its run `running`). Each limit is far above what the paper's
//! experiments use and is documented in docs/failure-modes.md ("Resource limits").

use crate::experts::ExpertConfig;
use crate::methods::params::MethodParams;

/// Cells of a Gridworld map (rows × cols): 100 × 100.
pub const MAX_MAP_CELLS: usize = 10_000;
/// Steps of an episode (Gridworld or MuJoCo `horizon`).
pub const MAX_HORIZON: usize = 100_000;
/// Units of one hidden layer of any network.
pub const MAX_LAYER_WIDTH: usize = 4096;
/// Hidden layers of any network.
pub const MAX_LAYERS: usize = 16;
/// Weights between the hidden layers of one network (2^24, 64 MiB as f32).
pub const MAX_NETWORK_PARAMS: usize = 1 << 24;
/// Parallel environments of one PPO learner (`forward_envs`, `expert_envs`).
pub const MAX_ENVS: usize = 256;
/// Steps of one PPO rollout over all its environments (2^22).
pub const MAX_ROLLOUT_STEPS: usize = 1 << 22;
/// Evaluation episodes per agent type, and sampled rollouts per iteration.
pub const MAX_EPISODES: usize = 100_000;
/// CFDE blocks.
pub const MAX_DENSITY_BLOCKS: usize = 64;

/// A limit exceeded: what, its value and the limit, for a located error.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{what} is {value}, above the limit of {limit} ({why}; see docs/failure-modes.md, resource limits)")]
pub struct LimitError {
    /// What is too large.
    pub what: String,
    /// Its value.
    pub value: u128,
    /// The limit.
    pub limit: usize,
    /// Why the limit is there.
    pub why: &'static str,
}

fn at_most(what: &str, value: u128, limit: usize, why: &'static str) -> Result<(), LimitError> {
    if value > limit as u128 {
        return Err(LimitError {
            what: what.to_string(),
            value,
            limit,
            why,
        });
    }
    Ok(())
}

/// A Gridworld map's size, before anything of that size is made.
pub fn map_size(rows: usize, cols: usize) -> Result<(), LimitError> {
    at_most(
        &format!("the map's cell count ({rows} × {cols})"),
        rows as u128 * cols as u128,
        MAX_MAP_CELLS,
        "the exact solver holds tables over every cell",
    )
}

/// An episode length.
pub fn horizon(h: usize) -> Result<(), LimitError> {
    at_most("`horizon`", h as u128, MAX_HORIZON, "steps of one episode")
}

/// Hidden layer sizes `hidden` of the network named by its spec key.
pub fn network(key: &str, hidden: &[usize]) -> Result<(), LimitError> {
    at_most(
        &format!("the layer count of `{key}`"),
        hidden.len() as u128,
        MAX_LAYERS,
        "hidden layers of one network",
    )?;
    for &w in hidden {
        at_most(
            &format!("a layer width of `{key}`"),
            w as u128,
            MAX_LAYER_WIDTH,
            "units of one layer",
        )?;
    }
    let params: u128 = hidden.windows(2).map(|p| p[0] as u128 * p[1] as u128).sum();
    at_most(
        &format!("the weight count between the hidden layers of `{key}`"),
        params,
        MAX_NETWORK_PARAMS,
        "parameters of one network",
    )
}

/// PPO's environments and rollout length (`*_envs`, `*_rollout`).
pub fn rollout(prefix: &str, n_envs: usize, n_steps: usize) -> Result<(), LimitError> {
    at_most(
        &format!("`{prefix}_envs`"),
        n_envs as u128,
        MAX_ENVS,
        "environments stepped in lockstep",
    )?;
    at_most(
        &format!("`{prefix}_rollout` × `{prefix}_envs`"),
        n_steps as u128 * n_envs as u128,
        MAX_ROLLOUT_STEPS,
        "steps held in one PPO rollout buffer",
    )
}

/// Everything a resolved run would allocate by its parameters.
pub fn run(p: &MethodParams, experts: &ExpertConfig) -> Result<(), LimitError> {
    at_most(
        "`sample_rollouts`",
        p.sample_rollouts as u128,
        MAX_EPISODES,
        "trajectories sampled per iteration",
    )?;
    network("hidden", &p.constraint.hidden)?;
    if let Some(m) = &p.multi {
        if let Some(d) = &m.density {
            network("density_hidden", &d.hidden)?;
            at_most(
                "`density_blocks`",
                d.blocks as u128,
                MAX_DENSITY_BLOCKS,
                "MADE blocks of the CFDE",
            )?;
        }
        if let Some(c) = &m.classifier {
            network("classifier_hidden", &c.hidden)?;
        }
        if let Some(n) = m.n_probings {
            at_most(
                "`n_probings`",
                n as u128,
                MAX_EPISODES,
                "probing trajectories per type",
            )?;
        }
    }
    if let Some(c) = &p.continuous {
        network("policy hidden", &c.ppo.hidden)?;
        rollout("forward", c.n_envs, c.ppo.n_steps)?;
        at_most(
            "`identifier_batch`",
            c.identifier_batch as u128,
            MAX_ROLLOUT_STEPS,
            "samples of one identifier minibatch",
        )?;
    }
    if let ExpertConfig::Learned(l) = experts {
        rollout("expert", l.n_envs, l.ppo.n_steps)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_name_the_value_and_the_limit() {
        let e = map_size(100_000, 100_000).unwrap_err().to_string();
        assert!(
            e.contains("100000 × 100000") && e.contains("10000000000") && e.contains("10000"),
            "{e}"
        );
        assert!(map_size(100, 100).is_ok() && map_size(101, 100).is_err());
        let e = network("hidden", &[100_000, 100_000])
            .unwrap_err()
            .to_string();
        assert!(e.contains("`hidden`") && e.contains("4096"), "{e}");
        assert!(network("hidden", &[4096, 4096]).is_ok());
        assert!(network("hidden", &[4096, 4096, 4096]).is_err());
        assert!(network("hidden", &[1; 17]).is_err());
        assert!(rollout("forward", 256, 16_384).is_ok());
        assert!(rollout("forward", 257, 1).is_err());
        assert!(horizon(MAX_HORIZON).is_ok() && horizon(MAX_HORIZON + 1).is_err());
    }
}
