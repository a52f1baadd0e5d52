//! The firmware's side of the host link (DESIGN §8): receive frames, check
//! them, run the controller on valid in-sequence steps, answer every frame,
//! and put the outputs in the safe state when the link goes silent.
//!
//! Deadline: one [`HostMsg::Step`] is answered within the controller period
//! `Ts` (10 ms); the step itself is measured by the board's counter
//! ([`Board::now`]) and reported in the answer. A route preview
//! ([`HostMsg::Route`], at a low rate between steps) is measured the same
//! way and must fit the same budget, so that it never delays the next step.
//!
//! Reset and watchdog: the link loop feeds the board's watchdog
//! ([`Board::watchdog_start`]); after every step the learnt state is written
//! to the retained RAM ([`crate::retained`]), outside the measured step, so a
//! reset at any point between steps loses none of it. At boot a valid image
//! is restored into the controller (and again after the first
//! [`HostMsg::Configure`] when no step has run since the boot); an invalid
//! one is counted and the controller starts from its defaults.

use crate::board::Board;
use crate::retained;
use crate::stack;
use core::mem::MaybeUninit;
use core::ptr::addr_of_mut;
use embedded_io::{Read, ReadReady, Write};
use pma_core::learnt::{LearntError, LearntState};
use pma_core::params::Params;
use pma_core::route::{RouteConfig, RoutePreview};
use pma_core::signals::Outputs;
use pma_core::wire::{
    encode, link_safe_outputs, BootInfo, EcuFault, FirmwareStats, FrameDecoder, Hello, HostMsg,
    LinkCounters, LinkError, TargetMsg, MAX_FRAME_LEN, PROTOCOL_VERSION,
};
use pma_core::Pma;

/// Link timeout: no valid frame for this long puts the outputs in the safe
/// state, ms (virtual time under QEMU: 10 controller periods of 10 ms).
pub const LINK_TIMEOUT_MS: u32 = 100;

/// Number of candidate splits of the firmware's controller (DESIGN §9 budget
/// is stated for K = 64).
pub const K: usize = 64;

/// The link state and the controller it feeds.
pub struct Link<B: Board> {
    board: B,
    pma: Pma<K>,
    rx: FrameDecoder,
    counters: LinkCounters,
    expected_seq: u32,
    steps: u32,
    step_count_max: u32,
    last_outputs: Outputs,
    /// Ticks since the last valid frame (saturating).
    silent_ticks: u64,
    last_now: u32,
    timed_out: bool,
    tx: [u8; MAX_FRAME_LEN],
    boot: BootInfo,
    /// The learnt state restored at boot, until the first step (re-applied
    /// by a [`HostMsg::Configure`] before it).
    restored: Option<LearntState>,
    retain_count_max: u32,
    /// The last route preview received ([`HostMsg::Route`]), in static RAM
    /// with the rest of the link: copied here from the frame, it does not
    /// keep the decoded message alive on the stack.
    preview: RoutePreview,
}

impl<B: Board> Link<B> {
    /// Timeout in board ticks.
    const TIMEOUT_TICKS: u64 = B::TICK_HZ as u64 * LINK_TIMEOUT_MS as u64 / 1000;

