//! Model predictive control with the paper's cost (eq. 12-17), solved by sequential convex
//! programming with clarabel, in two presets: the paper's (`faithful`) and one that keeps
//! personal space (`social`).
//!
//! The decision is `T` action pairs, each held for `step` ticks. Each SCP iteration linearises the
//! unicycle rollout around the current plan (a dense nalgebra Jacobian), takes the tracking term
//! exactly (Gauss-Newton), the sigmoid collision terms to first order plus their convex curvature,
//! adds a trust region and linearised "no closer to the wall than r + margin" half-planes, and
//! solves the QP. A step is kept only when the true cost (plus a heavy penalty on wall
//! violations) goes down.
//!
//! The social preset adds, for every predicted neighbour over the whole horizon, linearised
//! separating half-planes "stay `margin` beyond contact" with one penalised slack per neighbour
//! (so the QP is always feasible and the violation it cannot avoid is as small as possible), an
//! asymmetric proxemic Gaussian cost (wider in the other's direction of travel), stop and
//! reverse plans among the SCP's starts (yielding is a legal action), and a safety filter that
//! replaces a first action leading into contact by the safest of a few held primitives. A
//! closing guard (`closing_gap`; the social preset's, off in the faithful one) is the last step:
//! within that gap of contact the applied action may not move the disc towards anyone, since the
//! core blames a contact onset on whoever's own move closed in more.
//!
//! Ticks follow one another closely, so each starts where the last one ended: its plan is among
//! the SCP's starting plans, as it was or (`warm_shift`) shifted by the tick that has passed, and
//! (`warm_trust`) the SCP may start from the trust region it ended with, whichever start wins;
//! both are off by default (docs/DESIGN.md, "A cheaper tick").

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};
use nalgebra::{DMatrix, DVector};

use crate::geometry::{Obstacles, P2};
use crate::predict::{Prediction, wrap_degrees};

/// A unicycle pose: pixels and degrees.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct State {
    /// x, pixels.
    pub x: f64,
    /// y, pixels.
    pub y: f64,
    /// Heading, degrees counter-clockwise from +x.
    pub theta: f64,
}

/// Bound on both action components (eq. 14).
pub const ACTION_LIMIT: f64 = 2.0;

/// One tick of eq. 6: move along the old heading, then turn.
pub fn unicycle_tick(s: State, v_p: f64, v_r: f64) -> State {
    let ((dx, dy), _) = sds_kernel::unicycle_step(s.theta, v_p, v_r);
    State { x: s.x + dx, y: s.y + dy, theta: wrap_degrees(s.theta + v_r) }
}

/// MPC settings; the defaults are the paper's T = 5, Q_c = 5, κ = 1.
#[derive(Debug, Clone, PartialEq)]
pub struct MpcConfig {
    /// Number of MPC steps T.
    pub horizon: usize,
    /// Ticks per MPC step; each step's action is held for this many ticks.
    pub step: usize,
    /// Collision weight Q_c of J_cs and J_cd.
    pub q_c: f64,
    /// Sigmoid steepness κ, per pixel.
    pub kappa: f64,
    /// Weight of the squared distance (px²) to each step's reference point.
    pub w_track: f64,
    /// Weight of squared changes between consecutive actions.
    pub w_smooth: f64,
    /// Weight of squared actions.
    pub w_effort: f64,
    /// Hard (linearised) minimum wall gap beyond the radius, pixels.
    pub wall_margin: f64,
    /// SCP iterations (QP solves) per tick.
    pub iterations: usize,
    /// Initial trust region per action component.
    pub trust: f64,
    /// At most this many other agents enter the cost (the nearest).
    pub max_agents: usize,
    /// Separation from predicted neighbours as constraints (`None` in the faithful preset).
    pub separation: Option<Separation>,
    /// The personal-space cost (`None` in the faithful preset).
    pub proxemics: Option<Proxemics>,
    /// Replace a first action that leads into contact by the safest held primitive.
    pub safety_filter: bool,
    /// Start the next tick from this tick's plan shifted by the one tick that passes, not from
    /// the plan as it was.
    pub warm_shift: bool,
    /// Start the next tick's SCP with the trust region this tick's ended with (clamped), not
    /// with `trust`.
    pub warm_trust: bool,
    /// Let clarabel rescale (equilibrate) each QP before solving it.
    pub qp_equilibrate: bool,
    /// Ticks between two ticks whose wall half-planes enter the QP (the first tick always
    /// does); the merit still checks the wall margin at every tick.
    pub wall_stride: usize,
    /// Gap beyond contact, pixels, inside which the applied action may not close in on a
    /// neighbour (`Mpc::closing_guard`); 0 turns the guard off.
    pub closing_gap: f64,
    /// The closing guard's gap from someone predicted to stand, pixels (at most `closing_gap`); it
    /// grows linearly to `closing_gap` at a predicted speed of `CLOSING_WALKING` px/tick. A standing person's
    /// forecast is nearly exact, and a full gap against them forbids passing close by.
    pub closing_standing_gap: f64,
    /// When the closing guard steps in, move away from the neighbours it watches (the held speed,
    /// forward or back, that keeps the largest predicted gap over the next `ESCAPE_TICKS`) instead of
    /// only slowing or stopping; the safety filter's primitives must then not close in either.
    pub closing_escape: bool,
}

/// Linearised separating half-planes between the plan and each predicted neighbour.
#[derive(Debug, Clone, PartialEq)]
pub struct Separation {
    /// Gap kept beyond contact at the first tick from someone walking at `walking_speed` or
    /// faster, pixels.
    pub margin: f64,
    /// Gap added by the end of the horizon for such a walker, pixels: forecasts grow less
    /// certain with time.
    pub growth: f64,
    /// Gap kept from someone predicted to stand still, pixels. The margin and its growth cover
    /// forecast error, which scales with how fast the other moves: a standing person's forecast
    /// is nearly exact, and a full margin against one who stands beside a passage leaves no
    /// way through at all.
    pub standing_margin: f64,
    /// Predicted speed (px/tick) from which the full `margin` and `growth` apply; below it they
    /// shrink linearly towards `standing_margin`.
    pub walking_speed: f64,
    /// Cost per pixel of slack, the exact penalty that keeps the QP feasible.
    pub slack_weight: f64,
    /// Ticks between two constrained ticks (the first tick is always constrained).
    pub stride: usize,
    /// A neighbour enters a tick's constraints when its predicted centre is within the required
    /// gap plus this many pixels of the plan there.
    pub range: f64,
}

/// An asymmetric Gaussian around each predicted neighbour (Kirby's proxemic model), wider ahead
/// of where it walks than beside or behind it.
#[derive(Debug, Clone, PartialEq)]
pub struct Proxemics {
    /// Peak cost per constrained tick.
    pub weight: f64,
    /// Standard deviation ahead of the neighbour, pixels.
    pub front: f64,
    /// Beside it.
    pub side: f64,
    /// Behind it.
    pub back: f64,
}

