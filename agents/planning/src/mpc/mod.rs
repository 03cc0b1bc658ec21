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

mod config;
mod reference;
mod safety;

pub use config::{MpcConfig, Proxemics, Separation};
pub use reference::reference_along;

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
    /// QPs solved this tick, and their constraint rows in all: the tick's work.
    pub qps: (usize, usize),
}

/// What one linearised QP gave.
enum QpStep {
    /// The step δU and the QP's constraint rows.
    Step(Vec<f64>, usize),
    /// clarabel failed.
    Failed,
    /// Solving it would pass the tick's row budget ([`MpcConfig::row_budget`]).
    OverBudget,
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
    /// Whether the robot's last action moved it slower than `SLOW_ROBOT` (this tick's solve).
    slow: bool,
}

/// Speed (px/tick) under which the robot counts as standing for [`Separation::slow_margin`].
pub const SLOW_ROBOT: f64 = 0.5;

/// Everything about a plan's rollout the cost and its linearisation need.
struct Rollout {
    pos: Vec<P2>,
    /// Ticks per MPC step.
    step: usize,
    /// ∂(x, y)/∂U: rows 2j and 2j + 1 are tick j's x and y, one column per decision variable.
    jac: DMatrix<f64>,
}

impl Rollout {
    /// The Jacobian of the centre at tick `j` projected on `dir`: a row of the linearisation.
    fn along(&self, j: usize, dir: P2) -> DVector<f64> {
        let (rx, ry) = (self.jac.row(2 * j), self.jac.row(2 * j + 1));
        (rx * dir.x + ry * dir.y).transpose()
    }

