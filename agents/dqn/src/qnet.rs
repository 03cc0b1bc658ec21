//! The Q-network: an [`Mlp`] from features to one Q value per grid move.

use sds_nn::{Activation, Mlp, Rng};

/// The four moves in the order of the network's outputs (eq. 20).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action4 {
    /// `δy = +1`.
    Up,
    /// `δy = −1`.
    Down,
    /// `δx = −1`.
    Left,
    /// `δx = +1`.
    Right,
}

/// Output index → move; the same order as `sds_core::dynamics::GridMove::ALL`.
pub const ACTIONS: [Action4; 4] = [Action4::Up, Action4::Down, Action4::Left, Action4::Right];

/// Table A.1's hidden layers.
pub const PAPER_HIDDEN: [usize; 3] = [600, 600, 800];

/// The index of the largest value; the first on ties, and NaNs never win.
#[must_use]
pub fn argmax(q: &[f32]) -> usize {
    let mut best = 0;
    for (i, v) in q.iter().enumerate() {
        if *v > q[best] || q[best].is_nan() {
            best = i;
        }
    }
    best
}

/// A Q-network: `inputs → hidden… → 4`, ReLU hidden layers, linear output.
#[derive(Debug, Clone, PartialEq)]
pub struct QNet {
    /// The network.
    pub mlp: Mlp,
}

impl QNet {
    /// A freshly initialised network.
    #[must_use]
    pub fn new(inputs: usize, hidden: &[usize], rng: &mut Rng) -> Self {
        let mut sizes = vec![inputs];
        sizes.extend_from_slice(hidden);
        sizes.push(ACTIONS.len());
        Self { mlp: Mlp::new(&sizes, Activation::Relu, Activation::Identity, rng) }
    }

    /// Q values for one feature vector.
    #[must_use]
    pub fn q(&self, features: &[f32]) -> Vec<f32> {
        self.mlp.forward(features, 1)
    }

    /// The greedy action's index for one feature vector.
    #[must_use]
    pub fn greedy(&self, features: &[f32]) -> usize {
        argmax(&self.q(features))
    }
}
