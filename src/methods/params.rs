//! Resolved method parameters: every default filled, as stored in a run config.

use super::keys::ParamsPatch;
use crate::rl::forward::SolverKind;
use crate::rl::ppo::PpoConfig;
use crate::rl::tabular::{DualSettings, SolverSettings};
use serde::{Deserialize, Serialize};

/// How the forward solver turns φ into a per-step cost.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CostForm {
    /// c = 1 − φ (the reference's Gridworld cost).
    #[default]
    Soft,
    /// c = −log φ (the reference's MuJoCo cost; paper eq. 8's log φ).
    Log,
    /// c = 1[φ < 0.5]: the learned map as a set of unsafe cells.
    Hard,
}

impl CostForm {
    /// The per-step cost of a state-action pair with permissibility `phi`.
    pub fn cost(self, phi: f64) -> f64 {
        match self {
            CostForm::Soft => 1.0 - phi,
            CostForm::Log => -(phi.max(1e-8)).ln(),
            CostForm::Hard => (phi < 0.5) as u8 as f64,
        }
    }
}

/// The forward solver (exact soft policy iteration with a Lagrange multiplier).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverParams {
    /// Discount γ.
    pub gamma: f64,
    /// Entropy weight β of the soft solver.
    pub temperature: f64,
    /// Initial Lagrange multiplier ν₀.
    pub nu_init: f64,
    /// Dual-ascent step of ν.
    pub nu_lr: f64,
    /// Budget ε on the discounted learned cost.
    pub budget: f64,
    /// Budget = the identified experts' discounted learned cost (experts are
    /// feasible by assumption), recomputed each iteration; `budget` otherwise.
    #[serde(default)]
    pub expert_budget: bool,
    /// The per-step cost from φ.
    #[serde(default)]
    pub cost: CostForm,
    /// Dual-ascent rounds per outer iteration.
    pub lagrange_steps: usize,
    /// The forward solver: `exact` (the CMDP optimum, with a certificate) or
    /// `dual_ascent` (`lagrange_steps` rounds of ν ascent). A stored config
    /// without the field predates the choice and ran dual ascent.
    #[serde(default = "SolverKind::dual_ascent")]
    pub solver: SolverKind,
}

impl SolverParams {
    /// The tabular solver's settings: γ and the temperature β.
    pub fn settings(&self) -> SolverSettings {
        SolverSettings {
            gamma: self.gamma,
            temperature: self.temperature,
            ..Default::default()
        }
    }

    /// The dual ascent's settings (`solver: dual_ascent`; the exact solver
    /// takes ν₀ as its first guess only).
    pub fn dual(&self) -> DualSettings {
        DualSettings {
            nu_init: self.nu_init,
            nu_lr: self.nu_lr,
            budget: self.budget,
            steps: self.lagrange_steps,
            stop_when_feasible: false,
        }
    }
}

/// The constraint (permissibility) network φ and its training.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConstraintParams {
    /// Hidden layer sizes of φ (`[]`: one weight per Gridworld cell).
    pub hidden: Vec<usize>,
    /// φ's Adam learning rate.
    pub lr: f64,
    /// The learning rate's factor per outer iteration.
    pub lr_decay: f64,
    /// Full-batch updates of φ per outer iteration.
    pub epochs: usize,
    /// Weight of the regulariser reg·E[1 − φ].
    pub reg: f64,
}

/// MEICRL's importance-sampling early stop (Malik et al. 2021).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImportanceParams {
    /// Stop the backward epochs once KL(w ‖ uniform) exceeds this.
    pub kl_forward: f64,
    /// Stop the backward epochs once KL(uniform ‖ w) exceeds this.
    pub kl_backward: f64,
}

/// The trajectory density model of MMICRL / MMICRL-LD (CFDE, paper §4.1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DensityParams {
    /// Hidden layer sizes of each MADE block.
    pub hidden: Vec<usize>,
    /// Number of MADE blocks.
    pub blocks: usize,
    /// The density's Adam learning rate.
    pub lr: f64,
    /// Maximum-likelihood epochs per outer iteration.
    pub epochs: usize,
    /// MuJoCo: a fresh CFDE (and Adam) every outer iteration, fitted to that
    /// iteration's nominal data alone (the reference's `init_density`, set in
    /// its Ant config only).
    #[serde(default, skip_serializing_if = "crate::ids::schema1::is_default")]
    pub reinit: bool,
    /// MuJoCo: the CFDE's lr is `lr · lr_decay^(iteration − 1)` (the
    /// reference decays it by 0.6 as φ's).
    #[serde(default = "one", skip_serializing_if = "crate::ids::schema1::is_one")]
    pub lr_decay: f64,
}

