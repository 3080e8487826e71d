//! The project's own Adam (Kingma & Ba 2015, with bias correction).
//!
//! It works on plain `f32` parameter buffers (one per parameter tensor), so it
//! is framework-independent; moments are kept in f64 for accuracy.

/// Adam hyper-parameters. `Default` is the usual `lr=1e-3, β=(0.9, 0.999), ε=1e-8`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AdamConfig {
    /// Learning rate (step size).
    pub lr: f64,
    /// Decay rate β₁ of the first-moment estimate.
    pub beta1: f64,
    /// Decay rate β₂ of the second-moment estimate.
    pub beta2: f64,
    /// ε added to the root of the second moment, for stability.
    pub eps: f64,
}

impl Default for AdamConfig {
    fn default() -> Self {
        AdamConfig {
            lr: 1e-3,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        }
    }
}

/// Adam optimiser state. Use one `Adam` per model: the moment buffers are
/// allocated lazily the first time a model is stepped and are tied to its layout.
/// Serialisable (moments included) so that training can checkpoint and resume.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Adam {
    cfg: AdamConfig,
    /// Number of steps taken so far.
    t: u64,
    /// beta1^t and beta2^t, kept as running products (not `powi`) so they are
    /// bit-identical on every platform.
    beta1_pow: f64,
    beta2_pow: f64,
    /// First and second moments, one buffer per parameter tensor; `None` until first step.
    moments: Option<Vec<(Vec<f64>, Vec<f64>)>>,
}

impl Adam {
    /// An optimiser at step 0, with no moments yet.
    pub fn new(cfg: AdamConfig) -> Adam {
        Adam {
            cfg,
            t: 0,
            beta1_pow: 1.0,
            beta2_pow: 1.0,
            moments: None,
        }
    }

    /// Changes the learning rate (for schedules); moments are kept.
    pub fn set_lr(&mut self, lr: f64) {
        self.cfg.lr = lr;
    }

    /// The current learning rate.
    pub fn lr(&self) -> f64 {
        self.cfg.lr
    }

    /// The hyperparameters, with the current learning rate.
    pub fn config(&self) -> AdamConfig {
        self.cfg
    }

    /// Number of update steps applied so far.
    pub fn steps(&self) -> u64 {
        self.t
    }

    /// Lengths of the moment buffers, one per parameter tensor; `None` before the
    /// first step. Lets a caller check a deserialised optimiser against its model.
    pub fn layout(&self) -> Option<Vec<usize>> {
        self.moments
            .as_ref()
            .map(|m| m.iter().map(|(m1, _)| m1.len()).collect())
    }

    /// Forgets the moments and step count (e.g. to reuse the optimiser after re-initialising a model).
    pub fn reset(&mut self) {
        *self = Adam::new(self.cfg);
    }

    /// One Adam step over a set of parameter tensors with matching gradients.
    ///
    /// # Panics
    /// If the layout (number of tensors or their lengths) differs from the one
    /// seen on the first step — i.e. the same `Adam` was used for two models,
    /// a programming error rather than bad input.
    pub(crate) fn step(&mut self, params: &mut [Vec<f32>], grads: &[Vec<f32>]) {
        assert_eq!(
            params.len(),
            grads.len(),
            "Adam::step: {} parameter tensors but {} gradients",
            params.len(),
            grads.len()
        );
        for (p, g) in params.iter().zip(grads) {
            assert_eq!(
                p.len(),
                g.len(),
                "Adam::step: parameter/gradient length mismatch"
            );
        }
        let moments = self.moments.get_or_insert_with(|| {
            params
                .iter()
                .map(|p| (vec![0.0; p.len()], vec![0.0; p.len()]))
                .collect()
        });
        let same_layout = moments.len() == params.len()
            && moments
                .iter()
                .zip(params.iter())
                .all(|((m, _), p)| m.len() == p.len());
        assert!(
            same_layout,
            "Adam::step: parameter layout changed; use one Adam per model"
        );

        let AdamConfig {
            lr,
            beta1,
            beta2,
            eps,
        } = self.cfg;
        self.t += 1;
        self.beta1_pow *= beta1;
        self.beta2_pow *= beta2;
        let bc1 = 1.0 - self.beta1_pow;
        let bc2 = 1.0 - self.beta2_pow;

        let c = Coefs {
            lr,
            beta1,
            beta2,
            eps,
            bc1,
            bc2,
        };
        for ((p, g), (m, v)) in params.iter_mut().zip(grads).zip(moments.iter_mut()) {
            update(p, g, m, v, c);
        }
    }
}

/// The scalars of one Adam step.
#[derive(Clone, Copy)]
struct Coefs {
    lr: f64,
    beta1: f64,
    beta2: f64,
    eps: f64,
    bc1: f64,
    bc2: f64,
}

/// One tensor's Adam update. The arithmetic is the same on every path (Rust
/// never fuses a multiply and an add by itself, and IEEE division and square
/// root are exact-rounded in every vector width), so the AVX build gives the
/// scalar build's bits, only several lanes at a time.
fn update(p: &mut [f32], g: &[f32], m: &mut [f64], v: &mut [f64], c: Coefs) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: AVX was detected at run time just above.
        return unsafe { update_avx(p, g, m, v, c) };
    }
    update_lanes(p, g, m, v, c)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn update_avx(p: &mut [f32], g: &[f32], m: &mut [f64], v: &mut [f64], c: Coefs) {
    update_lanes(p, g, m, v, c)
}

#[inline(always)]
fn update_lanes(p: &mut [f32], g: &[f32], m: &mut [f64], v: &mut [f64], c: Coefs) {
    for (((p, &g), m), v) in p.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
        let gi = g as f64;
        *m = c.beta1 * *m + (1.0 - c.beta1) * gi;
        *v = c.beta2 * *v + (1.0 - c.beta2) * gi * gi;
        let m_hat = *m / c.bc1;
        let v_hat = *v / c.bc2;
        *p = (*p as f64 - c.lr * m_hat / (v_hat.sqrt() + c.eps)) as f32;
    }
}
