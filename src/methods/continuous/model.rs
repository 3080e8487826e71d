//! The identifier on the continuous environments: its minibatch training and
//! its checkpointed parameters, and the reward shaping of the multi-modal
//! methods' forward phase (the contrastive score or the log-posterior).

use super::Standardiser;
use crate::methods::kit::augment::{contrastive_score, ContrastiveForm};
use crate::methods::kit::identify::softmax_xent;
use crate::methods::MethodError;
use crate::nn::{Adam, NativeMlp};
use crate::rl::ppo::RewardShaper;
use crate::seed::Rng;
use rand::seq::SliceRandom as _;

/// The identifier of a multi-modal run on MuJoCo.
pub type Model = crate::methods::kit::model::Model<NativeMlp>;

impl Model {
    /// The identifier's weights and a copy of its optimiser, for a checkpoint.
    pub fn params(&self) -> (Vec<f32>, Adam) {
        match self {
            Model::Density(m, o, _) => (m.params(), o.clone()),
            Model::Classifier(q, o, _) => (q.params(), o.clone()),
        }
    }

    /// Puts back weights and optimiser saved by [`Model::params`]; fails if the weights do not fit the network.
    pub fn restore(&mut self, params: &[f32], opt: Adam) -> Result<(), MethodError> {
        let r = match self {
            Model::Density(m, o, _) => {
                *o = opt;
                m.set_params(params)
            }
            Model::Classifier(q, o, _) => {
                *o = opt;
                q.set_params(params)
            }
        };
        r.map_err(|e| MethodError::Other(format!("checkpoint: identifier: {e}")))
    }

    /// Minibatch maximum likelihood (density) or cross-entropy (classifier)
    /// over `epochs` shuffled passes; returns the last epoch's mean loss.
    pub fn train(
        &mut self,
        x: &[f32],
        codes: &[usize],
        batch: usize,
        rng: &mut Rng,
    ) -> Result<f64, MethodError> {
        let n = codes.len();
        if n == 0 {
            return Ok(f64::NAN);
        }
        let d = x.len() / n;
        let k = self.n_codes();
        let epochs = match self {
            Model::Density(_, _, e) | Model::Classifier(_, _, e) => *e,
        };
        let mut order: Vec<usize> = (0..n).collect();
        let mut last = f64::NAN;
        for _ in 0..epochs {
            order.shuffle(rng);
            let (mut sum, mut count) = (0.0f64, 0usize);
            for idx in order.chunks(batch.max(1)) {
                let xb: Vec<f32> = idx
                    .iter()
                    .flat_map(|&i| x[i * d..(i + 1) * d].iter().copied())
                    .collect();
                let cb: Vec<usize> = idx.iter().map(|&i| codes[i]).collect();
                let m = idx.len();
                let l = match self {
                    Model::Density(f, opt, _) => f.train_step(&xb, &cb, m, opt) as f64,
                    Model::Classifier(q, opt, _) => {
                        let w = vec![1.0 / m as f64; m];
                        let mut loss = 0.0;
                        let (_, g) = q.forward_then_grad(&xb, m, |logits| {
                            let (l, g) = softmax_xent(logits, &cb, &w, k);
                            loss = l;
                            g
                        });
                        q.apply_grad(&g, opt)
                            .map_err(|e| MethodError::Other(e.to_string()))?;
                        loss
                    }
                };
                sum += l * m as f64;
                count += m;
            }
            last = sum / count.max(1) as f64;
            if !last.is_finite() {
                return Err(MethodError::Numerical(format!("identifier loss is {last}")));
            }
        }
        Ok(last)
    }
}

/// The reward bonus of a multi-modal method: α₁ times eq. (11)'s contrastive
/// score over the probing sets, or times the identifier's log-posterior.
pub struct Shaping<'a> {
    pub norm: &'a Standardiser,
    pub weight: f64,
    pub kind: ShapingKind<'a>,
}

pub enum ShapingKind<'a> {
    Contrastive(&'a [Vec<Vec<f32>>], ContrastiveForm),
    /// log p(z|x) from the density (uniform prior) or the classifier.
    LogPosterior(&'a Model),
}

impl RewardShaper for Shaping<'_> {
    fn bonus(&self, obs: &[f64], action: &[f64], code: usize) -> f64 {
        self.bonus_batch(obs, action, 1, code)[0]
    }

    /// One identifier call for a whole rollout: the CFDE costs ~150 µs per
    /// call whatever the rows (dfdx), so per step it was most of a run.
    fn bonus_batch(&self, obs: &[f64], actions: &[f64], n: usize, code: usize) -> Vec<f64> {
        let (od, ad) = (obs.len() / n.max(1), actions.len() / n.max(1));
        let mut x = Vec::with_capacity(n * (od + ad));
        for i in 0..n {
            x.extend(obs[i * od..(i + 1) * od].iter().map(|&v| v as f32));
            x.extend(actions[i * ad..(i + 1) * ad].iter().map(|&v| v as f32));
        }
        self.norm.apply(&mut x);
        let d = od + ad;
        match &self.kind {
            ShapingKind::Contrastive(probing, form) => x
                .chunks(d.max(1))
                .map(|r| self.weight * contrastive_score(r, probing, code, *form))
                .collect(),
            ShapingKind::LogPosterior(model) => {
                let k = model.n_codes();
                let post = model.log_posterior(&x, n);
                (0..n).map(|i| self.weight * post[i * k + code]).collect()
            }
        }
    }
}
