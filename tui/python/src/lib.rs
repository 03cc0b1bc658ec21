//! `sds_env._sds`: the Python extension behind the `sds_env` package, one class `Sim` over
//! `sim::Sim`; the Gymnasium and PettingZoo classes are pure Python on top of it.
//!
//! Every method runs inside `guard`, so a Rust error becomes a Python exception with its
//! message and a panic becomes a `RuntimeError`, never an abort of the interpreter.

#![allow(unsafe_code, reason = "pyo3's macros expand to the unsafe FFI glue of the extension module")]

mod features;
mod render;
mod sim;

use std::panic::{AssertUnwindSafe, catch_unwind};

use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use sds_core::dynamics::Action;

use crate::sim::{RewardKind, SimError, SimOptions};

impl From<SimError> for PyErr {
    fn from(e: SimError) -> Self {
        match e {
            SimError::Argument(m) | SimError::Action(m) => PyValueError::new_err(m),
            SimError::State(m) | SimError::Setup(m) => PyRuntimeError::new_err(m),
            SimError::Io(m) => PyOSError::new_err(m),
        }
    }
}

/// Runs `f`, turning a panic into a `RuntimeError` so that none unwinds into Python.
fn guard<T>(f: impl FnOnce() -> Result<T, SimError>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r.map_err(PyErr::from),
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| (*s).to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(PyRuntimeError::new_err(format!("internal error in sds (a bug, please report it): {what}")))
        }
    }
}

