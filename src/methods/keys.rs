//! The method keys a spec may set, each declared once in `declare_keys!`'s
//! table below: its name, its type, its documentation, its group (which
//! methods take it), the environments it applies to and where its value goes
//! in [`MethodParams`]. The patch type [`ParamsPatch`], its merging, applying
//! a patch, each method's accepted keys and the parameter reference of
//! docs/spec.md ([`markdown`]) all come from that table.

use super::grid_encoding::IdentifierEncoding;
use super::kit::augment::{ContrastiveForm, ContrastiveScale};
use super::kit::identify::{Assignment, IdentifierData, TrajectoryScore};
use super::kit::loss::ConstraintLossKind;
use super::params::{CostForm, IdentifierInputs, MethodParams, ParamError, PhiInputs, PhiScale};
use crate::rl::forward::SolverKind;
use crate::rl::ppo::DualRule;
use serde::{Deserialize, Serialize};

/// A family of keys that methods take together; a method names its groups
/// ([`super::Method::key_groups`]) and takes exactly their keys.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeyGroup {
    /// Every method: the outer loop, the forward solver and φ.
    Common,
    /// The single-constraint methods' per-type diagnostic.
    PerType,
    /// MEICRL's importance-sampling early stop.
    Importance,
    /// Every multi-modal method: identification and the per-type constraints.
    Multi,
    /// The flow density (CFDE) of MMICRL and MMICRL-LD, and what it assigns.
    Density,
    /// MMICRL's contrastive term over probing sets.
    Contrastive,
    /// The log-posterior reward weight of MMICRL-LD and InfoGAIL-ICRL.
    LogPosterior,
    /// InfoGAIL-ICRL's posterior classifier.
    Classifier,
}

/// The environment kinds a key applies to; elsewhere setting it is an error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Applies {
    /// The Gridworld and the continuous environments.
    All,
    /// The Gridworld only.
    Gridworld,
    /// The continuous environments only (MuJoCo and driving).
    Continuous,
}

impl Applies {
    /// An error where a key that applies to `self` is set on a run whose
    /// environment is continuous (`continuous`) or not.
    fn check(self, key: &str, continuous: bool) -> Result<(), ParamError> {
        match (self, continuous) {
            (Applies::Gridworld, true) => Err(not_applicable(key, "continuous (MuJoCo)")),
            (Applies::Continuous, false) => Err(not_applicable(key, "Gridworld")),
            _ => Ok(()),
        }
    }

    /// The environments, as the parameter reference lists them.
    pub fn describe(self) -> &'static str {
        match self {
            Applies::All => "all",
            Applies::Gridworld => "Gridworld",
            Applies::Continuous => "MuJoCo, driving",
        }
    }
}

/// The error of a key set where it does not apply.
fn not_applicable(key: &str, kind: &str) -> ParamError {
    ParamError(format!("`{key}` does not apply to {kind} environments"))
}

/// One declared key.
#[derive(Debug, Clone, Copy)]
pub struct Key {
    /// The key as a spec writes it.
    pub name: &'static str,
    /// The lines of its documentation.
    pub doc: &'static [&'static str],
    /// Which methods take it.
    pub group: KeyGroup,
    /// Which environments it applies to.
    pub applies: Applies,
    /// The form of its value, e.g. `number` or `` one of `soft`, `log` ``.
    pub form: fn() -> String,
}

impl Key {
    /// The documentation as one line.
    pub fn doc_line(&self) -> String {
        self.doc
            .iter()
            .map(|l| l.trim())
            .collect::<Vec<_>>()
            .join(" ")
    }
}

/// The keys of `groups`, in the groups' order and each group's declaration order.
pub fn accepted(groups: &[KeyGroup]) -> Vec<&'static str> {
    groups
        .iter()
        .flat_map(|g| KEYS.iter().filter(move |k| k.group == *g).map(|k| k.name))
        .collect()
}