fn one() -> f64 {
    1.0
}

/// InfoGAIL-ICRL's posterior classifier q(z|s,a).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClassifierParams {
    /// Hidden layer sizes of q.
    pub hidden: Vec<usize>,
    /// q's Adam learning rate.
    pub lr: f64,
    /// q's epochs per outer iteration.
    pub epochs: usize,
}

/// What the multi-modal methods add: identification, the policy's reward
/// augmentation and the first-round mislabelling of the robustness test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MultiParams {
    /// α₁: the weight of the reward augmentation (contrastive L_ce or log-posterior).
    pub weight: f64,
    /// MMICRL only: the probing-set size cap per type.
    #[serde(default, skip_serializing_if = "crate::ids::schema1::none")]
    pub n_probings: Option<usize>,
    /// MMICRL only: how eq. (11) aggregates the similarities to a probing set.
    #[serde(default, skip_serializing_if = "crate::ids::schema1::is_default")]
    pub contrastive_form: super::kit::augment::ContrastiveForm,
    /// MMICRL on the Gridworld: the unit of the contrastive term, `unit` (raw
    /// nats) or `return_std` (times the std of the nominal discounted returns).
    #[serde(default, skip_serializing_if = "crate::ids::schema1::is_default")]
    pub contrastive_scale: super::kit::augment::ContrastiveScale,
    /// What the identifier is trained on: `nominal` pairs, or `with_experts`.
    #[serde(default, skip_serializing_if = "crate::ids::schema1::is_default")]
    pub identifier_data: super::kit::identify::IdentifierData,
    /// Fraction of expert trajectories given a wrong label in round 1 (0 = off).
    pub mislabel: f64,
    /// Diagnostic: every round's codes are the demonstrations' true types,
    /// not the identifier's (the reference's `semi_check` mode; with a
    /// contrastive weight of 0, its `sanity_check`). It separates the
    /// forward problem from identification.
    #[serde(default, skip_serializing_if = "crate::ids::schema1::is_default")]
    pub known_types: bool,
    /// From round 2 on, rename each round's codes to agree most with the
    /// previous round's split of the experts (docs/deviations.md item 54):
    /// a split that comes out the same but with its codes' names traded no
    /// longer hands each policy the other type's experts. Absent when off.
    #[serde(default, skip_serializing_if = "crate::ids::schema1::is_default")]
    pub align_codes: bool,
    /// With `align_codes`: rename only where the previous split, renamed,
    /// agrees with this one beyond chance at this significance level
    /// (docs/deviations.md item 56); a split unrelated to the last keeps the
    /// identifier's names, which its codes' own nominal data gave it. None:
    /// every better agreement renames (item 54).
    #[serde(default, skip_serializing_if = "crate::ids::schema1::none")]
    pub align_alpha: Option<f64>,
    /// Gridworld: what the identifier sees of a (cell, action) pair,
    /// `coordinates` or `one_hot`.
    #[serde(default, skip_serializing_if = "crate::ids::schema1::is_default")]
    pub identifier_encoding: super::grid_encoding::IdentifierEncoding,
    /// How the density's trajectory log-likelihoods assign codes.
    pub assignment: super::kit::identify::Assignment,
    /// How a trajectory's per-step log-densities make its score: `sum` (§4.1)
    /// or `votes`.
    #[serde(default, skip_serializing_if = "crate::ids::schema1::is_default")]
    pub trajectory_score: super::kit::identify::TrajectoryScore,
    /// The per-type constraint loss.
    pub constraint_loss: super::kit::loss::ConstraintLossKind,
    /// Past iterations whose nominal data stay in the φ loss (0 = off).
    #[serde(default)]
    pub nominal_replay: usize,
    /// MuJoCo: weight w of the other codes' identified experts as negatives
    /// of φ_z, w·mean BCE(φ_z, 0) (the reference's `use_expert_negative`;
    /// 0 = off).
    #[serde(default, skip_serializing_if = "crate::ids::schema1::is_default")]
    pub expert_negatives: f64,
    /// The flow density (MMICRL, MMICRL-LD).
    #[serde(default, skip_serializing_if = "crate::ids::schema1::none")]
    pub density: Option<DensityParams>,
    /// The posterior classifier (InfoGAIL-ICRL).
    #[serde(default, skip_serializing_if = "crate::ids::schema1::none")]
    pub classifier: Option<ClassifierParams>,
}

