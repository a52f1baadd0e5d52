//! The generic DP of `pma_host_sim::baselines::dp` against brute-force
//! enumeration of every control sequence on tiny problems.

use pma_core::signals::Mode;
use pma_host_sim::baselines::dp::{solve, DpOptions, DpProblem, SocGrid};
use pma_host_sim::baselines::quasi_static::{engine_step, Split, ENGINE_OFF, ENGINE_ON};
use proptest::prelude::*;

/// A tiny problem whose transitions land exactly on grid points (SOC steps
/// are multiples of 1/8, exact in binary), so that the interpolated
/// cost-to-go is exact and DP must equal brute force to rounding.
#[derive(Debug, Clone)]
struct Tiny {
    /// cost[stage][control][grid index], kg; `None` = infeasible.
    cost: Vec<Vec<Vec<Option<f64>>>>,
    /// SOC change of each control in grid steps (may leave the grid).
    delta: Vec<Vec<i32>>,
    /// Terminal cost per grid index (`inf` = forbidden).
    terminal: Vec<f64>,
    grid: SocGrid,
}

impl Tiny {
    fn index(&self, soc: f64) -> usize {
        ((soc - self.grid.min()) / self.grid.step()).round() as usize
    }
}

impl DpProblem for Tiny {
    type Stage = usize;
    fn stages(&self) -> usize {
        self.cost.len()
    }
    fn stage(&self, k: usize) -> usize {
        k
    }
    fn controls(&self, k: &usize) -> usize {
        self.cost[*k].len()
    }
    fn transition(&self, k: &usize, u: usize, soc: f64) -> Option<(f64, f64)> {
        let i = self.index(soc);
        let c = self.cost[*k][u][i]?;
        Some((c, soc + f64::from(self.delta[*k][u]) * self.grid.step()))
    }
    fn terminal_cost(&self, soc: f64) -> f64 {
        self.terminal[self.index(soc)]
    }
}

/// Minimum over all `controls^stages` sequences from grid index `i0`,
/// leaving the grid = infeasible.
/// Options of a quiet solve on `threads` threads.
fn options(threads: usize, infeasible_cost: Option<f64>) -> DpOptions {
    DpOptions {
        threads,
        progress: false,
        infeasible_cost,
    }
}

fn brute_force(p: &Tiny, i0: usize) -> f64 {
    let nu: Vec<usize> = p.cost.iter().map(|s| s.len()).collect();
    let total: usize = nu.iter().product();
    let mut best = f64::INFINITY;
    for mut code in 0..total {
        let mut i = i0 as i64;
        let mut cost = 0.0;
        let mut ok = true;
        for (k, &nk) in nu.iter().enumerate() {
            let u = code % nk;
            code /= nk;
            match p.cost[k][u][i as usize] {
                Some(c) => cost += c,
                None => {
                    ok = false;
                    break;
                }
            }
            i += i64::from(p.delta[k][u]);
            if i < 0 || i >= p.grid.points() as i64 {
                ok = false;
                break;
            }
        }
        if ok {
            let t = p.terminal[i as usize];
            if cost + t < best {
                best = cost + t;
            }
        }
    }
    best
}

