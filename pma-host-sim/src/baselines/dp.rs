//! Deterministic dynamic programming over a SOC grid: the non-causal global
//! optimum of the power split (publication §1.2, "frequently used as
//! benchmark"), as a generic, problem-independent algorithm.
//!
//! # The algorithm
//! State: the battery SOC (fraction), discretised on a uniform [`SocGrid`],
//! and a discrete mode `m = 0..M` of the problem (e.g. the engine off, cranking
//! or running; `M = 1` for a SOC-only problem), so the table is `M` grids.
//! Stages `k = 0..N`: per stage a bounded set of control candidates (the power
//! splits of that stage), each with a stage cost (fuel mass, kg) and a SOC
//! transition given by the problem ([`DpProblem::transition`]).
//!
//! * **Backward recursion** (Bellman):
//!   `J_N(m, s) = terminal_cost(s)`,
//!   `J_k(m, s_i) = min_u [ cost_k(m, s_i, u) + J_{k+1}(g_k(m, u), f_k(m, s_i, u)) ]`
//!   at every mode `m` and grid point `s_i`, with `J_{k+1}(m', ·)` **linearly
//!   interpolated** between grid points (never across modes). A transition the problem rejects (a limit of eq. 22
//!   broken) or that leaves the grid (SOC outside `[SOC_min, SOC_max]`) costs
//!   `+inf`; so does interpolating next to an infeasible grid point.
//! * **Forward pass**: from the start SOC, at every stage the control that
//!   minimises `cost + J_{k+1}(next)` at the *actual* (off-grid) SOC, recomputed
//!   with the same interpolation ([`DpSolution::decide`]). The same decision
//!   rule is what the closed-loop `dp` strategy evaluates at the measured SOC
//!   (a feedback form of the optimal policy).
//! * Ties are broken deterministically: the lowest control index wins.
//!
//! The end-SOC constraint is the problem's business: `terminal_cost` may be
//! `+inf` away from the target (hard) or a steep penalty (see the quasi-static
//! problem in [`super::quasi_static`]).
//!
//! # Memory and time
//! The cost-to-go of every stage is kept, `(N + 1) × M × points` `f64` values
//! (8 bytes each), so that the forward pass and the closed-loop replay can
//! evaluate the policy anywhere: 3,700 stages × 2 modes × 501 points ≈ 29.7 MB.
//! Nothing else grows with the problem. Each stage's `M × points` states are
//! split into contiguous chunks evaluated on `threads` scoped std threads; the
//! work is `N × M × points × controls` transitions.

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressStyle};

/// Errors of the DP (bad grid, bad start, no feasible solution).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DpError {
    /// The SOC grid is not a valid grid.
    #[error("SOC grid: {0}")]
    BadGrid(String),
    /// The problem has no stages.
    #[error("DP problem has no stages")]
    NoStages,
    /// The start SOC lies outside the grid.
    #[error("start SOC {soc} outside the DP grid [{min}, {max}]")]
    StartOutsideGrid {
        /// Start SOC, fraction.
        soc: f64,
        /// Grid minimum, fraction.
        min: f64,
        /// Grid maximum, fraction.
        max: f64,
    },
    /// No control sequence from the start SOC meets every constraint.
    #[error("DP: no feasible control at stage {stage} (SOC {soc:.4}, mode {mode}): the constraints cannot be met from the start SOC")]
    Infeasible {
        /// Stage where the forward pass found no finite-cost control.
        stage: usize,
        /// SOC at that stage, fraction.
        soc: f64,
        /// Mode at that stage.
        mode: usize,
    },
    /// A thread of the backward recursion panicked (a bug in the problem).
    #[error("DP worker thread panicked")]
    Worker,
}

/// A uniform SOC grid `min, min + step, ..., max` (`points` values, fractions).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SocGrid {
    min: f64,
    max: f64,
    points: usize,
}

