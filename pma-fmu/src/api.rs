//! The exported C functions of FMI 2.0 (common and co-simulation), written
//! by hand. Each one checks its pointers, runs the instance operation inside
//! `catch_unwind` (no panic crosses the C boundary: a panic becomes
//! `fmi2Fatal` with a logged message), and logs every error with the
//! function's name. Functions without a meaning for these models
//! (derivatives, serialised states, asynchronous steps) return `fmi2Error`.

use crate::instance::{Instance, Phase, Snapshot};
use crate::model_description::{which_by_guid, Which};
use crate::types::*;
use crate::variables::Type;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// The instance behind `c`, or `None` for NULL.
///
/// # Safety
/// `c` is NULL or a component returned by [`fmi2Instantiate`] and not yet
/// freed, used by one thread at a time (the FMI 2.0 contract).
unsafe fn instance<'a>(c: Component) -> Option<&'a mut Instance> {
    // SAFETY: by the function's contract `c` is NULL or points to a live
    // `Instance` created by `Box::into_raw` in `fmi2Instantiate`.
    unsafe { c.cast::<Instance>().as_mut() }
}

/// Runs `f` on the instance `c`: NULL → `fmi2Error`; `Err` → logged,
/// `fmi2Error`; a panic → logged, `fmi2Fatal`.
///
/// # Safety
/// As [`instance`].
unsafe fn call(
    c: Component,
    function: &str,
    f: impl FnOnce(&mut Instance) -> Result<Status, String>,
) -> Status {
    // SAFETY: forwarded contract.
    let Some(inst) = (unsafe { instance(c) }) else {
        return ERROR;
    };
    match catch_unwind(AssertUnwindSafe(|| f(&mut *inst))) {
        Ok(Ok(status)) => status,
        Ok(Err(message)) => {
            inst.log(ERROR, "logStatusError", &format!("{function}: {message}"));
            ERROR
        }
        Err(_) => {
            inst.log(
                FATAL,
                "logStatusFatal",
                &format!("{function}: internal error (panic caught at the FMI boundary)"),
            );
            FATAL
        }
    }
}

/// A C array of `n` elements as a slice (`&[]` for `n == 0`).
///
/// # Safety
/// `p` is NULL or points to `n` initialised elements valid for the call.
unsafe fn slice<'a, T>(p: *const T, n: usize) -> Result<&'a [T], String> {
    if n == 0 {
        Ok(&[])
    } else if p.is_null() {
        Err("NULL array".into())
    } else {
        // SAFETY: non-NULL and `n` elements by the function's contract.
        Ok(unsafe { std::slice::from_raw_parts(p, n) })
    }
}

/// A mutable C array of `n` elements as a slice.
///
/// # Safety
/// `p` is NULL or points to `n` writable elements valid for the call.
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Result<&'a mut [T], String> {
    if n == 0 {
        Ok(&mut [])
    } else if p.is_null() {
        Err("NULL array".into())
    } else {
        // SAFETY: non-NULL and `n` writable elements by the function's contract.
        Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
    }
}

/// A C string as `&str` (`None` for NULL or not UTF-8).
///
/// # Safety
/// `p` is NULL or a NUL-terminated string valid for the call.
unsafe fn text<'a>(p: *const c_char) -> Option<&'a str> {
    if p.is_null() {
        None
    } else {
        // SAFETY: non-NULL and NUL-terminated by the function's contract.
        unsafe { CStr::from_ptr(p) }.to_str().ok()
    }
}

