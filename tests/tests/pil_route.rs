//! The route mode (`pma-route`) on the firmware in QEMU: the route-mode and
//! route-preview frames reach the controller, a refused preview is refused
//! with the same field and rule as on the host and the host sees it (the
//! `RouteStatus` in the answer), every step after them is bit-identical to
//! the host core given the same frames, `update_route` of a full preview
//! fits the step budget; and the `pma-route` PiL journey is the host's
//! `pma-route` run, bit for bit.
//!
//! Like `pil_link.rs`, these tests need `qemu-system-arm` and the release
//! firmware ELF (`cargo xtask firmware`); without them they print
//! `SKIPPED: …` and pass, unless `PMA_REQUIRE_QEMU=1` (`cargo xtask ci`).
//! Instruction counts are QEMU `-icount shift=0` counts: deterministic.

use pma_core::params::Params;
use pma_core::route::{
    PreviewError, PreviewField, PreviewRule, RoutePreview, RouteStatus, PREVIEW_HALTS,
    PREVIEW_POINTS,
};
use pma_core::signals::{Inputs, Outputs};
use pma_core::Pma;
use pma_host_sim::pil::{
    adversarial_previews, compare_outputs, firmware_elf, nominal_inputs, qemu_available,
    qemu_binary, run_pil, LinkKind, PilOptions, PilStrategy, Target,
};
use pma_host_sim::strategies::pma_route::DEFAULT_CONFIG;

/// The step budget of DESIGN §9, instructions.
const BUDGET_INSTRUCTIONS: u32 = 10_000;

/// The CI's short PiL line.
const SHORT_TRACK: &str = "../pma-firmware/pil/short-line.toml";

/// QEMU and the ELF, or why not (and `None`; a failure under `PMA_REQUIRE_QEMU=1`).
fn qemu_or_skip(test: &str) -> Option<()> {
    let qemu = qemu_binary(None);
    let elf = firmware_elf(None);
    let required = std::env::var("PMA_REQUIRE_QEMU").is_ok_and(|v| v == "1");
    let missing = if !qemu_available(&qemu) {
        Some(format!("{} not available", qemu.display()))
    } else if !elf.is_file() {
        Some(format!(
            "firmware ELF {} missing (cargo xtask firmware)",
            elf.display()
        ))
    } else {
        None
    };
    if let Some(why) = missing {
        assert!(!required, "{test}: PMA_REQUIRE_QEMU=1 but {why}");
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), "SKIPPED: {test}: {why}");
        return None;
    }
    Some(())
}

fn start_or_skip(test: &str) -> Option<Target> {
    qemu_or_skip(test)?;
    let log = std::env::temp_dir().join(format!("pma-{test}-{}.defmt", std::process::id()));
    Some(
        Target::start_on(
            &qemu_binary(None),
            &firmware_elf(None),
            &log,
            LinkKind::Ethernet,
        )
        .expect("firmware starts in QEMU"),
    )
}

/// Cruising at 20 m/s, 150 kW asked, the batteries at SOC 0.45 (below
/// SOC_Trg: without a plan the charge trigger charges).
fn cruising(params: &Params) -> Inputs {
    let mut i = nominal_inputs(params);
    i.traction_power_request_w = 1.5e5;
    i.vehicle_speed_mps = 20.0;
    for u in i.units.iter_mut() {
        u.engine_speed_radps = 160.0;
        u.mg_speed_radps = 160.0;
    }
    for b in i.batteries.iter_mut() {
        b.soc = 0.45;
    }
    i
}

/// Steps the firmware and `reference`; asserts bit-identical outputs and
/// returns the firmware's.
fn step_both(t: &mut Target, reference: &mut Pma, inputs: &Inputs, what: &str) -> Outputs {
    let (out, _) = t.step(inputs).expect("step");
    let want = reference.step(inputs);
    let (same, diff) = compare_outputs(&out, &want);
    assert!(
        same,
        "{what}: firmware differs from the host core by {diff}"
    );
    out
}

