//! The last phases of an outer iteration of the continuous loop: each true
//! type evaluated with the code matched to it, the evaluation and boundary
//! metrics, the checkpoint, and the run's artifacts once it ends.

use super::boundary::{boundary, BoundaryArtifact, PositionsArtifact};
use super::episode::{record_episode, EpisodeRecord};
use super::phi::PhiArtifact;
use super::run::Run;
use crate::eval;
use crate::methods::engine::Shared;
use crate::methods::kit::loss::ConstraintLoss;
use crate::methods::kit::output::{json, IdentificationArtifact};
use crate::methods::{MethodError, RunOutput};
use crate::nn::NativeMlp;

impl<L: ConstraintLoss> Run<'_, L> {
    /// Phase 6: Each true type's episodes with its matched code, deterministic (by
    /// default); without labels, each code's episodes once and the matching
    /// of codes to types that keeps the true constraints best.
    pub fn evaluate_types(
        &mut self,
        agent_for_type: &mut Vec<usize>,
    ) -> Result<Vec<eval::Episode>, MethodError> {
        let s = self.s;
        let st = &mut self.st;
        let (n_types, n_codes) = (s.n_types, s.n_codes);
        let (n_eval, deterministic) = (s.ctx.eval_episodes, s.ctx.eval_deterministic);
        let mut episodes = Vec::new();
        self.last_eval.clear();
        if s.labels.is_none() && n_codes > 1 {
            let mut by_code: Vec<Vec<EpisodeRecord>> = Vec::with_capacity(n_codes);
            for (c, agent) in st.agents.iter().enumerate() {
                let mut rs = Vec::with_capacity(n_eval);
                for _ in 0..n_eval {
                    rs.push(record_episode(
                        agent,
                        self.envs.eval.as_mut(),
                        c,
                        deterministic,
                        &mut st.eval_rng,
                    )?);
                }
                by_code.push(rs);
            }
            let judged: Vec<Vec<eval::Summary>> = by_code
                .iter()
                .enumerate()
                .map(|(c, rs)| {
                    (0..n_types)
                        .map(|k| {
                            let e: Vec<eval::Episode> =
                                rs.iter().map(|r| r.judge(k, n_types, c)).collect();
                            eval::summarize(&e, n_types)[k]
                        })
                        .collect()
                })
                .collect();
            *agent_for_type = eval::matching_by_constraints(&judged, n_types);
            for (k, &c) in agent_for_type.iter().enumerate() {
                for r in &by_code[c] {
                    episodes.push(r.judge(k, n_types, c));
                    self.last_eval.push((k, r.clone()));
                }
            }
        } else {
            for (k, &c) in agent_for_type.iter().enumerate() {
                for _ in 0..n_eval {
                    let r = record_episode(
                        &st.agents[c],
                        self.envs.eval.as_mut(),
                        c,
                        deterministic,
                        &mut st.eval_rng,
                    )?;
                    episodes.push(r.judge(k, n_types, c));
                    self.last_eval.push((k, r));
                }
            }
        }
        Ok(episodes)
    }

    /// The evaluation's metrics per type, and where φ of each type's code
    /// crosses 0.5 along the constraint axis.
    pub fn eval_metrics(
        &self,
        episodes: &[eval::Episode],
        shared: &Shared,
        metrics: &mut Vec<(String, f64)>,
    ) -> BoundaryArtifact {
        let (s, st) = (self.s, &self.st);
        let sums = eval::summarize(episodes, s.n_types);
        for (k, sm) in sums.iter().enumerate() {
            metrics.push((format!("eval/violation_rate/type{k}"), sm.violation_rate));
            metrics.push((format!("eval/feasible_reward/type{k}"), sm.feasible_reward));
            let mean_reward = episodes
                .iter()
                .filter(|e| e.agent_type == k)
                .map(|e| e.reward)
                .sum::<f64>()
                / s.ctx.eval_episodes.max(1) as f64;
            metrics.push((format!("eval/reward/type{k}"), mean_reward));
        }
        let boundary = boundary(
            &st.phis,
            &s.phi_norm,
            &s.expert_raw,
            &shared.tcodes,
            &s.expert_traj,
            &shared.agent_for_type,
            s.d,
            &s.axis,
        );
        for (k, c) in boundary.crossing.iter().enumerate() {
            metrics.push((
                format!("recovery/boundary_found/type{k}"),
                c.is_some() as u8 as f64,
            ));
            if let Some(x) = c {
                metrics.push((format!("recovery/boundary_x/type{k}"), *x));
                metrics.push((
                    format!("recovery/boundary_error/type{k}"),
                    (x - boundary.truth[k]).abs(),
                ));
            }
        }
        boundary
    }

    /// The run's output: every metric, the last evaluation, and the
    /// artifacts (boundary, positions, identification, φ per code).
    pub fn output(self, shared: Shared) -> Result<RunOutput, MethodError> {
        let (s, st) = (self.s, self.st);
        let mut out = self.out;
        out.metrics = shared.metrics;
        let mut positions = vec![Vec::new(); s.n_types];
        for (k, r) in &self.last_eval {
            positions[*k].extend_from_slice(&r.positions);
        }
        out.artifacts.push(json(
            "positions",
            "positions",
            &PositionsArtifact {
                positions,
                agent_for_type: shared.agent_for_type.clone(),
                threshold: s.axis.threshold,
            },
        )?);
        if !shared.rounds.history.is_empty() {
            out.artifacts.push(json(
                "identification",
                "identification",
                &IdentificationArtifact {
                    codes: shared.rounds.history,
                    labels: s.labels.clone(),
                },
            )?);
        }
        for (z, phi) in st.phis.iter().enumerate() {
            out.artifacts.push(json(
                &format!("phi/code{z}"),
                "model_weights",
                &PhiArtifact {
                    spec: s.phi_spec.clone(),
                    params: NativeMlp::params(phi),
                    standardiser: &s.phi_norm,
                },
            )?);
        }
        Ok(out)
    }
}
