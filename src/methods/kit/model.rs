//! The identifier of a multi-modal run, built and read the same way by every
//! loop: the conditional flow density p(x|z) or the posterior classifier
//! q(z|x), each with its optimiser and its epochs per iteration.

use super::identify::{log_softmax_rows, Identifier};
use crate::methods::params::MultiParams;
use crate::methods::MethodError;
use crate::nn::{Activation, Adam, Cfde, CfdeSpec, Mlp, MlpSpec, NativeMlp, NnError};
use crate::seed::SeedTree;

/// A classifier network: its logits for n rows and its number of outputs.
pub trait Logits {
    /// The logits of `n` rows of `x` (row-major), `n × n_out()`.
    fn logits(&self, x: &[f32], n: usize) -> Vec<f32>;
    /// Number of outputs (classes).
    fn n_out(&self) -> usize;
}

impl Logits for Mlp {
    fn logits(&self, x: &[f32], n: usize) -> Vec<f32> {
        self.forward(x, n)
    }
    fn n_out(&self) -> usize {
        self.spec().output
    }
}

impl Logits for NativeMlp {
    fn logits(&self, x: &[f32], n: usize) -> Vec<f32> {
        self.forward(x, n)
    }
    fn n_out(&self) -> usize {
        self.spec().output
    }
}

/// The trained identifier of a run, over the classifier network `Q` (one per
/// run, so the flow's larger variant costs nothing worth boxing).
#[allow(clippy::large_enum_variant)]
pub enum Model<Q> {
    /// The flow, its optimiser and its epochs per iteration.
    Density(Cfde, Adam, usize),
    /// The classifier, its optimiser and its epochs per iteration.
    Classifier(Q, Adam, usize),
}

impl<Q: Logits> Model<Q> {
    /// The identifier of `identifier` over `dim`-wide rows, from the
    /// `density/init` or `classifier/init` seed; `adam(lr)` is the loop's
    /// optimiser and `classifier` builds its network.
    pub fn build(
        identifier: Identifier,
        mp: &MultiParams,
        dim: usize,
        n_codes: usize,
        seeds: &SeedTree,
        adam: impl Fn(f64) -> Adam,
        classifier: impl FnOnce(&MlpSpec, u64) -> Result<Q, NnError>,
    ) -> Result<Model<Q>, MethodError> {
        match identifier {
            Identifier::Density => {
                let d = mp
                    .density
                    .as_ref()
                    .ok_or_else(|| MethodError::Other("density parameters missing".into()))?;
                let spec = CfdeSpec {
                    dim,
                    n_codes,
                    hidden: d.hidden.clone(),
                    blocks: d.blocks,
                };
                let m = Cfde::new(&spec, seeds.seed("density/init"))
                    .map_err(|e| MethodError::Other(e.to_string()))?;
                Ok(Model::Density(m, adam(d.lr), d.epochs))
            }
            Identifier::Classifier => {
                let c = mp
                    .classifier
                    .as_ref()
                    .ok_or_else(|| MethodError::Other("classifier parameters missing".into()))?;
                let spec = MlpSpec {
                    input: dim,
                    hidden: c.hidden.clone(),
                    output: n_codes,
                    hidden_activation: Activation::Relu,
                    output_activation: Activation::Identity,
                };
                let q = classifier(&spec, seeds.seed("classifier/init"))
                    .map_err(|e| MethodError::Other(e.to_string()))?;
                Ok(Model::Classifier(q, adam(c.lr), c.epochs))
            }
        }
    }

    /// n × n_codes: log p(x|k) (density) or log q(k|x) (classifier).
    pub fn scores(&self, x: &[f32], n: usize) -> Vec<f32> {
        match self {
            Model::Density(m, _, _) => m.log_prob_all(x, n),
            Model::Classifier(m, _, _) => {
                let k = m.n_out();
                log_softmax_rows(&m.logits(x, n), k)
                    .into_iter()
                    .map(|v| v as f32)
                    .collect()
            }
        }
    }

    /// n × n_codes: log p(z|x), by Bayes with a uniform prior from the
    /// density (log p(x|z) − log Σ_k p(x|k)) or the classifier's own.
    pub fn log_posterior(&self, x: &[f32], n: usize) -> Vec<f64> {
        let s = self.scores(x, n);
        match self {
            Model::Density(..) => log_softmax_rows(&s, self.n_codes()),
            Model::Classifier(..) => s.iter().map(|&v| v as f64).collect(),
        }
    }

    /// Number of codes the identifier tells apart.
    pub fn n_codes(&self) -> usize {
        match self {
            Model::Density(m, _, _) => m.spec().n_codes,
            Model::Classifier(m, _, _) => m.n_out(),
        }
    }

    /// The name of the identifier's training loss among the metrics.
    pub fn loss_metric(&self) -> &'static str {
        match self {
            Model::Density(..) => "density/nll",
            Model::Classifier(..) => "classifier/xent",
        }
    }
}