fn tiny_strategy() -> impl Strategy<Value = Tiny> {
    // 4..=6 stages, 3..=4 controls, 9-point grid [0, 1] (step 1/8).
    (4usize..=6, 3usize..=4).prop_flat_map(|(n, nu)| {
        let pts = 9;
        (
            proptest::collection::vec(
                proptest::collection::vec(
                    proptest::collection::vec(
                        prop_oneof![9 => (0.0f64..5.0).prop_map(Some), 1 => Just(None)],
                        pts,
                    ),
                    nu,
                ),
                n,
            ),
            proptest::collection::vec(proptest::collection::vec(-2i32..=2, nu), n),
            proptest::collection::vec(prop_oneof![3 => 0.0f64..3.0, 1 => Just(f64::INFINITY)], pts),
        )
            .prop_map(move |(cost, delta, terminal)| Tiny {
                cost,
                delta,
                terminal,
                grid: SocGrid::new(0.0, 1.0, pts).unwrap(),
            })
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    /// DP's cost-to-go at every start point equals the brute-force optimum,
    /// and the forward pass realises it.
    #[test]
    fn dp_equals_brute_force(p in tiny_strategy(), threads in 1usize..=3) {
        let sol = solve(&p, p.grid, options(threads, None)).unwrap();
        for i0 in 0..p.grid.points() {
            let bf = brute_force(&p, i0);
            let s0 = p.grid.value(i0);
            let j0 = sol.cost_to_go(0, s0);
            if bf.is_finite() {
                prop_assert!((j0 - bf).abs() <= 1e-9 * (1.0 + bf), "start {i0}: dp {j0} bf {bf}");
                let tr = sol.forward(&p, s0).unwrap();
                prop_assert!((tr.total_cost - bf).abs() <= 1e-9 * (1.0 + bf));
                prop_assert_eq!(tr.controls.len(), p.cost.len());
            } else {
                prop_assert!(j0.is_infinite(), "start {i0}: dp {j0} but no feasible sequence");
                prop_assert!(sol.forward(&p, s0).is_err());
            }
        }
    }
}

/// A hand-made case: 4 stages, 3 controls (discharge 1 step for cost 1,
/// hold for cost 2, charge 1 step for cost 4); terminal constraint end = start.
/// Any feasible sequence has as many charges as discharges: the optimum is
/// two discharge + two charge = 10, or four holds = 8 → 8.
#[test]
fn hand_case_end_soc_constraint() {
    let grid = SocGrid::new(0.0, 1.0, 9).unwrap();
    let n = 4;
    let p = Tiny {
        cost: vec![vec![vec![Some(1.0); 9], vec![Some(2.0); 9], vec![Some(4.0); 9]]; n],
        delta: vec![vec![-1, 0, 1]; n],
        terminal: (0..9)
            .map(|i| if i == 4 { 0.0 } else { f64::INFINITY })
            .collect(),
        grid,
    };
    let sol = solve(&p, grid, options(2, None)).unwrap();
    assert_eq!(sol.cost_to_go(0, 0.5), 8.0);
    let tr = sol.forward(&p, 0.5).unwrap();
    assert_eq!(tr.controls, vec![1, 1, 1, 1]);
    assert_eq!(tr.soc, vec![0.5; 5]);
    // With cheaper charging (cost 2.5 for charge): 1 + 1 + 2.5 + 2.5 = 7 < 8.
    let mut q = p.clone();
    for s in &mut q.cost {
        s[2] = vec![Some(2.5); 9];
    }
    let sol = solve(&q, grid, options(1, None)).unwrap();
    assert_eq!(sol.cost_to_go(0, 0.5), 7.0);
    let tr = sol.forward(&q, 0.5).unwrap();
    assert_eq!(tr.soc.last().copied(), Some(0.5));
    assert_eq!(tr.total_cost, 7.0);
    // From the bottom of the grid, discharging leaves the grid: infeasible.
    assert!(sol.cost_to_go(0, 0.0).is_finite());
    assert!(sol.cost_to_go(1, 0.0) >= 2.0);
}

/// Interpolation: exact at grid points, linear between, +inf outside and next
/// to an infeasible point.
#[test]
fn grid_interpolation() {
    let g = SocGrid::new(0.25, 0.75, 3).unwrap();
    assert_eq!(g.step(), 0.25);
    let v = [1.0, 3.0, f64::INFINITY];
    assert_eq!(g.interpolate(&v, 0.25), 1.0);
    assert_eq!(g.interpolate(&v, 0.5), 3.0);
    assert_eq!(g.interpolate(&v, 0.375), 2.0);
    assert!(g.interpolate(&v, 0.6).is_infinite());
    assert!(g.interpolate(&v, 0.2).is_infinite());
    assert!(g.interpolate(&v, 0.8).is_infinite());
    assert!(g.interpolate(&v, f64::NAN).is_infinite());
    assert!(SocGrid::new(0.5, 0.4, 3).is_err());
    assert!(SocGrid::new(0.0, 1.0, 1).is_err());
    assert!(SocGrid::new(-0.1, 1.0, 5).is_err());
}

/// The grid artefact and its remedy: with SOC steps smaller than the grid
/// spacing, exact (+inf) infeasibility cannot propagate a feasible band
/// (interpolating next to +inf is +inf), so a feasible problem looks
/// infeasible; with a finite infeasible cost the DP finds the true optimum.
/// Grid 1/8, charge +1/32 per stage for cost 1 (or hold for 0), 12 stages,
/// end SOC >= 0.5 required, start 0.25: exactly 8 charges, cost 8.
#[test]
fn soft_infeasibility_recovers_sub_grid_steps() {
    let grid = SocGrid::new(0.0, 1.0, 9).unwrap();
    struct Climb(SocGrid);
    impl DpProblem for Climb {
        type Stage = ();
        fn stages(&self) -> usize {
            12
        }
        fn stage(&self, _k: usize) {}
        fn controls(&self, _s: &()) -> usize {
            2
        }
        fn transition(&self, _s: &(), u: usize, soc: f64) -> Option<(f64, f64)> {
            Some(if u == 0 {
                (0.0, soc)
            } else {
                (1.0, soc + 1.0 / 32.0)
            })
        }
        fn terminal_cost(&self, soc: f64) -> f64 {
            if soc >= 0.5 {
                0.0
            } else {
                f64::INFINITY
            }
        }
    }
    let p = Climb(grid);
    let hard = solve(&p, grid, options(1, None)).unwrap();
    assert!(hard.cost_to_go(0, 0.25).is_infinite(), "the artefact");
    let soft = solve(&p, grid, options(2, Some(1e4))).unwrap();
    let tr = soft.forward(&p, 0.25).unwrap();
    assert_eq!(tr.total_cost, 8.0);
    assert_eq!(tr.controls.iter().filter(|&&u| u == 1).count(), 8);
    assert_eq!(*tr.soc.last().unwrap(), 0.5);
    let _ = p.0;
}

/// A tiny problem with the DP's engine state (`quasi_static::engine_step`,
/// the plant's start/stop model): every control is a split with its engines
/// on or off and its clutch open or closed; a start cranks for `crank`
/// stages (no fuel, only declutched splits), a stop is immediate, the
/// engines start running.
#[derive(Debug, Clone)]
struct TinyEngine {
    tiny: Tiny,
    /// (engines on, clutch closed) of each control.
    splits: Vec<(bool, bool)>,
    crank: usize,
}

fn split(on: bool, closed: bool) -> Split {
    Split {
        engine_power_w: 0.0,
        mg_power_w: 0.0,
        engine_on: on,
        clutch_closed: closed,
        friction_brake_w: 0.0,
        mode: Mode::PureIce,
        follows_engine: false,
        spare_stopped: false,
        keeps_engines: false,
    }
}

impl DpProblem for TinyEngine {
    type Stage = usize;
    fn stages(&self) -> usize {
        self.tiny.stages()
    }
    fn stage(&self, k: usize) -> usize {
        k
    }
    fn controls(&self, k: &usize) -> usize {
        self.tiny.controls(k)
    }
    fn transition(&self, k: &usize, u: usize, soc: f64) -> Option<(f64, f64)> {
        self.tiny.transition(k, u, soc)
    }
    fn terminal_cost(&self, soc: f64) -> f64 {
        self.tiny.terminal_cost(soc)
    }
    fn modes(&self) -> usize {
        2 + self.crank.saturating_sub(1)
    }
    fn initial_mode(&self) -> usize {
        ENGINE_ON
    }
    fn transition_in(
        &self,
        k: &usize,
        mode: usize,
        u: usize,
        soc: f64,
    ) -> Option<(f64, f64, usize)> {
        let (on, closed) = self.splits[u];
        let (next, fuelled) = engine_step(Some(self.crank), mode, &split(on, closed))?;
        let (c, s1) = self.tiny.transition(k, u, soc)?;
        Some((if fuelled { c } else { 0.0 }, s1, next))
    }
}

/// The plant's engine (pma-plant `EngineState::commanded`) counted in
/// stages, written out independently of the DP's mode numbering.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Engine {
    Off,
    /// Cranking stages still to do, this one included.
    Starting(usize),
    Running,
}

/// Minimum over all control sequences of the engine problem from grid index
/// `i0` with the engines running.
fn brute_force_engine(p: &TinyEngine, i0: usize) -> f64 {
    let t = &p.tiny;
    let nu: Vec<usize> = t.cost.iter().map(|s| s.len()).collect();
    let total: usize = nu.iter().product();
    let mut best = f64::INFINITY;
    for mut code in 0..total {
        let mut i = i0 as i64;
        let mut cost = 0.0;
        let mut engine = Engine::Running;
        let mut ok = true;
        for (k, &nk) in nu.iter().enumerate() {
            let u = code % nk;
            code /= nk;
            let (on, closed) = p.splits[u];
            // The engine at the start of the stage and what the command does.
            let (fuelled, next) = match (engine, on) {
                (_, false) => (false, Engine::Off),
                (Engine::Running, true) => (true, Engine::Running),
                (Engine::Off, true) if p.crank == 0 => (true, Engine::Running),
                (Engine::Off, true) => (false, Engine::Starting(p.crank)),
                (s @ Engine::Starting(_), true) => (false, s),
            };
            // A cranking stage: one stage of the start done.
            let next = match next {
                Engine::Starting(r) if r <= 1 => Engine::Running,
                Engine::Starting(r) => Engine::Starting(r - 1),
                e => e,
            };
            let needs_running = on && closed;
            if needs_running
                && engine != Engine::Running
                && !(engine == Engine::Off && p.crank == 0)
            {
                ok = false;
                break;
            }
            match t.cost[k][u][i as usize] {
                Some(c) => cost += if fuelled { c } else { 0.0 },
                None => {
                    ok = false;
                    break;
                }
            }
            engine = next;
            i += i64::from(t.delta[k][u]);
            if i < 0 || i >= t.grid.points() as i64 {
                ok = false;
                break;
            }
        }
        if ok {
            let tc = t.terminal[i as usize];
            if cost + tc < best {
                best = cost + tc;
            }
        }
    }
    best
}

fn engine_strategy() -> impl Strategy<Value = TinyEngine> {
    (tiny_strategy(), 0usize..=3).prop_flat_map(|(tiny, crank)| {
        let nu = tiny.cost[0].len();
        (
            Just(tiny),
            proptest::collection::vec((any::<bool>(), any::<bool>()), nu),
            Just(crank),
        )
            .prop_map(|(tiny, splits, crank)| TinyEngine {
                tiny,
                splits,
                crank,
            })
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    /// With the engine state (off, cranking, running) DP's cost-to-go in the
    /// running mode equals the brute-force optimum over every control
    /// sequence under the plant's start/stop rules, and the forward pass
    /// realises it.
    #[test]
    fn dp_with_engine_state_equals_brute_force(p in engine_strategy(), threads in 1usize..=3) {
        let sol = solve(&p, p.tiny.grid, DpOptions { threads, progress: false, infeasible_cost: None }).unwrap();
        prop_assert_eq!(sol.modes(), p.modes());
        for i0 in 0..p.tiny.grid.points() {
            let bf = brute_force_engine(&p, i0);
            let s0 = p.tiny.grid.value(i0);
            let j0 = sol.cost_to_go_in(0, ENGINE_ON, s0);
            if bf.is_finite() {
                prop_assert!((j0 - bf).abs() <= 1e-9 * (1.0 + bf), "start {i0}: dp {j0} bf {bf}");
                let tr = sol.forward(&p, s0).unwrap();
                prop_assert!((tr.total_cost - bf).abs() <= 1e-9 * (1.0 + bf));
                prop_assert_eq!(tr.modes.len(), p.tiny.cost.len() + 1);
            } else {
                prop_assert!(j0.is_infinite(), "start {i0}: dp {j0} but no feasible sequence");
                prop_assert!(sol.forward(&p, s0).is_err());
            }
        }
    }
}

/// By hand: a start costs the cranking stages. Three stages; controls
/// "coupled, engines on" (cost 1), "engines off" (cost 0), "declutched,
/// engines on" (idle, cost 0.5); the last stage needs traction (only the
/// coupled control is feasible there).
/// * Crank 1 stage: off, declutched-on (the crank: no fuel), coupled = 1
///   (all running is at least 0.5 + 0.5 + 1 = 2).
/// * Crank 2 stages: a stop in stage 0 or 1 leaves the engine cranking or
///   off in stage 2, so the engine must keep running: 0.5 + 0.5 + 1 = 2.
/// * Instant start: off, off, coupled = 1.
#[test]
fn hand_case_start_costs_the_crank() {
    let grid = SocGrid::new(0.0, 1.0, 9).unwrap();
    let free = vec![vec![Some(1.0); 9], vec![Some(0.0); 9], vec![Some(0.5); 9]];
    let traction = vec![vec![Some(1.0); 9], vec![None; 9], vec![None; 9]];
    let mk = |crank| TinyEngine {
        tiny: Tiny {
            cost: vec![free.clone(), free.clone(), traction.clone()],
            delta: vec![vec![0, 0, 0]; 3],
            terminal: vec![0.0; 9],
            grid,
        },
        splits: vec![(true, true), (false, false), (true, false)],
        crank,
    };
    let opts = DpOptions {
        threads: 1,
        progress: false,
        infeasible_cost: None,
    };
    for (crank, expect, modes) in [
        (
            1,
            1.0,
            Some(vec![ENGINE_ON, ENGINE_OFF, ENGINE_ON, ENGINE_ON]),
        ),
        (2, 2.0, None),
        (
            0,
            1.0,
            Some(vec![ENGINE_ON, ENGINE_OFF, ENGINE_OFF, ENGINE_ON]),
        ),
    ] {
        let p = mk(crank);
        let sol = solve(&p, grid, opts).unwrap();
        let tr = sol.forward(&p, 0.5).unwrap();
        assert_eq!(tr.total_cost, expect, "crank {crank}");
        assert_eq!(brute_force_engine(&p, 4), expect, "crank {crank}");
        if let Some(m) = modes {
            assert_eq!(tr.modes, m, "crank {crank}");
        }
    }
    // From off with a one-stage crank a coupled split is infeasible; the
    // declutched start is one crank stage at no fuel, then running.
    let p = mk(1);
    assert!(p.transition_in(&0, ENGINE_OFF, 0, 0.5).is_none());
    assert_eq!(
        p.transition_in(&0, ENGINE_OFF, 2, 0.5),
        Some((0.0, 0.5, ENGINE_ON))
    );
}
