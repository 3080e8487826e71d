//! What the engine carries across iterations for every environment family:
//! the identification rounds, the latest codes, the matching of codes to
//! true types, the mislabelling generator and every metric so far.

use crate::methods::kit::identify::{random_balanced, Rounds};
use crate::methods::Metric;
use crate::rl::ppo::RngState;
use crate::seed::{Rng, SeedTree};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The engine's part of a run's state.
#[derive(Serialize, Deserialize)]
pub struct Shared {
    /// Outer iterations completed.
    pub iteration: u32,
    /// Every round's codes, and the previous round's per trajectory.
    pub rounds: Rounds,
    /// The code of each expert trajectory (the latest identification).
    pub tcodes: Vec<usize>,
    /// The code acting for each true type.
    pub agent_for_type: Vec<usize>,
    /// The robustness test's generator of mislabels.
    #[serde(serialize_with = "save_rng", deserialize_with = "load_rng")]
    pub label_rng: Rng,
    /// Every metric so far.
    pub metrics: Vec<Metric>,
}

impl Shared {
    /// The state before the first iteration: a random balanced split of the
    /// `n_demos` expert trajectories as the "previous" round, and code k
    /// for type k (code 0 for every type with one code).
    pub fn new(seeds: &SeedTree, n_demos: usize, n_codes: usize, n_types: usize) -> Shared {
        let rounds = Rounds {
            prev_codes: random_balanced(n_demos, n_codes, &mut seeds.rng("initial")),
            history: Vec::new(),
        };
        let (tcodes, agent_for_type) = if n_codes == 1 {
            (vec![0; n_demos], vec![0; n_types])
        } else {
            (rounds.prev_codes.clone(), (0..n_types).collect())
        };
        Shared {
            iteration: 0,
            rounds,
            tcodes,
            agent_for_type,
            label_rng: seeds.rng("mislabel"),
            metrics: Vec::new(),
        }
    }

    /// Whether a checkpoint's shared state has this run's shapes.
    pub fn fits(&self, other: &Shared) -> bool {
        other.rounds.prev_codes.len() == self.rounds.prev_codes.len()
            && other.tcodes.len() == self.tcodes.len()
            && other.agent_for_type.len() == self.agent_for_type.len()
    }
}

fn save_rng<S: Serializer>(v: &Rng, s: S) -> Result<S::Ok, S::Error> {
    RngState::of(v).serialize(s)
}

fn load_rng<'de, D: Deserializer<'de>>(d: D) -> Result<Rng, D::Error> {
    Ok(RngState::deserialize(d)?.restore())
}
