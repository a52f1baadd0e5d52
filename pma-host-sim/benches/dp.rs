//! The DP's backward recursion ([`pma_host_sim::baselines::dp::solve`]) on
//! the quasi-static stages of the default journey (Staudenbahn round trip,
//! VT642): the part of `dp` that grows with stages × SOC points × candidates.
//!
//! * `dp_backward/<stages>x<points>/threads<n>`: the first `STAGES` stages of
//!   the journey (a launch, a run, braking and a halt) on the default grid
//!   (501 points over SOC 0.30–0.80) with 1 and 2 worker threads.
//!
//! * the scaling table (`PMA_DP_SCALING=1`, what `cargo xtask bench` runs):
//!   the backward pass over the whole journey, once, on one thread, for the
//!   SOC grids 251/501/1001 points and the journey repeated 1, 2 and 4 times
//!   (its stages concatenated: the round trip driven twice, four times),
//!   each case in a fresh process: CPU time, wall time, and memory (the
//!   process's peak resident set, `VmHWM`, less its resident set before the
//!   pass; beside it the size of the cost-to-go table, `(N + 1) × points × 8`
//!   bytes). Printed as a table and written to
//!   `<target>/criterion/dp-scaling.md`.
//!
//! Run with `cargo bench -p pma-host-sim --bench dp` (criterion) or
//! `PMA_DP_SCALING=1 cargo bench -p pma-host-sim --bench dp` (the table).

use criterion::{criterion_group, Criterion};
use pma_host_sim::baselines::dp::{self, DpOptions, SocGrid};
use pma_host_sim::baselines::dp_strategy::build_stages;
use pma_host_sim::baselines::harness::K;
use pma_host_sim::baselines::plant_model::PlantModel;
use pma_host_sim::baselines::profile::{Driveline, StageRecorder};
use pma_host_sim::baselines::quasi_static::{BatteryModel, QsProblem, Stage};
use pma_host_sim::controller::Hooked;
use pma_host_sim::scenario::ScenarioSpec;
use pma_host_sim::sim::{self, Scenario};
use pma_host_sim::strategies::pma::PmaStrategy;
use std::hint::black_box;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Stages in one benchmarked backward pass.
const STAGES: usize = 400;
/// SOC grid points (the default of `dp`).
const POINTS: usize = 501;

/// The default journey's quasi-static stages (1 s), from one `pma` run.
fn journey_stages(sc: &Scenario) -> (Vec<Stage>, PlantModel) {
    let params = sc.calibration.params;
    let per_stage = (1.0 / sc.dt_s).round() as usize;
    let mut rec = StageRecorder::new(per_stage, sc.dt_s)
        .with_driveline(Driveline::of(&sc.train).expect("driveline"));
    {
        let ctrl = Hooked {
            inner: pma_core::Pma::<K>::new(params),
            hook: |i: &pma_core::signals::Inputs, o: &pma_core::signals::Outputs| rec.push(i, o),
        };
        let mut st = PmaStrategy::new(ctrl, &params);
        sim::run(sc, &mut st, None).expect("pma run");
    }
    let records = rec.finish();
    let plant = PlantModel::new(&sc.train).expect("plant model");
    (build_stages(&params, &plant, &records, 1.0), plant)
}

/// The DP problem over `stages` of the default journey with start/stop off
/// (no candidate stops the engines: no engine state).
fn problem<'a, B: BatteryModel>(
    sc: &Scenario,
    stages: &'a [Stage],
    pack: &'a B,
) -> QsProblem<'a, B> {
    QsProblem {
        stages,
        battery: pack,
        soc_start: sc.soc0,
        lambda_kg_per_soc: sc
            .calibration
            .lambda_kg_per_soc(pma_core::params::StartStop::Off, sc.train.batteries.len()),
        end_band_soc: 0.0,
        crank_stages: None,
        individual: false,
    }
}

fn bench_backward(c: &mut Criterion) {
    let sc = Scenario::load(&ScenarioSpec::default()).expect("default scenario");
    let (stages, plant) = journey_stages(&sc);
    let stages = &stages[..STAGES.min(stages.len())];
    let pack = plant.pack().expect("battery");
    let params = sc.calibration.params;
    let problem = problem(&sc, stages, &pack);
    let grid =
        SocGrid::new(f64::from(params.soc_min), f64::from(params.soc_max), POINTS).expect("grid");
    let mut g = c.benchmark_group("dp_backward");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    for threads in [1usize, 2] {
        let options = DpOptions {
            threads,
            progress: false,
            infeasible_cost: Some(pma_host_sim::baselines::run::DP_INFEASIBLE_COST_KG),
        };
        g.bench_function(format!("{}x{POINTS}/threads{threads}", stages.len()), |b| {
            b.iter(|| black_box(dp::solve(&problem, grid, options).expect("solve")))
        });
    }
    g.finish();
}

criterion_group!(benches, bench_backward);

