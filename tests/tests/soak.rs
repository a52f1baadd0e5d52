//! Soak run: the default journey (embedded Staudenbahn round trip,
//! two-unit hybrid VT642, PMA without start/stop) repeated back to back for
//! 24 simulated hours in one process, with one controller whose state (ϱ,
//! F_Rec, SOC control, plausibility windows) carries over from journey to
//! journey, and each journey starting at the SOC the previous one ended
//! with (the plant restarts at position 0, at rest, MG at coolant
//! temperature: the train stands between two round trips).
//!
//! Asserted for every journey:
//! * SOC inside the controller's [SOC_min, SOC_max];
//! * ϱ follows its law (eqs. 28–31) at every controller step
//!   (`common::RhoLaw`: held bit for bit while discharging, rising with
//!   free charge below 1), and it moves: over the day it both rises and
//!   falls, journey after journey (an account that drifted to a bound, or
//!   a fuel term that was never counted, would stop one of the two);
//! * the energy balance closes: relative error < 0.005 per journey, and it
//!   does not grow: the mean over the last third of the journeys stays
//!   within 1.5 × (+1e-5) the mean over the first third;
//! * no demand outside the reported limits.
//!
//! And for the process: resident memory (VmRSS of /proc/self/status) after
//! the last journey exceeds that after the first (the warm-up: tables,
//! scenario, allocator pools) by at most [`RSS_SLACK_KIB`].
//!
//! `SOAK_HOURS` overrides the 24 h (e.g. for a quick look). Wall time is
//! printed, never asserted: in the test profile (opt-level 3) the 24 h (22
//! journeys) took 68 s on the 2-core development machine while another test
//! ran beside it.

mod common;

use common::RhoLaw;
use pma_host_sim::controller::Hooked;
use pma_host_sim::scenario::ScenarioSpec;
use pma_host_sim::sim::{self, Scenario};
use pma_host_sim::strategies::{self, pma::PmaStrategy};
use pma_host_sim::strategy::StartStop;
use std::cell::RefCell;

/// Allowed growth of the resident set between the first and the last
/// journey, KiB (one journey's time series is ~0.6 MiB and is dropped after
/// each journey; the slack covers allocator fragmentation).
const RSS_SLACK_KIB: u64 = 8 * 1024;

fn rss_kib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

#[test]
fn default_journey_for_24_simulated_hours() {
    let hours: f64 = std::env::var("SOAK_HOURS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(24.0);
    let t0 = std::time::Instant::now();
    let mut sc = match Scenario::load(&ScenarioSpec::default()) {
        Ok(s) => s,
        Err(e) => panic!("default scenario: {e:#}"),
    };
    let p = match strategies::pma_params(&sc.calibration.params, StartStop::Off) {
        Ok(v) => v,
        Err(e) => panic!("strategy: {e:#}"),
    };
    let (soc_lo, soc_hi) = (f64::from(p.soc_min), f64::from(p.soc_max));
    let nb = if p.topology.shared_battery() {
        1
    } else {
        p.units
    };
    let law = RefCell::new(RhoLaw::new(nb, (p.soc_min, p.soc_max)));
    let controller = Hooked {
        inner: pma_core::Pma::<64>::new(p),
        hook: |x: &pma_core::signals::Inputs, o: &pma_core::signals::Outputs| {
            law.borrow_mut().observe(x, o)
        },
    };
    let mut strategy = PmaStrategy::new(controller, &p);
    let mut simulated = 0.0;
    let mut errors = Vec::new();
    let mut rss_after_first = None;
    let mut k = 0;
    while simulated < hours * 3600.0 {
        let out = match sim::run(&sc, &mut strategy, None) {
            Ok(o) => o,
            Err(e) => panic!("journey {k}: {e:#}"),
        };
        let s = &out.summary;
        simulated += s.duration_s;
        assert!(
            s.soc_min >= soc_lo - 1e-3 && s.soc_max <= soc_hi + 1e-3,
            "journey {k}: SOC {:.4}..{:.4} outside [{soc_lo}, {soc_hi}]",
            s.soc_min,
            s.soc_max
        );
        {
            let mut l = law.borrow_mut();
            assert_eq!(
                l.violation_count, 0,
                "journey {k}: ϱ law: {:?}",
                l.violations
            );
            assert!(
                l.risen > 0 && l.fell > 0,
                "journey {k}: ϱ did not move both ways (rose {} steps, fell {}; {:?})",
                l.risen,
                l.fell,
                l.range
            );
            eprintln!(
                "journey {k:>2}: ϱ {:.4}..{:.4}, held {} steps, rose {}, fell {}",
                l.range.0, l.range.1, l.held, l.risen, l.fell
            );
            l.reset_counts();
        }
        assert!(
            s.energy_balance_rel_error < 0.005,
            "journey {k}: energy balance error {}",
            s.energy_balance_rel_error
        );
        assert_eq!(s.constraint_violations, 0, "journey {k}");
        errors.push(s.energy_balance_rel_error);
        eprintln!(
            "journey {k:>2}: {:>6.0} s, SOC {:.4} → {:.4} (min {:.4}, max {:.4}), FC_Cor {:.3} L, balance {:.2e}, RSS {:?} KiB",
            s.duration_s, s.soc_start, s.soc_end, s.soc_min, s.soc_max, s.fc_cor_l,
            s.energy_balance_rel_error, rss_kib()
        );
        sc.soc0 = s.soc_end;
        drop(out);
        if k == 0 {
            rss_after_first = rss_kib();
        }
        k += 1;
    }
    let n = errors.len();
    assert!(n >= 3 || hours < 24.0, "only {n} journeys in {hours} h");
    if n >= 3 {
        let third = n / 3;
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let (first, last) = (mean(&errors[..third]), mean(&errors[n - third..]));
        assert!(
            last <= 1.5 * first + 1e-5,
            "energy balance error grows: first third {first:.3e}, last third {last:.3e}"
        );
    }
    let rss_end = rss_kib();
    eprintln!(
        "soak: {n} journeys, {:.1} simulated h in {:.1} s wall; VmRSS after the first {:?} KiB, at the end {:?} KiB",
        simulated / 3600.0,
        t0.elapsed().as_secs_f64(),
        rss_after_first,
        rss_end
    );
    if let (Some(a), Some(b)) = (rss_after_first, rss_end) {
        assert!(
            b <= a + RSS_SLACK_KIB,
            "resident memory grew from {a} KiB to {b} KiB"
        );
    }
}
