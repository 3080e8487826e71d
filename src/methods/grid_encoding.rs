//! How a Gridworld (cell, action) pair is fed to the identifier (the CFDE
//! or the posterior classifier): `identifier_encoding`.
//!
//! The contrastive term's cosine similarities keep the coordinate features
//! of `kit::grid::features` whatever the encoding: this is only what the
//! identifier sees.

use super::kit::grid::{features, FEATURES};
use crate::envs::gridworld::{GridMap, N_ACTIONS};
use crate::experts::Trajectory;
use crate::seed::Rng;
use rand::Rng as _;
use serde::{Deserialize, Serialize};

/// The identifier's input encoding on the Gridworld.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IdentifierEncoding {
    /// The cell's row and column centred and scaled to [-1, 1] and the move
    /// (dr, dc), dequantised by half a grid step per coordinate.
    #[default]
    Coordinates,
    /// The one-hot of the cell followed by the one-hot of the action,
    /// dequantised by U[0, 1) per dim: every cell is as far from every
    /// other, so a density cannot give an unseen cell the mass of its
    /// neighbours.
    OneHot,
}

impl IdentifierEncoding {
    /// The width of one encoded pair.
    pub fn dim(self, map: &GridMap) -> usize {
        match self {
            IdentifierEncoding::Coordinates => FEATURES,
            IdentifierEncoding::OneHot => map.n_cells() + N_ACTIONS,
        }
    }

    /// One pair, appended to `out`.
    pub fn push(self, map: &GridMap, cell: (usize, usize), action: usize, out: &mut Vec<f32>) {
        match self {
            IdentifierEncoding::Coordinates => out.extend_from_slice(&features(map, cell, action)),
            IdentifierEncoding::OneHot => {
                let start = out.len();
                out.resize(start + self.dim(map), 0.0);
                out[start + map.index(cell)] = 1.0;
                out[start + map.n_cells() + action] = 1.0;
            }
        }
    }

    /// Every step of `trajs`, flattened row-major.
    pub fn steps(self, map: &GridMap, trajs: &[&Trajectory]) -> Vec<f32> {
        let mut x = Vec::new();
        for t in trajs {
            for (i, &a) in t.actions.iter().enumerate() {
                self.push(map, t.cells[i], a, &mut x);
            }
        }
        x
    }

    /// Every (state, action) pair of the MDP, in table order.
    pub fn table(self, map: &GridMap) -> Vec<f32> {
        let mut x = Vec::with_capacity(map.n_cells() * N_ACTIONS * self.dim(map));
        for s in 0..map.n_cells() {
            for a in 0..N_ACTIONS {
                self.push(map, map.cell(s), a, &mut x);
            }
        }
        x
    }

    /// Uniform dequantisation noise, so that a continuous density fitted to
    /// discrete points stays a proper density (its likelihood would be
    /// unbounded on the points themselves): half a grid step per coordinate
    /// (and ±0.5 on each move component), or U[0, 1) per one-hot dim.
    pub fn dequantise(self, map: &GridMap, x: &mut [f32], rng: &mut Rng) {
        match self {
            IdentifierEncoding::Coordinates => {
                let half = |n: usize| ((n.max(2) - 1) as f32) / 2.0;
                let steps = [1.0 / half(map.rows), 1.0 / half(map.cols), 1.0, 1.0];
                for row in x.chunks_mut(FEATURES) {
                    for (v, s) in row.iter_mut().zip(steps) {
                        *v += (rng.gen::<f32>() - 0.5) * s;
                    }
                }
            }
            IdentifierEncoding::OneHot => {
                for v in x.iter_mut() {
                    *v += rng.gen::<f32>();
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_hot_marks_the_cell_and_the_action() {
        let map = GridMap::setting(1).unwrap();
        let e = IdentifierEncoding::OneHot;
        assert_eq!(e.dim(&map), 49 + N_ACTIONS);
        let mut x = vec![];
        e.push(&map, (1, 2), 3, &mut x);
        e.push(&map, (0, 0), 0, &mut x);
        assert_eq!(x.len(), 2 * e.dim(&map));
        let ones: Vec<usize> = (0..x.len()).filter(|&i| x[i] == 1.0).collect();
        assert_eq!(ones, [9, 49 + 3, 57, 57 + 49]);
        let table = e.table(&map);
        assert_eq!(table.len(), 49 * N_ACTIONS * e.dim(&map));
        // Every dim is dequantised within [0, 1).
        let mut rng = crate::seed::SeedTree::new(1).rng("d");
        let mut y = x.clone();
        e.dequantise(&map, &mut y, &mut rng);
        assert!(y.iter().zip(&x).all(|(a, b)| a - b >= 0.0 && a - b < 1.0));
        assert!(y.iter().zip(&x).any(|(a, b)| a != b));
    }

    #[test]
    fn coordinates_are_the_contrastive_features() {
        let map = GridMap::setting(2).unwrap();
        let e = IdentifierEncoding::Coordinates;
        let mut x = vec![];
        e.push(&map, (3, 4), 5, &mut x);
        assert_eq!(x, features(&map, (3, 4), 5));
    }

    #[test]
    fn the_key_reaches_the_identifying_methods_on_the_gridworld_only() {
        let plan = |methods: &str, env: &str| {
            let text =
                format!("name: t\nseeds: [1]\nenvironments:\n  - {env}\nmethods: {methods}\n");
            let spec = crate::spec::Spec::parse(std::path::Path::new("t.yaml"), text)
                .map_err(|e| e.to_string())?;
            crate::plan::expand(&spec).map_err(|e| e.to_string())
        };
        let grid = "gridworld: {setting: 1}";
        let multi = |p: &crate::plan::Plan| p.runs[0].config.method.params.multi.clone().unwrap();
        let base = plan("[mmicrl]", grid).unwrap();
        assert!(
            !crate::ids::schema1::serialising(|| serde_json::to_string(&multi(&base)))
                .unwrap()
                .contains("identifier_encoding")
        );
        for m in ["mmicrl", "mmicrl-ld", "infogail-icrl"] {
            let p = plan(
                &format!("[{{method: {m}, identifier_encoding: one_hot}}]"),
                grid,
            )
            .unwrap();
            assert_eq!(
                multi(&p).identifier_encoding,
                IdentifierEncoding::OneHot,
                "{m}"
            );
            assert_ne!(p.runs[0].id, base.runs[0].id);
        }
        assert!(plan("[{method: meicrl, identifier_encoding: one_hot}]", grid).is_err());
        let e = plan(
            "[{method: mmicrl, identifier_encoding: one_hot}]",
            "mujoco: {task: blocked-half-cheetah}",
        )
        .unwrap_err();
        assert!(e.contains("`identifier_encoding` does not apply"), "{e}");
    }
}
