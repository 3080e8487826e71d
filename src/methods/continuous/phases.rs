//! The continuous family's side of the engine: PPO-Lagrangian opens each
//! iteration, training every code's policy under the costs and
//! augmentation of the iteration before (the reference's order), or, with
//! `forward_first: false`, closes it under this iteration's (Algorithm 2's).

use super::run::{no_model, Nominal, Run};
use super::state::LoopState;
use crate::methods::engine::{Identify, Metrics, Phases, Shared};
use crate::methods::kit::loss::ConstraintLoss;
use crate::methods::kit::output::json;
use crate::methods::{MethodError, RunOutput};

impl<'a, L: ConstraintLoss> Phases for Run<'a, L> {
    type Nominal = Nominal;
    type Saved<'b>
        = &'b LoopState
    where
        Self: 'b;
    type State = LoopState;
    type Output = RunOutput;
    fn forward_first(&self) -> bool {
        self.s.cp.forward_first
    }

    fn n_codes(&self) -> usize {
        self.s.n_codes
    }
    fn identifies(&self) -> bool {
        self.s.multi.is_some() && self.st.model.is_some()
    }
    fn forward(&mut self, _: u32, _: &Shared, m: &mut Metrics) -> Result<(), MethodError> {
        self.train_policies(m)
    }
    fn nominal(&mut self, m: &mut Metrics) -> Result<Nominal, MethodError> {
        self.sample(m)
    }
    fn train_identifier(
        &mut self,
        it: u32,
        nom: &Nominal,
        shared: &Shared,
        m: &mut Metrics,
    ) -> Result<(), MethodError> {
        let mp = self.s.multi.ok_or_else(no_model)?;
        self.train_model(mp, it, nom, &shared.rounds.prev_codes, m)
    }
    fn identification(&self, m: &mut Metrics) -> Result<Identify<'_>, MethodError> {
        self.expert_scores(m)
    }
    fn fit_phis(
        &mut self,
        it: u32,
        nom: &Nominal,
        step_codes: Option<&[usize]>,
        m: &mut Metrics,
    ) -> Result<(), MethodError> {
        match (step_codes, self.s.multi) {
            (Some(codes), Some(mp)) => self.fit_codes(mp, it, nom, codes, m),
            _ => self.fit_one(it, nom, m),
        }
    }
    fn augment(&mut self, nom: &Nominal, m: &mut Metrics) -> Result<(), MethodError> {
        self.probe(nom, m)
    }
    fn evaluate(
        &mut self,
        iter: u32,
        iterations: u32,
        shared: &mut Shared,
        m: &mut Metrics,
    ) -> Result<(), MethodError> {
        let episodes = self.evaluate_types(&mut shared.agent_for_type)?;
        let boundary = self.eval_metrics(&episodes, shared, m);
        if iter == iterations {
            self.out.evaluations = episodes.into_iter().map(|e| (iter, e)).collect();
            self.out.artifacts.push(json(
                "constraint_boundary",
                "constraint_boundary",
                &boundary,
            )?);
        }
        Ok(())
    }
    fn saved(&self) -> &LoopState {
        &self.st
    }
    fn restore(&mut self, state: LoopState) -> Result<(), MethodError> {
        self.st = LoopState::fitting(state, &self.st)?;
        Ok(())
    }
    fn finish(self, shared: Shared) -> Result<RunOutput, MethodError> {
        self.output(shared)
    }
}
