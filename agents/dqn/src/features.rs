//! State features: the paper's own state `(p_x, p_y, p_m)` (eq. 18-19), its position scaled and
//! optionally also one-hot per column and row, optionally with the relative positions of the nearest
//! others (the observation-rich variant).

/// Version of the feature layout, stored in checkpoints; bump it when [`features`] changes.
pub const FEATURE_VERSION: u32 = 1;

/// Which features the network sees.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FeatureKind {
    /// The paper's `(p_x, p_y, p_m)`: 3 inputs.
    Own,
    /// Own state plus, for each of the `k` nearest others, `(dx, dy, present)`: `3 + 3k` inputs.
    Rich {
        /// Others described.
        k: usize,
    },
}

/// How features are computed and scaled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeatureSpec {
    /// Own state only, or with neighbours.
    pub kind: FeatureKind,
    /// World width and height in px: `p_x / width`, `p_y / height` lie in `[0, 1]`.
    pub width: f64,
    /// World height in px.
    pub height: f64,
    /// `p_m / pm_scale`: the move count divided by the episode's step budget, in `[0, 1]`.
    pub pm_scale: f64,
    /// Relative positions are divided by this (px) and clamped to `[-1, 1]`.
    pub neighbour_range: f64,
    /// 0: the position as `(p_x / width, p_y / height)`, 2 inputs. `n > 0`: those two and the
    /// same position one-hot over `n` columns and, separately, `n` rows (2 + 2n inputs): the
    /// scaled pair carries the smooth pull of the distance term across the map, the one-hots let
    /// a small network tell apart the cells on either side of a wall, which the pair blurs.
    pub position_cells: usize,
}

impl FeatureSpec {
    /// Number of inputs of the network.
    #[must_use]
    pub fn inputs(&self) -> usize {
        let own = 3 + 2 * self.position_cells;
        match self.kind {
            FeatureKind::Own => own,
            FeatureKind::Rich { k } => own + 3 * k,
        }
    }
}

/// The feature vector for an agent at `me` after `moves` moves, given the others present
/// (`(id, position)`; only used by [`FeatureKind::Rich`], nearest first, ties by id).
#[must_use]
#[expect(
    clippy::cast_possible_truncation,
    clippy::cast_precision_loss,
    clippy::cast_sign_loss,
    reason = "features are f32; bins are clamped to [0, n)"
)]
pub fn features(spec: &FeatureSpec, me: [f64; 2], moves: u64, others: &[(u32, [f64; 2])]) -> Vec<f32> {
    let mut f = Vec::with_capacity(spec.inputs());
    let n = spec.position_cells;
    f.push((me[0] / spec.width) as f32);
    f.push((me[1] / spec.height) as f32);
    if n > 0 {
        for (p, extent) in [(me[0], spec.width), (me[1], spec.height)] {
            // Cells are centred on multiples of extent / n, so grid positions (multiples of the
            // step) sit mid-cell and rounding noise never flips a bin.
            let bin = ((p * n as f64 / extent + 0.5).floor().max(0.0) as usize).min(n - 1);
            f.extend((0..n).map(|i| if i == bin { 1.0 } else { 0.0 }));
        }
    }
    f.push((moves as f64 / spec.pm_scale).min(1.0) as f32);
    if let FeatureKind::Rich { k } = spec.kind {
        let mut near: Vec<(f64, u32, [f64; 2])> =
            others.iter().map(|&(id, p)| ((p[0] - me[0]).hypot(p[1] - me[1]), id, p)).collect();
        near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for i in 0..k {
            match near.get(i) {
                Some(&(_, _, p)) => {
                    f.push(((p[0] - me[0]) / spec.neighbour_range).clamp(-1.0, 1.0) as f32);
                    f.push(((p[1] - me[1]) / spec.neighbour_range).clamp(-1.0, 1.0) as f32);
                    f.push(1.0);
                }
                None => f.extend([0.0, 0.0, 0.0]),
            }
        }
    }
    f
}
