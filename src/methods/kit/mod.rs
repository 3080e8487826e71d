//! The method-agnostic pieces of Algorithm 2 that every loop shares: the
//! identification of agent types, the reward augmentation, φ's losses, the
//! Gridworld's step encodings, the identifier model, the artifacts and
//! metric rows, and the defaults and spec keys the methods start from.

pub mod augment;
pub mod defaults;
pub mod grid;
pub mod identify;
pub mod loss;
pub mod model;
pub mod mujoco_defaults;
pub mod output;
