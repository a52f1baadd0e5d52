//! The C API driven from Rust as a master would: instantiate, set/get,
//! doStep, bad parameters, calls out of order, state save/restore.

use pma_core::signals::{Inputs, Outputs};
use pma_fmu::api::*;
use pma_fmu::instance::Phase;
use pma_fmu::model_description::{guid, Which};
use pma_fmu::types::{self, Component};
use pma_fmu::variables::{self, Variable};
use std::ffi::{c_char, CString};

fn vars(which: Which) -> &'static [Variable] {
    which.variables()
}

fn vr(which: Which, name: &str) -> u32 {
    vars(which)
        .iter()
        .position(|v| v.name == name)
        .unwrap_or_else(|| panic!("no variable `{name}`")) as u32
}

fn instantiate(which: Which) -> Component {
    let name = CString::new("test").unwrap();
    let g = CString::new(guid(which)).unwrap();
    // SAFETY: valid strings, NULL callbacks (allowed).
    let c = unsafe {
        fmi2Instantiate(
            name.as_ptr(),
            types::CO_SIMULATION,
            g.as_ptr(),
            std::ptr::null(),
            std::ptr::null(),
            types::FALSE,
            types::FALSE,
        )
    };
    assert!(!c.is_null());
    c
}

fn message(c: Component) -> String {
    // SAFETY: live component.
    unsafe { last_message(c) }.unwrap()
}

fn set_real(c: Component, r: u32, x: f64) -> i32 {
    // SAFETY: one element each.
    unsafe { fmi2SetReal(c, &r, 1, &x) }
}

fn get_real(c: Component, r: u32) -> (i32, f64) {
    let mut x = f64::NAN;
    // SAFETY: one element each.
    let s = unsafe { fmi2GetReal(c, &r, 1, &mut x) };
    (s, x)
}

fn init(c: Component) -> i32 {
    // SAFETY: live component.
    unsafe {
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), types::OK);
        assert_eq!(fmi2EnterInitializationMode(c), types::OK);
        fmi2ExitInitializationMode(c)
    }
}

fn free(c: Component) {
    // SAFETY: live component, not used afterwards.
    unsafe { fmi2FreeInstance(c) }
}

/// Every number variable of the controller's inputs set from `inputs`,
/// through the C API by type.
fn set_inputs(c: Component, inputs: &Inputs) {
    for (r, v) in vars(Which::Controller).iter().enumerate() {
        let variables::Slot::Input(var) = v.slot else {
            continue;
        };
        let x = var.get(inputs);
        let r = r as u32;
        // SAFETY: one element each.
        let s = unsafe {
            match v.ty {
                variables::Type::Real => fmi2SetReal(c, &r, 1, &x),
                variables::Type::Integer => fmi2SetInteger(c, &r, 1, &(x as i32)),
                variables::Type::Boolean => fmi2SetBoolean(c, &r, 1, &(x as i32)),
                variables::Type::String => unreachable!(),
            }
        };
        assert_eq!(s, types::OK, "{}", v.name);
    }
}

/// Every controller output read through the C API into an `Outputs`.
fn get_outputs(c: Component) -> Outputs {
    let mut o = Outputs::default();
    for (r, v) in vars(Which::Controller).iter().enumerate() {
        let variables::Slot::Output(var) = v.slot else {
            continue;
        };
        let r = r as u32;
        let x = match v.ty {
            variables::Type::Real => get_real(c, r).1,
            variables::Type::Integer => {
                let mut i = 0;
                // SAFETY: one element each.
                assert_eq!(unsafe { fmi2GetInteger(c, &r, 1, &mut i) }, types::OK);
                f64::from(i)
            }
            variables::Type::Boolean => {
                let mut b = 0;
                // SAFETY: one element each.
                assert_eq!(unsafe { fmi2GetBoolean(c, &r, 1, &mut b) }, types::OK);
                f64::from(b)
            }
            variables::Type::String => unreachable!(),
        };
        var.set(&mut o, x).unwrap();
    }
    o
}

