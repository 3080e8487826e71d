//! The policy and value networks on either backend, with their shapes and SB3-style init gains.

use super::*;
use crate::nn::{Activation, Adam, Mlp, MlpSpec, NativeMlp, NnError};

/// One of PPO's networks on either backend.
#[derive(Debug, Clone)]
pub(super) enum Net {
    Native(NativeMlp),
    Dfdx(Mlp),
}

impl Net {
    pub(super) fn orthogonal(
        backend: NetBackend,
        spec: &MlpSpec,
        gains: &[f64],
        seed: u64,
    ) -> Result<Net, NnError> {
        Ok(match backend {
            NetBackend::Native => Net::Native(NativeMlp::try_new_orthogonal(spec, gains, seed)?),
            NetBackend::Dfdx => Net::Dfdx(Mlp::try_new_orthogonal(spec, gains, seed)?),
        })
    }

    pub(super) fn from_params(
        backend: NetBackend,
        spec: &MlpSpec,
        params: &[f32],
    ) -> Result<Net, NnError> {
        Ok(match backend {
            NetBackend::Native => Net::Native(NativeMlp::try_from_params(spec, params)?),
            NetBackend::Dfdx => {
                let mut m = Mlp::try_new(spec, 0)?;
                m.set_params(params)?;
                Net::Dfdx(m)
            }
        })
    }

    pub(super) fn forward(&self, x: &[f32], n: usize) -> Vec<f32> {
        match self {
            Net::Native(m) => m.forward(x, n),
            Net::Dfdx(m) => m.forward(x, n),
        }
    }

    pub(super) fn forward_then_grad<F>(
        &self,
        x: &[f32],
        n: usize,
        grad_of_output: F,
    ) -> (Vec<f32>, Vec<f32>)
    where
        F: FnOnce(&[f32]) -> Vec<f32>,
    {
        match self {
            Net::Native(m) => m.forward_then_grad(x, n, grad_of_output),
            Net::Dfdx(m) => m.forward_then_grad(x, n, grad_of_output),
        }
    }

    pub(super) fn apply_grad(&mut self, grad: &[f32], opt: &mut Adam) -> Result<(), NnError> {
        match self {
            Net::Native(m) => m.apply_grad(grad, opt),
            Net::Dfdx(m) => m.apply_grad(grad, opt),
        }
    }

    pub(super) fn params(&self) -> Vec<f32> {
        match self {
            Net::Native(m) => m.params(),
            Net::Dfdx(m) => m.params(),
        }
    }
}

pub(super) fn net_spec(input: usize, hidden: &[usize], output: usize) -> MlpSpec {
    MlpSpec {
        input,
        hidden: hidden.to_vec(),
        output,
        hidden_activation: Activation::Tanh,
        output_activation: Activation::Identity,
    }
}

pub(super) fn gains(hidden: &[usize], head: f64) -> Vec<f64> {
    let mut g = vec![std::f64::consts::SQRT_2; hidden.len()];
    g.push(head);
    g
}

/// The per-tensor lengths of an MLP's parameters (what its Adam's moments hold).
pub(super) fn tensor_layout(spec: &MlpSpec) -> Vec<usize> {
    spec.widths()
        .windows(2)
        .flat_map(|io| [io[0] * io[1], io[1]])
        .collect()
}
