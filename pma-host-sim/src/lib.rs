//! # pma-host-sim
//!
//! Joins `pma-core` (the controller) and `pma-plant` (the physics) in a
//! fixed-step closed loop, runs the publication's case study, and writes the
//! reports of DESIGN §7 (tables, JSON, CSV, SVG plots).
//!
//! The modules form layers; each uses only the layers beneath it:
//!
//! 1. **data and reports**: [`scenario`] (tracks and vehicles by name or
//!    file), [`sizing`] (battery capacity and MG rating of a study),
//!    [`calibration`] (controller parameters from the vehicle or a TOML
//!    file, λ and FC_Cor), [`mapping`] (measurements → `Inputs`, `Outputs` →
//!    command), [`report`] (summaries, time series, plots, output files),
//!    [`identification`] (battery R_i(SOC) tables fitted to a log, §3.2.1);
//! 2. **controllers**: [`controller`] (the [`controller::CoreController`] seam:
//!    host core or firmware link, and the recorders), [`strategy`] (the
//!    [`strategy::Strategy`] seam), [`strategies`] (`conventional`, `pma`,
//!    `rule`), [`baselines`] (ECMS, A-ECMS, DP and their harness),
//!    [`plant_glue`] (driver and timetable on the plant);
//! 3. **the closed loop**: [`sim`] ([`sim::run`], [`sim::Scenario`]);
//! 4. **journeys**: [`strategies::build`] (the registry, which tunes or plans
//!    the non-causal baselines by running the loop), [`case_study`],
//!    [`comparison`], [`fault_injection`], [`pil`] (processor-in-the-loop),
//!    [`request`] (one run as its caller names it: `run`, Python, a sweep
//!    point), [`sweep`] (Cartesian grids of runs over every core);
//! 5. **the command line**: [`cli`] (the clap types) and [`commands`] (one
//!    module per subcommand); the binary's `main.rs` parses and dispatches.
//!
//! The main entry points are re-exported here: [`Scenario`], [`ScenarioSpec`],
//! [`run`] (one journey), [`build_strategy`], [`run_case_study`],
//! [`compare`], [`StrategySpec`], [`StartStop`], [`Summary`].
//!
//! ```no_run
//! use pma_host_sim::{build_strategy, run, Scenario, ScenarioSpec, StartStop, StrategySpec};
//! let scenario = Scenario::load(&ScenarioSpec::default())?;
//! let mut pma = build_strategy(&StrategySpec::Pma(StartStop::Halt), &scenario, None)?;
//! let out = run(&scenario, &mut pma, None)?;
//! println!("FC_Cor {:.2} L", out.summary.fc_cor_l);
//! # Ok::<(), anyhow::Error>(())
//! ```

pub mod baselines;
pub mod calibration;
pub mod case_study;
pub mod cli;
pub mod commands;
pub mod comparison;
pub mod component_maps;
pub mod controller;
pub mod fault_injection;
pub mod halt_point;
pub mod identification;
pub mod mapping;
pub mod pil;
pub mod plant_glue;
pub mod report;
pub mod request;
pub mod scenario;
pub mod sim;
pub mod sizing;
pub mod strategies;
pub mod strategy;
pub mod sweep;

pub use case_study::{conventional_scenario, run as run_case_study, CaseStudy};
pub use comparison::{compare, compare_in};
pub use report::summary::{CaseStudySummary, Summary};
pub use scenario::ScenarioSpec;
pub use sim::{run, RunOutput, Scenario};
pub use strategies::build as build_strategy;
pub use strategy::{StartStop, Strategy, StrategySpec};
