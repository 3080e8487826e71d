//! Everything a continuous run carries from one outer iteration to the
//! next, as one serialisable value: the checkpoint is this state written as
//! JSON, and resuming reads it back. The live models and generators are
//! written in their saved forms (a PPO agent's state, a network's spec and
//! weights, a generator's state).

use super::phi::NominalSet;
use super::setup::Setup;
use super::Model;
use crate::methods::MethodError;
use crate::nn::{Adam, AdamConfig, NativeMlp};
use crate::rl::ppo::PpoLagrangian;
use crate::seed::Rng;
use serde::{Deserialize, Serialize};

/// The loop's state. Restoring it and running the remaining iterations
/// gives the same numbers as never stopping (test
/// `interrupted_run_resumes_to_identical_results`).
#[derive(Serialize, Deserialize)]
pub struct LoopState {
    #[serde(with = "saved::agents")]
    pub agents: Vec<PpoLagrangian>,
    #[serde(with = "saved::mlps")]
    pub phis: Vec<NativeMlp>,
    pub phi_opts: Vec<Adam>,
    /// The identifier (multi-modal methods).
    #[serde(with = "saved::model")]
    pub model: Option<Model>,
    #[serde(with = "saved::rngs")]
    pub forward_rngs: Vec<Rng>,
    #[serde(with = "saved::rng")]
    pub sample_rng: Rng,
    #[serde(with = "saved::rng")]
    pub ident_rng: Rng,
    #[serde(with = "saved::rng")]
    pub eval_rng: Rng,
    pub probing: Vec<Vec<Vec<f32>>>,
    /// Whether an augmentation exists for the next forward phase.
    pub have_augment: bool,
    pub replay: Vec<Vec<NominalSet>>,
    pub env_steps_total: u64,
}

/// The optimiser of every continuous model.
pub fn adam(lr: f64) -> Adam {
    Adam::new(AdamConfig {
        lr,
        eps: 1e-5,
        ..Default::default()
    })
}

impl LoopState {
    /// The state before the first iteration: every model from its own seed.
    pub fn new(s: &Setup) -> Result<LoopState, MethodError> {
        let (ctx, n_codes) = (s.ctx, s.n_codes);
        let other = super::setup::other;
        // Forward agents, one per code, each with its own seed; they persist.
        let agents: Vec<PpoLagrangian> = (0..n_codes)
            .map(|z| {
                PpoLagrangian::new(
                    &s.cp.ppo,
                    s.obs_dim,
                    s.low.len(),
                    n_codes,
                    &s.low,
                    &s.high,
                    ctx.seeds.seed(&format!("agent/{z}")),
                )
                .map_err(|e| other(&e))
            })
            .collect::<Result<_, _>>()?;
        let phis: Vec<NativeMlp> = (0..n_codes)
            .map(|z| NativeMlp::try_new(&s.phi_spec, ctx.seeds.seed(&format!("phi/init/{z}"))))
            .collect::<Result<_, _>>()
            .map_err(|e| other(&e))?;
        let phi_opts: Vec<Adam> = (0..n_codes).map(|_| adam(s.p.constraint.lr)).collect();
        let model: Option<Model> = match (s.design.identifier, s.multi) {
            (Some(identifier), Some(mp)) => Some(Model::build(
                identifier,
                mp,
                s.d,
                n_codes,
                &ctx.seeds,
                adam,
                NativeMlp::try_new,
            )?),
            _ => None,
        };
        Ok(LoopState {
            agents,
            phis,
            phi_opts,
            model,
            forward_rngs: (0..n_codes)
                .map(|z| ctx.seeds.rng(&format!("forward/{z}")))
                .collect(),
            sample_rng: ctx.seeds.rng("nominal"),
            ident_rng: ctx.seeds.rng("identifier"),
            eval_rng: ctx.seeds.rng("eval"),
            probing: vec![Vec::new(); n_codes],
            have_augment: false,
            replay: vec![Vec::new(); n_codes],
            env_steps_total: 0,
        })
    }