impl Default for MpcConfig {
    fn default() -> Self {
        Self::faithful()
    }
}

impl MpcConfig {
    /// The paper's formulation: T = 5 steps of 12 ticks, Q_c = 5, κ = 1, sigmoid costs only.
    pub fn faithful() -> Self {
        Self {
            horizon: 5,
            step: 12,
            q_c: 5.0,
            kappa: 1.0,
            w_track: 0.003,
            w_smooth: 0.05,
            w_effort: 0.001,
            wall_margin: 2.0,
            iterations: 4,
            trust: 1.0,
            max_agents: 11,
            separation: None,
            proxemics: None,
            safety_filter: false,
            warm_shift: false,
            warm_trust: false,
            qp_equilibrate: true,
            wall_stride: 1,
            closing_gap: 0.0,
            closing_standing_gap: 2.0,
            closing_escape: false,
        }
    }

    /// The personal-space preset: 10 steps of 6 ticks (the predictor's 10-step forecast),
    /// separation constraints, the proxemic cost and the safety filter.
    pub fn social() -> Self {
        Self {
            horizon: 10,
            step: 6,
            // Tuned on the validation rooms (docs/RESULTS.md): 3.3 times the paper's pull along
            // the path, 6 px of gap from a walker growing to 10 px, 2 px from someone standing,
            // a light proxemic cost.
            w_track: 0.01,
            w_smooth: 0.02,
            separation: Some(Separation {
                margin: 6.0,
                growth: 4.0,
                standing_margin: 2.0,
                walking_speed: 1.0,
                slack_weight: 200.0,
                stride: 3,
                range: 30.0,
            }),
            proxemics: Some(Proxemics { weight: 0.5, front: 40.0, side: 24.0, back: 18.0 }),
            safety_filter: true,
            // Chosen for the tick's cost on the validation rooms (docs/RESULTS.md, "A cheaper
            // tick"): wall half-planes on every third tick and no equilibration make each QP
            // smaller and cheaper at no measurable cost. The warm starts across ticks stay off:
            // with three QPs they matched four on the sparser rooms, but on the denser ones they
            // cost 1.5 s to the goal even with four.
            warm_shift: false,
            warm_trust: false,
            qp_equilibrate: false,
            wall_stride: 3,
            // Chosen on validation rooms (docs/RESULTS.md, "The closing guard"): within 2 px of
            // contact with someone walking (0.5 px with someone standing) the applied action may
            // not move towards them, and backs away when that keeps a larger gap than standing.
            closing_gap: 2.0,
            closing_standing_gap: 0.5,
            closing_escape: true,
            ..Self::faithful()
        }
    }

    /// Ticks the plan covers: `horizon · step`.
    pub fn horizon_ticks(&self) -> usize {
        self.horizon.max(1) * self.step.max(1)
    }
}

/// How the tick's action was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MpcStatus {
    /// SCP ran; `accepted` of its QP steps lowered the cost.
    Solved {
        /// QP steps that were kept.
        accepted: usize,
    },
    /// The solver failed and the initial plan was unsafe: brake and turn away.
    Fallback,
    /// The plan's first action led into contact; the safety filter chose a held primitive.
    Filtered,
}

/// The result of one MPC solve.
#[derive(Debug, Clone, PartialEq)]
pub struct MpcOutput {
    /// The action to apply now, `(v_p, v_r)`, inside the bounds.
    pub action: (f64, f64),
    /// The whole planned action sequence, one pair per MPC step.
    pub plan: Vec<(f64, f64)>,
    /// The planned centre positions, one per tick.
    pub trajectory: Vec<P2>,
    /// Objective value of the plan.
    pub cost: f64,
    /// How it was found.
    pub status: MpcStatus,
}

/// The problem of one tick: where the agent is, where it should go, what is around.
#[derive(Debug, Clone, Copy)]
pub struct MpcProblem<'a> {
    /// Current pose.
    pub state: State,
    /// The action applied last tick, for the smoothness term.
    pub last_action: (f64, f64),
    /// The agent's radius.
    pub radius: f64,
    /// Reference point for the end of each MPC step (`horizon` points; the last is repeated if short).
    pub reference: &'a [P2],
    /// The static map (its real walls and bounds feed J_cs and the wall constraints).
    pub map: &'a Obstacles,
    /// Predicted other agents, positions per tick from the next tick on.
    pub others: &'a [Prediction],
}

/// The MPC controller; it keeps the last plan to warm-start the next tick.
#[derive(Debug, Clone)]
pub struct Mpc {
    /// Settings.
    pub cfg: MpcConfig,
    warm: Option<Vec<(f64, f64)>>,
    /// The trust region the last tick's SCP ended with, when [`MpcConfig::warm_trust`] is on.
    warm_trust: Option<f64>,
}

/// Everything about a plan's rollout the cost and its linearisation need.
struct Rollout {
    pos: Vec<P2>,
    /// ∂(x, y)/∂U: rows 2j and 2j + 1 are tick j's x and y, one column per decision variable.
    jac: DMatrix<f64>,
}

impl Rollout {
    /// The Jacobian of the centre at tick `j` projected on `dir`: a row of the linearisation.
    fn along(&self, j: usize, dir: P2) -> DVector<f64> {
        let (rx, ry) = (self.jac.row(2 * j), self.jac.row(2 * j + 1));
        (rx * dir.x + ry * dir.y).transpose()
    }
}

/// The true cost of a plan and what it violates.
struct Merit {
    /// Objective: tracking, collision sigmoids, personal space, smoothness, effort.
    cost: f64,
    /// Pixels inside `radius + wall_margin` of a wall, summed over ticks.
    wall: f64,
    /// Per neighbour, the largest shortfall of the required separation, summed, pixels.
    separation: f64,
}

/// Gap beyond the radius, pixels, inside which no action may move the disc closer to a wall.
const WALL_GUARD: f64 = 1.0;

/// Ticks of a plan the safety filter checks: half a second.
const FILTER_TICKS: usize = 30;

/// Predicted gap beyond contact, pixels, under which the safety filter steps in.
const FILTER_GAP: f64 = 3.0;

/// Displacement per tick (px) below which the closing guard counts the disc as standing: well
/// under the core's own threshold for standing at a contact onset (0.05 px).
const CLOSING_STANDING: f64 = 0.01;

/// Share of its displacement by which a move must point away from a neighbour the closing guard
/// watches: a margin for the line moving with the neighbour during the tick.
const CLOSING_AWAY: f64 = 0.1;

/// Predicted speed (px/tick) from which the closing guard keeps its full gap.
const CLOSING_WALKING: f64 = 1.0;

