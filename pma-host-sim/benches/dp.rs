//! The DP's backward recursion ([`pma_host_sim::baselines::dp::solve`]) on
//! the quasi-static stages of the default journey (Staudenbahn round trip,
//! VT642): the part of `dp` that grows with stages × SOC points × candidates.
//!
//! * `dp_backward/<stages>x<points>/threads<n>`: the first `STAGES` stages of
//!   the journey (a launch, a run, braking and a halt) on the default grid
//!   (501 points over SOC 0.30–0.80) with 1 and 2 worker threads.
//!
//! Run with `cargo bench -p pma-host-sim --bench dp`. The whole default
//! journey (about 4,060 stages) takes about `4060 / STAGES` times the figure.

use criterion::{criterion_group, criterion_main, Criterion};
use pma_host_sim::baselines::dp::{self, DpOptions, SocGrid};
use pma_host_sim::baselines::dp_strategy::{build_stages, StageRecorder};
use pma_host_sim::baselines::harness::K;
use pma_host_sim::baselines::plant_model::PlantModel;
use pma_host_sim::baselines::quasi_static::{QsProblem, Stage};
use pma_host_sim::controller::Hooked;
use pma_host_sim::scenario::ScenarioSpec;
use pma_host_sim::sim::{self, Scenario};
use pma_host_sim::strategies::pma::PmaStrategy;
use std::hint::black_box;
use std::time::Duration;

/// Stages in one benchmarked backward pass.
const STAGES: usize = 400;
/// SOC grid points (the default of `dp`).
const POINTS: usize = 501;

/// The default journey's quasi-static stages (1 s), from one `pma` run.
fn journey_stages(sc: &Scenario) -> (Vec<Stage>, PlantModel) {
    let params = sc.calibration.params;
    let per_stage = (1.0 / sc.dt_s).round() as usize;
    let mut rec = StageRecorder::new(per_stage, sc.dt_s);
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

fn bench_backward(c: &mut Criterion) {
    let sc = Scenario::load(&ScenarioSpec::default()).expect("default scenario");
    let (stages, plant) = journey_stages(&sc);
    let stages = &stages[..STAGES.min(stages.len())];
    let pack = plant.pack().expect("battery");
    let params = sc.calibration.params;
    let problem = QsProblem {
        stages,
        battery: &pack,
        soc_start: sc.soc0,
        lambda_kg_per_soc: sc
            .calibration
            .lambda_kg_per_soc(pma_core::params::StartStop::Off, sc.train.batteries.len()),
        crank_stages: None,
    };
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
criterion_main!(benches);