impl SocGrid {
    /// Grid over `[min, max]` with `points >= 2` points, `0 <= min < max <= 1`.
    pub fn new(min: f64, max: f64, points: usize) -> Result<Self, DpError> {
        if !(min.is_finite() && max.is_finite()) || min < 0.0 || max > 1.0 || min >= max {
            return Err(DpError::BadGrid(format!(
                "need 0 <= min < max <= 1, got min {min}, max {max}"
            )));
        }
        if points < 2 {
            return Err(DpError::BadGrid(format!(
                "need at least 2 points, got {points}"
            )));
        }
        Ok(Self { min, max, points })
    }
    /// Lowest grid SOC, fraction.
    pub fn min(&self) -> f64 {
        self.min
    }
    /// Highest grid SOC, fraction.
    pub fn max(&self) -> f64 {
        self.max
    }
    /// Number of grid points.
    pub fn points(&self) -> usize {
        self.points
    }
    /// Grid spacing, fraction of SOC.
    pub fn step(&self) -> f64 {
        (self.max - self.min) / (self.points - 1) as f64
    }
    /// SOC of grid point `i` (the last point is exactly `max`).
    pub fn value(&self, i: usize) -> f64 {
        if i + 1 >= self.points {
            self.max
        } else {
            self.min + i as f64 * self.step()
        }
    }
    /// Linear interpolation of `values` (one per grid point) at `soc`.
    /// `+inf` outside `[min, max]`, for a non-finite `soc`, and where a
    /// neighbour with non-zero weight is `+inf`.
    pub fn interpolate(&self, values: &[f64], soc: f64) -> f64 {
        debug_assert_eq!(values.len(), self.points);
        if !(soc >= self.min && soc <= self.max) {
            return f64::INFINITY;
        }
        let x = (soc - self.min) / self.step();
        let i = (x.floor() as usize).min(self.points - 1);
        let frac = x - i as f64;
        if frac <= 0.0 || i + 1 >= self.points {
            return values[i];
        }
        let (a, b) = (values[i], values[i + 1]);
        if a.is_infinite() || b.is_infinite() {
            return f64::INFINITY;
        }
        a + frac * (b - a)
    }
}

/// A deterministic multi-stage decision problem over SOC.
///
/// `Stage` is whatever the problem precomputes once per stage (e.g. the
/// candidate splits with their fuel rate and DC-link power); it is shared by
/// the worker threads.
pub trait DpProblem: Sync {
    /// Precomputed data of one stage.
    type Stage: Sync;
    /// Number of stages `N`.
    fn stages(&self) -> usize;
    /// Precomputes stage `k` (`0..N`).
    fn stage(&self, k: usize) -> Self::Stage;
    /// Number of control candidates of a stage (bounded; may be 0 if none).
    fn controls(&self, stage: &Self::Stage) -> usize;
    /// Stage cost (kg of fuel, `>= 0` for fuel problems) and next SOC of
    /// applying candidate `control` from `soc` over the stage; `None` when a
    /// constraint is broken.
    fn transition(&self, stage: &Self::Stage, control: usize, soc: f64) -> Option<(f64, f64)>;
    /// Terminal cost `J_N(soc)`, kg (`+inf` where the end state is forbidden).
    fn terminal_cost(&self, soc: f64) -> f64;
    /// Number of discrete modes `M >= 1` beside the SOC (e.g. engine on/off);
    /// the state is `(mode, SOC)`. Default 1 (SOC alone).
    fn modes(&self) -> usize {
        1
    }
    /// Mode of the start state (`0..modes`). Default 0.
    fn initial_mode(&self) -> usize {
        0
    }
    /// Stage cost, next SOC and next mode of applying `control` in `mode`
    /// from `soc`; `None` when a constraint is broken. Default: the mode is
    /// kept and [`DpProblem::transition`] decides.
    fn transition_in(
        &self,
        stage: &Self::Stage,
        mode: usize,
        control: usize,
        soc: f64,
    ) -> Option<(f64, f64, usize)> {
        self.transition(stage, control, soc)
            .map(|(c, s)| (c, s, mode))
    }
}

/// Options of [`solve`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DpOptions {
    /// Worker threads (>= 1).
    pub threads: usize,
    /// Show an indicatif progress bar on stderr (hidden anyway when stderr is
    /// not a terminal).
    pub progress: bool,
    /// `None`: exact semantics, a grid point with no feasible control has
    /// cost-to-go `+inf` (what the brute-force tests check). `Some(c)`: it
    /// gets the large finite cost `c` instead (a "soft" infeasibility). With
    /// `+inf`, linear interpolation next to an infeasible point is `+inf`,
    /// so where the SOC moves by less than one grid step per stage the
    /// feasible band can only shrink, never grow back, stage after stage: a
    /// known artefact of grid DP that makes feasible problems look
    /// infeasible. A finite `c` lets interpolation blend into the
    /// feasible region (costs near the edge are of order `c`, so the optimum
    /// avoids them unless forced). Transitions that leave the grid stay
    /// `+inf`, and the forward pass only takes real transitions, so its
    /// trajectory always keeps SOC inside the grid.
    pub infeasible_cost: Option<f64>,
}

impl Default for DpOptions {
    fn default() -> Self {
        Self {
            threads: std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1),
            progress: true,
            infeasible_cost: None,
        }
    }
}