/// A plausible cruising input: two units at 1200 rpm in 4th gear, batteries
/// at 55 %, 300 kW requested.
fn cruising(request_w: f32) -> Inputs {
    let mut i = Inputs {
        traction_power_request_w: request_w,
        vehicle_speed_mps: 15.0,
        ..Inputs::default()
    };
    for u in i.units.iter_mut().take(2) {
        u.engine_speed_radps = 125.7;
        u.mg_speed_radps = 125.7;
        u.engine_running = true;
        u.engine_max_power_w = 330_000.0;
        u.pto_power_w = 10_000.0;
        u.mg_max_motor_power_w = 300_000.0;
        u.mg_max_generator_power_w = 300_000.0;
        u.mg_temperature_k = 330.0;
        u.gearbox_max_power_w = 600_000.0;
        u.gearbox_min_power_w = -600_000.0;
        u.gear = 4;
        u.clutch_closed = true;
    }
    for b in i.batteries.iter_mut().take(2) {
        b.soc = 0.55;
        b.voltage_v = 670.0;
        b.max_discharge_current_a = 300.0;
        b.max_charge_current_a = 300.0;
        b.connected = true;
        b.aux_power_w = 15_000.0;
    }
    i
}

#[test]
fn the_controller_steps_like_the_core() {
    let c = instantiate(Which::Controller);
    assert_eq!(init(c), types::OK);
    let mut core: pma_core::Pma =
        pma_core::Pma::new(variables::default_params().validate().unwrap());
    for k in 0..200 {
        let inputs = cruising(100_000.0 + 2_000.0 * k as f32);
        set_inputs(c, &inputs);
        // SAFETY: live component.
        let status = unsafe { fmi2DoStep(c, k as f64 * 0.01, 0.01, 1) };
        assert_eq!(status, types::OK);
        let want = core.step(&inputs);
        assert_eq!(get_outputs(c), want, "step {k}");
    }
    // A communication step of 5 Ts runs five controller steps.
    // SAFETY: live component.
    assert_eq!(unsafe { fmi2DoStep(c, 2.0, 0.05, 1) }, types::OK);
    let inputs = cruising(100_000.0 + 2_000.0 * 199.0);
    let mut want = Outputs::default();
    for _ in 0..5 {
        want = core.step(&inputs);
    }
    assert_eq!(get_outputs(c), want);
    free(c);
}

#[test]
fn a_bad_parameter_is_an_error_naming_it() {
    let c = instantiate(Which::Controller);
    assert_eq!(
        set_real(c, vr(Which::Controller, "soc_max"), 0.2),
        types::OK
    );
    assert_eq!(init(c), types::ERROR);
    let m = message(c);
    assert!(
        m.contains("`soc_max`") && m.contains("fmi2ExitInitializationMode"),
        "{m}"
    );
    // SAFETY: live component.
    assert_eq!(unsafe { phase(c) }, Some(Phase::Initialization));
    // Fixed, initialisation succeeds.
    assert_eq!(
        set_real(c, vr(Which::Controller, "soc_max"), 0.8),
        types::OK
    );
    // SAFETY: live component.
    assert_eq!(unsafe { fmi2ExitInitializationMode(c) }, types::OK);
    free(c);

    // A value the field cannot hold is refused when set.
    let c = instantiate(Which::Controller);
    let r = vr(Which::Controller, "topology");
    // SAFETY: one element each.
    assert_eq!(unsafe { fmi2SetInteger(c, &r, 1, &7) }, types::ERROR);
    assert!(message(c).contains("`topology`"), "{}", message(c));
    // NaN into a real parameter is caught by the validation, named.
    assert_eq!(
        set_real(c, vr(Which::Controller, "ts_s"), f64::NAN),
        types::OK
    );
    assert_eq!(init(c), types::ERROR);
    assert!(
        message(c).contains("`ts_s` must be finite"),
        "{}",
        message(c)
    );
    free(c);
}