    /// A checkpoint's state, refused unless its models are those this
    /// run's configuration builds (`fresh`).
    pub fn fitting(st: LoopState, fresh: &LoopState) -> Result<LoopState, MethodError> {
        let bad = crate::methods::engine::bad_checkpoint;
        let same_phis = st.phis.len() == fresh.phis.len()
            && st
                .phis
                .iter()
                .zip(&fresh.phis)
                .all(|(a, b)| a.spec() == b.spec());
        if st.agents.len() != fresh.agents.len() || !same_phis {
            return Err(bad(&"it does not match this run's configuration"));
        }
        let same_model = match (&st.model, &fresh.model) {
            (Some(Model::Density(a, _, _)), Some(Model::Density(b, _, _))) => a.spec() == b.spec(),
            (Some(Model::Classifier(a, _, _)), Some(Model::Classifier(b, _, _))) => {
                a.spec() == b.spec()
            }
            (None, None) => true,
            _ => false,
        };
        if !same_model {
            return Err(bad(&"identifier state does not match the method"));
        }
        Ok(st)
    }
}

/// The saved forms of the live models and generators, for `serde(with)`.
mod saved {
    use super::Model;
    use crate::nn::{Adam, Cfde, CfdeSpec, MlpSpec, NativeMlp};
    use crate::rl::ppo::{PpoLagrangian, PpoState, RngState};
    use crate::seed::Rng;
    use serde::de::Error as _;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub mod agents {
        use super::*;
        pub fn serialize<S: Serializer>(v: &[PpoLagrangian], s: S) -> Result<S::Ok, S::Error> {
            v.iter()
                .map(PpoLagrangian::state)
                .collect::<Vec<_>>()
                .serialize(s)
        }
        pub fn deserialize<'de, D: Deserializer<'de>>(
            d: D,
        ) -> Result<Vec<PpoLagrangian>, D::Error> {
            Vec::<PpoState>::deserialize(d)?
                .into_iter()
                .map(|st| PpoLagrangian::from_state(st).map_err(D::Error::custom))
                .collect()
        }
    }

    pub mod mlps {
        use super::*;
        pub fn serialize<S: Serializer>(v: &[NativeMlp], s: S) -> Result<S::Ok, S::Error> {
            v.iter()
                .map(|m| (m.spec().clone(), m.params()))
                .collect::<Vec<_>>()
                .serialize(s)
        }
        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<NativeMlp>, D::Error> {
            Vec::<(MlpSpec, Vec<f32>)>::deserialize(d)?
                .iter()
                .map(|(spec, w)| NativeMlp::try_from_params(spec, w).map_err(D::Error::custom))
                .collect()
        }
    }

    #[derive(Serialize, Deserialize)]
    enum Saved {
        Density(CfdeSpec, Vec<f32>, Adam, usize),
        Classifier(MlpSpec, Vec<f32>, Adam, usize),
    }

    pub mod model {
        use super::*;
        pub fn serialize<S: Serializer>(v: &Option<Model>, s: S) -> Result<S::Ok, S::Error> {
            v.as_ref()
                .map(|m| match m {
                    Model::Density(f, o, e) => {
                        Saved::Density(f.spec().clone(), f.params(), o.clone(), *e)
                    }
                    Model::Classifier(q, o, e) => {
                        Saved::Classifier(q.spec().clone(), q.params(), o.clone(), *e)
                    }
                })
                .serialize(s)
        }
        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Model>, D::Error> {
            Option::<Saved>::deserialize(d)?
                .map(|m| match m {
                    Saved::Density(spec, w, o, e) => {
                        // The masks follow from the spec; the weights replace the init.
                        let mut f = Cfde::new(&spec, 0).map_err(D::Error::custom)?;
                        f.set_params(&w).map_err(D::Error::custom)?;
                        Ok(Model::Density(f, o, e))
                    }
                    Saved::Classifier(spec, w, o, e) => {
                        let q = NativeMlp::try_from_params(&spec, &w).map_err(D::Error::custom)?;
                        Ok(Model::Classifier(q, o, e))
                    }
                })
                .transpose()
        }
    }

    pub mod rng {
        use super::*;
        pub fn serialize<S: Serializer>(v: &Rng, s: S) -> Result<S::Ok, S::Error> {
            RngState::of(v).serialize(s)
        }
        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Rng, D::Error> {
            Ok(RngState::deserialize(d)?.restore())
        }
    }

    pub mod rngs {
        use super::*;
        pub fn serialize<S: Serializer>(v: &[Rng], s: S) -> Result<S::Ok, S::Error> {
            v.iter().map(RngState::of).collect::<Vec<_>>().serialize(s)
        }
        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Rng>, D::Error> {
            Ok(Vec::<RngState>::deserialize(d)?
                .iter()
                .map(RngState::restore)
                .collect())
        }
    }
}