/// `fmi2GetTypesPlatform`.
#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`.
#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2Instantiate`: a co-simulation instance of the model whose GUID is
/// `guid`; NULL (logged when a logger is given) for model exchange, an
/// unknown GUID or a NULL name.
///
/// # Safety
/// The strings are NULL or NUL-terminated; `functions` is NULL or points to
/// a valid `fmi2CallbackFunctions` that outlives the instance.
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: *const c_char,
    fmu_type: c_int,
    guid: *const c_char,
    _resource_location: *const c_char,
    functions: *const CallbackFunctions,
    _visible: Boolean,
    logging_on: Boolean,
) -> Component {
    let made = catch_unwind(|| {
        // SAFETY: NULL or a valid struct by the function's contract.
        let cb = unsafe { functions.as_ref() }.copied();
        let logger = cb.and_then(|f| f.logger);
        let env = cb.map_or(std::ptr::null_mut(), |f| f.component_environment);
        // SAFETY: NULL or NUL-terminated by the function's contract.
        let name = unsafe { text(instance_name) }.unwrap_or("");
        // SAFETY: as above.
        let guid = unsafe { text(guid) }.unwrap_or("");
        let cname = CString::new(name).unwrap_or_default();
        let which = which_by_guid(guid);
        let mut inst = Instance::new(
            cname,
            which.unwrap_or(Which::Controller),
            logger,
            env,
            logging_on != FALSE,
        );
        let problem = if instance_name.is_null() || name.is_empty() {
            Some("fmi2Instantiate: the instance name is NULL or empty".to_string())
        } else if fmu_type != CO_SIMULATION {
            Some(format!(
                "fmi2Instantiate: fmuType {fmu_type}: this FMU supports co-simulation (1) only"
            ))
        } else if which.is_none() {
            Some(format!(
                "fmi2Instantiate: GUID `{guid}` is not pma's ({}) or pma_plant's ({}) of this build",
                crate::model_description::guid(Which::Controller),
                crate::model_description::guid(Which::Plant)
            ))
        } else {
            None
        };
        match problem {
            Some(p) => {
                inst.log(ERROR, "logStatusError", &p);
                std::ptr::null_mut()
            }
            None => Box::into_raw(Box::new(inst)).cast::<c_void>(),
        }
    });
    made.unwrap_or(std::ptr::null_mut())
}

/// `fmi2FreeInstance` (NULL is ignored).
///
/// # Safety
/// `c` is NULL or a live component; it is not used afterwards.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: Component) {
    if !c.is_null() {
        // SAFETY: `c` came from `Box::into_raw` in fmi2Instantiate and is
        // freed exactly once (the caller's contract).
        let boxed = unsafe { Box::from_raw(c.cast::<Instance>()) };
        let _ = catch_unwind(AssertUnwindSafe(move || drop(boxed)));
    }
}

/// `fmi2SetDebugLogging`: informational messages on or off (errors and
/// warnings are always logged); categories are not filtered.
///
/// # Safety
/// `c` is NULL or a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: Component,
    logging_on: Boolean,
    _n_categories: usize,
    _categories: *const *const c_char,
) -> Status {
    // SAFETY: forwarded contract.
    unsafe {
        call(c, "fmi2SetDebugLogging", |i| {
            i.set_logging(logging_on != FALSE);
            Ok(OK)
        })
    }
}

/// `fmi2SetupExperiment` (tolerance and stop time are not used).
///
/// # Safety
/// `c` is NULL or a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: Component,
    _tolerance_defined: Boolean,
    _tolerance: f64,
    start_time: f64,
    _stop_time_defined: Boolean,
    _stop_time: f64,
) -> Status {
    // SAFETY: forwarded contract.
    unsafe {
        call(c, "fmi2SetupExperiment", |i| {
            i.setup_experiment(start_time).map(|()| OK)
        })
    }
}

/// `fmi2EnterInitializationMode`.
///
/// # Safety
/// `c` is NULL or a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Component) -> Status {
    // SAFETY: forwarded contract.
    unsafe {
        call(c, "fmi2EnterInitializationMode", |i| {
            i.enter_initialization().map(|()| OK)
        })
    }
}

/// `fmi2ExitInitializationMode`: parameters validated, a bad one an
/// `fmi2Error` with a message naming it.
///
/// # Safety
/// `c` is NULL or a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Component) -> Status {
    // SAFETY: forwarded contract.
    unsafe {
        call(c, "fmi2ExitInitializationMode", |i| {
            i.exit_initialization().map(|()| OK)
        })
    }
}

/// `fmi2Terminate`.
///
/// # Safety
/// `c` is NULL or a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: Component) -> Status {
    // SAFETY: forwarded contract.
    unsafe { call(c, "fmi2Terminate", |i| i.terminate().map(|()| OK)) }
}