/// Ticks over which the escaping closing guard compares held speeds: a fifth of a second.
const ESCAPE_TICKS: usize = 12;

/// Bounds on a carried-over trust region, as multiples of [`MpcConfig::trust`].
const WARM_TRUST_MIN: f64 = 0.25;
/// See [`WARM_TRUST_MIN`].
const WARM_TRUST_MAX: f64 = 2.0;

/// κ·(d − d0) beyond which a collision sigmoid counts as zero (e^-36 ≈ 2e-16).
const SIGMOID_REACH: f64 = 36.0;

fn sigmoid(q: f64, kappa: f64, d: f64, d0: f64) -> (f64, f64, f64) {
    // f = q / (1 + e^{κ(d - d0)}); returns f, f', f''.
    let e = (kappa * (d - d0)).clamp(-50.0, 50.0).exp();
    let f = q / (1.0 + e);
    let s = 1.0 / (1.0 + e);
    let df = -q * kappa * e * s * s;
    let ddf = q * kappa * kappa * e * (e - 1.0) * s * s * s;
    (f, df, ddf)
}

impl Mpc {
    /// A controller with no warm start.
    pub fn new(cfg: MpcConfig) -> Self {
        Self { cfg, warm: None, warm_trust: None }
    }

    /// Forgets the warm start (after a replan or a jump).
    pub fn reset(&mut self) {
        self.warm = None;
        self.warm_trust = None;
    }

    /// Keeps `plan` as the next tick's warm start: as it is, or (with
    /// [`MpcConfig::warm_shift`]) moved on by the one tick that will have passed. Each step holds
    /// its action for `step` ticks, so the next tick's step i covers `step − 1` ticks of this
    /// plan's step i and one of step i + 1: their tick-weighted mean.
    fn keep_warm(&mut self, plan: Vec<(f64, f64)>, trust: f64) {
        self.warm = Some(if self.cfg.warm_shift { shift_one_tick(&plan, self.cfg.step) } else { plan });
        if !self.cfg.warm_trust {
            return;
        }
        // Where the last tick's steps were cut back (or grew), the next tick's problem is nearly
        // the same one: start there instead of spending a rejected QP to find it again. Clamped
        // so one bad tick cannot freeze the next, nor one good one overshoot.
        let t0 = self.cfg.trust;
        self.warm_trust = Some(trust.clamp(WARM_TRUST_MIN * t0, WARM_TRUST_MAX * t0));
    }

    fn ticks(&self) -> usize {
        self.cfg.horizon.max(1) * self.cfg.step.max(1)
    }

    fn rollout(&self, s0: State, u: &[(f64, f64)], with_jac: bool) -> Rollout {
        let n = 2 * u.len();
        let k = self.cfg.step.max(1);
        let ticks = self.ticks();
        let mut s = s0;
        // Sensitivities of x, y and θ (radians) to the decision vector.
        let (mut sx, mut sy, mut st) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut pos = Vec::with_capacity(ticks);
        let mut jac = DMatrix::zeros(if with_jac { 2 * ticks } else { 0 }, n);
        for j in 0..ticks {
            let i = (j / k).min(u.len() - 1);
            let (v, w) = u[i];
            if with_jac {
                let (sin, cos) = s.theta.to_radians().sin_cos();
                for c in 0..n {
                    sx[c] -= v * sin * st[c];
                    sy[c] += v * cos * st[c];
                }
                sx[2 * i] += cos;
                sy[2 * i] += sin;
                st[2 * i + 1] += std::f64::consts::PI / 180.0;
                for c in 0..n {
                    jac[(2 * j, c)] = sx[c];
                    jac[(2 * j + 1, c)] = sy[c];
                }
            }
            s = unicycle_tick(s, v, w);
            pos.push(P2::new(s.x, s.y));
        }
        Rollout { pos, jac }
    }

    fn reference(p: &MpcProblem<'_>, i: usize) -> P2 {
        let r = p.reference;
        r.get(i).or(r.last()).copied().unwrap_or(P2::new(p.state.x, p.state.y))
    }

    /// Where `o` is predicted at tick `j`; nowhere past the end of a forecast shorter than the
    /// horizon (the oracle's walker whose run ends and who leaves the world).
    fn predicted(o: &Prediction, j: usize) -> Option<P2> {
        o.positions.get(j).copied()
    }

    /// The separation required at tick `j` beyond the discs' contact distance from a neighbour
    /// whose forecast moves `speed` px/tick on average.
    fn gap(&self, j: usize, speed: f64) -> f64 {
        self.cfg.separation.as_ref().map_or(0.0, |s| {
            let f = if s.walking_speed > 0.0 { (speed / s.walking_speed).clamp(0.0, 1.0) } else { 1.0 };
            let t = j as f64 / self.ticks().saturating_sub(1).max(1) as f64;
            let margin = s.standing_margin + (s.margin - s.standing_margin) * f;
            margin + s.growth * f * t
        })
    }

    /// A neighbour's mean predicted speed over the horizon, px/tick.
    fn forecast_speed(&self, o: &Prediction) -> f64 {
        let n = o.positions.len().min(self.ticks());
        if n < 2 {
            return 0.0;
        }
        let travelled: f64 = o.positions[..n].windows(2).map(|w| w[0].dist(w[1])).sum();
        travelled / (n - 1) as f64
    }

    /// Whether tick `j` carries separation constraints and proxemic costs.
    fn social_tick(&self, j: usize) -> bool {
        let stride = self.cfg.separation.as_ref().map_or(3, |s| s.stride.max(1));
        j.is_multiple_of(stride) || j + 1 == self.ticks()
    }

    /// Ticks between constrained ticks, the weight that makes per-tick sums independent of the stride.
    fn social_stride(&self) -> f64 {
        self.cfg.separation.as_ref().map_or(3, |s| s.stride.max(1)) as f64
    }

    /// The proxemic cost of standing at `q` near neighbour `o` at tick `j`, and its gradient in q.
    fn proxemic(&self, o: &Prediction, j: usize, q: P2) -> Option<(f64, P2)> {
        let px = self.cfg.proxemics.as_ref()?;
        let a = Self::predicted(o, j)?;
        let d = q - a;
        let reach = 3.0 * px.front.max(px.side).max(px.back);
        if d.norm2() > reach * reach {
            return None;
        }
        // The direction of travel from the forecast itself; a standing neighbour is isotropic.
        let prev = if j == 0 { o.positions.get(1).map(|&b| a - (b - a)) } else { o.positions.get(j - 1).copied() };
        let vel = prev.map_or(P2::new(0.0, 0.0), |b| a - b);
        let (u, moving) = if vel.norm() > 0.05 { (vel * (1.0 / vel.norm()), true) } else { (P2::new(1.0, 0.0), false) };
        let perp = P2::new(-u.y, u.x);
        let (dp, ds) = (d.dot(u), d.dot(perp));
        let sp = if !moving {
            px.side
        } else if dp >= 0.0 {
            px.front
        } else {
            px.back
        };
        let phi = 0.5 * (dp * dp / (sp * sp) + ds * ds / (px.side * px.side));
        let c = px.weight * (-phi).exp();
        // ∇φ in q; ∇c = −c ∇φ.
        let grad_phi = u * (dp / (sp * sp)) + perp * (ds / (px.side * px.side));
        Some((c, grad_phi))
    }