fn f64_bytes(v: &[f64]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// One episode of a scenario in which the listed agents take their actions from Python.
// Unsendable: the WASM controllers are Send but not Sync, and an env belongs to one thread.
#[pyclass(module = "sds_env._sds", unsendable)]
struct Sim {
    inner: sim::Sim,
    scratch: Vec<f64>,
}

#[pymethods]
impl Sim {
    #[new]
    #[pyo3(signature = (
        scenario, room=None, no_ghosts=false, data_dir=None, learners=None, k=8, reward="eq22",
        goal_reward=None, contact_penalty=-3.0, personal_space_penalty=-0.1, cell=10.0, expert=false, trail=0
    ))]
    #[expect(clippy::too_many_arguments, reason = "mirrors the keyword arguments of sds_env.make")]
    fn new(
        scenario: String,
        room: Option<String>,
        no_ghosts: bool,
        data_dir: Option<std::path::PathBuf>,
        learners: Option<Vec<String>>,
        k: usize,
        reward: &str,
        goal_reward: Option<f32>,
        contact_penalty: f32,
        personal_space_penalty: f32,
        cell: f64,
        expert: bool,
        trail: usize,
    ) -> PyResult<Self> {
        guard(|| {
            let reward = match reward {
                "eq22" => RewardKind::Eq22,
                "social" => RewardKind::Social,
                other => {
                    return Err(SimError::Argument(format!("unknown reward `{other}`: use \"eq22\" or \"social\"")));
                }
            };
            let finite = [goal_reward.unwrap_or(0.0), contact_penalty, personal_space_penalty];
            if finite.iter().any(|x| !x.is_finite()) {
                return Err(SimError::Argument("reward constants must be finite".into()));
            }
            let options = SimOptions {
                scenario,
                room,
                no_ghosts,
                data_dir,
                learners: learners.unwrap_or_default(),
                k,
                reward,
                goal_reward,
                contact_penalty,
                personal_space_penalty,
                cell,
                expert,
                trail: trail.min(100_000),
            };
            Ok(Sim { inner: sim::Sim::new(options)?, scratch: Vec::new() })
        })
    }

    /// Names of every live agent of the scenario.
    fn agent_names(&self) -> Vec<String> {
        self.inner.agent_names()
    }

    /// Names of the agents Python drives.
    fn learner_names(&self) -> Vec<String> {
        self.inner.learner_names()
    }

    /// Per learner: its grid step in px, or None for a unicycle.
    fn grid_steps(&self) -> Vec<Option<f64>> {
        (0..self.inner.learner_count()).map(|i| self.inner.grid_step(i)).collect()
    }

    /// The map's width and height in px.
    fn map_size(&self) -> (f64, f64) {
        self.inner.map_size()
    }

    /// Length of one observation vector.
    fn observation_len(&self) -> usize {
        self.inner.observation_len()
    }

    /// The scenario's name.
    fn scenario_name(&self) -> String {
        self.inner.scenario_name().to_string()
    }

    /// The room whose ghosts replay, if any.
    fn room(&self) -> Option<String> {
        self.inner.room().map(str::to_string)
    }

    /// Number of ghosts replayed.
    fn ghost_count(&self) -> usize {
        self.inner.ghost_count()
    }

    /// The current episode's seed, as `sds run` derives it.
    fn episode_seed(&self) -> Option<u64> {
        self.inner.episode_seed()
    }

    /// The current tick.
    fn tick(&self) -> PyResult<u64> {
        guard(|| Ok(self.inner.view()?.0.world.tick()))
    }

    /// Starts an episode: with a seed, the first episode of `sds run --seed SEED`, else the next one.
    #[pyo3(signature = (seed=None))]
    fn reset(&mut self, seed: Option<u64>) -> PyResult<()> {
        guard(|| self.inner.reset(seed))
    }

    /// Learner `i`'s observation as little-endian f64 bytes.
    fn observe<'py>(&mut self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyBytes>> {
        let i = self.index(i)?;
        guard(|| self.inner.observe(i, &mut self.scratch))?;
        Ok(PyBytes::new(py, &f64_bytes(&self.scratch)))
    }

    /// Whether learner `i` still acts.
    fn is_running(&self, i: usize) -> PyResult<bool> {
        let i = self.index(i)?;
        guard(|| self.inner.is_running(i))
    }

    /// Whether the episode is over for every learner.
    fn all_done(&self) -> PyResult<bool> {
        guard(|| self.inner.all_done())
    }

    /// One step of the single learner 0 with a unicycle action: (observation bytes, reward,
    /// terminated, truncated).
    fn step_unicycle<'py>(
        &mut self,
        py: Python<'py>,
        v_p: f64,
        v_r: f64,
    ) -> PyResult<(Bound<'py, PyBytes>, f64, bool, bool)> {
        let action = guard(|| sim::Sim::unicycle(v_p, v_r))?;
        self.step_one(py, action)
    }

    /// One step of the single learner 0 with a grid move (0 up, 1 down, 2 left, 3 right).
    fn step_grid<'py>(&mut self, py: Python<'py>, index: i64) -> PyResult<(Bound<'py, PyBytes>, f64, bool, bool)> {
        let action = guard(|| sim::Sim::grid(index))?;
        self.step_one(py, action)
    }

    /// One step of every learner: `actions[i]` is `[v_p, v_r]`, a grid index, or None for a
    /// learner that is done or mid-move. Returns per learner (reward, terminated, truncated), or
    /// None for one whose end was reported before.
    fn step(&mut self, actions: Vec<Option<Bound<'_, PyAny>>>) -> PyResult<Vec<Option<(f64, bool, bool)>>> {
        let mut parsed = Vec::with_capacity(actions.len());
        for (i, a) in actions.iter().enumerate() {
            parsed.push(match a {
                None => None,
                Some(a) => Some(self.parse_action(i, a)?),
            });
        }
        let out = guard(|| self.inner.step(&parsed))?;
        Ok(out.into_iter().map(|s| s.map(|s| (s.reward, s.terminated, s.truncated))).collect())
    }

    /// What learner `i`'s scenario agent would do now: `(v_p, v_r)` or a grid index.
    fn expert_action(&mut self, py: Python<'_>, i: usize) -> PyResult<Py<PyAny>> {
        let i = self.index(i)?;
        let a = guard(|| self.inner.expert_action(i))?;
        Ok(match a {
            Action::Unicycle { v_p, v_r } => (v_p, v_r).into_pyobject(py)?.into_any().unbind(),
            Action::Grid(m) => {
                let idx = sds_core::dynamics::GridMove::ALL.iter().position(|&g| g == m).unwrap_or(0);
                idx.into_pyobject(py)?.into_any().unbind()
            }
        })
    }

    /// Metrics of every live agent so far, as the JSON rows of `sds run --json`.
    fn metrics_json(&self) -> PyResult<String> {
        guard(|| {
            let m = self.inner.metrics()?;
            serde_json::to_string(&m).map_err(|e| SimError::State(e.to_string()))
        })
    }

    /// Every live agent's recording so far, as recording JSON (docs/FORMATS.md).
    fn recordings_json(&self) -> PyResult<Vec<String>> {
        guard(|| Ok(self.inner.recordings()?.iter().map(|r| r.to_json()).collect()))
    }

    /// Saves the learners' runs (every live agent's with `all`) to `room`; returns the paths.
    #[pyo3(signature = (room, all=false))]
    fn save(&self, room: &str, all: bool) -> PyResult<Vec<String>> {
        guard(|| Ok(self.inner.save(room, all)?.iter().map(|p| p.display().to_string()).collect()))
    }

    /// The `sds watch` screen as text, `width` × `height` cells.
    #[pyo3(signature = (width=100, height=36))]
    fn render_ansi(&self, width: u16, height: u16) -> PyResult<String> {
        guard(|| {
            let (ep, trails) = self.inner.view()?;
            let title = format!("sds_env · {} · seed {}", ep.scenario, ep.seed);
            Ok(render::ansi(ep, trails, &title, width.clamp(1, 1000), height.clamp(1, 1000)))
        })
    }

    /// The world as an RGB image: (height, width, bytes), `scale` image px per world px.
    #[pyo3(signature = (scale=1.0))]
    fn render_rgb<'py>(&self, py: Python<'py>, scale: f64) -> PyResult<(usize, usize, Bound<'py, PyBytes>)> {
        let (h, w, px) = guard(|| {
            if !(scale.is_finite() && (0.05..=8.0).contains(&scale)) {
                return Err(SimError::Argument(format!("scale = {scale} must lie in [0.05, 8]")));
            }
            let (ep, trails) = self.inner.view()?;
            let learners: Vec<usize> = (0..self.inner.learner_count()).map(|i| self.inner.learner_slot(i)).collect();
            Ok(render::rgb(ep, trails, &learners, scale))
        })?;
        Ok((h, w, PyBytes::new(py, &px)))
    }

    /// Ends the episode in progress (controllers hear how it ended).
    fn close(&mut self) -> PyResult<()> {
        guard(|| {
            self.inner.close();
            Ok(())
        })
    }
}