/// `fmi2Reset`.
///
/// # Safety
/// `c` is NULL or a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: Component) -> Status {
    // SAFETY: forwarded contract.
    unsafe {
        call(c, "fmi2Reset", |i| {
            i.reset();
            Ok(OK)
        })
    }
}

/// Reads `nvr` number variables of type `ty` through `put`.
///
/// # Safety
/// `c` NULL or live; `vr` and `value` NULL or `nvr` elements.
unsafe fn get_numbers<T>(
    c: Component,
    function: &str,
    ty: Type,
    vr: *const ValueReference,
    nvr: usize,
    value: *mut T,
    put: impl Fn(f64) -> T,
) -> Status {
    let f = |i: &mut Instance| {
        // SAFETY: `nvr` elements each (the caller's contract).
        let (vr, out) = unsafe { (slice(vr, nvr)?, slice_mut(value, nvr)?) };
        for (r, o) in vr.iter().zip(out.iter_mut()) {
            *o = put(i.get_number(*r, ty)?);
        }
        Ok(OK)
    };
    // SAFETY: forwarded contract.
    unsafe { call(c, function, f) }
}

/// Writes `nvr` number variables of type `ty` from `take`.
///
/// # Safety
/// `c` NULL or live; `vr` and `value` NULL or `nvr` elements.
unsafe fn set_numbers<T: Copy>(
    c: Component,
    function: &str,
    ty: Type,
    vr: *const ValueReference,
    nvr: usize,
    value: *const T,
    take: impl Fn(T) -> f64,
) -> Status {
    let f = |i: &mut Instance| {
        // SAFETY: `nvr` elements each (the caller's contract).
        let (vr, values) = unsafe { (slice(vr, nvr)?, slice(value, nvr)?) };
        for (r, v) in vr.iter().zip(values.iter()) {
            i.set_number(*r, ty, take(*v))?;
        }
        Ok(OK)
    };
    // SAFETY: forwarded contract.
    unsafe { call(c, function, f) }
}

/// `fmi2GetReal`.
///
/// # Safety
/// `c` NULL or live; `vr` and `value` NULL or `nvr` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: Component,
    vr: *const ValueReference,
    nvr: usize,
    value: *mut f64,
) -> Status {
    // SAFETY: forwarded contract.
    unsafe { get_numbers(c, "fmi2GetReal", Type::Real, vr, nvr, value, |x| x) }
}

/// `fmi2GetInteger`.
///
/// # Safety
/// `c` NULL or live; `vr` and `value` NULL or `nvr` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: Component,
    vr: *const ValueReference,
    nvr: usize,
    value: *mut c_int,
) -> Status {
    // The tables' integers are u8, u16 and enum numbers and flags below
    // 2^31: the conversion is exact.
    // SAFETY: forwarded contract.
    unsafe {
        get_numbers(c, "fmi2GetInteger", Type::Integer, vr, nvr, value, |x| {
            x as c_int
        })
    }
}

/// `fmi2GetBoolean`.
///
/// # Safety
/// `c` NULL or live; `vr` and `value` NULL or `nvr` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: Component,
    vr: *const ValueReference,
    nvr: usize,
    value: *mut Boolean,
) -> Status {
    // SAFETY: forwarded contract.
    unsafe {
        get_numbers(c, "fmi2GetBoolean", Type::Boolean, vr, nvr, value, |x| {
            if x != 0.0 {
                TRUE
            } else {
                FALSE
            }
        })
    }
}

/// `fmi2GetString`: the pointers stay valid until the next call on `c`.
///
/// # Safety
/// `c` NULL or live; `vr` and `value` NULL or `nvr` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: Component,
    vr: *const ValueReference,
    nvr: usize,
    value: *mut *const c_char,
) -> Status {
    let f = |i: &mut Instance| {
        // SAFETY: `nvr` elements each (the caller's contract).
        let (vr, out) = unsafe { (slice(vr, nvr)?, slice_mut(value, nvr)?) };
        let mut texts = Vec::with_capacity(nvr);
        for r in vr {
            texts.push(CString::new(i.get_string(*r)?).unwrap_or_default());
        }
        i.strings = texts;
        for (o, s) in out.iter_mut().zip(i.strings.iter()) {
            *o = s.as_ptr();
        }
        Ok(OK)
    };
    // SAFETY: forwarded contract.
    unsafe { call(c, "fmi2GetString", f) }
}

