//! Evaluation on test rooms: action error, ADE and FDE per goal, for a model set and for constant velocity.
//!
//! Positions are rolled out through eq. 6 (`sds_planning::predict::rollout`) from the true pose
//! at the sample tick, each predicted action held for `horizon_stride` ticks, and compared with
//! the recorded positions over the `horizon_ticks()` (60) ticks: ADE is the mean distance over
//! those ticks, FDE the distance at the last. Action errors compare the predicted strided
//! actions with the targets (the mean recorded action of each block). Constant velocity keeps
//! the action that led to the sample's pose, as the planner's baseline does. A sample whose goal
//! has no model in the set is predicted by constant velocity in the model column too, as the
//! planner would.

use sds_planning::predict::rollout;
use sds_planning::{GoalKind, State};
use serde::Serialize;

use crate::dataset::Dataset;
use crate::rnn::ModelSet;

/// Errors of one predictor on a set of samples.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Metrics {
    /// Mean absolute error of v_p, px/tick.
    pub mae_vp: f64,
    /// Mean absolute error of v_r, deg/tick.
    pub mae_vr: f64,
    /// Average displacement error, px.
    pub ade: f64,
    /// Final displacement error, px.
    pub fde: f64,
}

/// One table row: a goal (or `all`), the model and the baseline.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalRow {
    /// Goal name, or `all`.
    pub goal: String,
    /// Samples in the row.
    pub samples: usize,
    /// Samples a network predicted (the rest fell back to constant velocity).
    pub predicted: usize,
    /// The model set's errors.
    pub model: Metrics,
    /// Constant velocity's errors.
    pub cv: Metrics,
}

/// The evaluation table, ready to print or serialise.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalTable {
    /// Ticks over which ADE and FDE are measured.
    pub horizon_ticks: usize,
    /// One row per goal with samples, then `all`.
    pub rows: Vec<EvalRow>,
}

#[derive(Debug, Clone, Copy, Default)]
struct Sums {
    n: usize,
    predicted: usize,
    model: [f64; 4],
    cv: [f64; 4],
}

/// Errors of strided `actions` against sample `i`: (|Δv_p|, |Δv_r|, ADE, FDE).
fn errors(data: &Dataset, i: usize, actions: &[(f64, f64)]) -> [f64; 4] {
    let f = data.features;
    let (h, o, ticks) = (f.horizon, f.outputs(), f.horizon_ticks());
    let y = &data.targets[i * o..(i + 1) * o];
    let (mut ev, mut ew) = (0.0, 0.0);
    for (k, &(v, w)) in actions.iter().enumerate().take(h) {
        ev += (v - f64::from(y[k])).abs();
        ew += (w - f64::from(y[h + k])).abs();
    }
    let per_tick: Vec<(f64, f64)> =
        actions.iter().flat_map(|&a| std::iter::repeat_n(a, f.horizon_stride.max(1))).take(ticks).collect();
    let (x, yy, theta) = data.starts[i];
    let pos = rollout(State { x, y: yy, theta }, &per_tick);
    let truth = &data.futures[i * ticks..(i + 1) * ticks];
    let d: Vec<f64> = pos.iter().zip(truth).map(|(p, t)| (p.x - t.0).hypot(p.y - t.1)).collect();
    let ade = d.iter().sum::<f64>() / d.len().max(1) as f64;
    [ev / h.max(1) as f64, ew / h.max(1) as f64, ade, d.last().copied().unwrap_or(0.0)]
}

/// Evaluates `models` and constant velocity on every sample of `data`.
pub fn evaluate(models: &ModelSet, data: &Dataset) -> EvalTable {
    let f = data.features;
    let n = data.len();
    // Network predictions, grouped by the model each goal uses, in batches.
    let mut predicted: Vec<Option<Vec<(f64, f64)>>> = vec![None; n];
    for goal in GoalKind::SOCIAL {
        let Some(model) = models.model_for(goal) else { continue };
        let mf = model.features();
        if mf.base() != f {
            continue;
        }
        let idx: Vec<usize> = (0..n).filter(|&i| data.goals[i] == goal).collect();
        for chunk in idx.chunks(256) {
            let sub = data.select(|i| chunk.binary_search(&i).is_ok());
            let actions = model.predict_actions(&sub.windows_for(mf), sub.len());
            for (k, &i) in chunk.iter().enumerate() {
                predicted[i] = Some(actions[k * mf.horizon..(k + 1) * mf.horizon].to_vec());
            }
        }
    }
    let mut sums = [Sums::default(); 6];
    for (i, pred) in predicted.iter().enumerate() {
        let cv = vec![data.last_actions[i]; f.horizon];
        let e_cv = errors(data, i, &cv);
        let (e_model, hit) = match pred {
            Some(a) => (errors(data, i, a), 1),
            None => (e_cv, 0),
        };
        for slot in data.goals[i].social_index().into_iter().chain([5]) {
            let s = &mut sums[slot];
            s.n += 1;
            s.predicted += hit;
            for k in 0..4 {
                s.model[k] += e_model[k];
                s.cv[k] += e_cv[k];
            }
        }
    }
    let metrics = |v: [f64; 4], n: usize| {
        let n = n.max(1) as f64;
        Metrics { mae_vp: v[0] / n, mae_vr: v[1] / n, ade: v[2] / n, fde: v[3] / n }
    };
    let rows = sums
        .iter()
        .enumerate()
        .filter(|(slot, s)| s.n > 0 || *slot == 5)
        .map(|(slot, s)| EvalRow {
            goal: if slot < 5 { GoalKind::SOCIAL[slot].name().to_string() } else { "all".to_string() },
            samples: s.n,
            predicted: s.predicted,
            model: metrics(s.model, s.n),
            cv: metrics(s.cv, s.n),
        })
        .collect();
    EvalTable { horizon_ticks: f.horizon_ticks(), rows }
}

impl EvalTable {
    /// The table as aligned text (one line per row).
    pub fn to_text(&self) -> String {
        let mut out = format!(
            "{:<10} {:>7} {:>7} | {:>8} {:>8} {:>7} {:>7} | {:>8} {:>8} {:>7} {:>7}\n",
            "goal", "samples", "rnn", "vp mae", "vr mae", "ADE", "FDE", "cv vp", "cv vr", "cv ADE", "cv FDE"
        );
        for r in &self.rows {
            out.push_str(&format!(
                "{:<10} {:>7} {:>7} | {:>8.3} {:>8.3} {:>7.2} {:>7.2} | {:>8.3} {:>8.3} {:>7.2} {:>7.2}\n",
                r.goal,
                r.samples,
                r.predicted,
                r.model.mae_vp,
                r.model.mae_vr,
                r.model.ade,
                r.model.fde,
                r.cv.mae_vp,
                r.cv.mae_vr,
                r.cv.ade,
                r.cv.fde
            ));
        }
        out
    }
}