#[test]
fn route_frames_are_applied_refused_visibly_and_bit_identical_to_the_host() {
    let Some(mut t) = start_or_skip("route_frames") else {
        return;
    };
    let params = Params::vt642();
    let valid = params.validate().unwrap();
    assert!(t.configure(&params).unwrap());
    let mut reference: Pma = Pma::new(valid);
    // the same core in route mode that never gets a preview: shows that the
    // preview made a difference on the firmware
    let mut unplanned: Pma = Pma::new(valid);
    assert!(t.set_route_mode(Some(DEFAULT_CONFIG)).unwrap());
    reference.set_route_mode(Some(DEFAULT_CONFIG));
    unplanned.set_route_mode(Some(DEFAULT_CONFIG));
    let inputs = cruising(&params);

    // A preview with a NaN altitude at point 3: refused by field and rule,
    // and the host sees why.
    let previews = adversarial_previews();
    let steep = previews[0].preview;
    let mut bad = steep;
    bad.altitude_m[3] = f32::NAN;
    let (status, _) = t.update_route(&bad).unwrap();
    let want = PreviewError {
        field: PreviewField::Altitude(3),
        rule: PreviewRule::NotFinite,
    };
    assert_eq!(status, RouteStatus::Refused(want));
    assert_eq!(reference.update_route(&bad), Err(want));
    for k in 0..5 {
        step_both(
            &mut t,
            &mut reference,
            &inputs,
            &format!("refused, step {k}"),
        );
        unplanned.step(&inputs);
    }

    // The full steep descent (32 points, 8 halts): planned; its update fits
    // the step budget.
    assert_eq!(steep.point_count as usize, PREVIEW_POINTS);
    assert_eq!(steep.halt_count as usize, PREVIEW_HALTS);
    let (status, count) = t.update_route(&steep).unwrap();
    assert_eq!(status, RouteStatus::Planned);
    assert_eq!(reference.update_route(&steep), Ok(()));
    assert!(
        count > 0 && count <= BUDGET_INSTRUCTIONS,
        "update_route of a full preview: {count} instructions (budget {BUDGET_INSTRUCTIONS})"
    );
    let mut differs = 0;
    for k in 0..300 {
        let fw = step_both(
            &mut t,
            &mut reference,
            &inputs,
            &format!("planned, step {k}"),
        );
        let plain = unplanned.step(&inputs);
        if !compare_outputs(&plain, &fw).0 {
            differs += 1;
        }
    }
    assert!(
        differs > 0,
        "the planned descent changed nothing against the core without a plan"
    );

    // A two-point plan over 0.5 m: expires after three steps at 20 m/s;
    // the firmware follows the host through it.
    let expiring = previews
        .iter()
        .find(|p| p.name.starts_with("two points"))
        .unwrap()
        .preview;
    assert_eq!(t.update_route(&expiring).unwrap().0, RouteStatus::Planned);
    reference.update_route(&expiring).unwrap();
    for k in 0..6 {
        step_both(
            &mut t,
            &mut reference,
            &inputs,
            &format!("expiring, step {k}"),
        );
    }
    assert_eq!(reference.route().status, RouteStatus::Expired);

    // Off again: the publication's PMA.
    assert!(!t.set_route_mode(None).unwrap());
    reference.set_route_mode(None);
    step_both(&mut t, &mut reference, &inputs, "route mode off");
    // A count beyond the array is refused at once.
    let (status, _) = t
        .update_route(&RoutePreview {
            point_count: u8::MAX,
            ..RoutePreview::default()
        })
        .unwrap();
    assert_eq!(
        status,
        RouteStatus::Refused(PreviewError {
            field: PreviewField::PointCount,
            rule: PreviewRule::Count,
        })
    );
    t.shutdown().unwrap();
}

#[test]
fn pma_route_pil_journey_is_the_host_run_bit_for_bit() {
    if qemu_or_skip("pma_route_pil_journey").is_none() {
        return;
    }
    let track = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(SHORT_TRACK)
        .display()
        .to_string();
    let r = run_pil(&PilOptions {
        strategy: PilStrategy::PmaRoute,
        track: track.clone(),
        ..PilOptions::default()
    })
    .expect("PiL run of pma-route");
    assert!(r.steps > 1000 && r.completed);
    assert_eq!(
        r.mismatches, 0,
        "firmware outputs differ from the host core"
    );
    assert_eq!(r.link_errors, 0);
    let j = &r.journey;
    // one preview a second of the journey (the last within 10 m of the end
    // is not sent)
    assert!(
        j.route_updates as f64 >= r.duration_s - 10.0
            && j.route_updates as f64 <= r.duration_s + 1.0,
        "{} previews over {} s",
        j.route_updates,
        r.duration_s
    );
    assert_eq!(j.route_mismatches, 0);
    assert_eq!(j.route_refused, 0);
    assert!(j.route_update_instructions_max <= BUDGET_INSTRUCTIONS);
    assert!(j.wcet_instructions_max <= BUDGET_INSTRUCTIONS);

    // The host's own pma-route run on the same scenario: the same journey.
    use pma_host_sim::scenario::ScenarioSpec;
    use pma_host_sim::sim::{self, Scenario};
    use pma_host_sim::strategy::{StartStop, StrategySpec};
    let sc = Scenario::load(&ScenarioSpec {
        track,
        ..ScenarioSpec::default()
    })
    .unwrap();
    let mut st =
        pma_host_sim::strategies::build(&StrategySpec::PmaRoute(StartStop::Off), &sc, None)
            .unwrap();
    let host = sim::run(&sc, &mut st, None).unwrap().summary;
    assert_eq!(host.fuel_l.to_bits(), r.fuel_l.to_bits(), "fuel");
    assert_eq!(host.fc_cor_l.to_bits(), r.fc_cor_l.to_bits(), "FC_Cor");
    assert_eq!(host.soc_end.to_bits(), r.soc_end.to_bits(), "end SOC");
}