/// `fmi2SetReal`.
///
/// # Safety
/// `c` NULL or live; `vr` and `value` NULL or `nvr` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: Component,
    vr: *const ValueReference,
    nvr: usize,
    value: *const f64,
) -> Status {
    // SAFETY: forwarded contract.
    unsafe { set_numbers(c, "fmi2SetReal", Type::Real, vr, nvr, value, |x| x) }
}

/// `fmi2SetInteger`.
///
/// # Safety
/// `c` NULL or live; `vr` and `value` NULL or `nvr` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: Component,
    vr: *const ValueReference,
    nvr: usize,
    value: *const c_int,
) -> Status {
    // SAFETY: forwarded contract.
    unsafe {
        set_numbers(
            c,
            "fmi2SetInteger",
            Type::Integer,
            vr,
            nvr,
            value,
            f64::from,
        )
    }
}

/// `fmi2SetBoolean`: any non-zero `fmi2Boolean` is true.
///
/// # Safety
/// `c` NULL or live; `vr` and `value` NULL or `nvr` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: Component,
    vr: *const ValueReference,
    nvr: usize,
    value: *const Boolean,
) -> Status {
    // SAFETY: forwarded contract.
    unsafe {
        set_numbers(c, "fmi2SetBoolean", Type::Boolean, vr, nvr, value, |b| {
            f64::from(u8::from(b != FALSE))
        })
    }
}

/// `fmi2SetString`.
///
/// # Safety
/// `c` NULL or live; `vr` and `value` NULL or `nvr` elements, each string
/// NUL-terminated.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: Component,
    vr: *const ValueReference,
    nvr: usize,
    value: *const *const c_char,
) -> Status {
    let f = |i: &mut Instance| {
        // SAFETY: `nvr` elements each (the caller's contract).
        let (vr, values) = unsafe { (slice(vr, nvr)?, slice(value, nvr)?) };
        for (r, p) in vr.iter().zip(values.iter()) {
            // SAFETY: each string NUL-terminated (the caller's contract).
            let s = unsafe { text(*p) }
                .ok_or_else(|| format!("value reference {r}: NULL or not UTF-8"))?;
            i.set_string(*r, s)?;
        }
        Ok(OK)
    };
    // SAFETY: forwarded contract.
    unsafe { call(c, "fmi2SetString", f) }
}

/// `fmi2GetFMUstate`: a copy of the whole model (a new one, or written
/// over `*state` when that is one of ours).
///
/// # Safety
/// `c` NULL or live; `state` NULL or a writable pointer holding NULL or a
/// state from this function not yet freed.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: Component, state: *mut FmuState) -> Status {
    let f = |i: &mut Instance| {
        // SAFETY: NULL or writable (the caller's contract).
        let slot = unsafe { state.as_mut() }.ok_or("NULL state pointer")?;
        let snap = i.snapshot();
        // SAFETY: `*slot` is NULL or a live `Snapshot` from `Box::into_raw`.
        match unsafe { slot.cast::<Snapshot>().as_mut() } {
            Some(old) => *old = snap,
            None => *slot = Box::into_raw(Box::new(snap)).cast::<c_void>(),
        }
        Ok(OK)
    };
    // SAFETY: forwarded contract.
    unsafe { call(c, "fmi2GetFMUstate", f) }
}

/// `fmi2SetFMUstate`.
///
/// # Safety
/// `c` NULL or live; `state` NULL or a state from [`fmi2GetFMUstate`] not yet freed.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: Component, state: FmuState) -> Status {
    let f = |i: &mut Instance| {
        // SAFETY: NULL or a live `Snapshot` (the caller's contract).
        let snap = unsafe { state.cast::<Snapshot>().as_ref() }.ok_or("NULL FMU state")?;
        i.restore(snap).map(|()| OK)
    };
    // SAFETY: forwarded contract.
    unsafe { call(c, "fmi2SetFMUstate", f) }
}