#[test]
fn calls_out_of_order_are_errors_not_crashes() {
    let c = instantiate(Which::Controller);
    // SAFETY: live component, valid or deliberately NULL arrays.
    unsafe {
        assert_eq!(fmi2DoStep(c, 0.0, 0.01, 1), types::ERROR);
        assert!(message(c).contains("fmi2DoStep"), "{}", message(c));
        assert_eq!(fmi2ExitInitializationMode(c), types::ERROR);
        assert_eq!(fmi2Terminate(c), types::ERROR);
        // Wrong type, unknown reference, output, NULL array.
        let r = vr(Which::Controller, "gear_0");
        assert_eq!(get_real(c, r).0, types::ERROR);
        assert!(message(c).contains("`gear_0`") && message(c).contains("Integer"));
        assert_eq!(get_real(c, 100_000).0, types::ERROR);
        assert_eq!(set_real(c, vr(Which::Controller, "psi"), 0.5), types::ERROR);
        let r = vr(Which::Controller, "ts_s");
        assert_eq!(fmi2GetReal(c, &r, 1, std::ptr::null_mut()), types::ERROR);
        assert_eq!(
            fmi2GetReal(c, std::ptr::null(), 0, std::ptr::null_mut()),
            types::OK
        );
    }
    assert_eq!(init(c), types::OK);
    // SAFETY: live component.
    unsafe {
        // Parameters are fixed now; a step size that is no multiple of Ts.
        assert_eq!(
            set_real(c, vr(Which::Controller, "ts_s"), 0.02),
            types::ERROR
        );
        assert!(message(c).contains("fixed"), "{}", message(c));
        assert_eq!(fmi2DoStep(c, 0.0, 0.015, 1), types::ERROR);
        assert_eq!(fmi2DoStep(c, 0.0, -0.01, 1), types::ERROR);
        assert_eq!(fmi2DoStep(c, 0.0, 0.01, 1), types::OK);
        assert_eq!(fmi2Terminate(c), types::OK);
        assert_eq!(fmi2DoStep(c, 0.01, 0.01, 1), types::ERROR);
        // Reset: instantiated again, defaults back.
        assert_eq!(fmi2Reset(c), types::OK);
        assert_eq!(init(c), types::OK);
        // Functions without meaning here.
        assert_eq!(fmi2CancelStep(c), types::ERROR);
        assert_eq!(
            fmi2GetDirectionalDerivative(
                c,
                std::ptr::null(),
                0,
                std::ptr::null(),
                0,
                std::ptr::null(),
                std::ptr::null_mut()
            ),
            types::ERROR
        );
        let mut size = 0usize;
        assert_eq!(
            fmi2SerializedFMUstateSize(c, std::ptr::null_mut(), &mut size),
            types::ERROR
        );
        // NULL component.
        assert_eq!(fmi2DoStep(std::ptr::null_mut(), 0.0, 0.01, 1), types::ERROR);
        fmi2FreeInstance(std::ptr::null_mut());
    }
    free(c);
}

#[test]
fn instantiation_refuses_other_guids_and_model_exchange() {
    let name = CString::new("x").unwrap();
    let bad = CString::new("{00000000-0000-0000-0000-000000000000}").unwrap();
    let good = CString::new(guid(Which::Controller)).unwrap();
    let null: *const c_char = std::ptr::null();
    // SAFETY: valid or NULL strings, NULL callbacks.
    unsafe {
        let c = fmi2Instantiate(name.as_ptr(), 1, bad.as_ptr(), null, std::ptr::null(), 0, 0);
        assert!(c.is_null());
        let c = fmi2Instantiate(
            name.as_ptr(),
            0,
            good.as_ptr(),
            null,
            std::ptr::null(),
            0,
            0,
        );
        assert!(c.is_null());
        let c = fmi2Instantiate(null, 1, good.as_ptr(), null, std::ptr::null(), 0, 0);
        assert!(c.is_null());
    }
}