    /// The decision variables that can move tick `j`: the actions of its step and the earlier
    /// ones. Beyond them a row of [`Rollout::along`] is exactly zero.
    fn live(&self, j: usize) -> usize {
        (2 * (j / self.step + 1)).min(self.jac.ncols())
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
        Self { cfg, warm: None, warm_trust: None, slow: false }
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
                // Later steps' actions cannot move this tick: their sensitivities stay exactly
                // zero, so only the first `live` columns are touched (and the Jacobian keeps
                // its zeros beyond them, which the QP's rows and rank-one updates skip).
                let live = 2 * (i + 1);
                for c in 0..live {
                    sx[c] -= v * sin * st[c];
                    sy[c] += v * cos * st[c];
                }
                sx[2 * i] += cos;
                sy[2 * i] += sin;
                st[2 * i + 1] += std::f64::consts::PI / 180.0;
                for c in 0..live {
                    jac[(2 * j, c)] = sx[c];
                    jac[(2 * j + 1, c)] = sy[c];
                }
            }
            s = unicycle_tick(s, v, w);
            pos.push(P2::new(s.x, s.y));
        }
        Rollout { pos, step: k, jac }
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
            let (m, g) =
                if self.slow { (s.margin + s.slow_margin, s.growth + s.slow_growth) } else { (s.margin, s.growth) };
            let margin = s.standing_margin + (m - s.standing_margin) * f;
            margin + g * f * t
        })
    }

    /// A neighbour's mean predicted speed over the horizon, px/tick.
    fn forecast_speed(&self, o: &Prediction) -> f64 {
        let n = o.positions.len().min(self.ticks());
        if n < 2 {
            return 0.0;
        }
        let travelled: f64 = o.positions[..n].windows(2).map(|w| w[0].distance(w[1])).sum();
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
        if d.length_sq() > reach * reach {
            return None;
        }
        // The direction of travel from the forecast itself; a standing neighbour is isotropic.
        let prev = if j == 0 { o.positions.get(1).map(|&b| a - (b - a)) } else { o.positions.get(j - 1).copied() };
        let vel = prev.map_or(P2::new(0.0, 0.0), |b| a - b);
        let (u, moving) =
            if vel.length() > 0.05 { (vel * (1.0 / vel.length()), true) } else { (P2::new(1.0, 0.0), false) };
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
                cost += c.w_track * (q - Self::reference(p, j / k)).length_sq();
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
                    if (q - a).length_sq() < (d0 + SIGMOID_REACH / c.kappa.max(1e-3)).powi(2) {
                        cost += per_tick * sigmoid(c.q_c, c.kappa, q.distance(a), d0).0;
                    }
                    if social && c.separation.is_some() {
                        shortfall[oi] = shortfall[oi].max(d0 + self.gap(j, speeds[oi]) - q.distance(a));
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

    /// One linearised QP around `u`: the step δU, unless clarabel fails or the QP has more than
    /// `room` constraint rows.
    fn qp_step(&self, p: &MpcProblem<'_>, u: &[(f64, f64)], ro: &Rollout, trust: f64, room: usize) -> QpStep {
        let c = &self.cfg;
        let n = 2 * u.len();
        let k = c.step.max(1);
        // Q_c weighs every tick in collision, not every MPC step: with steps of k ticks, a per-step
        // weight would make running through someone for a few ticks cheaper than a detour.
        let per_tick = 1.0;
        let mut hess = DMatrix::<f64>::zeros(n, n);
        let mut grad = DVector::<f64>::zeros(n);
        // Adds w·(gᵀδ)² + lin·gᵀδ to the model, with g = nᵀJ (a 1 × n row).
        // Only the first `live` entries of g can be nonzero (Rollout::live); the rest would add
        // exact zeros, so the update skips them and gives the same bits.
        let add_row = |hess: &mut DMatrix<f64>,
                       grad: &mut DVector<f64>,
                       (g, live): (&DVector<f64>, usize),
                       quad: f64,
                       lin: f64| {
            let g = g.rows(0, live);
            grad.rows_mut(0, live).axpy(lin, &g, 1.0);
            if quad > 0.0 {
                hess.view_mut((0, 0), (live, live)).ger(2.0 * quad, &g, &g, 1.0);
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
            let live = ro.live(j);
            if (j + 1) % k == 0 {
                let e = q - Self::reference(p, j / k);
                // w‖e + Jδ‖² = w‖e‖² + 2w eᵀJδ + w δᵀJᵀJδ, one row per coordinate.
                let gx = ro.along(j, P2::new(1.0, 0.0));
                let gy = ro.along(j, P2::new(0.0, 1.0));
                add_row(&mut hess, &mut grad, (&gx, live), c.w_track, 2.0 * c.w_track * e.x);
                add_row(&mut hess, &mut grad, (&gy, live), c.w_track, 2.0 * c.w_track * e.y);
            }
            let sig_term = |a: P2, d0: f64, hess: &mut DMatrix<f64>, grad: &mut DVector<f64>| {
                if (q - a).length_sq() > (d0 + 12.0 / c.kappa.max(1e-3)).powi(2) {
                    return None;
                }
                let d = q.distance(a);
                if d < 1e-9 {
                    return None;
                }
                let g = ro.along(j, (q - a) * (1.0 / d));
                let (_, df, ddf) = sigmoid(c.q_c, c.kappa, d, d0);
                add_row(hess, grad, (&g, live), 0.5 * per_tick * ddf.max(0.0), per_tick * df);
                Some(d)
            };
            p.map.walls_near(q, 2.0 * p.radius + 30.0 / c.kappa.max(1e-3), &mut near);
            let wall_rows = j.is_multiple_of(c.wall_stride.max(1)) || j + 1 == ro.pos.len();
            for &(_, w) in &near {
                let d = sig_term(w, 2.0 * p.radius, &mut hess, &mut grad);
                let d = d.unwrap_or(q.distance(w));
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
                    let d = q.distance(a);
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
                    add_row(&mut hess, &mut grad, (&g, live), 0.5 * w * pc, -w * pc);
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
        if rows.len() > room {
            return QpStep::OverBudget;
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
            tol_gap_abs: c.qp_tolerance,
            tol_gap_rel: c.qp_tolerance,
            tol_feas: c.qp_tolerance,
            iterative_refinement_enable: c.qp_refine,
            ..DefaultSettings::default()
        };
        let Ok(mut solver) = DefaultSolver::new(&p_mat, &q_full, &a_mat, &b, &[NonnegativeConeT(m)], settings) else {
            return QpStep::Failed;
        };
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                let x = solver.solution.x[..n].to_vec();
                if x.iter().all(|v| v.is_finite()) { QpStep::Step(x, rows.len()) } else { QpStep::Failed }
            }
            _ => QpStep::Failed,
        }
    }

    /// Solves one tick and returns the action to apply, always inside the bounds.
    pub fn solve(&mut self, p: &MpcProblem<'_>) -> MpcOutput {
        self.slow = p.last_action.0.abs() < SLOW_ROBOT;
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
        let mut qps = (0, 0);
        for _ in 0..self.cfg.iterations {
            let ro = self.rollout(p.state, &u, true);
            // The first QP always runs; later ones only while the tick's rows stay in budget.
            let room = match self.cfg.row_budget {
                0 => usize::MAX,
                _ if qps.0 == 0 => usize::MAX,
                budget => budget.saturating_sub(qps.1),
            };
            let delta = match self.qp_step(p, &u, &ro, trust, room) {
                QpStep::Step(delta, rows) => {
                    qps = (qps.0 + 1, qps.1 + rows);
                    delta
                }
                QpStep::OverBudget => break,
                QpStep::Failed => {
                    failed = true;
                    break;
                }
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
            return MpcOutput { action, plan, trajectory: ro.pos, cost, status: MpcStatus::Fallback, qps };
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
            return MpcOutput { action, plan, trajectory: ro.pos, cost, status: MpcStatus::Filtered, qps };
        }
        let ro = self.rollout(p.state, &u, false);
        let cost = self.evaluate(p, &u, &ro).cost;
        self.keep_warm(u.clone(), trust);
        let action = self.closing_guard(p, self.wall_guard(p, u[0]));
        MpcOutput { action, plan: u, trajectory: ro.pos, cost, status: MpcStatus::Solved { accepted }, qps }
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
    P2::new(s.x, s.y).distance(t)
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

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    proptest! {
        /// `qp_step` updates only the first `live` entries of each row: that gives the same bits
        /// as the whole row only while the rest are exact (positive) zeros.
        #[test]
        fn a_ticks_jacobian_row_is_exactly_zero_beyond_its_live_actions(
            theta in -180.0f64..180.0,
            plan in prop::collection::vec((-2.0f64..2.0, -2.0f64..2.0), 10),
        ) {
            let mpc = Mpc::new(MpcConfig::social());
            let ro = mpc.rollout(State { x: 300.0, y: 300.0, theta }, &plan, true);
            for j in 0..ro.pos.len() {
                let live = ro.live(j);
                prop_assert!(live >= 2 && live <= 2 * plan.len());
                for r in [2 * j, 2 * j + 1] {
                    for c in live..ro.jac.ncols() {
                        prop_assert_eq!(ro.jac[(r, c)].to_bits(), 0, "tick {}, row {}, column {}", j, r, c);
                    }
                }
            }
        }
    }
}
