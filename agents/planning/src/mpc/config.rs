//! The MPC's settings and its two presets: the paper's (`faithful`) and the personal-space one
//! (`social`).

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
    /// Let clarabel refine each KKT solve iteratively (to 1e-13) against the regularisation it
    /// adds; without it every interior-point step solves the regularised system as factored.
    pub qp_refine: bool,
    /// clarabel's duality-gap (absolute and relative) and feasibility tolerance for each QP.
    pub qp_tolerance: f64,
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
    /// Constraint rows (separation and wall half-planes) the SCP may solve in one tick, summed
    /// over its QPs; a QP that would pass it is not solved, though the first always is (0: no
    /// budget). A QP's cost grows with its rows, and in a jam with a dozen neighbours within
    /// reach four of them passed the 500 M fuel budget of a planning tick.
    pub row_budget: usize,
    /// The safety filter steps in at the separation's own gap from a neighbour (the standing
    /// margin from someone standing) where that is under its 3 px, instead of at 3 px from
    /// everyone: otherwise it forbids passing someone standing as close as the QP allows.
    pub filter_margins: bool,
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
    /// Gap added to `margin` while the robot itself moves slower than
    /// [`SLOW_ROBOT`](crate::mpc::SLOW_ROBOT) px/tick (its last action): a robot that stands has
    /// to turn before it can dodge, so it may want to step off a walker's line sooner. 0 in both
    /// presets; on validation rooms 3 px here and in `slow_growth` changed nothing beyond noise
    /// (docs/RESULTS.md, "Sixteenth round").
    pub slow_margin: f64,
    /// Gap added to `growth` while the robot moves that slowly.
    pub slow_growth: f64,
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
            qp_refine: true,
            qp_tolerance: 1e-6,
            wall_stride: 1,
            closing_gap: 0.0,
            closing_standing_gap: 2.0,
            closing_escape: false,
            row_budget: 0,
            filter_margins: false,
        }
    }

    /// The personal-space preset: 10 steps of 6 ticks (the predictor's 10-step forecast),
    /// separation constraints, the proxemic cost and the safety filter.
    pub fn social() -> Self {
        Self {
            horizon: 10,
            step: 6,
            // Tuned on the validation rooms (docs/RESULTS.md): 3.3 times the paper's pull along
            // the path, a light proxemic cost, and a hard gap of 3 px beyond contact from a
            // walker growing to 4 px by the horizon's end, 2 px from someone standing. The first
            // rounds chose 6 px growing to 10 px; once the closing guard and the safety filter
            // kept the robot from closing in on anyone, that cost 0.3-0.4 s a crossing with
            // constant velocity on every validation setting and prevented no contact
            // (docs/RESULTS.md, "Fifteenth round"). A learned forecast keeps the wider gap
            // (`social_learned`).
            w_track: 0.01,
            w_smooth: 0.02,
            separation: Some(Separation {
                margin: 3.0,
                growth: 1.0,
                standing_margin: 2.0,
                walking_speed: 1.0,
                slack_weight: 200.0,
                stride: 3,
                range: 30.0,
                slow_margin: 0.0,
                slow_growth: 0.0,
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
            // Chosen for the tick's cost (docs/RESULTS.md, "Thirteenth round"): refining each
            // KKT solve to 1e-13 is a quarter of the tail tick's fuel, for a QP that only needs
            // 1e-6 and whose model is first-order accurate anyway.
            qp_refine: false,
            wall_stride: 3,
            // Chosen on validation rooms (docs/RESULTS.md, "The closing guard"): within 2 px of
            // contact with someone walking (0.5 px with someone standing) the applied action may
            // not move towards them, and backs away when that keeps a larger gap than standing.
            closing_gap: 2.0,
            closing_standing_gap: 0.5,
            closing_escape: true,
            // Chosen on validation rooms (docs/RESULTS.md, "Sixth round"): in a jam, four QPs of
            // 150-170 rows each passed a planning tick's fuel budget; at 300 rows the ghost rooms
            // and the reactive crowd showed no difference in time, contacts or success.
            row_budget: 300,
            // Chosen on validation rooms (docs/RESULTS.md, "Seventh round"): the filter lets a
            // plan pass someone standing at the separation's 2 px (less half a pixel of SCP
            // slack) instead of 3 px; at 3 px it held the robot before a passage that someone
            // standing in it had narrowed, for as long as they stood.
            filter_margins: true,
            ..Self::faithful()
        }
    }

    /// The personal-space preset for a learned forecast (the GRU): the wider hard gap of the
    /// first rounds, 6 px beyond contact from a walker growing to 10 px by the horizon's end.
    /// The gap covers the forecast's error beside the robot. With the constant-velocity gap the
    /// GRU's robot was touched in twice as many validation crossings, mostly by people walking
    /// into it as it stood (docs/RESULTS.md, "Fifteenth round"), so the network's error there
    /// points at the robot more often than constant velocity's.
    pub fn social_learned() -> Self {
        let mut c = Self::social();
        if let Some(s) = c.separation.as_mut() {
            s.margin = 6.0;
            s.growth = 4.0;
        }
        c
    }

    /// Ticks the plan covers: `horizon · step`.
    pub fn horizon_ticks(&self) -> usize {
        self.horizon.max(1) * self.step.max(1)
    }
}
