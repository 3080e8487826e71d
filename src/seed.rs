//! Seed trees: one root seed per run, a named child seed per component.
//!
//! Children are derived by hashing (root, path), not by drawing from a shared
//! stream, so adding randomness in one component never shifts another's.

use rand::{RngCore as _, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sha2::{Digest, Sha256};

/// The portable, seeded generator used everywhere (ChaCha8: same stream on every platform).
pub type Rng = ChaCha8Rng;

/// A root seed, from which every component's seed is derived by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SeedTree {
    root: u64,
}

impl SeedTree {
    /// The tree rooted at seed `root`.
    pub fn new(root: u64) -> Self {
        SeedTree { root }
    }

    /// The seed of the component named `path` (e.g. "expert/type0", "method/phi").
    pub fn seed(&self, path: &str) -> u64 {
        let mut h = Sha256::new();
        h.update(self.root.to_le_bytes());
        h.update(path.as_bytes());
        let d = h.finalize();
        let mut b = [0u8; 8];
        b.copy_from_slice(&d[..8]);
        u64::from_le_bytes(b)
    }

    /// A subtree rooted at `path`, for handing a component its own namespace.
    pub fn child(&self, path: &str) -> SeedTree {
        SeedTree::new(self.seed(path))
    }

    /// A generator seeded with [`SeedTree::seed`] of `path`.
    pub fn rng(&self, path: &str) -> Rng {
        Rng::seed_from_u64(self.seed(path))
    }
}

/// A standard normal by Box–Muller (the cosine branch) from 2 × 53 random bits:
/// pinned by this code and ChaCha8 alone (no dependence on `rand`'s float
/// conversions). Used for MuJoCo's reset noise and PPO's action noise.
pub fn standard_normal(rng: &mut Rng) -> f64 {
    let unit = |rng: &mut Rng| ((rng.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64);
    let u1 = unit(rng);
    let u2 = unit(rng);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng as _;

    #[test]
    fn children_are_stable_and_independent() {
        let t = SeedTree::new(123);
        assert_eq!(t.seed("a"), SeedTree::new(123).seed("a"));
        assert_ne!(t.seed("a"), t.seed("b"));
        assert_ne!(t.seed("a"), SeedTree::new(124).seed("a"));
        let x: u64 = t.rng("a").gen();
        let y: u64 = t.rng("a").gen();
        assert_eq!(x, y);
    }

    #[test]
    fn chacha_stream_and_seed_tree_are_pinned() {
        // Literal values: if one changes, every stored run's numbers change
        // with it (the stream, the child seeds, the normal draw).
        let mut r = Rng::seed_from_u64(42);
        let v: Vec<u64> = (0..3).map(|_| r.next_u64()).collect();
        assert_eq!(
            v,
            [
                12578764544318200737,
                17529487244874322312,
                7886285670807131020
            ]
        );
        assert_eq!(SeedTree::new(0).seed(""), 8794265229978523055);
        assert_eq!(SeedTree::new(123).seed("expert/type0"), 379799887946229560);
        let mut r = SeedTree::new(7).rng("method/phi");
        assert_eq!(standard_normal(&mut r).to_bits(), 4604978591251517658);
    }

    #[test]
    fn a_run_id_is_pinned() {
        // The id of setting 1 × b2cl × seed 1 under the default profile: it
        // changes only when a default, the config's JSON form or its schema
        // version does. Under schema 1 it was 45c2ee1ea04be2cd.
        let spec = crate::spec::Spec::parse(
            std::path::Path::new("s.yaml"),
            "name: t\nseeds: [1]\nenvironments:\n  - gridworld: {setting: 1}\nmethods: [b2cl]\n"
                .to_string(),
        )
        .unwrap();
        let p = crate::plan::expand(&spec).unwrap();
        assert_eq!(p.runs[0].id, "bf0c78d81eac27a5");
        assert_eq!(p.runs[0].config.schema1_id(), "45c2ee1ea04be2cd");
    }
}