/// The form of a value of type `T`, from what its deserialiser expects.
fn form_of<T: serde::de::DeserializeOwned>() -> String {
    fn expected<T: serde::de::DeserializeOwned>(probe: &str) -> String {
        let Err(e) = serde_json::from_str::<T>(probe) else {
            return "a string".into();
        };
        let m = e.to_string();
        let after = m.split_once("expected ").map_or("", |(_, r)| r);
        let form = after.split(" at line").next().unwrap_or(after);
        match form {
            "f64" => "number".into(),
            "u32" | "u64" | "usize" => "integer".into(),
            "a boolean" => "`true` or `false`".into(),
            other => other.to_string(),
        }
    }
    match expected::<T>("\"?\"").as_str() {
        "a sequence" => format!("list of {}s", expected::<T>("[\"?\"]")),
        form => form.to_string(),
    }
}

/// Declares every key: `/// doc`, then `name: Type, Group, Applies, |params,
/// value| { where the value goes }`. Generates [`ParamsPatch`] (one optional
/// field per key), [`KEYS`] and the patch's `keys`, `merged` and `apply_to`.
macro_rules! declare_keys {
    ($(
        $(#[doc = $doc:literal])+
        $key:ident: $ty:ty, $group:ident, $applies:ident, |$m:ident, $v:ident| $set:block
    )*) => {
        /// Method parameters a spec may set: one optional field per declared
        /// key, unknown keys rejected. Which keys a method takes is its
        /// [`KeyGroup`]s' business.
        #[derive(Debug, Default, Clone, Deserialize, Serialize, PartialEq)]
        #[serde(deny_unknown_fields)]
        pub struct ParamsPatch {
            /// The method a variant runs (a method entry's `method:`).
            #[serde(skip_serializing_if = "Option::is_none")]
            pub method: Option<String>,
            /// A variant's label (a method entry's `label:`).
            #[serde(skip_serializing_if = "Option::is_none")]
            pub label: Option<String>,
            $(
                $(#[doc = $doc])+
                #[serde(skip_serializing_if = "Option::is_none")]
                pub $key: Option<$ty>,
            )*
        }

        /// Every key, in declaration order.
        pub const KEYS: &[Key] = &[$(
            Key {
                name: stringify!($key),
                doc: &[$($doc),+],
                group: KeyGroup::$group,
                applies: Applies::$applies,
                form: form_of::<$ty>,
            },
        )*];

        impl ParamsPatch {
            /// The names of the keys this patch sets, `method` and `label`
            /// included, in alphabetical order.
            pub fn keys(&self) -> Vec<&'static str> {
                let mut keys = Vec::new();
                if self.method.is_some() {
                    keys.push("method");
                }
                if self.label.is_some() {
                    keys.push("label");
                }
                $(
                    if self.$key.is_some() {
                        keys.push(stringify!($key));
                    }
                )*
                keys.sort_unstable();
                keys
            }

            /// `other` wins where both set a key.
            pub fn merged(&self, other: &ParamsPatch) -> ParamsPatch {
                ParamsPatch {
                    method: other.method.clone().or_else(|| self.method.clone()),
                    label: other.label.clone().or_else(|| self.label.clone()),
                    $($key: other.$key.clone().or_else(|| self.$key.clone()),)*
                }
            }

            /// Puts the patch's values into `params`; a key that does not
            /// apply to the run's environment kind is an error.
            pub(crate) fn apply_to(&self, params: &mut MethodParams) -> Result<(), ParamError> {
                let continuous = params.continuous.is_some();
                $(
                    if let Some(value) = self.$key.clone() {
                        Applies::$applies.check(stringify!($key), continuous)?;
                        fn set($m: &mut MethodParams, $v: $ty) -> Result<(), ParamError> {
                            $set;
                            Ok(())
                        }
                        set(params, value)?;
                    }
                )*
                Ok(())
            }
        }
    };
}

declare_keys! {
    /// PPO-Lagrangian environment steps per agent type per outer iteration.
    forward_steps: u64, Common, Continuous, |m, v| {
        if let Some(c) = m.continuous.as_mut() { c.forward_steps = v; }
    }
    /// The forward PPO-Lagrangian's learning rate.
    forward_lr: f64, Common, Continuous, |m, v| {
        if let Some(c) = m.continuous.as_mut() { c.ppo.lr = v; }
    }
    /// Steps per environment per PPO rollout of the forward agents.
    forward_rollout: usize, Common, Continuous, |m, v| {
        if let Some(c) = m.continuous.as_mut() { c.ppo.n_steps = v; }
    }
    /// Environments each forward agent steps in lockstep.
    forward_envs: usize, Common, Continuous, |m, v| {
        if let Some(c) = m.continuous.as_mut() { c.n_envs = v; }
    }
    /// Scale the learned costs the forward agents' cost critic sees
    /// by the std of their discounted return, as the reference's VecNormalize
    /// does (default true; docs/deviations.md 44).
    forward_cost_scaling: bool, Common, Continuous, |m, v| {
        if let Some(c) = m.continuous.as_mut() { c.ppo.normalise_cost = v; }
    }
    /// How the forward agents' ν follows the cost, `adam` (the
    /// reference's) or `sgd` (projected ascent ν ← max(0, ν + ν_lr·(cost − budget))).
    dual: DualRule, Common, Continuous, |m, v| {
        if let Some(c) = m.continuous.as_mut() { c.ppo.dual = v; }
    }
    /// What φ sees, `state_action` (the reference's, all dims), `state`
    /// (the action dims enter as 0; docs/deviations.md 47) or, a diagnostic,
    /// `axis` (dim 0 alone: the root x, or driving's gap).
    phi_inputs: PhiInputs, Common, Continuous, |m, v| {
        if let Some(c) = m.continuous.as_mut() { c.phi_inputs = v; }
    }
    /// The scale of what φ sees, `standardised` (by the experts' mean and
    /// std, as every learned model; docs/deviations.md 35) or `raw` (the
    /// reference's φ; docs/deviations.md 60).
    phi_scale: PhiScale, Common, Continuous, |m, v| {
        if let Some(c) = m.continuous.as_mut() { c.phi_scale = v; }
    }
    /// Whether each iteration opens with the forward phase, `true` (the
    /// reference's order), or closes with it after φ, the identifier and
    /// the probing sets are fitted, `false` (Algorithm 2's; docs/deviations.md 61).
    forward_first: bool, Common, Continuous, |m, v| {
        if let Some(c) = m.continuous.as_mut() { c.forward_first = v; }
    }
    /// Minibatch size of the identifier's training (CFDE or classifier).
    identifier_batch: usize, Common, Continuous, |m, v| {
        if let Some(c) = m.continuous.as_mut() { c.identifier_batch = v; }
    }
    /// Outer iterations (Algorithm 2's N); Gridworld default 20 in both
    /// profiles (the Gridworld is cheap).
    iterations: u32, Common, All, |m, v| { m.iterations = v; }
    /// Nominal trajectories sampled per iteration (Gridworld default 20).
    sample_rollouts: usize, Common, All, |m, v| { m.sample_rollouts = v; }
    /// Discount of the forward solver (Gridworld default 0.7); on MuJoCo the
    /// forward PPO-Lagrangian's, for reward and cost.
    gamma: f64, Common, All, |m, v| {
        if let Some(s) = m.solver.as_mut() { s.gamma = v; }
        if let Some(c) = m.continuous.as_mut() {
            c.ppo.gamma = v;
            c.ppo.cost_gamma = v;
        }
    }
    /// Entropy weight β of the soft forward solver (default 0.01).
    temperature: f64, Common, Gridworld, |m, v| {
        if let Some(s) = m.solver.as_mut() { s.temperature = v; }
    }
    /// Initial Lagrange multiplier ν₀ (Gridworld default 0.1; the exact
    /// solver uses ν only as a starting guess).
    nu_init: f64, Common, All, |m, v| {
        if let Some(s) = m.solver.as_mut() { s.nu_init = v; }
        if let Some(c) = m.continuous.as_mut() { c.ppo.nu_init = v; }
    }
    /// Dual-ascent step of ν (Gridworld default 0.1).
    nu_lr: f64, Common, All, |m, v| {
        if let Some(s) = m.solver.as_mut() { s.nu_lr = v; }
        if let Some(c) = m.continuous.as_mut() { c.ppo.nu_lr = v; }
    }
    /// Budget ε on the discounted learned cost (default 0).
    budget: f64, Common, All, |m, v| {
        if let Some(s) = m.solver.as_mut() { s.budget = v; }
        if let Some(c) = m.continuous.as_mut() { c.ppo.budget = v; }
    }
    /// The solver's cost from φ: `soft` (1 − φ), `log` (−log φ) or `hard`
    /// (φ < 0.5); Gridworld default `soft`, MuJoCo `log`.
    cost: CostForm, Common, All, |m, v| {
        if let Some(s) = m.solver.as_mut() { s.cost = v; }
        if let Some(c) = m.continuous.as_mut() { c.cost = v; }
    }
    /// Dual-ascent rounds of the forward solver per outer iteration with
    /// `solver: dual_ascent` (default 20).
    lagrange_steps: usize, Common, Gridworld, |m, v| {
        if let Some(s) = m.solver.as_mut() { s.lagrange_steps = v; }
    }
    /// The forward solver: `exact` (the entropy-regularised CMDP optimum
    /// under the budget, with a certificate stored as `solver/*` metrics:
    /// `feasible`, `violation`, `gap`, `least_cost`; the default) or
    /// `dual_ascent` (`lagrange_steps` rounds of ν ← max(0, ν + ν_lr·(J_c − ε))).
    solver: SolverKind, Common, Gridworld, |m, v| {
        if let Some(s) = m.solver.as_mut() { s.solver = v; }
    }
    /// Budget = the (identified) experts' own learned cost, per code,
    /// recomputed each iteration (Gridworld: discounted from the start, every
    /// method, default true; MuJoCo: mean per step, multi-modal methods only,
    /// default false).
    expert_budget: bool, Common, All, |m, v| {
        if m.continuous.is_some() && m.multi.is_none() {
            return Err(not_applicable(
                "expert_budget",
                "single-constraint methods on continuous (MuJoCo)",
            ));
        }
        if let Some(s) = m.solver.as_mut() { s.expert_budget = v; }
        if let Some(c) = m.continuous.as_mut() { c.expert_budget = v; }
    }
    /// Hidden layer sizes of the constraint network φ (Gridworld default `[]`:
    /// one weight per cell).
    hidden: Vec<usize>, Common, All, |m, v| { m.constraint.hidden = v; }
    /// φ's Adam learning rate (Gridworld default 3e-3; MuJoCo: the reference's).
    lr: f64, Common, All, |m, v| { m.constraint.lr = v; }
    /// φ's learning-rate factor per outer iteration, lr_i = lr·decay^i
    /// (Gridworld default 1.0; MuJoCo 0.6, Blocked Ant 1.0, docs/deviations.md 57).
    lr_decay: f64, Common, All, |m, v| { m.constraint.lr_decay = v; }
    /// φ updates per outer iteration, full batch (Gridworld default 50).
    epochs: usize, Common, All, |m, v| { m.constraint.epochs = v; }
    /// Regulariser weight, reg·E[1 − φ] (Gridworld default 0.1).
    reg: f64, Common, All, |m, v| { m.constraint.reg = v; }
    /// Diagnostic: one constraint per true type, each learned from that
    /// type's demonstrations alone (selected by the hidden labels) and
    /// evaluated for that type; the decomposition table's "MEICRL, one type"
    /// (default false).
    per_type: bool, PerType, Gridworld, |m, v| { m.per_type = v; }
    /// Importance-sampling early stop: the bound on KL(new‖old) (default 2.5).
    kl_forward: f64, Importance, All, |m, v| {
        if let Some(i) = m.importance.as_mut() { i.kl_forward = v; }
    }
    /// Importance-sampling early stop: the bound on KL(old‖new) (default 10).
    kl_backward: f64, Importance, All, |m, v| {
        if let Some(i) = m.importance.as_mut() { i.kl_backward = v; }
    }
    /// Per-type constraint loss, `me` (objective 7) or `bce` (the reference's
    /// code); default `me`, MuJoCo `bce` (docs/deviations.md 46).
    constraint_loss: ConstraintLossKind, Multi, All, |m, v| {
        if let Some(x) = m.multi.as_mut() { x.constraint_loss = v; }
    }
    /// Past iterations whose nominal data stay in φ's loss (default 0).
    nominal_replay: usize, Multi, All, |m, v| {
        if let Some(x) = m.multi.as_mut() { x.nominal_replay = v; }
    }
    /// The identifier's training data: the `nominal` pairs (Algorithm 2, the
    /// default) or `with_experts` (plus the expert pairs under the previous
    /// round's codes).
    identifier_data: IdentifierData, Multi, All, |m, v| {
        if let Some(x) = m.multi.as_mut() { x.identifier_data = v; }
    }
    /// What the identifier sees of a (cell, action) pair: `coordinates` (row
    /// and column in [-1, 1] and the move, dequantised by half a step; the
    /// default) or `one_hot` (the cell's and the action's one-hots,
    /// dequantised by U[0, 1) per dim); the contrastive term's similarities
    /// keep the coordinates.
    identifier_encoding: IdentifierEncoding, Multi, Gridworld, |m, v| {
        if let Some(x) = m.multi.as_mut() { x.identifier_encoding = v; }
    }
    /// Weight w of the other codes' identified experts as negatives of each
    /// φ_z, w·mean BCE(φ_z, 0), the reference's `use_expert_negative`
    /// (default 0.5 on Half-Cheetah and Swimmer, 0 = off elsewhere).
    expert_negatives: f64, Multi, Continuous, |m, v| {
        if let Some(x) = m.multi.as_mut() { x.expert_negatives = v; }
    }
    /// Diagnostic: every round uses the demonstrations' true types instead of
    /// the identifier's codes (the reference's `semi_check`; with
    /// `contrastive_weight: 0`, its `sanity_check`), so the forward problem
    /// can be judged apart from identification; excludes `mislabel` (default false).
    known_types: bool, Multi, All, |m, v| {
        if let Some(x) = m.multi.as_mut() { x.known_types = v; }
    }
    /// From round 2 on, rename each round's codes to agree most with the
    /// previous round's split of the experts, so that a split whose names
    /// traded does not hand each policy the other type's experts
    /// (docs/deviations.md 54; default false, Blocked Ant true, 57).
    align_codes: bool, Multi, All, |m, v| {
        if let Some(x) = m.multi.as_mut() { x.align_codes = v; }
    }
    /// With `align_codes: true`: rename only where the best renaming's
    /// agreement with the previous split would be this rare between unrelated
    /// splits (k!·P(Bin(n, 1/k) ≥ m) ≤ α); a split unrelated to the last keeps
    /// the identifier's names (docs/deviations.md 56; default absent: every
    /// better agreement renames).
    align_alpha: f64, Multi, All, |m, v| {
        if let Some(x) = m.multi.as_mut() { x.align_alpha = Some(v); }
    }
    /// What the identifier sees: `all` (the default), `without_contact_forces`
    /// (Blocked Ant's contact dims at 0, as the reference's), `state`,
    /// `state_without_contact_forces`, `root_x` or `between_trajectories`
    /// (Blocked Ant's default; docs/deviations.md 51, 55, 57).
    identifier_inputs: IdentifierInputs, Multi, Continuous, |m, v| {
        if let Some(c) = m.continuous.as_mut() { c.identifier_inputs = v; }
    }
    /// The CFDE: hidden layer sizes of each MADE block (default [64, 64]).
    density_hidden: Vec<usize>, Density, All, |m, v| {
        if let Some(d) = m.multi.as_mut().and_then(|x| x.density.as_mut()) { d.hidden = v; }
    }
    /// The CFDE: number of MADE blocks (default 3).
    density_blocks: usize, Density, All, |m, v| {
        if let Some(d) = m.multi.as_mut().and_then(|x| x.density.as_mut()) { d.blocks = v; }
    }
    /// The CFDE's Adam learning rate (default 3e-3, 1e-3 with three types).
    density_lr: f64, Density, All, |m, v| {
        if let Some(d) = m.multi.as_mut().and_then(|x| x.density.as_mut()) { d.lr = v; }
    }
    /// The CFDE's maximum-likelihood epochs per outer iteration (default 100).
    density_epochs: usize, Density, All, |m, v| {
        if let Some(d) = m.multi.as_mut().and_then(|x| x.density.as_mut()) { d.epochs = v; }
    }
    /// A fresh CFDE every outer iteration, as the reference's Ant config
    /// (default false; docs/deviations.md 50).
    density_reinit: bool, Density, Continuous, |m, v| {
        if let Some(d) = m.multi.as_mut().and_then(|x| x.density.as_mut()) { d.reinit = v; }
    }
    /// The CFDE's learning-rate factor per outer iteration (default 1.0; the
    /// reference's 0.6).
    density_lr_decay: f64, Density, Continuous, |m, v| {
        if let Some(d) = m.multi.as_mut().and_then(|x| x.density.as_mut()) { d.lr_decay = v; }
    }
    /// Robustness test: fraction of expert trajectories mislabelled in round 1
    /// (default 0).
    mislabel: f64, Density, All, |m, v| {
        if let Some(x) = m.multi.as_mut() { x.mislabel = v; }
    }
    /// How the density's trajectory log-likelihoods assign codes: `balanced`
    /// (uniform prior as capacities; the default) or `argmax` (§4.1).
    assignment: Assignment, Density, All, |m, v| {
        if let Some(x) = m.multi.as_mut() { x.assignment = v; }
    }
    /// A trajectory's score per code: the `sum` of its steps' log-densities
    /// (§4.1, the default) or `votes` (the number of its steps whose
    /// log-density is highest under that code; docs/deviations.md 52).
    trajectory_score: TrajectoryScore, Density, All, |m, v| {
        if let Some(x) = m.multi.as_mut() { x.trajectory_score = v; }
    }
    /// Weight α₁ of the contrastive term L_ce (objective 10); Gridworld
    /// default 1e-3, MuJoCo the reference's per environment.
    contrastive_weight: f64, Contrastive, All, |m, v| {
        if let Some(x) = m.multi.as_mut() { x.weight = v; }
    }
    /// At most this many probing points per agent type (Algorithm 1; Gridworld
    /// default 10).
    n_probings: usize, Contrastive, All, |m, v| {
        if let Some(x) = m.multi.as_mut() { x.n_probings = Some(v); }
    }
    /// Eq. (11)'s similarities to a probing set summed (`sum`, as written; the
    /// default) or averaged (`mean`); Gridworld also `information`: the mean
    /// form's log-posterior centred at chance and weighted by (1 − γ) per step.
    contrastive_form: ContrastiveForm, Contrastive, All, |m, v| {
        if m.continuous.is_some() && v == ContrastiveForm::Information {
            return Err(not_applicable(
                "contrastive_form: information",
                "continuous (MuJoCo)",
            ));
        }
        if let Some(x) = m.multi.as_mut() { x.contrastive_form = v; }
    }
    /// The contrastive term in nats (`unit`, the default) or times the std of
    /// the nominal discounted returns (`return_std`).
    contrastive_scale: ContrastiveScale, Contrastive, Gridworld, |m, v| {
        if let Some(x) = m.multi.as_mut() { x.contrastive_scale = v; }
    }
    /// Weight α₁ of the per-step log-posterior reward (objective 9); Gridworld
    /// default 1e-3, MuJoCo 1.0.
    alpha1: f64, LogPosterior, All, |m, v| {
        if let Some(x) = m.multi.as_mut() { x.weight = v; }
    }
    /// Hidden layer sizes of the posterior classifier q(z|s,a) (default [64, 64]).
    classifier_hidden: Vec<usize>, Classifier, All, |m, v| {
        if let Some(c) = m.multi.as_mut().and_then(|x| x.classifier.as_mut()) { c.hidden = v; }
    }
    /// The posterior classifier's Adam learning rate (default 3e-3).
    classifier_lr: f64, Classifier, All, |m, v| {
        if let Some(c) = m.multi.as_mut().and_then(|x| x.classifier.as_mut()) { c.lr = v; }
    }
    /// The posterior classifier's epochs per outer iteration (default 100).
    classifier_epochs: usize, Classifier, All, |m, v| {
        if let Some(c) = m.multi.as_mut().and_then(|x| x.classifier.as_mut()) { c.epochs = v; }
    }
}

/// The parameter reference of docs/spec.md, as a Markdown table: one row per
/// key with its value's form, its environments, the methods that take it and
/// its documentation.
pub fn markdown() -> String {
    let methods = super::registry();
    let mut s =
        String::from("| key | value | environments | methods | meaning |\n|---|---|---|---|---|\n");
    for k in KEYS {
        let takers: Vec<String> = methods
            .iter()
            .filter(|m| m.key_groups().contains(&k.group))
            .map(|m| format!("`{}`", m.name()))
            .collect();
        let takers = if takers.len() == methods.len() {
            "all".to_string()
        } else {
            takers.join(", ")
        };
        s.push_str(&format!(
            "| `{}` | {} | {} | {} | {} |\n",
            k.name,
            cell(&(k.form)()),
            k.applies.describe(),
            takers,
            cell(&k.doc_line())
        ));
    }
    s
}

/// `text` fit for a table cell.
fn cell(text: &str) -> String {
    text.replace('|', "\\|")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::envs::gridworld::GridMap;
    use crate::envs::mujoco::MujocoConfig;
    use crate::envs::EnvConfig;
    use crate::profile::Profile;

    /// Two distinct values of a key's form, as JSON.
    fn two_values(form: &str) -> [serde_json::Value; 2] {
        use serde_json::json;
        match form {
            "number" => [json!(0.375), json!(0.625)],
            "integer" => [json!(3), json!(7)],
            "`true` or `false`" => [json!(true), json!(false)],
            "list of integers" => [json!([3]), json!([5, 5])],
            variants => {
                let v: Vec<&str> = variants.split('`').skip(1).step_by(2).collect();
                assert!(v.len() >= 2, "{form}");
                [json!(v[0]), json!(v[1])]
            }
        }
    }

    #[test]
    fn every_key_is_taken_by_some_method() {
        for k in KEYS {
            assert!(
                super::super::registry()
                    .iter()
                    .any(|m| m.accepts().contains(&k.name)),
                "no method takes `{}`",
                k.name
            );
        }
    }

    #[test]
    fn every_key_a_method_takes_lands_in_its_parameters_where_it_applies() {
        let envs = [
            EnvConfig::Gridworld(GridMap::setting(1).unwrap()),
            EnvConfig::Mujoco(MujocoConfig::new("blocked-half-cheetah").unwrap()),
        ];
        for env in &envs {
            let continuous = !matches!(env, EnvConfig::Gridworld(_));
            for m in super::super::registry() {
                let base = m.defaults(Profile::Quick, env).unwrap();
                for k in KEYS.iter().filter(|k| m.accepts().contains(&k.name)) {
                    let applied = two_values(&(k.form)()).map(|v| {
                        let patch: ParamsPatch =
                            serde_json::from_value(serde_json::json!({ k.name: v })).unwrap();
                        let mut p = base.clone();
                        p.apply(&patch).map(|()| serde_json::to_string(&p).unwrap())
                    });
                    let applies = match k.applies {
                        Applies::All => true,
                        Applies::Gridworld => !continuous,
                        Applies::Continuous => continuous,
                    };
                    match applied {
                        [Ok(a), Ok(b)] => {
                            assert!(applies, "{} took `{}` on {}", m.name(), k.name, env.label());
                            assert_ne!(a, b, "`{}` of {} goes nowhere", k.name, m.name());
                        }
                        [Err(e), _] | [_, Err(e)] => {
                            assert!(e.0.contains("does not apply"), "{}: {e}", k.name)
                        }
                    }
                }
            }
        }
    }
}