    /// Builds the link around `board` and a controller with the built-in
    /// parameters ([`Params::vt642`]) in
    /// `slot`, field by field, so that the few KiB of state never pass
    /// through the stack (the boot frame would stay on it for good, `main`
    /// never returns).
    ///
    /// The compiled-in parameter set is validated here, once, before the
    /// first step; out of line, so that its frame is gone when the link runs.
    #[inline(never)]
    pub fn init_in(slot: &'static mut MaybeUninit<Self>, mut board: B) -> &'static mut Self {
        let params = match Params::vt642().validate() {
            Ok(p) => p,
            Err(_) => {
                defmt::error!("built-in parameters do not validate");
                board.exit(false)
            }
        };
        let last_now = board.now();
        let found = retained::boot();
        let mut pma = Pma::new(params);
        let mut images_refused = found.images_refused;
        let refused = match found.learnt {
            Ok(l) => match pma.restore(&l) {
                Ok(()) => None,
                Err(e) => {
                    retained::count_refused();
                    images_refused = images_refused.wrapping_add(1);
                    Some(e)
                }
            },
            Err(e) => Some(e),
        };
        let restored = found.learnt.ok().filter(|_| refused.is_none());
        let boot = BootInfo {
            cause: found.cause,
            resets: found.resets,
            refused,
            images_refused,
            watchdog_timeout_ms: B::WATCHDOG_TIMEOUT_MS,
        };
        let p = slot.as_mut_ptr();
        // SAFETY: every field is written exactly once before the reference is
        // made; `slot` is 'static and exclusively ours.
        unsafe {
            addr_of_mut!((*p).board).write(board);
            addr_of_mut!((*p).pma).write(pma);
            addr_of_mut!((*p).rx).write(FrameDecoder::new());
            addr_of_mut!((*p).counters).write(LinkCounters::default());
            addr_of_mut!((*p).expected_seq).write(0);
            addr_of_mut!((*p).steps).write(0);
            addr_of_mut!((*p).step_count_max).write(0);
            addr_of_mut!((*p).last_outputs).write(Outputs::default());
            addr_of_mut!((*p).silent_ticks).write(0);
            addr_of_mut!((*p).last_now).write(last_now);
            addr_of_mut!((*p).timed_out).write(false);
            addr_of_mut!((*p).tx).write([0; MAX_FRAME_LEN]);
            addr_of_mut!((*p).boot).write(boot);
            addr_of_mut!((*p).restored).write(restored);
            addr_of_mut!((*p).retain_count_max).write(0);
            addr_of_mut!((*p).preview).write(RoutePreview::default());
            &mut *p
        }
    }

    fn send(&mut self, msg: &TargetMsg) {
        // Every TargetMsg fits (tested in pma-core's wire tests); an encoding
        // failure would send nothing, and the host would time out on it.
        if let Ok(n) = encode(msg, &mut self.tx) {
            let serial = self.board.serial();
            let _ = serial.write_all(self.tx.get(..n).unwrap_or(&[]));
            let _ = serial.flush();
        }
    }

    fn reject(&mut self, code: LinkError) {
        self.counters.count(code);
        defmt::debug!("frame rejected: {}", defmt::Debug2Format(&code));
        let expected_seq = self.expected_seq;
        self.send(&TargetMsg::Error { code, expected_seq });
    }

    /// Advances the silence clock; fires the timeout once per silence.
    fn tick(&mut self) {
        let now = self.board.now();
        let dt = B::elapsed(self.last_now, now);
        self.last_now = now;
        self.silent_ticks = self.silent_ticks.saturating_add(u64::from(dt));
        if !self.timed_out && self.silent_ticks >= Self::TIMEOUT_TICKS {
            self.timed_out = true;
            self.counters.timeouts = self.counters.timeouts.wrapping_add(1);
            let outputs = link_safe_outputs(&self.last_outputs);
            let silent_us = (self.silent_ticks.saturating_mul(1_000_000) / u64::from(B::TICK_HZ))
                .min(u64::from(u32::MAX)) as u32;
            defmt::warn!("link timeout after {} us: safe state", silent_us);
            let expected_seq = self.expected_seq;
            self.send(&TargetMsg::Timeout {
                expected_seq,
                silent_us,
                outputs,
            });
        }
    }

    fn valid_frame(&mut self) {
        self.silent_ticks = 0;
        self.timed_out = false;
        self.expected_seq = self.expected_seq.wrapping_add(1);
        self.counters.accepted = self.counters.accepted.wrapping_add(1);
    }

    #[inline(never)]
    fn run_step(&mut self, inputs: &mut pma_core::signals::Inputs) -> (Outputs, u32) {
        #[cfg(feature = "deliberate-panic")]
        {
            // A panic the optimiser cannot remove: the release build must fail
            // to link (the no-panic proof), see `cargo xtask firmware`.
            let table = [1u32, 2, 3];
            let i = core::hint::black_box(inputs.units[0].gear as usize);
            core::hint::black_box(table[i]);
        }
        // Interrupts masked: the count holds the step alone (the watchdog's
        // exception, if due, runs right after).
        let (outputs, ticks) = cortex_m::interrupt::free(|_| {
            let t0 = self.board.now();
            // sanitised in place: the inputs are not needed afterwards
            let outputs = self.pma.step_in_place(inputs);
            let t1 = self.board.now();
            (outputs, B::elapsed(t0, t1))
        });
        self.restored = None;
        let t2 = self.board.now();
        retained::store(&self.pma.learnt_state());
        let t3 = self.board.now();
        self.retain_count_max = self.retain_count_max.max(B::elapsed(t2, t3));
        (outputs, ticks)
    }

    /// Fault injection: the unit fails now and does not answer.
    #[inline(never)]
    fn fail(&mut self, fault: EcuFault) -> ! {
        defmt::warn!("ECU fault: {}", fault);
        match fault {
            EcuFault::Reset => {}
            EcuFault::CorruptRetainedAndReset => retained::corrupt(),
            EcuFault::Hang => loop {
                // Waits for an event that never comes (a deadlocked wait):
                // serves nothing, feeds nothing; the watchdog's exception
                // wakes it and resets the core. (Under QEMU -icount a
                // sleeping core's virtual time runs at wall-clock speed, so
                // the reset comes after the watchdog time, not after
                // 10^9 spun instructions.)
                cortex_m::asm::wfi();
            },
        }
        retained::mark_reset(false);
        cortex_m::peripheral::SCB::sys_reset()
    }

    fn handle(&mut self, msg: HostMsg) {
        if msg.seq() != self.expected_seq {
            self.reject(LinkError::OutOfSequence);
            return;
        }
        self.valid_frame();
        match msg {
            HostMsg::Step { seq, mut inputs } => {
                let (outputs, ticks) = self.run_step(&mut inputs);
                let step_count = self.counts(ticks);
                self.steps = self.steps.wrapping_add(1);
                self.step_count_max = self.step_count_max.max(step_count);
                self.last_outputs = outputs;
                self.send(&TargetMsg::Outputs {
                    seq,
                    outputs,
                    step_count,
                });
            }
            HostMsg::Configure { seq, params } => self.configure(seq, &params),
            HostMsg::Calibrate { seq, iterations } => {
                let count = self.calibrate(iterations);
                self.send(&TargetMsg::Calibration {
                    seq,
                    iterations,
                    count,
                });
            }
            HostMsg::Stats { seq } => {
                let (stack_high_water_bytes, stack_painted_bytes) = stack::high_water();
                let counters = self.counters;
                let (steps, step_count_max) = (self.steps, self.step_count_max);
                let retain_count_max = self.counts(self.retain_count_max);
                self.send(&TargetMsg::Stats {
                    seq,
                    stats: FirmwareStats {
                        counters,
                        steps,
                        step_count_max,
                        stack_high_water_bytes,
                        stack_painted_bytes,
                        retain_count_max,
                    },
                });
            }
            HostMsg::EcuFault { fault, .. } => self.fail(fault),
            // out of line, the preview copied into the link's static state:
            // the route frames must enlarge this frame, which every step
            // passes through, as little as they can
            HostMsg::RouteMode { seq, config } => self.route_mode(seq, config),
            HostMsg::Route { seq, preview } => {
                self.preview = preview;
                self.route(seq);
            }
            HostMsg::Shutdown { seq } => {
                defmt::info!("shutdown after {} steps", self.steps);
                self.send(&TargetMsg::Bye { seq });
                self.board.exit(true);
            }
        }
    }

    /// Board ticks in the unit of the step count.
    fn counts(&self, ticks: u32) -> u32 {
        match B::COUNTER {
            pma_core::wire::StepCounter::QemuInstructions {
                instructions_per_tick,
            } => ticks.saturating_mul(instructions_per_tick),
            pma_core::wire::StepCounter::CpuCycles { .. } => ticks,
        }
    }

    /// Validates `params` and restarts the controller with them; answers.
    /// Kept out of line so its temporaries do not enlarge the frame of the
    /// step path.
    #[inline(never)]
    fn configure(&mut self, seq: u32, params: &Params) {
        let accepted = match params.validate() {
            Ok(valid) => {
                self.pma.reconfigure(valid);
                if let Some(l) = self.restored {
                    if self.pma.restore(&l).is_err() {
                        self.restored = None;
                        self.boot.refused = Some(LearntError::OutOfRange);
                        self.boot.images_refused = self.boot.images_refused.wrapping_add(1);
                        retained::count_refused();
                    }
                }
                self.last_outputs = Outputs::default();
                true
            }
            Err(_) => false,
        };
        defmt::info!("configure: accepted = {}", accepted);
        self.send(&TargetMsg::Configured { seq, accepted });
    }

    /// Sets the controller's route mode; answers. Out of line, like
    /// [`Link::route`].
    #[inline(never)]
    fn route_mode(&mut self, seq: u32, config: Option<RouteConfig>) {
        self.pma.set_route_mode(config);
        defmt::info!("route mode: {}", config.is_some());
        self.send(&TargetMsg::RouteMode {
            seq,
            enabled: config.is_some(),
        });
    }

    /// Hands the route preview just received (`self.preview`) to the
    /// controller ([`Pma::update_route`]:
    /// checked and planned, or refused and the plan cleared), measured like
    /// a step (interrupts masked, the board's counter around the call
    /// alone); answers with the planner's status. Out of line, like
    /// [`Link::configure`]: the preview and its plan stay off the frame of
    /// the step path.
    #[inline(never)]
    fn route(&mut self, seq: u32) {
        let ticks = cortex_m::interrupt::free(|_| {
            let t0 = self.board.now();
            // the outcome is read back from the planner's status below
            let _ = self.pma.update_route(&self.preview);
            let t1 = self.board.now();
            B::elapsed(t0, t1)
        });
        let update_count = self.counts(ticks);
        let status = self.pma.route().status;
        defmt::debug!("route preview: {}", status);
        self.send(&TargetMsg::Route {
            seq,
            status,
            update_count,
        });
    }

    /// Runs `iterations` turns of a two-instruction loop (`subs`, `bne`)
    /// between two counter reads; returns the counter difference in the unit
    /// of the step counter.
    #[inline(never)]
    fn calibrate(&mut self, iterations: u32) -> u32 {
        let n = iterations.max(1);
        let t0 = self.board.now();
        // SAFETY: register-only loop, no memory or stack access.
        unsafe {
            core::arch::asm!(
                "2:",
                "subs {0}, {0}, #1",
                "bne 2b",
                inout(reg) n => _,
                options(nomem, nostack),
            );
        }
        let t1 = self.board.now();
        self.counts(B::elapsed(t0, t1))
    }

    /// Sends the hello frame. Out of line: its temporaries (the schema
    /// fingerprint's serialisers) must not enlarge the frame of [`Link::run`].
    #[inline(never)]
    fn send_hello(&mut self) {
        let schema = pma_core::wire::schema_fingerprint_in(&mut self.tx);
        self.send(&TargetMsg::Hello(Hello {
            version: PROTOCOL_VERSION,
            schema,
            candidates: K as u16,
            counter: B::COUNTER,
            link_timeout_ms: LINK_TIMEOUT_MS,
            boot: self.boot,
        }));
        defmt::info!(
            "boot: {}, resets {}, learnt state refused: {}, retained at {=u32:#x}",
            self.boot.cause,
            self.boot.resets,
            self.boot.refused,
            retained::address()
        );
        defmt::info!(
            "pma-firmware up: K = {}, link timeout {} ms",
            K,
            LINK_TIMEOUT_MS
        );
    }

    /// Sends the hello frame, then serves the link forever.
    pub fn run(&mut self) -> ! {
        self.send_hello();
        self.board.watchdog_start();
        let mut buf = [0u8; 64];
        loop {
            self.board.watchdog_feed();
            self.tick();
            if !matches!(self.board.serial().read_ready(), Ok(true)) {
                B::idle();
                continue;
            }
            let n = match self.board.serial().read(&mut buf) {
                Ok(n) => n.min(buf.len()),
                Err(_) => 0,
            };
            for &byte in buf.iter().take(n) {
                if let Some(r) = self.rx.push::<HostMsg>(byte) {
                    match r {
                        Ok(msg) => self.handle(msg),
                        Err(e) => self.reject(e),
                    }
                }
            }
        }
    }
}
