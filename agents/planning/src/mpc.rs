//! Model predictive control with the paper's cost (eq. 12-17), solved by sequential convex
//! programming with clarabel.
//!
//! The decision is `T` action pairs, each held for `step` ticks. Each SCP iteration linearises the
//! unicycle rollout around the current plan, takes the tracking term exactly (Gauss-Newton), the
//! sigmoid collision terms to first order plus their convex curvature, adds a trust region and
//! linearised "no closer to the wall than r + margin" half-planes, and solves the QP. A step is
//! kept only when the true cost (plus a heavy penalty on wall violations) goes down.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};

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
    let (sin, cos) = s.theta.to_radians().sin_cos();
    State { x: s.x + v_p * cos, y: s.y + v_p * sin, theta: wrap_degrees(s.theta + v_r) }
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
}

impl Default for MpcConfig {
    fn default() -> Self {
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
        }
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
}

/// Everything about a plan's rollout the cost and its linearisation need.
struct Rollout {
    pos: Vec<P2>,
    /// ∂(x, y)/∂U per tick, row-major 2 × 2T.
    jac: Vec<[Vec<f64>; 2]>,
}

/// Gap beyond the radius, pixels, inside which no action may move the disc closer to a wall.
const WALL_GUARD: f64 = 1.0;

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
        Self { cfg, warm: None }
    }

    /// Forgets the warm start (after a replan or a jump).
    pub fn reset(&mut self) {
        self.warm = None;
    }

    fn ticks(&self) -> usize {
        self.cfg.horizon.max(1) * self.cfg.step.max(1)
    }

    fn rollout(&self, s0: State, u: &[(f64, f64)], with_jac: bool) -> Rollout {
        let n = 2 * u.len();
        let k = self.cfg.step.max(1);
        let mut s = s0;
        // Sensitivities of x, y and θ (radians) to the decision vector.
        let (mut sx, mut sy, mut st) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut pos = Vec::with_capacity(self.ticks());
        let mut jac = Vec::with_capacity(if with_jac { self.ticks() } else { 0 });
        for j in 0..self.ticks() {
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
            }
            s = unicycle_tick(s, v, w);
            pos.push(P2::new(s.x, s.y));
            if with_jac {
                jac.push([sx.clone(), sy.clone()]);
            }
        }
        Rollout { pos, jac }
    }

    fn reference(p: &MpcProblem<'_>, i: usize) -> P2 {
        let r = p.reference;
        r.get(i).or(r.last()).copied().unwrap_or(P2::new(p.state.x, p.state.y))
    }

    fn predicted(o: &Prediction, j: usize) -> Option<P2> {
        o.positions.get(j).or(o.positions.last()).copied()
    }

    /// True cost of a plan and its wall violation (pixels inside `radius + margin`, summed).
    fn evaluate(&self, p: &MpcProblem<'_>, u: &[(f64, f64)], ro: &Rollout) -> (f64, f64) {
        let c = &self.cfg;
        let k = c.step.max(1);
        // Q_c weighs every tick in collision, not every MPC step: with steps of k ticks, a per-step
        // weight would make running through someone for a few ticks cheaper than a detour.
        let per_tick = 1.0;
        let mut cost = 0.0;
        let mut violation = 0.0;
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
            for o in p.others.iter().take(c.max_agents) {
                if let Some(a) = Self::predicted(o, j) {
                    let d0 = p.radius + o.radius;
                    // Beyond d0 + 36/κ the sigmoid is below 1e-15·Q_c: skip the root and the exp.
                    if (q - a).norm2() < (d0 + SIGMOID_REACH / c.kappa.max(1e-3)).powi(2) {
                        cost += per_tick * sigmoid(c.q_c, c.kappa, q.dist(a), d0).0;
                    }
                }
            }
        }
        let mut prev = p.last_action;
        for &(v, w) in u {
            cost += c.w_smooth * ((v - prev.0).powi(2) + (w - prev.1).powi(2)) + c.w_effort * (v * v + w * w);
            prev = (v, w);
        }
        (cost, violation)
    }

    fn merit(&self, p: &MpcProblem<'_>, u: &[(f64, f64)]) -> (f64, f64, Rollout) {
        let ro = self.rollout(p.state, u, false);
        let (cost, violation) = self.evaluate(p, u, &ro);
        (cost + 1e3 * violation, violation, ro)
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
        let mut hess = vec![0.0; n * n];
        let mut grad = vec![0.0; n];
        // Adds w·(gᵀδ)² + lin·gᵀδ to the model, with g = nᵀJ (a 1 × n row).
        let add_row = |hess: &mut [f64], grad: &mut [f64], g: &[f64], quad: f64, lin: f64| {
            for a in 0..n {
                if g[a] == 0.0 {
                    continue;
                }
                grad[a] += lin * g[a];
                if quad > 0.0 {
                    for b in 0..n {
                        hess[a * n + b] += 2.0 * quad * g[a] * g[b];
                    }
                }
            }
        };
        let mut g = vec![0.0; n];
        let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
        let mut near = Vec::new();
        for (j, &q) in ro.pos.iter().enumerate() {
            let [jx, jy] = &ro.jac[j];
            if (j + 1) % k == 0 {
                let e = q - Self::reference(p, j / k);
                // w‖e + Jδ‖² = w‖e‖² + 2w eᵀJδ + w δᵀJᵀJδ, one row per coordinate.
                add_row(&mut hess, &mut grad, jx, c.w_track, 2.0 * c.w_track * e.x);
                add_row(&mut hess, &mut grad, jy, c.w_track, 2.0 * c.w_track * e.y);
            }
            let sig_term = |a: P2, d0: f64, hess: &mut [f64], grad: &mut [f64], g: &mut [f64]| {
                if (q - a).norm2() > (d0 + 12.0 / c.kappa.max(1e-3)).powi(2) {
                    return None;
                }
                let d = q.dist(a);
                if d < 1e-9 {
                    return None;
                }
                let nrm = (q - a) * (1.0 / d);
                for b in 0..n {
                    g[b] = nrm.x * jx[b] + nrm.y * jy[b];
                }
                let (_, df, ddf) = sigmoid(c.q_c, c.kappa, d, d0);
                add_row(hess, grad, g, 0.5 * per_tick * ddf.max(0.0), per_tick * df);
                Some(d)
            };
            p.map.walls_near(q, 2.0 * p.radius + 30.0 / c.kappa.max(1e-3), &mut near);
            for &(_, w) in &near {
                let d = sig_term(w, 2.0 * p.radius, &mut hess, &mut grad, &mut g);
                let d = d.unwrap_or(q.dist(w));
                if d < p.radius + c.wall_margin + 12.0 && d > 1e-9 {
                    let nrm = (q - w) * (1.0 / d);
                    let row: Vec<f64> = (0..n).map(|b| -(nrm.x * jx[b] + nrm.y * jy[b])).collect();
                    // nᵀ(q + Jδ − w) ≥ min(r + m, d): never closer than the margin, nor than now.
                    rows.push((row, d - (p.radius + c.wall_margin).min(d)));
                }
            }
            for o in p.others.iter().take(c.max_agents) {
                if let Some(a) = Self::predicted(o, j) {
                    sig_term(a, p.radius + o.radius, &mut hess, &mut grad, &mut g);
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
                hess[a * n + a] += 2.0 * c.w_smooth;
                if let Some(pi) = prev.2 {
                    let b = 2 * pi + comp;
                    grad[b] -= 2.0 * c.w_smooth * diff;
                    hess[b * n + b] += 2.0 * c.w_smooth;
                    hess[a * n + b] -= 2.0 * c.w_smooth;
                    hess[b * n + a] -= 2.0 * c.w_smooth;
                }
                grad[a] += 2.0 * c.w_effort * x;
                hess[a * n + a] += 2.0 * c.w_effort;
            }
            prev = (v, w, Some(i));
        }
        // A proximal term keeps the model honest where the linearisation is poor.
        for a in 0..n {
            hess[a * n + a] += 1e-3 + 0.05 / trust.max(1e-3);
        }
        let p_mat = upper_csc(&hess, n);
        let flat: Vec<f64> = u.iter().flat_map(|&(v, w)| [v, w]).collect();
        let m = 2 * n + rows.len();
        let mut cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
        let mut b = Vec::with_capacity(m);
        for a in 0..n {
            cols[a].push((2 * a, 1.0));
            cols[a].push((2 * a + 1, -1.0));
            b.push((ACTION_LIMIT - flat[a]).min(trust).max(0.0));
            b.push((ACTION_LIMIT + flat[a]).min(trust).max(0.0));
        }
        for (r, (row, rhs)) in rows.iter().enumerate() {
            for (a, &val) in row.iter().enumerate() {
                if val != 0.0 {
                    cols[a].push((2 * n + r, val));
                }
            }
            b.push(rhs.max(0.0));
        }
        let a_mat = csc_from_columns(m, n, &cols);
        // An SCP step needs no 1e-8 optimality: the model is only first-order accurate anyway.
        let settings = DefaultSettings {
            verbose: false,
            max_iter: 40,
            tol_gap_abs: 1e-6,
            tol_gap_rel: 1e-6,
            tol_feas: 1e-6,
            ..DefaultSettings::default()
        };
        let mut solver = DefaultSolver::new(&p_mat, &grad, &a_mat, &b, &[NonnegativeConeT(m)], settings).ok()?;
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                let x = solver.solution.x.clone();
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
            .map(|(c, m)| (c, (m.0, m.1)))
            .expect("at least the heuristic candidate");
        let initial_violation = best.1;
        let mut trust = self.cfg.trust;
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
            let (m, viol, _) = self.merit(p, &next);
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
        if failed && accepted == 0 && initial_violation > 0.0 {
            let action = self.wall_guard(p, self.fallback(p));
            self.warm = None;
            let plan = vec![action; t];
            let ro = self.rollout(p.state, &plan, false);
            let (cost, _) = self.evaluate(p, &plan, &ro);
            return MpcOutput { action, plan, trajectory: ro.pos, cost, status: MpcStatus::Fallback };
        }
        let ro = self.rollout(p.state, &u, false);
        let (cost, _) = self.evaluate(p, &u, &ro);
        self.warm = Some(u.clone());
        let action = self.wall_guard(p, u[0]);
        MpcOutput { action, plan: u, trajectory: ro.pos, cost, status: MpcStatus::Solved { accepted } }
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

/// The upper triangle of a dense symmetric `n × n` matrix, as clarabel's P.
fn upper_csc(dense: &[f64], n: usize) -> CscMatrix<f64> {
    let cols: Vec<Vec<(usize, f64)>> =
        (0..n).map(|c| (0..=c).map(|r| (r, 0.5 * (dense[r * n + c] + dense[c * n + r]))).collect()).collect();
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

/// Reference points for the MPC steps: from the point of `path` nearest `from` (searching from
/// segment `*cursor` on, so progress never runs backwards), points `spacing` apart along the path,
/// stopping at its end.
pub fn reference_along(path: &[P2], from: P2, cursor: &mut usize, spacing: f64, count: usize) -> Vec<P2> {
    if path.len() < 2 {
        return vec![path.first().copied().unwrap_or(from); count];
    }
    // Project onto segments cursor.. (a short window, so a path that doubles back stays ordered).
    let mut best = (f64::INFINITY, *cursor, 0.0);
    for s in (*cursor).min(path.len() - 2)..(path.len() - 1).min(*cursor + 3) {
        let (a, b) = (path[s], path[s + 1]);
        let ab = b - a;
        let t = if ab.norm2() > 0.0 { ((from - a).dot(ab) / ab.norm2()).clamp(0.0, 1.0) } else { 0.0 };
        let d = (a + ab * t).dist(from);
        if d < best.0 - 1e-9 {
            best = (d, s, t);
        }
    }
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