    /// True cost of a plan and what it violates.
    fn evaluate(&self, p: &MpcProblem<'_>, u: &[(f64, f64)], ro: &Rollout) -> Merit {
        let c = &self.cfg;
        let k = c.step.max(1);
        // Q_c weighs every tick in collision, not every MPC step: with steps of k ticks, a per-step
        // weight would make running through someone for a few ticks cheaper than a detour.
        let per_tick = 1.0;
        let mut cost = 0.0;
        let mut violation = 0.0;
        let others = &p.others[..p.others.len().min(c.max_agents)];
        let mut shortfall = vec![0.0f64; others.len()];
        let speeds: Vec<f64> = others.iter().map(|o| self.forecast_speed(o)).collect();
        let mut near = Vec::new();
        for (j, &q) in ro.pos.iter().enumerate() {
            if (j + 1) % k == 0 {
                cost += c.w_track * (q - Self::reference(p, j / k)).norm2();
            }
            p.map.walls_near(q, 2.0 * p.radius + 30.0 / c.kappa.max(1e-3), &mut near);
            for &(d, _) in &near {
                cost += per_tick * sigmoid(c.q_c, c.kappa, d, 2.0 * p.radius).0;
                violation += (p.radius + c.wall_margin - d).max(0.0);
            }
            let social = self.social_tick(j);
            for (oi, o) in others.iter().enumerate() {
                if let Some(a) = Self::predicted(o, j) {
                    let d0 = p.radius + o.radius;
                    // Beyond d0 + 36/κ the sigmoid is below 1e-15·Q_c: skip the root and the exp.
                    if (q - a).norm2() < (d0 + SIGMOID_REACH / c.kappa.max(1e-3)).powi(2) {
                        cost += per_tick * sigmoid(c.q_c, c.kappa, q.dist(a), d0).0;
                    }
                    if social && c.separation.is_some() {
                        shortfall[oi] = shortfall[oi].max(d0 + self.gap(j, speeds[oi]) - q.dist(a));
                    }
                }
                if social && let Some((pc, _)) = self.proxemic(o, j, q) {
                    cost += self.social_stride() * pc;
                }
            }
        }
        let mut prev = p.last_action;
        for &(v, w) in u {
            cost += c.w_smooth * ((v - prev.0).powi(2) + (w - prev.1).powi(2)) + c.w_effort * (v * v + w * w);
            prev = (v, w);
        }
        let separation = shortfall.iter().map(|s| s.max(0.0)).sum();
        Merit { cost, wall: violation, separation }
    }

    /// The merit SCP descends: the cost plus exact penalties on wall and separation violations.
    fn merit(&self, p: &MpcProblem<'_>, u: &[(f64, f64)]) -> (f64, f64) {
        let ro = self.rollout(p.state, u, false);
        let m = self.evaluate(p, u, &ro);
        let rho = self.cfg.separation.as_ref().map_or(0.0, |s| s.slack_weight);
        (m.cost + 1e3 * m.wall + rho * m.separation, m.wall)
    }

    /// A plan that turns towards the references and walks, veering by `bias` degrees over the
    /// first two steps; the veering variants give SCP starts on either side of an obstacle, which
    /// a local method cannot find from a plan that runs straight through it.
    fn heuristic(&self, p: &MpcProblem<'_>, bias: f64) -> Vec<(f64, f64)> {
        let target = Self::reference(p, 0);
        let mut s = p.state;
        let k = self.cfg.step.max(1);
        (0..self.cfg.horizon.max(1))
            .map(|i| {
                let t = Self::reference(p, i).max_dist_or(target);
                let veer = if i < 2 { bias } else { 0.0 };
                let bearing = wrap_degrees((t.y - s.y).atan2(t.x - s.x).to_degrees() + veer - s.theta);
                let w = (bearing / k as f64).clamp(-ACTION_LIMIT, ACTION_LIMIT);
                let v = if bearing.abs() < 60.0 { ACTION_LIMIT * (1.0 - bearing.abs() / 60.0) } else { 0.0 };
                let v = v.min(s_dist(s, t) / k as f64);
                for _ in 0..k {
                    s = unicycle_tick(s, v, w);
                }
                (v, w)
            })
            .collect()
    }

