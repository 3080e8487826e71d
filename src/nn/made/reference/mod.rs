//! The CFDE on dfdx's taped autograd: the flow's first implementation, kept as
//! the reference that the native [`Cfde`]'s log-densities and gradients are
//! tested against, and as the baseline of `bench`. The same model and
//! parameter layout (see the parent module); its masks multiply into the
//! weights inside the taped forward, so masked entries get zero gradient.

use super::*;
use dfdx::tensor::{Cpu, NoneTape, Tensor};

mod block;
use block::*;
mod forward;
mod model;

type Mat<T = NoneTape> = Tensor<(usize, usize), f32, Cpu, T>;
type Vector<T = NoneTape> = Tensor<(usize,), f32, Cpu, T>;

/// The dfdx implementation of the flow [`Cfde`] implements natively.
#[derive(Clone)]
pub struct DfdxCfde {
    spec: CfdeSpec,
    dev: Cpu,
    blocks: Vec<Block>,
    /// Hidden masks, shared by all blocks: `masks[0]` is `(hidden[0], D)`,
    /// `masks[l]` is `(hidden[l], hidden[l-1])`.
    masks: Vec<Mat>,
    /// Output mask `(D, hidden_last)`, shared by both heads of every block.
    out_mask: Mat,
    /// `(D, D)` anti-identity: `u.matmul(rev)` reverses the columns of `u`.
    rev: Mat,
}