/// `fmi2FreeFMUstate`: frees `*state` and sets it to NULL.
///
/// # Safety
/// `c` NULL or live; `state` NULL or pointing to NULL or a live state.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: Component, state: *mut FmuState) -> Status {
    let f = |_: &mut Instance| {
        // SAFETY: NULL or writable (the caller's contract).
        if let Some(slot) = unsafe { state.as_mut() } {
            if !slot.is_null() {
                // SAFETY: a `Snapshot` from `Box::into_raw`, freed once.
                drop(unsafe { Box::from_raw(slot.cast::<Snapshot>()) });
                *slot = std::ptr::null_mut();
            }
        }
        Ok(OK)
    };
    // SAFETY: forwarded contract.
    unsafe { call(c, "fmi2FreeFMUstate", f) }
}

/// An error for a function these models do not provide.
///
/// # Safety
/// `c` NULL or live.
unsafe fn unsupported(c: Component, function: &str, why: &str) -> Status {
    // SAFETY: forwarded contract.
    unsafe { call(c, function, |_| Err(why.to_string())) }
}

/// `fmi2SerializedFMUstateSize`: not supported (`canSerializeFMUstate="false"`).
///
/// # Safety
/// `c` NULL or live.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: Component,
    _state: FmuState,
    _size: *mut usize,
) -> Status {
    // SAFETY: forwarded contract.
    unsafe {
        unsupported(
            c,
            "fmi2SerializedFMUstateSize",
            "FMU states cannot be serialised",
        )
    }
}

/// `fmi2SerializeFMUstate`: not supported.
///
/// # Safety
/// `c` NULL or live.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: Component,
    _state: FmuState,
    _bytes: *mut c_char,
    _size: usize,
) -> Status {
    // SAFETY: forwarded contract.
    unsafe {
        unsupported(
            c,
            "fmi2SerializeFMUstate",
            "FMU states cannot be serialised",
        )
    }
}

/// `fmi2DeSerializeFMUstate`: not supported.
///
/// # Safety
/// `c` NULL or live.
#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: Component,
    _bytes: *const c_char,
    _size: usize,
    _state: *mut FmuState,
) -> Status {
    // SAFETY: forwarded contract.
    unsafe {
        unsupported(
            c,
            "fmi2DeSerializeFMUstate",
            "FMU states cannot be serialised",
        )
    }
}

/// `fmi2GetDirectionalDerivative`: not provided (`providesDirectionalDerivative` is false).
///
/// # Safety
/// `c` NULL or live.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: Component,
    _unknown: *const ValueReference,
    _n_unknown: usize,
    _known: *const ValueReference,
    _n_known: usize,
    _dv_known: *const f64,
    _dv_unknown: *mut f64,
) -> Status {
    // SAFETY: forwarded contract.
    unsafe {
        unsupported(
            c,
            "fmi2GetDirectionalDerivative",
            "directional derivatives are not provided",
        )
    }
}

/// `fmi2SetRealInputDerivatives`: not supported (`canInterpolateInputs="false"`).
///
/// # Safety
/// `c` NULL or live.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: Component,
    _vr: *const ValueReference,
    _nvr: usize,
    _order: *const c_int,
    _value: *const f64,
) -> Status {
    // SAFETY: forwarded contract.
    unsafe {
        unsupported(
            c,
            "fmi2SetRealInputDerivatives",
            "inputs are held over a step; input derivatives are not used",
        )
    }
}

/// `fmi2GetRealOutputDerivatives`: not supported (`maxOutputDerivativeOrder="0"`).
///
/// # Safety
/// `c` NULL or live.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: Component,
    _vr: *const ValueReference,
    _nvr: usize,
    _order: *const c_int,
    _value: *mut f64,
) -> Status {
    // SAFETY: forwarded contract.
    unsafe {
        unsupported(
            c,
            "fmi2GetRealOutputDerivatives",
            "output derivatives are not provided",
        )
    }
}