    /// One linearised QP around `u`; returns the step δU, or `None` when clarabel fails.
    fn qp_step(&self, p: &MpcProblem<'_>, u: &[(f64, f64)], ro: &Rollout, trust: f64) -> Option<Vec<f64>> {
        let c = &self.cfg;
        let n = 2 * u.len();
        let k = c.step.max(1);
        // Q_c weighs every tick in collision, not every MPC step: with steps of k ticks, a per-step
        // weight would make running through someone for a few ticks cheaper than a detour.
        let per_tick = 1.0;
        let mut hess = DMatrix::<f64>::zeros(n, n);
        let mut grad = DVector::<f64>::zeros(n);
        // Adds w·(gᵀδ)² + lin·gᵀδ to the model, with g = nᵀJ (a 1 × n row).
        let add_row = |hess: &mut DMatrix<f64>, grad: &mut DVector<f64>, g: &DVector<f64>, quad: f64, lin: f64| {
            grad.axpy(lin, g, 1.0);
            if quad > 0.0 {
                hess.ger(2.0 * quad, g, g, 1.0);
            }
        };
        // Constraint rows gᵀδ − slack ≤ rhs, with the slack's index for separation rows.
        let mut rows: Vec<(DVector<f64>, f64, Option<usize>)> = Vec::new();
        let others = &p.others[..p.others.len().min(c.max_agents)];
        let mut slack_of: Vec<Option<usize>> = vec![None; others.len()];
        let speeds: Vec<f64> = others.iter().map(|o| self.forecast_speed(o)).collect();
        let mut slacks = 0;
        let mut near = Vec::new();
        for (j, &q) in ro.pos.iter().enumerate() {
            if (j + 1) % k == 0 {
                let e = q - Self::reference(p, j / k);
                // w‖e + Jδ‖² = w‖e‖² + 2w eᵀJδ + w δᵀJᵀJδ, one row per coordinate.
                add_row(&mut hess, &mut grad, &ro.along(j, P2::new(1.0, 0.0)), c.w_track, 2.0 * c.w_track * e.x);
                add_row(&mut hess, &mut grad, &ro.along(j, P2::new(0.0, 1.0)), c.w_track, 2.0 * c.w_track * e.y);
            }
            let sig_term = |a: P2, d0: f64, hess: &mut DMatrix<f64>, grad: &mut DVector<f64>| {
                if (q - a).norm2() > (d0 + 12.0 / c.kappa.max(1e-3)).powi(2) {
                    return None;
                }
                let d = q.dist(a);
                if d < 1e-9 {
                    return None;
                }
                let g = ro.along(j, (q - a) * (1.0 / d));
                let (_, df, ddf) = sigmoid(c.q_c, c.kappa, d, d0);
                add_row(hess, grad, &g, 0.5 * per_tick * ddf.max(0.0), per_tick * df);
                Some(d)
            };
            p.map.walls_near(q, 2.0 * p.radius + 30.0 / c.kappa.max(1e-3), &mut near);
            let wall_rows = j.is_multiple_of(c.wall_stride.max(1)) || j + 1 == ro.pos.len();
            for &(_, w) in &near {
                let d = sig_term(w, 2.0 * p.radius, &mut hess, &mut grad);
                let d = d.unwrap_or(q.dist(w));
                if wall_rows && d < p.radius + c.wall_margin + 12.0 && d > 1e-9 {
                    let row = -ro.along(j, (q - w) * (1.0 / d));
                    // nᵀ(q + Jδ − w) ≥ min(r + m, d): never closer than the margin, nor than now.
                    rows.push((row, d - (p.radius + c.wall_margin).min(d), None));
                }
            }
            let social = self.social_tick(j);
            for (oi, o) in others.iter().enumerate() {
                let Some(a) = Self::predicted(o, j) else { continue };
                sig_term(a, p.radius + o.radius, &mut hess, &mut grad);
                if !social {
                    continue;
                }
                if let Some(sep) = &c.separation {
                    let need = p.radius + o.radius + self.gap(j, speeds[oi]);
                    let d = q.dist(a);
                    if d < need + sep.range {
                        // Linearised about the plan: nᵀ(q + Jδ − a) ≥ need − s, n from them to us.
                        // Coincident centres have no normal: push along our heading's normal.
                        let nrm = if d > 1e-6 {
                            (q - a) * (1.0 / d)
                        } else {
                            let t = p.state.theta.to_radians();
                            P2::new(-t.sin(), t.cos())
                        };
                        let slack = *slack_of[oi].get_or_insert_with(|| {
                            slacks += 1;
                            slacks - 1
                        });
                        rows.push((-ro.along(j, nrm), d - need, Some(slack)));
                    }
                }
                if let Some((pc, gphi)) = self.proxemic(o, j, q) {
                    // c(q + Jδ) ≈ c − c∇φᵀJδ + ½ c (∇φᵀJδ)²: the convex (Gauss-Newton) part of the Hessian.
                    let g = ro.along(j, gphi);
                    let w = self.social_stride();
                    add_row(&mut hess, &mut grad, &g, 0.5 * w * pc, -w * pc);
                }
            }
        }
        let mut prev = (p.last_action.0, p.last_action.1, None::<usize>);
        for (i, &(v, w)) in u.iter().enumerate() {
            for (comp, (x, xp)) in [(v, prev.0), (w, prev.1)].into_iter().enumerate() {
                let a = 2 * i + comp;
                // w_s (x + δa − xp − δb)², with δb the previous step's component when it is a variable.
                let diff = x - xp;
                grad[a] += 2.0 * c.w_smooth * diff;
                hess[(a, a)] += 2.0 * c.w_smooth;
                if let Some(pi) = prev.2 {
                    let b = 2 * pi + comp;
                    grad[b] -= 2.0 * c.w_smooth * diff;
                    hess[(b, b)] += 2.0 * c.w_smooth;
                    hess[(a, b)] -= 2.0 * c.w_smooth;
                    hess[(b, a)] -= 2.0 * c.w_smooth;
                }
                grad[a] += 2.0 * c.w_effort * x;
                hess[(a, a)] += 2.0 * c.w_effort;
            }
            prev = (v, w, Some(i));
        }
        // A proximal term keeps the model honest where the linearisation is poor.
        for a in 0..n {
            hess[(a, a)] += 1e-3 + 0.05 / trust.max(1e-3);
        }
        // Variables: δ (n), then one slack per constrained neighbour, priced linearly.
        let nv = n + slacks;
        let rho = c.separation.as_ref().map_or(0.0, |s| s.slack_weight);
        let mut p_full = DMatrix::<f64>::zeros(nv, nv);
        p_full.view_mut((0, 0), (n, n)).copy_from(&hess);
        for a in n..nv {
            // A whisker of curvature keeps the slack block strictly convex.
            p_full[(a, a)] = 1e-6;
        }
        let mut q_full = vec![0.0; nv];
        q_full[..n].copy_from_slice(grad.as_slice());
        q_full[n..].fill(rho);
        let p_mat = upper_csc(&p_full);
        let flat: Vec<f64> = u.iter().flat_map(|&(v, w)| [v, w]).collect();
        let m = 2 * n + rows.len() + slacks;
        let mut cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); nv];
        let mut b = Vec::with_capacity(m);
        for a in 0..n {
            cols[a].push((2 * a, 1.0));
            cols[a].push((2 * a + 1, -1.0));
            b.push((ACTION_LIMIT - flat[a]).min(trust).max(0.0));
            b.push((ACTION_LIMIT + flat[a]).min(trust).max(0.0));
        }
        for (r, (row, rhs, slack)) in rows.iter().enumerate() {
            for (a, &val) in row.iter().enumerate() {
                if val != 0.0 {
                    cols[a].push((2 * n + r, val));
                }
            }
            match slack {
                // −nᵀJδ − s ≤ d − need: the slack buys what the half-plane cannot give.
                Some(sl) => {
                    cols[n + sl].push((2 * n + r, -1.0));
                    b.push(*rhs);
                }
                None => b.push(rhs.max(0.0)),
            }
        }
        for sl in 0..slacks {
            cols[n + sl].push((2 * n + rows.len() + sl, -1.0));
            b.push(0.0);
        }
        let a_mat = csc_from_columns(m, nv, &cols);
        // An SCP step needs no 1e-8 optimality: the model is only first-order accurate anyway.
        let settings = DefaultSettings {
            verbose: false,
            max_iter: 40,
            equilibrate_enable: c.qp_equilibrate,
            tol_gap_abs: 1e-6,
            tol_gap_rel: 1e-6,
            tol_feas: 1e-6,
            ..DefaultSettings::default()
        };
        let mut solver = DefaultSolver::new(&p_mat, &q_full, &a_mat, &b, &[NonnegativeConeT(m)], settings).ok()?;
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                let x = solver.solution.x[..n].to_vec();
                x.iter().all(|v| v.is_finite()).then_some(x)
            }
            _ => None,
        }
    }

    /// Solves one tick and returns the action to apply, always inside the bounds.
    pub fn solve(&mut self, p: &MpcProblem<'_>) -> MpcOutput {
        let t = self.cfg.horizon.max(1);
        let clamp = |(v, w): (f64, f64)| {
            let f = |x: f64| if x.is_finite() { x.clamp(-ACTION_LIMIT, ACTION_LIMIT) } else { 0.0 };
            (f(v), f(w))
        };
        let mut candidates: Vec<Vec<(f64, f64)>> =
            [0.0, 35.0, -35.0, 70.0, -70.0].into_iter().map(|b| self.heuristic(p, b)).collect();
        if self.cfg.separation.is_some() {
            // Yielding is a plan too: SCP cannot find "wait" from plans that all walk on.
            let walk = &candidates[0];
            let half: Vec<(f64, f64)> = walk.iter().map(|&(v, w)| (0.5 * v, w)).collect();
            candidates.extend([half, vec![(0.0, 0.0); t], vec![(-1.0, 0.0); t]]);
        }
        if let Some(w) = self.warm.take().filter(|w| w.len() == t) {
            candidates.push(w);
        }
        let (mut u, mut best) = candidates
            .into_iter()
            .map(|c| {
                let c: Vec<(f64, f64)> = c.into_iter().map(clamp).collect();
                let m = self.merit(p, &c);
                (c, m)
            })
            .min_by(|a, b| a.1.0.total_cmp(&b.1.0))
            .expect("at least the heuristic candidate");
        let initial_violation = best.1;
        let mut trust = self.warm_trust.take().unwrap_or(self.cfg.trust);
        let mut accepted = 0;
        let mut failed = false;
        for _ in 0..self.cfg.iterations {
            let ro = self.rollout(p.state, &u, true);
            let Some(delta) = self.qp_step(p, &u, &ro, trust) else {
                failed = true;
                break;
            };
            let next: Vec<(f64, f64)> =
                u.iter().enumerate().map(|(i, &(v, w))| clamp((v + delta[2 * i], w + delta[2 * i + 1]))).collect();
            let (m, viol) = self.merit(p, &next);
            if m < best.0 {
                // Converged: another QP would buy less than a millionth of the cost.
                let converged = best.0 - m < 1e-6 * best.0.abs().max(1.0);
                u = next;
                best = (m, viol);
                accepted += 1;
                trust = (trust * 1.5).min(2.0 * ACTION_LIMIT);
                if converged {
                    break;
                }
            } else {
                trust *= 0.4;
                if trust < 1e-3 {
                    break;
                }
            }
        }
        // A failed solve alone is no reason to brake: the starting plan may be perfectly safe.
        if failed && accepted == 0 && initial_violation > 0.0 && !self.cfg.safety_filter {
            let action = self.closing_guard(p, self.wall_guard(p, self.fallback(p)));
            self.reset();
            let plan = vec![action; t];
            let ro = self.rollout(p.state, &plan, false);
            let cost = self.evaluate(p, &plan, &ro).cost;
            return MpcOutput { action, plan, trajectory: ro.pos, cost, status: MpcStatus::Fallback };
        }
        if self.cfg.safety_filter
            && let Some(action) = self.filter(p, &u)
        {
            // The plan is kept as the next warm start: the filter overrides one tick at a time.
            let action = self.closing_guard(p, self.wall_guard(p, action));
            self.keep_warm(u, trust);
            let plan = vec![action; t];
            let ro = self.rollout(p.state, &plan, false);
            let cost = self.evaluate(p, &plan, &ro).cost;
            return MpcOutput { action, plan, trajectory: ro.pos, cost, status: MpcStatus::Filtered };
        }
        let ro = self.rollout(p.state, &u, false);
        let cost = self.evaluate(p, &u, &ro).cost;
        self.keep_warm(u.clone(), trust);
        let action = self.closing_guard(p, self.wall_guard(p, u[0]));
        MpcOutput { action, plan: u, trajectory: ro.pos, cost, status: MpcStatus::Solved { accepted } }
    }

    /// The smallest predicted gap beyond contact over the first [`FILTER_TICKS`] ticks of a plan,
    /// and whether the plan stays clear of the walls (never closer than the radius plus
    /// [`WALL_GUARD`], unless it starts closer and does not close in).
    fn clearance(&self, p: &MpcProblem<'_>, plan: &[(f64, f64)]) -> (f64, bool) {
        let k = self.cfg.step.max(1);
        let mut s = p.state;
        let mut gap = f64::INFINITY;
        let mut wall_ok = true;
        let mut wall_now = p.map.nearest_wall(P2::new(s.x, s.y)).0;
        for j in 0..FILTER_TICKS {
            let (v, w) = plan[(j / k).min(plan.len() - 1)];
            s = unicycle_tick(s, v, w);
            let q = P2::new(s.x, s.y);
            let wall = p.map.nearest_wall(q).0;
            if wall < p.radius + WALL_GUARD && wall < wall_now - 1e-9 {
                wall_ok = false;
            }
            wall_now = wall;
            for o in p.others.iter().take(self.cfg.max_agents) {
                if let Some(a) = Self::predicted(o, j) {
                    gap = gap.min(q.dist(a) - p.radius - o.radius);
                }
            }
        }
        (gap, wall_ok)
    }

    /// The safety filter: when the plan's first half-second runs within [`FILTER_GAP`] of a
    /// predicted neighbour, the held primitive (a speed from full reverse to full ahead, turning
    /// either way or not) with the largest predicted gap, if it beats the plan's.
    fn filter(&self, p: &MpcProblem<'_>, plan: &[(f64, f64)]) -> Option<(f64, f64)> {
        let (gap, wall_ok) = self.clearance(p, plan);
        if gap >= FILTER_GAP && wall_ok {
            return None;
        }
        let first = plan[0];
        let mut best: Option<((f64, f64), f64, f64)> = None;
        for v in [0.0, -1.0, 1.0, -2.0, 2.0] {
            for w in [0.0, -ACTION_LIMIT, ACTION_LIMIT] {
                let (g, ok) = self.clearance(p, &[(v, w)]);
                if !ok {
                    continue;
                }
                // With the escaping guard, a primitive that closes in now is no way out.
                let watched = self.cfg.closing_gap > 0.0 && self.cfg.closing_escape;
                if watched && !self.closing_ok(p, v, w) {
                    continue;
                }
                // Clearance beyond the threshold buys nothing more; then stay close to the plan.
                let score = g.min(FILTER_GAP);
                let near = (v - first.0).abs() + (w - first.1).abs();
                if best.is_none_or(|(_, bs, bn)| score > bs + 1e-9 || (score > bs - 1e-9 && near < bn)) {
                    best = Some(((v, w), score, near));
                }
            }
        }
        let ((v, w), score, _) = best?;
        (score > gap.min(FILTER_GAP) + 1e-9 || !wall_ok).then_some((v, w))
    }

    /// The last line of defence: an action whose first tick would bring the disc within
    /// [`WALL_GUARD`] of a wall, and closer than it is now, keeps its turn but does not move.
    /// The merit trades wall margin against the rest of the horizon, so without this a plan that
    /// skims the wall now and veers off later can still win; standing still never closes a gap.
    fn wall_guard(&self, p: &MpcProblem<'_>, (v, w): (f64, f64)) -> (f64, f64) {
        let now = p.map.nearest_wall(P2::new(p.state.x, p.state.y)).0;
        let s = unicycle_tick(p.state, v, w);
        let next = p.map.nearest_wall(P2::new(s.x, s.y)).0;
        if next < p.radius + WALL_GUARD && next < now { (0.0, w) } else { (v, w) }
    }

    /// Whether moving by `v` this tick keeps clear of closing in on anyone within
    /// [`MpcConfig::closing_gap`] of contact: the tick's displacement must point away from each
    /// such neighbour (where they are predicted next tick, and where they are now), along the line
    /// from where the tick ends. At a contact onset the core blames whoever's own displacement
    /// closed in more along that line (`contact_blame`), so a disc that moves away from everyone
    /// it could touch, or stands, is never the one at fault.
    fn closing_ok(&self, p: &MpcProblem<'_>, v: f64, w: f64) -> bool {
        let me0 = P2::new(p.state.x, p.state.y);
        let s = unicycle_tick(p.state, v, w);
        let me1 = P2::new(s.x, s.y);
        let m = me1 - me0;
        if m.norm() < CLOSING_STANDING {
            return true;
        }
        for o in p.others.iter().take(self.cfg.max_agents) {
            let Some(&next) = o.positions.first() else { continue };
            // Where they are now: the forecast's first step taken back.
            let now = o.positions.get(1).map_or(next, |&after| next - (after - next));
            let speed = (next - now).norm();
            let gap = self.cfg.closing_standing_gap.min(self.cfg.closing_gap);
            let gap = gap + (self.cfg.closing_gap - gap) * (speed / CLOSING_WALKING).min(1.0);
            let reach = p.radius + o.radius + gap;
            for a in [next, now] {
                let line = a - me1;
                let d = line.norm();
                if d < reach && (d < 1e-9 || m.dot(line) / d > -CLOSING_AWAY * m.norm()) {
                    return false;
                }
            }
        }
        true
    }

    /// The guard against closing in: an action that would move the disc towards a neighbour
    /// within [`MpcConfig::closing_gap`] of contact is slowed to half, and if that still closes
    /// in, to a stop (its turn is kept). Off when the gap is 0.
    fn closing_guard(&self, p: &MpcProblem<'_>, (v, w): (f64, f64)) -> (f64, f64) {
        if self.cfg.closing_gap <= 0.0 || self.closing_ok(p, v, w) {
            return (v, w);
        }
        if self.closing_ok(p, 0.5 * v, w) {
            return (0.5 * v, w);
        }
        if !self.cfg.closing_escape {
            return (0.0, w);
        }
        // Standing is never at fault, but someone walking in still touches: of the held speeds
        // that move away from everyone watched (and not onto a wall), the one that keeps the
        // largest predicted gap over the next ticks, if it beats standing's.
        let gap = |v: f64| self.short_clearance(p, v, w);
        let mut best = (0.0, gap(0.0));
        for cand in [-2.0, -1.0, 1.0, 2.0] {
            if self.closing_ok(p, cand, w) && self.wall_guard(p, (cand, w)).0 == cand {
                let g = gap(cand);
                if g > best.1 + 1e-9 {
                    best = (cand, g);
                }
            }
        }
        (best.0, w)
    }

    /// The smallest predicted gap beyond contact over the next [`ESCAPE_TICKS`] ticks, holding
    /// `(v, w)`.
    fn short_clearance(&self, p: &MpcProblem<'_>, v: f64, w: f64) -> f64 {
        let mut s = p.state;
        let mut gap = f64::INFINITY;
        for j in 0..ESCAPE_TICKS {
            s = unicycle_tick(s, v, w);
            let q = P2::new(s.x, s.y);
            for o in p.others.iter().take(self.cfg.max_agents) {
                if let Some(a) = Self::predicted(o, j) {
                    gap = gap.min(q.dist(a) - p.radius - o.radius);
                }
            }
        }
        gap
    }

    /// Brake and turn away from the nearest wall or agent.
    pub fn fallback(&self, p: &MpcProblem<'_>) -> (f64, f64) {
        let me = P2::new(p.state.x, p.state.y);
        let (mut d, mut away_from) = p.map.nearest_wall(me);
        for o in p.others {
            if let Some(&a) = o.positions.first() {
                let gap = me.dist(a) - o.radius;
                if gap < d {
                    d = gap;
                    away_from = a;
                }
            }
        }
        let away = me - away_from;
        if away.norm() < 1e-9 {
            return (0.0, ACTION_LIMIT);
        }
        let turn = wrap_degrees(away.y.atan2(away.x).to_degrees() - p.state.theta);
        // Backing off is safe only when the threat is ahead; otherwise just stop.
        let v = if turn.abs() > 90.0 && d < p.radius + self.cfg.wall_margin + 2.0 { -0.5 } else { 0.0 };
        (v, turn.clamp(-ACTION_LIMIT, ACTION_LIMIT))
    }
}

