//! Baseline strategies in the same harness as the PMA (publication §1.2,
//! DESIGN §7), so that every fuel figure has its yardstick beside it:
//!
//! * `ecms`: equivalent consumption minimisation with a constant factor `s`,
//!   tuned by bisection over whole journeys to end at the start SOC
//!   (**non-causal** tuning) — [`ecms::Ecms`], [`equivalence::tune_constant_factor`];
//! * `aecms`: the same with `s` adapted online by a PI law on the SOC error
//!   (causal) — [`ecms::Aecms`], [`equivalence::AdaptiveFactor`];
//! * `dp`: deterministic dynamic programming over a SOC grid on the journey's
//!   hybrid profile, end SOC = start SOC (**non-causal**, the global optimum
//!   up to the grid), replayed through the full plant as the DP's feedback
//!   policy — [`dp`], [`quasi_static`], [`plant_model`], [`profile`], [`dp_strategy`];
//! * `compare`: all strategies on one track and train — [`compare`], [`run::compare`].
//!
//! All three choose among the PMA's own candidate splits with the PMA's
//! limits, drive events, gears and braking rules ([`harness`]); only the
//! choice differs.
//!
//! ```text
//! pma-host-sim compare [--track T] [--vehicle V] [--out DIR] [--json FILE]
//! pma-host-sim run --strategy ecms|aecms|dp [--track T] [--vehicle V] [--json FILE]
//! ```

pub mod compare;
pub mod controller;
pub mod dp;
pub mod dp_strategy;
pub mod ecms;
pub mod equivalence;
pub mod harness;
pub mod individual;
pub mod plant_model;
pub mod profile;
pub mod quasi_static;
pub mod run;
pub mod shares;