/// Result of the backward recursion: the cost-to-go of every stage.
#[derive(Debug, Clone)]
pub struct DpSolution {
    grid: SocGrid,
    stages: usize,
    modes: usize,
    /// `(stages + 1) × modes × points` values, stage-major then mode-major, kg.
    cost_to_go: Vec<f64>,
}

/// Result of the forward pass.
#[derive(Debug, Clone, PartialEq)]
pub struct DpTrajectory {
    /// Chosen control index per stage.
    pub controls: Vec<usize>,
    /// SOC at the start of each stage and at the end (`stages + 1` values).
    pub soc: Vec<f64>,
    /// Mode at the start of each stage and at the end (`stages + 1` values).
    pub modes: Vec<usize>,
    /// Cost of each stage's chosen control, kg.
    pub costs: Vec<f64>,
    /// Sum of the stage costs, kg.
    pub stage_cost: f64,
    /// Stage costs plus the terminal cost, kg.
    pub total_cost: f64,
}

/// Solves `problem` by backward recursion on `grid`.
pub fn solve<P: DpProblem>(
    problem: &P,
    grid: SocGrid,
    options: DpOptions,
) -> Result<DpSolution, DpError> {
    let n = problem.stages();
    if n == 0 {
        return Err(DpError::NoStages);
    }
    let pts = grid.points();
    let modes = problem.modes().max(1);
    let layer = modes * pts;
    let threads = options.threads.max(1).min(layer);
    let mut j = vec![f64::INFINITY; (n + 1) * layer];
    for (i, v) in j[n * layer..].iter_mut().enumerate() {
        *v = problem.terminal_cost(grid.value(i % pts));
    }
    let bar = if options.progress && std::io::stderr().is_terminal() {
        let b = ProgressBar::new(n as u64);
        if let Ok(style) = ProgressStyle::with_template(
            "dp backward {bar:40} {pos}/{len} stages {elapsed}/{duration}",
        ) {
            b.set_style(style);
        }
        b
    } else {
        ProgressBar::hidden()
    };
    let chunk = layer.div_ceil(threads);
    let dead = options.infeasible_cost.unwrap_or(f64::INFINITY);
    if options.infeasible_cost.is_some() {
        for v in j[n * layer..].iter_mut() {
            if !v.is_finite() {
                *v = dead;
            }
        }
    }
    for k in (0..n).rev() {
        let stage = problem.stage(k);
        let (head, tail) = j.split_at_mut((k + 1) * layer);
        let next = &tail[..layer];
        let cur = &mut head[k * layer..];
        let fill = |offset: usize, out: &mut [f64]| {
            for (m, v) in out.iter_mut().enumerate() {
                let state = offset + m;
                let soc = grid.value(state % pts);
                *v = best(problem, &stage, &grid, next, state / pts, soc).map_or(dead, |b| b.total);
            }
        };
        if threads == 1 {
            fill(0, cur);
        } else {
            let res = std::thread::scope(|s| {
                let mut chunks = cur.chunks_mut(chunk).enumerate();
                let first = chunks.next();
                let handles: Vec<_> = chunks
                    .map(|(c, out)| {
                        let fill = &fill;
                        s.spawn(move || fill(c * chunk, out))
                    })
                    .collect();
                if let Some((_, out)) = first {
                    fill(0, out);
                }
                handles.into_iter().all(|h| h.join().is_ok())
            });
            if !res {
                return Err(DpError::Worker);
            }
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(DpSolution {
        grid,
        stages: n,
        modes,
        cost_to_go: j,
    })
}

/// One decision: the chosen control, its total `cost + J_next`, its stage
/// cost, the next SOC and the next mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// Control index.
    pub control: usize,
    /// Stage cost plus the interpolated cost-to-go of the next state, kg.
    pub total: f64,
    /// Stage cost, kg.
    pub cost: f64,
    /// Next SOC, fraction.
    pub soc: f64,
    /// Next mode.
    pub mode: usize,
}

/// Best control in `mode` at `soc` against the next layer `next` (`M` grids).
fn best<P: DpProblem>(
    problem: &P,
    stage: &P::Stage,
    grid: &SocGrid,
    next: &[f64],
    mode: usize,
    soc: f64,
) -> Option<Decision> {
    let pts = grid.points();
    let modes = next.len() / pts;
    let mut out: Option<Decision> = None;
    for u in 0..problem.controls(stage) {
        if let Some((c, s1, m1)) = problem.transition_in(stage, mode, u, soc) {
            if m1 >= modes {
                continue;
            }
            let total = c + grid.interpolate(&next[m1 * pts..(m1 + 1) * pts], s1);
            if total.is_finite() && out.is_none_or(|b| total < b.total) {
                out = Some(Decision {
                    control: u,
                    total,
                    cost: c,
                    soc: s1,
                    mode: m1,
                });
            }
        }
    }
    out
}

impl DpSolution {
    /// The grid the solution was computed on.
    pub fn grid(&self) -> SocGrid {
        self.grid
    }
    /// Number of stages.
    pub fn stages(&self) -> usize {
        self.stages
    }
    /// Number of modes.
    pub fn modes(&self) -> usize {
        self.modes
    }
    /// Cost-to-go values of stage `k` (`0..=stages`) in mode 0 at the grid
    /// points, kg.
    pub fn stage_values(&self, k: usize) -> &[f64] {
        self.mode_values(k, 0)
    }
    /// Cost-to-go values of stage `k` (`0..=stages`) in `mode` at the grid
    /// points, kg.
    pub fn mode_values(&self, k: usize, mode: usize) -> &[f64] {
        let p = self.grid.points();
        let at = (k * self.modes + mode) * p;
        &self.cost_to_go[at..at + p]
    }
    fn layer(&self, k: usize) -> &[f64] {
        let l = self.grid.points() * self.modes;
        &self.cost_to_go[k * l..(k + 1) * l]
    }
    /// Interpolated cost-to-go `J_k(0, soc)`, kg (`+inf` where infeasible).
    pub fn cost_to_go(&self, k: usize, soc: f64) -> f64 {
        self.grid.interpolate(self.stage_values(k), soc)
    }
    /// Interpolated cost-to-go `J_k(mode, soc)`, kg (`+inf` where
    /// infeasible or `mode` out of range).
    pub fn cost_to_go_in(&self, k: usize, mode: usize, soc: f64) -> f64 {
        if mode >= self.modes {
            return f64::INFINITY;
        }
        self.grid.interpolate(self.mode_values(k, mode), soc)
    }
    /// Bytes held by the cost-to-go table.
    pub fn memory_bytes(&self) -> usize {
        self.cost_to_go.len() * std::mem::size_of::<f64>()
    }
    /// The optimal decision at stage `k` in mode 0 from `soc` (any SOC, on
    /// or off the grid): `(control, stage cost, next soc)`, or `None` if
    /// every control leads to an infeasible state.
    pub fn decide<P: DpProblem>(
        &self,
        problem: &P,
        stage: &P::Stage,
        k: usize,
        soc: f64,
    ) -> Option<(usize, f64, f64)> {
        self.decide_in(problem, stage, k, 0, soc)
            .map(|d| (d.control, d.cost, d.soc))
    }
    /// The optimal decision at stage `k` in `mode` from `soc`.
    pub fn decide_in<P: DpProblem>(
        &self,
        problem: &P,
        stage: &P::Stage,
        k: usize,
        mode: usize,
        soc: f64,
    ) -> Option<Decision> {
        best(problem, stage, &self.grid, self.layer(k + 1), mode, soc)
    }
    /// Forward pass from `soc0` in the problem's initial mode: the optimal
    /// control sequence and state trajectory.
    pub fn forward<P: DpProblem>(&self, problem: &P, soc0: f64) -> Result<DpTrajectory, DpError> {
        if !(soc0 >= self.grid.min() && soc0 <= self.grid.max()) {
            return Err(DpError::StartOutsideGrid {
                soc: soc0,
                min: self.grid.min(),
                max: self.grid.max(),
            });
        }
        let mut soc = soc0;
        let mut mode = problem.initial_mode().min(self.modes - 1);
        let mut traj = DpTrajectory {
            controls: Vec::with_capacity(self.stages),
            soc: Vec::with_capacity(self.stages + 1),
            modes: Vec::with_capacity(self.stages + 1),
            costs: Vec::with_capacity(self.stages),
            stage_cost: 0.0,
            total_cost: 0.0,
        };
        traj.soc.push(soc);
        traj.modes.push(mode);
        for k in 0..self.stages {
            let stage = problem.stage(k);
            let d = self
                .decide_in(problem, &stage, k, mode, soc)
                .ok_or(DpError::Infeasible {
                    stage: k,
                    soc,
                    mode,
                })?;
            traj.controls.push(d.control);
            traj.costs.push(d.cost);
            traj.stage_cost += d.cost;
            soc = d.soc;
            mode = d.mode;
            traj.soc.push(soc);
            traj.modes.push(mode);
        }
        traj.total_cost = traj.stage_cost + problem.terminal_cost(soc);
        Ok(traj)
    }
}