#[test]
fn a_saved_state_replays_the_same_outputs() {
    let c = instantiate(Which::Controller);
    assert_eq!(init(c), types::OK);
    let step = |k: usize| {
        set_inputs(c, &cruising(50_000.0 + 7_000.0 * k as f32));
        // SAFETY: live component.
        let status = unsafe { fmi2DoStep(c, k as f64 * 0.01, 0.01, 1) };
        assert_eq!(status, types::OK);
        get_outputs(c)
    };
    for k in 0..50 {
        step(k);
    }
    let mut state: types::FmuState = std::ptr::null_mut();
    // SAFETY: live component, writable state pointer.
    assert_eq!(unsafe { fmi2GetFMUstate(c, &mut state) }, types::OK);
    let first: Vec<Outputs> = (50..120).map(step).collect();
    // SAFETY: the state from fmi2GetFMUstate.
    assert_eq!(unsafe { fmi2SetFMUstate(c, state) }, types::OK);
    let again: Vec<Outputs> = (50..120).map(step).collect();
    assert_eq!(first, again);
    // The replay is not trivially equal: the outputs changed over the steps.
    assert_ne!(first[0], first[69]);
    // SAFETY: frees the state once; NULL afterwards.
    unsafe {
        assert_eq!(fmi2FreeFMUstate(c, &mut state), types::OK);
        assert!(state.is_null());
        assert_eq!(fmi2SetFMUstate(c, state), types::ERROR);
    }
    free(c);
}

#[test]
fn the_plant_loads_its_journey_and_names_a_bad_track() {
    let c = instantiate(Which::Plant);
    let track = vr(Which::Plant, "track");
    let bad = CString::new("no-such-track").unwrap();
    // SAFETY: one element each.
    unsafe {
        assert_eq!(fmi2SetString(c, &track, 1, &bad.as_ptr()), types::OK);
    }
    assert_eq!(init(c), types::ERROR);
    assert!(message(c).contains("no-such-track"), "{}", message(c));
    let good = CString::new("staudenbahn-oneway").unwrap();
    // SAFETY: one element each; the returned pointer is read before the next call.
    unsafe {
        assert_eq!(fmi2SetString(c, &track, 1, &good.as_ptr()), types::OK);
        assert_eq!(fmi2ExitInitializationMode(c), types::OK);
        let mut p: *const c_char = std::ptr::null();
        assert_eq!(fmi2GetString(c, &track, 1, &mut p), types::OK);
        assert_eq!(
            std::ffi::CStr::from_ptr(p).to_str().unwrap(),
            "staudenbahn-oneway"
        );
    }
    let soc = get_real(c, vr(Which::Plant, "battery_soc_0")).1;
    assert_eq!(
        soc,
        f64::from(variables::default_params().soc_target as f32)
    );
    assert_eq!(get_real(c, vr(Which::Plant, "speed_mps")).1, 0.0);
    // Standing at the first stop with idle commands: the plant steps, no
    // fuel appears from nowhere (the engines are off: engine_on false).
    // SAFETY: live component.
    unsafe {
        for k in 0..100 {
            assert_eq!(fmi2DoStep(c, k as f64 * 0.01, 0.01, 1), types::OK);
        }
        let mut over = 1;
        assert_eq!(
            fmi2GetBooleanStatus(c, types::TERMINATED, &mut over),
            types::OK
        );
        assert_eq!(over, types::FALSE);
        let mut t = 0.0;
        assert_eq!(
            fmi2GetRealStatus(c, types::LAST_SUCCESSFUL_TIME, &mut t),
            types::OK
        );
        assert!((t - 1.0).abs() < 1e-12, "{t}");
    }
    assert_eq!(get_real(c, vr(Which::Plant, "position_m")).1, 0.0);
    free(c);

    // soc0 outside 0..=1 is refused by name.
    let c = instantiate(Which::Plant);
    assert_eq!(set_real(c, vr(Which::Plant, "soc0"), 1.5), types::OK);
    assert_eq!(init(c), types::ERROR);
    assert!(message(c).contains("`soc0`"), "{}", message(c));
    free(c);
}