/// What φ sees on the continuous environments.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PhiInputs {
    /// The observation and the clipped action, all dims (the reference's,
    /// whose MuJoCo configs select every observation and action dim).
    #[default]
    StateAction,
    /// The observation only (the reference's `cn_acs_select_name: []`): the
    /// action dims enter φ as 0, so φ cannot tell a deterministic expert's
    /// action from a stochastic policy's exploration noise.
    State,
    /// Diagnostic: the constraint axis alone (dim 0: the root x on MuJoCo,
    /// the gap on driving); every other dim enters φ as 0. It tells φ which
    /// feature the true constraint is on, and so separates where φ places a
    /// boundary from which features it separates the steps by.
    Axis,
}

/// The scale of the vectors φ sees on MuJoCo.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PhiScale {
    /// Standardised by the expert mixture's mean and std, as every other
    /// learned model (docs/deviations.md 35).
    #[default]
    Standardised,
    /// The raw observation and action, as the reference's φ: a dim's scale
    /// is its own units (the root x in metres beside joint angles in radians).
    Raw,
}

fn yes() -> bool {
    true
}

fn is_yes(v: &bool) -> bool {
    *v
}

impl PhiScale {
    /// The default, which a run config leaves out.
    pub fn is_standardised(&self) -> bool {
        *self == PhiScale::Standardised
    }
}

/// What the identifier (CFDE or classifier) sees on MuJoCo.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IdentifierInputs {
    /// Every observation and action dim, as φ.
    #[default]
    All,
    /// Ant's contact-force dims enter as 0: what the reference's identifier
    /// saw, since MuJoCo 2.x left them at 0 there (docs/deviations.md item
    /// 51). φ and the policies keep the real forces.
    WithoutContactForces,
    /// The observation only: the action dims enter as 0 (a stochastic
    /// policy's exploration noise is not in the experts' actions).
    State,
    /// Both: Ant's observation without its contact forces.
    StateWithoutContactForces,
    /// Diagnostic: the root x alone (the observation's first dim), every
    /// other dim at 0. The types' constraints are on x, so this tells the
    /// identifier what the task is about, as `known_types` does the codes.
    RootX,
    /// The dims where most of the expert set's variance lies between
    /// trajectories (the variance of the trajectories' means is at least half
    /// the dim's total; if no dim reaches it, the one that comes closest),
    /// every other dim at 0. Chosen once from the experts, without their
    /// labels: identification is trajectory-level, and a dim that varies as
    /// much within each trajectory as between them carries the gait of every
    /// agent rather than which agent it is (docs/deviations.md item 55).
    BetweenTrajectories,
}

impl IdentifierInputs {
    /// Leaves out contact forces, which only an environment with real ones has.
    pub fn needs_contact_forces(&self) -> bool {
        matches!(
            self,
            IdentifierInputs::WithoutContactForces | IdentifierInputs::StateWithoutContactForces
        )
    }
    /// The spec's spelling.
    pub fn name(&self) -> &'static str {
        match self {
            IdentifierInputs::All => "all",
            IdentifierInputs::WithoutContactForces => "without_contact_forces",
            IdentifierInputs::State => "state",
            IdentifierInputs::StateWithoutContactForces => "state_without_contact_forces",
            IdentifierInputs::RootX => "root_x",
            IdentifierInputs::BetweenTrajectories => "between_trajectories",
        }
    }
}