impl Sim {
    fn index(&self, i: usize) -> PyResult<usize> {
        let n = self.inner.learner_count();
        if i < n { Ok(i) } else { Err(PyValueError::new_err(format!("learner index {i} out of range ({n} learners)"))) }
    }

    fn parse_action(&self, i: usize, a: &Bound<'_, PyAny>) -> PyResult<Action> {
        let i = self.index(i)?;
        let name = &self.inner.learner_names()[i];
        match self.inner.grid_step(i) {
            Some(_) => {
                let idx: i64 = a.extract().map_err(|_| {
                    PyValueError::new_err(format!("agent `{name}` moves on the grid: its action is an int in 0..4"))
                })?;
                guard(|| sim::Sim::grid(idx))
            }
            None => {
                let pair: Vec<f64> = a.extract().map_err(|_| {
                    PyValueError::new_err(format!("agent `{name}` is a unicycle: its action is [v_p, v_r]"))
                })?;
                match pair[..] {
                    [v_p, v_r] => guard(|| sim::Sim::unicycle(v_p, v_r)),
                    _ => Err(PyValueError::new_err(format!(
                        "agent `{name}`: action must have shape (2,), got {} values",
                        pair.len()
                    ))),
                }
            }
        }
    }

    fn step_one<'py>(&mut self, py: Python<'py>, action: Action) -> PyResult<(Bound<'py, PyBytes>, f64, bool, bool)> {
        if self.inner.learner_count() != 1 {
            return Err(PyValueError::new_err("step_unicycle and step_grid need exactly one learner; use step"));
        }
        let out = guard(|| self.inner.step(&[Some(action)]))?;
        let s = out.first().copied().flatten().ok_or_else(|| PyRuntimeError::new_err("the episode is over"))?;
        guard(|| self.inner.observe(0, &mut self.scratch))?;
        Ok((PyBytes::new(py, &f64_bytes(&self.scratch)), s.reward, s.terminated, s.truncated))
    }
}

/// The sds simulator, stepped from Python.
#[pymodule]
fn _sds(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Sim>()?;
    m.add("OBSERVATION_OWN", features::OWN)?;
    m.add("OBSERVATION_PER_OTHER", features::PER_OTHER)?;
    Ok(())
}
