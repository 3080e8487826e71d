//! What an environment family gives the engine: the phases of one outer
//! iteration of Algorithm 2 on its own models and solver.

use super::{Metrics, Shared};
use crate::methods::kit::identify::{ExpertSteps, Identifier};
use crate::methods::params::MultiParams;
use crate::methods::MethodError;
use serde::de::DeserializeOwned;
use serde::Serialize;

/// What identification reads: the method's multi-modal parameters, its
/// identifier, the identifier's scores of every expert step and the
/// experts' layout (with their hidden labels, for evaluation only).
pub struct Identify<'a> {
    /// The method's multi-modal parameters.
    pub mp: &'a MultiParams,
    /// How the scores become codes.
    pub identifier: Identifier,
    /// The identifier's scores, `n_codes` per expert step.
    pub scores: Vec<f32>,
    /// Which trajectory each expert step belongs to, and the labels.
    pub experts: ExpertSteps<'a>,
}

/// One environment family's side of Algorithm 2: each code's policy and its
/// forward solver, its nominal episodes, the identifier, φ per code, the
/// reward's augmentation and the evaluation. The engine calls the phases in
/// order and owns what every family shares: the identification rounds, the
/// matching of codes to types, the metrics and the checkpoints.
pub trait Phases {
    /// One iteration's nominal episodes, as the later phases read them.
    type Nominal;
    /// The family's state as a checkpoint writes it.
    type Saved<'a>: Serialize
    where
        Self: 'a;
    /// The family's state as a checkpoint reads it back.
    type State: DeserializeOwned;
    /// What a finished run gives back.
    type Output;

    /// Whether the forward phase opens each iteration (PPO-Lagrangian: the
    /// policies train under the previous iteration's costs, and the
    /// evaluation judges them after this iteration's fit) or closes it (the
    /// exact tabular solver: solved under this iteration's costs, then judged).
    fn forward_first(&self) -> bool;

    /// Codes (learned constraints and policies).
    fn n_codes(&self) -> usize;
    /// Whether the method identifies agent types (a multi-modal method);
    /// a single-constraint baseline fits its one φ to every expert step.
    fn identifies(&self) -> bool;
    /// Phase: each code's policy improved under its learned cost and its
    /// augmented reward.
    fn forward(&mut self, it: u32, shared: &Shared, m: &mut Metrics) -> Result<(), MethodError>;
    /// Phase: nominal episodes from the current policies.
    fn nominal(&mut self, m: &mut Metrics) -> Result<Self::Nominal, MethodError>;
    /// Phase (multi-modal): the identifier's training on the nominal pairs
    /// and their codes; nothing for a family whose methods never identify.
    fn train_identifier(
        &mut self,
        _it: u32,
        _nom: &Self::Nominal,
        _shared: &Shared,
        _m: &mut Metrics,
    ) -> Result<(), MethodError> {
        Ok(())
    }
    /// Phase (multi-modal): what identification reads (and any diagnostic of
    /// the scores, to `m`); an error for a family whose methods never identify.
    fn identification(&self, _m: &mut Metrics) -> Result<Identify<'_>, MethodError> {
        Err(MethodError::Other(
            "a single-constraint method identifies no types".into(),
        ))
    }
    /// Phase: φ per code, on the expert steps of each code (`step_codes`;
    /// `None`: every step, for the one φ of a baseline) against its nominal steps.
    fn fit_phis(
        &mut self,
        it: u32,
        nom: &Self::Nominal,
        step_codes: Option<&[usize]>,
        m: &mut Metrics,
    ) -> Result<(), MethodError>;
    /// Phase: each code's augmentation of the reward for its next forward
    /// phase; nothing for a family without one.
    fn augment(&mut self, _nom: &Self::Nominal, _m: &mut Metrics) -> Result<(), MethodError> {
        Ok(())
    }
    /// Phase: each true type judged with the code matched to it; iteration
    /// `iter` (1-based) of `iterations`. A family that matches codes to types
    /// by their behaviour sets `shared.agent_for_type` here.
    fn evaluate(
        &mut self,
        iter: u32,
        iterations: u32,
        shared: &mut Shared,
        m: &mut Metrics,
    ) -> Result<(), MethodError>;
    /// The family's state for a checkpoint.
    fn saved(&self) -> Self::Saved<'_>;
    /// This fresh run brought to a checkpoint's state; refused unless it fits.
    fn restore(&mut self, state: Self::State) -> Result<(), MethodError>;
    /// The run's output from the finished state.
    fn finish(self, shared: Shared) -> Result<Self::Output, MethodError>;
}