/// `fmi2DoStep`: `communication_step_size / step` model steps, synchronous;
/// an error before initialisation; the plant returns `fmi2Discard` once its
/// journey has ended.
///
/// # Safety
/// `c` NULL or live.
#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: Component,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior: Boolean,
) -> Status {
    // SAFETY: forwarded contract.
    unsafe {
        call(c, "fmi2DoStep", |i| {
            i.do_step(current_communication_point, communication_step_size)
        })
    }
}

/// `fmi2CancelStep`: steps are synchronous, there is nothing to cancel.
///
/// # Safety
/// `c` NULL or live.
#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: Component) -> Status {
    // SAFETY: forwarded contract.
    unsafe {
        unsupported(
            c,
            "fmi2CancelStep",
            "steps are synchronous; nothing to cancel",
        )
    }
}

/// `fmi2GetStatus`: no asynchronous step is ever pending.
///
/// # Safety
/// `c` NULL or live.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(
    c: Component,
    _kind: StatusKind,
    _value: *mut Status,
) -> Status {
    // SAFETY: forwarded contract.
    unsafe {
        unsupported(
            c,
            "fmi2GetStatus",
            "steps are synchronous; no fmi2DoStepStatus or fmi2PendingStatus",
        )
    }
}

/// `fmi2GetRealStatus`: `fmi2LastSuccessfulTime`.
///
/// # Safety
/// `c` NULL or live; `value` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: Component,
    kind: StatusKind,
    value: *mut f64,
) -> Status {
    let f = |i: &mut Instance| {
        if kind != LAST_SUCCESSFUL_TIME {
            return Err(format!(
                "status kind {kind}: only fmi2LastSuccessfulTime (2)"
            ));
        }
        // SAFETY: NULL or writable (the caller's contract).
        *unsafe { value.as_mut() }.ok_or("NULL value pointer")? = i.time_s();
        Ok(OK)
    };
    // SAFETY: forwarded contract.
    unsafe { call(c, "fmi2GetRealStatus", f) }
}

/// `fmi2GetIntegerStatus`: no integer status exists.
///
/// # Safety
/// `c` NULL or live.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: Component,
    _kind: StatusKind,
    _value: *mut c_int,
) -> Status {
    // SAFETY: forwarded contract.
    unsafe {
        unsupported(
            c,
            "fmi2GetIntegerStatus",
            "FMI 2.0 defines no integer status",
        )
    }
}

/// `fmi2GetBooleanStatus`: `fmi2Terminated` (the plant's journey has ended).
///
/// # Safety
/// `c` NULL or live; `value` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: Component,
    kind: StatusKind,
    value: *mut Boolean,
) -> Status {
    let f = |i: &mut Instance| {
        if kind != TERMINATED {
            return Err(format!("status kind {kind}: only fmi2Terminated (3)"));
        }
        // SAFETY: NULL or writable (the caller's contract).
        *unsafe { value.as_mut() }.ok_or("NULL value pointer")? =
            if i.journey_over() { TRUE } else { FALSE };
        Ok(OK)
    };
    // SAFETY: forwarded contract.
    unsafe { call(c, "fmi2GetBooleanStatus", f) }
}

/// `fmi2GetStringStatus`: no string status is provided.
///
/// # Safety
/// `c` NULL or live.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: Component,
    _kind: StatusKind,
    _value: *mut *const c_char,
) -> Status {
    // SAFETY: forwarded contract.
    unsafe { unsupported(c, "fmi2GetStringStatus", "no string status is provided") }
}

/// The last message an instance logged (Rust tests without a C logger).
///
/// # Safety
/// `c` NULL or live.
pub unsafe fn last_message(c: Component) -> Option<String> {
    // SAFETY: forwarded contract.
    unsafe { instance(c) }.map(|i| i.last_message.clone())
}

/// The phase of an instance (Rust tests).
///
/// # Safety
/// `c` NULL or live.
pub unsafe fn phase(c: Component) -> Option<Phase> {
    // SAFETY: forwarded contract.
    unsafe { instance(c) }.map(|i| i.phase())
}