/// `plan` (one action per step of `step` ticks) as seen one tick later: each step's action is
/// the tick-weighted mean of the `step − 1` ticks left of it and the first tick of the next
/// step; the last step repeats.
pub fn shift_one_tick(plan: &[(f64, f64)], step: usize) -> Vec<(f64, f64)> {
    let k = step.max(1) as f64;
    let last = plan.len().saturating_sub(1);
    (0..plan.len())
        .map(|i| {
            let (a, b) = (plan[i], plan[(i + 1).min(last)]);
            (a.0 + (b.0 - a.0) / k, a.1 + (b.1 - a.1) / k)
        })
        .collect()
}

trait MaxDistOr {
    fn max_dist_or(self, other: P2) -> P2;
}

impl MaxDistOr for P2 {
    fn max_dist_or(self, other: P2) -> P2 {
        if self.is_finite() { self } else { other }
    }
}

fn s_dist(s: State, t: P2) -> f64 {
    P2::new(s.x, s.y).dist(t)
}

/// The upper triangle of a dense symmetric matrix, as clarabel's P.
fn upper_csc(dense: &DMatrix<f64>) -> CscMatrix<f64> {
    let n = dense.nrows();
    let cols: Vec<Vec<(usize, f64)>> =
        (0..n).map(|c| (0..=c).map(|r| (r, 0.5 * (dense[(r, c)] + dense[(c, r)]))).collect()).collect();
    csc_from_columns(n, n, &cols)
}