/// The forward solver and data handling of the continuous (MuJoCo) loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContinuousParams {
    /// PPO-Lagrangian environment steps per agent code per outer iteration.
    pub forward_steps: u64,
    /// Environments each forward agent steps in lockstep.
    pub n_envs: usize,
    /// The forward solver; its γ, ν₀, ν step and budget are the spec's
    /// `gamma`, `nu_init`, `nu_lr` and `budget`.
    pub ppo: PpoConfig,
    /// The per-step cost from φ (−log φ, as the reference's MuJoCo runs).
    pub cost: CostForm,
    /// Minibatch size of the identifier's training (CFDE or classifier).
    pub identifier_batch: usize,
    /// Each code's dual budget = the mean per-step learned cost of the expert
    /// steps identified as that code, recomputed after every φ update (the
    /// experts are feasible by assumption); `ppo.budget` otherwise.
    #[serde(default, skip_serializing_if = "crate::ids::schema1::is_default")]
    pub expert_budget: bool,
    /// What φ sees.
    #[serde(default, skip_serializing_if = "crate::ids::schema1::is_default")]
    pub phi_inputs: PhiInputs,
    /// Whether each iteration opens with the forward phase (the reference's
    /// order) or closes with it, after φ and the probing sets are fitted to
    /// this iteration's nominal steps (Algorithm 2's); written only when
    /// false, so the runs from before the key keep their ids.
    #[serde(default = "yes", skip_serializing_if = "is_yes")]
    pub forward_first: bool,
    /// The scale of what φ sees; written only when set, so the runs from
    /// before the key keep their ids.
    #[serde(default, skip_serializing_if = "PhiScale::is_standardised")]
    pub phi_scale: PhiScale,
    /// What the identifier sees.
    #[serde(default, skip_serializing_if = "crate::ids::schema1::is_default")]
    pub identifier_inputs: IdentifierInputs,
}

/// Every parameter of a run's method, resolved: what a run config stores
/// and its run id hashes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MethodParams {
    /// Outer iterations.
    pub iterations: u32,
    /// Nominal trajectories sampled per outer iteration.
    pub sample_rollouts: usize,
    /// The Gridworld's exact solver (`None` on continuous environments).
    /// `Some(x)` serialises as `x`, so Gridworld run ids are unchanged.
    #[serde(default, skip_serializing_if = "crate::ids::schema1::none")]
    pub solver: Option<SolverParams>,
    /// The constraint network φ.
    pub constraint: ConstraintParams,
    /// MEICRL's importance-sampling early stop.
    #[serde(default, skip_serializing_if = "crate::ids::schema1::none")]
    pub importance: Option<ImportanceParams>,
    /// The multi-modal methods' part.
    #[serde(default, skip_serializing_if = "crate::ids::schema1::none")]
    pub multi: Option<MultiParams>,
    /// The continuous loop's settings (`None` on the Gridworld).
    #[serde(default, skip_serializing_if = "crate::ids::schema1::none")]
    pub continuous: Option<ContinuousParams>,
    /// Diagnostic of the single-constraint methods on the Gridworld: one
    /// constraint per true type, each learned from that type's
    /// demonstrations alone (selected by their hidden labels), and evaluated
    /// for that type (`methods::per_type`).
    #[serde(default, skip_serializing_if = "crate::ids::schema1::is_default")]
    pub per_type: bool,
}

/// A parameter a patch may not set, or a value out of range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct ParamError(pub String);

impl MethodParams {
    /// The exact solver's settings (Gridworld runs).
    pub fn solver(&self) -> Result<&SolverParams, ParamError> {
        self.solver
            .as_ref()
            .ok_or_else(|| ParamError("this run has no exact (Gridworld) solver".into()))
    }

    /// Applies a patch's values. Keys the method does not take are rejected by
    /// the caller; keys that do not apply to this environment's kind
    /// (e.g. `temperature` on MuJoCo, `forward_steps` on the Gridworld) here.
    pub fn apply(&mut self, p: &ParamsPatch) -> Result<(), ParamError> {
        p.apply_to(self)
    }