/// SOC grid points of the scaling table.
const SCALING_POINTS: [usize; 3] = [251, 501, 1001];
/// Journey repetitions of the scaling table.
const SCALING_REPEATS: [usize; 3] = [1, 2, 4];

/// A field of `/proc/self/status` (kB), e.g. `VmHWM`.
fn status_kb(field: &str) -> Option<f64> {
    let text = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = text.lines().find(|l| l.starts_with(&format!("{field}:")))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// CPU time (user + system) of this process so far, s (`/proc/self/stat`,
/// clock ticks of 1/100 s).
fn cpu_s() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/self/stat").ok()?;
    // the fields after the command name (in parentheses, may hold spaces)
    let rest = &text[text.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok());
    Some((ticks(11)? + ticks(12)?) / 100.0)
}

/// One case of the scaling table, in this process: prints one `CASE` line.
fn scaling_case(points: usize, repeats: usize) {
    let sc = Scenario::load(&ScenarioSpec::default()).expect("default scenario");
    let (once, plant) = journey_stages(&sc);
    let stages: Vec<Stage> = (0..repeats).flat_map(|_| once.iter().cloned()).collect();
    let pack = plant.pack().expect("battery");
    let params = sc.calibration.params;
    let problem = problem(&sc, &stages, &pack);
    let grid =
        SocGrid::new(f64::from(params.soc_min), f64::from(params.soc_max), points).expect("grid");
    let options = DpOptions {
        threads: 1,
        progress: false,
        infeasible_cost: Some(pma_host_sim::baselines::run::DP_INFEASIBLE_COST_KG),
    };
    let rss0 = status_kb("VmRSS").unwrap_or(f64::NAN);
    let cpu0 = cpu_s().unwrap_or(f64::NAN);
    let t0 = Instant::now();
    let solution = dp::solve(&problem, grid, options).expect("solve");
    let wall = t0.elapsed().as_secs_f64();
    let cpu = cpu_s().unwrap_or(f64::NAN) - cpu0;
    let hwm = status_kb("VmHWM").unwrap_or(f64::NAN);
    black_box(&solution);
    let table_mb = ((stages.len() + 1) * points * 8) as f64 / 1e6;
    println!(
        "CASE\t{points}\t{repeats}\t{}\t{cpu:.2}\t{wall:.2}\t{:.1}\t{table_mb:.1}",
        stages.len(),
        (hwm - rss0) / 1e3
    );
}

/// The scaling table: each case in a child process (its own peak memory).
fn scaling_table() {
    let exe = std::env::current_exe().expect("bench executable");
    let mut rows = vec![
        "| SOC points | journey | stages | CPU s | wall s | µs per stage·point | memory MB (peak RSS − RSS before) | cost-to-go table MB |".to_string(),
        "| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |".to_string(),
    ];
    for repeats in SCALING_REPEATS {
        for points in SCALING_POINTS {
            eprintln!("dp scaling: {points} SOC points, journey ×{repeats} …");
            let out = std::process::Command::new(&exe)
                .env("PMA_DP_CASE", format!("{points},{repeats}"))
                .env_remove("PMA_DP_SCALING")
                .output()
                .expect("run a scaling case");
            let text = String::from_utf8_lossy(&out.stdout);
            let Some(line) = text.lines().find(|l| l.starts_with("CASE\t")) else {
                panic!(
                    "scaling case {points}×{repeats} failed: {}",
                    String::from_utf8_lossy(&out.stderr)
                );
            };
            let f: Vec<&str> = line.split('\t').collect();
            let stages: f64 = f[3].parse().unwrap_or(f64::NAN);
            let cpu: f64 = f[4].parse().unwrap_or(f64::NAN);
            let per = cpu / (stages * points as f64) * 1e6;
            rows.push(format!(
                "| {points} | ×{repeats} | {} | {} | {} | {per:.3} | {} | {} |",
                f[3], f[4], f[5], f[6], f[7]
            ));
            eprintln!("{}", rows.last().map(String::as_str).unwrap_or(""));
        }
    }
    let table = rows.join("\n") + "\n";
    println!("\nDP backward pass (1 thread), default journey (Staudenbahn, VT642):\n\n{table}");
    let dir = std::env::var_os("CRITERION_HOME")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            std::env::var_os("CARGO_TARGET_DIR")
                .map(PathBuf::from)
                .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target"))
                .join("criterion")
        });
    let _ = std::fs::create_dir_all(&dir);
    let _ = std::fs::write(dir.join("dp-scaling.md"), table);
}

fn main() {
    if let Ok(case) = std::env::var("PMA_DP_CASE") {
        let mut it = case.split(',').map(|v| v.parse::<usize>());
        match (it.next(), it.next()) {
            (Some(Ok(points)), Some(Ok(repeats))) => scaling_case(points, repeats),
            _ => panic!("PMA_DP_CASE: expected `points,repeats`, got `{case}`"),
        }
        return;
    }
    if std::env::var_os("PMA_DP_SCALING").is_some() {
        scaling_table();
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