fn csc_from_columns(m: usize, n: usize, cols: &[Vec<(usize, f64)>]) -> CscMatrix<f64> {
    let mut colptr = Vec::with_capacity(n + 1);
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    colptr.push(0);
    for col in cols {
        let mut col = col.clone();
        col.sort_by_key(|&(r, _)| r);
        for (r, v) in col {
            rowval.push(r);
            nzval.push(v);
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(m, n, colptr, rowval, nzval)
}

/// Pixels within which a later path segment counts as close as the nearest one.
const PROJECTION_TIE: f64 = 2.0;

/// Reference points for the MPC steps: from the point of `path` nearest `from` (searching from
/// segment `*cursor` on, so progress never runs backwards), points `spacing` apart along the path,
/// stopping at its end.
pub fn reference_along(path: &[P2], from: P2, cursor: &mut usize, spacing: f64, count: usize) -> Vec<P2> {
    if path.len() < 2 {
        return vec![path.first().copied().unwrap_or(from); count];
    }
    // Project onto segments cursor.. (a short window, so a path that doubles back stays ordered).
    let projections: Vec<(f64, usize, f64)> = ((*cursor).min(path.len() - 2)..(path.len() - 1).min(*cursor + 3))
        .map(|s| {
            let (a, b) = (path[s], path[s + 1]);
            let ab = b - a;
            let t = if ab.norm2() > 0.0 { ((from - a).dot(ab) / ab.norm2()).clamp(0.0, 1.0) } else { 0.0 };
            ((a + ab * t).dist(from), s, t)
        })
        .collect();
    let nearest = projections.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
    // Of the segments (nearly) as close as the nearest, the latest: at a waypoint where the path
    // turns back, the first segment's projection would put the first reference where the agent
    // already stands, and a plan that waits there one step is found again every tick.
    let best =
        projections.iter().rev().find(|p| p.0 <= nearest + PROJECTION_TIE).copied().unwrap_or((nearest, *cursor, 0.0));
    *cursor = best.1;
    let (mut seg, mut t) = (best.1, best.2);
    let mut out = Vec::with_capacity(count);
    for _ in 0..count {
        let mut left = spacing;
        loop {
            let (a, b) = (path[seg], path[seg + 1]);
            let len = a.dist(b);
            let rest = len * (1.0 - t);
            if left <= rest || seg + 2 >= path.len() {
                t = if len > 0.0 { (t + left / len).min(1.0) } else { 1.0 };
                break;
            }
            left -= rest;
            seg += 1;
            t = 0.0;
        }
        out.push(path[seg] + (path[seg + 1] - path[seg]) * t);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Neighbours who stand where they are for the whole horizon.
    fn standing(at: &[P2], ticks: usize) -> Vec<Prediction> {
        at.iter()
            .enumerate()
            .map(|(i, &a)| Prediction {
                id: i as u32,
                radius: 10.0,
                actions: vec![(0.0, 0.0); ticks],
                positions: vec![a; ticks],
            })
            .collect()
    }

    fn guarded(gap: f64, escape: bool, at: &[P2], action: (f64, f64)) -> (f64, f64) {
        let cfg =
            MpcConfig { closing_gap: gap, closing_standing_gap: 2.0, closing_escape: escape, ..MpcConfig::social() };
        let mpc = Mpc::new(cfg);
        let map = Obstacles::new(1000.0, 1000.0, Vec::new(), 15.0);
        let others = standing(at, mpc.cfg.horizon_ticks());
        let reference = [P2::new(600.0, 500.0)];
        let p = MpcProblem {
            state: State { x: 500.0, y: 500.0, theta: 0.0 },
            last_action: (0.0, 0.0),
            radius: 10.0,
            reference: &reference,
            map: &map,
            others: &others,
        };
        mpc.closing_guard(&p, action)
    }

    #[test]
    fn the_closing_guard_stops_a_disc_driving_at_someone_within_its_gap() {
        let ahead = [P2::new(521.5, 500.0)];
        assert_eq!(guarded(2.0, false, &ahead, (2.0, 1.0)), (0.0, 1.0));
        // Off, or with the neighbour beyond the gap, the action stands.
        assert_eq!(guarded(0.0, false, &ahead, (2.0, 1.0)), (2.0, 1.0));
        assert_eq!(guarded(2.0, false, &[P2::new(530.0, 500.0)], (2.0, 1.0)), (2.0, 1.0));
        // Moving away from someone close behind is no closing in.
        assert_eq!(guarded(2.0, false, &[P2::new(478.5, 500.0)], (2.0, 1.0)), (2.0, 1.0));
    }

    #[test]
    fn someone_standing_may_be_passed_closer_than_someone_walking() {
        let ahead = [P2::new(521.5, 500.0)];
        // Half a pixel per tick towards them ends 21 px from their centre: inside the 2 px gap,
        // outside a standing gap of 0.5 px.
        assert_eq!(guarded(2.0, false, &ahead, (0.5, 0.0)), (0.0, 0.0));
        let mpc = Mpc::new(MpcConfig {
            closing_gap: 2.0,
            closing_standing_gap: 0.5,
            closing_escape: false,
            ..MpcConfig::social()
        });
        let map = Obstacles::new(1000.0, 1000.0, Vec::new(), 15.0);
        let reference = [P2::new(600.0, 500.0)];
        let still = standing(&ahead, mpc.cfg.horizon_ticks());
        // The same neighbour walking at 1 px/tick across the robot's heading keeps the full gap.
        let walking: Vec<Prediction> = still
            .iter()
            .map(|o| Prediction {
                positions: (1..=60).map(|j| P2::new(521.5, 500.0 + j as f64)).collect(),
                ..o.clone()
            })
            .collect();
        for (others, want) in [(&still, (0.5, 0.0)), (&walking, (0.0, 0.0))] {
            let p = MpcProblem {
                state: State { x: 500.0, y: 500.0, theta: 0.0 },
                last_action: (0.0, 0.0),
                radius: 10.0,
                reference: &reference,
                map: &map,
                others,
            };
            assert_eq!(mpc.closing_guard(&p, (0.5, 0.0)), want);
        }
    }

    #[test]
    fn the_escaping_guard_backs_away_unless_someone_is_behind_too() {
        let (v, _) = guarded(2.0, true, &[P2::new(521.5, 500.0)], (2.0, 0.0));
        assert!(v < 0.0, "backs away, not {v}");
        let both = [P2::new(521.5, 500.0), P2::new(478.5, 500.0)];
        assert_eq!(guarded(2.0, true, &both, (2.0, 0.0)), (0.0, 0.0));
    }
}