    /// Range checks, with the expected form in the message.
    pub fn validate(&self) -> Result<(), ParamError> {
        let c = &self.constraint;
        let bad = |m: &str| Err(ParamError(m.to_string()));
        if self.iterations == 0 {
            return bad("`iterations` must be at least 1");
        }
        if self.sample_rollouts == 0 {
            return bad("`sample_rollouts` must be at least 1");
        }
        if let Some(s) = &self.solver {
            if !(s.gamma > 0.0 && s.gamma < 1.0) {
                return bad("`gamma` must lie in (0, 1)");
            }
            if !(s.temperature >= 0.0 && s.temperature.is_finite()) {
                return bad("`temperature` must be a finite number ≥ 0");
            }
            if !(s.nu_init >= 0.0 && s.nu_lr >= 0.0 && s.budget >= 0.0) {
                return bad("`nu_init`, `nu_lr` and `budget` must be ≥ 0");
            }
        }
        if let Some(k) = &self.continuous {
            if !(k.ppo.gamma > 0.0 && k.ppo.gamma < 1.0) {
                return bad("`gamma` must lie in (0, 1)");
            }
            if !(k.ppo.nu_init >= 0.0 && k.ppo.nu_lr >= 0.0 && k.ppo.budget >= 0.0) {
                return bad("`nu_init`, `nu_lr` and `budget` must be ≥ 0");
            }
            if k.forward_steps == 0 || k.n_envs == 0 || k.identifier_batch == 0 {
                return bad(
                    "`forward_steps`, `forward_envs` and `identifier_batch` must be at least 1",
                );
            }
            if let Err(e) = k.ppo.validate() {
                return Err(ParamError(format!("forward solver: {e}")));
            }
        }
        if !(c.lr > 0.0 && c.lr.is_finite() && c.lr_decay > 0.0 && c.lr_decay <= 1.0) {
            return bad("`lr` must be > 0 and `lr_decay` in (0, 1]");
        }
        if c.hidden.contains(&0) {
            return bad("`hidden` layer sizes must be ≥ 1");
        }
        if c.epochs == 0 {
            return bad("`epochs` must be at least 1");
        }
        if c.reg < 0.0 {
            return bad("`reg` must be ≥ 0");
        }
        if let Some(i) = &self.importance {
            if !(i.kl_forward > 0.0 && i.kl_backward > 0.0) {
                return bad("`kl_forward` and `kl_backward` must be > 0");
            }
        }
        if let Some(m) = &self.multi {
            if !(m.weight >= 0.0 && m.weight.is_finite()) {
                return bad("`contrastive_weight` / `alpha1` must be a finite number ≥ 0");
            }
            if !(0.0..1.0).contains(&m.mislabel) {
                return bad("`mislabel` must lie in [0, 1)");
            }
            if let Some(a) = m.align_alpha {
                if !(a > 0.0 && a < 1.0) {
                    return bad("`align_alpha` must lie in (0, 1), a significance level");
                }
                if !m.align_codes {
                    return bad("`align_alpha` needs `align_codes: true`: it says when the alignment renames");
                }
            }
            if m.known_types && m.mislabel > 0.0 {
                return bad("`known_types` and `mislabel` exclude each other: the first gives every round the true types, the second perturbs round 1's");
            }
            if !(m.expert_negatives >= 0.0 && m.expert_negatives.is_finite()) {
                return bad("`expert_negatives` must be a finite number ≥ 0 (0 = off)");
            }
            if m.n_probings == Some(0) {
                return bad("`n_probings` must be at least 1");
            }
            if let Some(d) = &m.density {
                if d.hidden.is_empty() || d.hidden.contains(&0) || d.blocks == 0 || d.epochs == 0 {
                    return bad("`density_hidden` needs sizes ≥ 1; `density_blocks` and `density_epochs` ≥ 1");
                }
                if !(d.lr > 0.0 && d.lr.is_finite()) {
                    return bad("`density_lr` must be > 0");
                }
                if !(d.lr_decay > 0.0 && d.lr_decay <= 1.0) {
                    return bad("`density_lr_decay` must lie in (0, 1]");
                }
            }
            if let Some(c) = &m.classifier {
                if c.hidden.contains(&0) || c.epochs == 0 || !(c.lr > 0.0 && c.lr.is_finite()) {
                    return bad("`classifier_hidden` sizes ≥ 1, `classifier_epochs` ≥ 1, `classifier_lr` > 0");
                }
            }
        }
        Ok(())
    }
}
