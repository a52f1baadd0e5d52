//! The firmware in QEMU at the other end of the link: the two pipes
//! ([`LinkKind`]) and the [`Target`] that speaks the frames of
//! [`pma_core::wire`] over them (QEMU itself: [`super::qemu`]).

use super::ecu_fault::{corrupt_frame, corrupts};
use super::link::{link_packet, LinkKind};
use super::qemu::{hello, qemu_args, qemu_args_ethernet, tail, QEMU_EXTRA_ARGS_ENV, REPLY_WAIT_S};
use anyhow::{anyhow, bail, Context, Result};
use pma_core::params::Params;
use pma_core::route::{RouteConfig, RoutePreview, RouteStatus};
use pma_core::signals::{Inputs, Outputs};
use pma_core::wire::ethernet;
use pma_core::wire::{
    encode, BootInfo, EcuFault, FirmwareStats, FrameDecoder, Hello, HostMsg, LinkCounters,
    ResetCause, StepCounter, TargetMsg, MAX_FRAME_LEN,
};
use std::collections::VecDeque;
use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream, UdpSocket};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// How one step over a faulty link ended ([`Target::step_faulty`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepResult {
    /// The firmware stepped and its outputs arrived.
    Outputs(Outputs, u32),
    /// Every attempt of the step frame was rejected: the firmware did not step.
    Rejected,
    /// The firmware stepped, but its reply was corrupted on the way.
    ReplyLost,
}

/// Frame corruption of `corrupt:P` ([`super::ecu_fault`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Corruption {
    /// Probability per frame and direction.
    pub probability: f64,
    /// Seed of the decisions.
    pub seed: u64,
}

/// Attempts of one step frame before the step is given up (`corrupt:P`).
pub const STEP_ATTEMPTS: u32 = 3;

enum Rx {
    Msg(TargetMsg),
    /// The reply to step `seq` arrived corrupted and was rejected.
    Lost(u32),
}

enum Pipe {
    Uart(TcpStream),
    Ethernet(UdpSocket),
}

/// The firmware in QEMU, at the other end of the link.
pub struct Target {
    child: Child,
    pipe: Pipe,
    rx: FrameDecoder,
    queue: VecDeque<Rx>,
    rx_raw: Vec<u8>,
    /// Frame corruption while stepping (`corrupt:P`), if any.
    pub corruption: Option<Corruption>,
    attempt: u32,
    /// Frames corrupted, host to firmware and firmware to host.
    pub frames_corrupted: u64,
    next_seq: u32,
    stderr_path: PathBuf,
    /// The pipe in use.
    pub link: LinkKind,
    /// What the firmware said at boot.
    pub hello: Hello,
    /// Frames the host's receiver rejected.
    pub host_counters: LinkCounters,
    /// [`TargetMsg::Timeout`] frames received.
    pub timeouts: u64,
    /// Last [`TargetMsg::Timeout`] received.
    pub last_timeout: Option<TargetMsg>,
    /// Bytes sent to and received from the firmware (frames, delimiters
    /// included; Ethernet headers not).
    pub bytes_sent: u64,
    /// See [`Target::bytes_sent`].
    pub bytes_received: u64,
}

impl Drop for Target {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Target {
    /// Starts `qemu` with `elf` on the UART link and waits for the
    /// firmware's hello frame: [`Target::start_on`] with [`LinkKind::Uart`].
    ///
    /// # Errors
    /// As [`Target::start_on`].
    pub fn start(qemu: &Path, elf: &Path, defmt_log: &Path) -> Result<Target> {
        Target::start_on(qemu, elf, defmt_log, LinkKind::Uart)
    }

    /// Starts `qemu` with `elf`, the host link on `link`, and waits for the
    /// firmware's hello frame. The defmt stream of the firmware (semihosting
    /// stdout) is written to `defmt_log` (decode it with `defmt-print -e
    /// <elf> < <log>`).
    ///
    /// # Errors
    /// QEMU or the ELF missing, QEMU exiting, no connection or hello in
    /// [`REPLY_WAIT_S`], a protocol version other than ours.
    pub fn start_on(qemu: &Path, elf: &Path, defmt_log: &Path, link: LinkKind) -> Result<Target> {
        if !elf.is_file() {
            bail!(
                "firmware ELF {} not found (build it with `cargo xtask firmware`)",
                elf.display()
            );
        }
        let stdout = std::fs::File::create(defmt_log)
            .with_context(|| format!("cannot create {}", defmt_log.display()))?;
        let stderr_path = defmt_log.with_extension("qemu-stderr.txt");
        let stderr = std::fs::File::create(&stderr_path)
            .with_context(|| format!("cannot create {}", stderr_path.display()))?;
        let extra: Vec<String> = std::env::var(QEMU_EXTRA_ARGS_ENV)
            .map(|v| v.split_whitespace().map(String::from).collect())
            .unwrap_or_default();
        let (listener, udp, mut args) = match link {
            LinkKind::Uart => {
                let l =
                    TcpListener::bind("127.0.0.1:0").context("cannot listen on a loopback port")?;
                let port = l.local_addr()?.port();
                (Some(l), None, qemu_args(port))
            }
            LinkKind::Ethernet => {
                let u =
                    UdpSocket::bind("127.0.0.1:0").context("cannot bind a loopback UDP port")?;
                let port = u.local_addr()?.port();
                (None, Some(u), qemu_args_ethernet(port))
            }
        };
        if extra.iter().any(|a| a == "-monitor") {
            if let Some(k) = args.iter().position(|a| a == "-monitor") {
                args.drain(k..k + 2);
            }
        }
        let mut child = Command::new(qemu)
            .args(&extra)
            .args(args)
            .arg(elf)
            .stdin(Stdio::null())
            .stdout(stdout)
            .stderr(stderr)
            .spawn()
            .with_context(|| format!("cannot start {}", qemu.display()))?;
        let t0 = Instant::now();
        let mut first_packet = Vec::new();
        let pipe = if let Some(listener) = listener {
            listener.set_nonblocking(true)?;
            let stream = loop {
                match listener.accept() {
                    Ok((s, _)) => break s,
                    Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
                    Err(e) => return Err(e).context("accepting QEMU's connection"),
                }
                if let Some(status) = child.try_wait()? {
                    bail!(
                        "QEMU exited ({status}) before connecting: {}",
                        tail(&stderr_path)
                    );
                }
                if t0.elapsed() > Duration::from_secs(REPLY_WAIT_S) {
                    let _ = child.kill();
                    bail!("QEMU did not connect within {REPLY_WAIT_S} s");
                }
                std::thread::sleep(Duration::from_millis(5));
            };
            stream.set_nonblocking(false)?;
            stream.set_nodelay(true)?;
            stream.set_read_timeout(Some(Duration::from_secs(REPLY_WAIT_S)))?;
            Pipe::Uart(stream)
        } else {
            let sock = udp.context("UDP socket")?;
            // QEMU binds an ephemeral port: learn it from the first packet
            // (the firmware's hello), then talk to that address only.
            sock.set_read_timeout(Some(Duration::from_millis(50)))?;
            let mut buf = [0u8; 2048];
            let from = loop {
                match sock.recv_from(&mut buf) {
                    Ok((n, from)) => {
                        first_packet.extend_from_slice(&buf[..n]);
                        break from;
                    }
                    Err(e)
                        if matches!(
                            e.kind(),
                            std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                        ) => {}
                    Err(e) => return Err(e).context("receiving from QEMU's network"),
                }
                if let Some(status) = child.try_wait()? {
                    bail!(
                        "QEMU exited ({status}) before the firmware sent a packet: {}",
                        tail(&stderr_path)
                    );
                }
                if t0.elapsed() > Duration::from_secs(REPLY_WAIT_S) {
                    let _ = child.kill();
                    bail!("no packet from the firmware within {REPLY_WAIT_S} s");
                }
            };
            sock.connect(from)
                .context("connecting the UDP socket to QEMU")?;
            sock.set_read_timeout(Some(Duration::from_secs(REPLY_WAIT_S)))?;
            Pipe::Ethernet(sock)
        };
        let mut t = Target {
            child,
            pipe,
            rx: FrameDecoder::new(),
            queue: VecDeque::new(),
            rx_raw: Vec::new(),
            corruption: None,
            attempt: 0,
            frames_corrupted: 0,
            next_seq: 0,
            stderr_path,
            link,
            hello: Hello {
                version: 0,
                schema: 0,
                candidates: 0,
                counter: StepCounter::CpuCycles { core_hz: 0 },
                link_timeout_ms: 0,
                boot: BootInfo {
                    cause: ResetCause::PowerOn,
                    resets: 0,
                    refused: None,
                    images_refused: 0,
                    watchdog_timeout_ms: 0,
                },
            },
            host_counters: LinkCounters::default(),
            timeouts: 0,
            last_timeout: None,
            bytes_sent: 0,
            bytes_received: 0,
        };
        if !first_packet.is_empty() {
            t.take_packet(&first_packet);
        }
        let first = t.recv()?;
        t.hello = hello(first, elf)?;
        Ok(t)
    }

    /// Makes the control unit fail ([`HostMsg::EcuFault`]); it does not answer.
    ///
    /// # Errors
    /// The socket is closed.
    pub fn ecu_fault(&mut self, fault: EcuFault) -> Result<()> {
        let seq = self.take_seq();
        self.send_msg(&HostMsg::EcuFault { seq, fault })
    }

    /// Waits for the firmware's hello after a reset (frames before it are
    /// dropped) and starts the sequence numbers again; returns what it found
    /// at boot.
    ///
    /// # Errors
    /// No hello within [`REPLY_WAIT_S`], another protocol or schema.
    pub fn await_reboot(&mut self, elf: &Path) -> Result<BootInfo> {
        loop {
            match self.recv()? {
                m @ TargetMsg::Hello(_) => {
                    self.hello = hello(m, elf)?;
                    self.next_seq = 0;
                    return Ok(self.hello.boot);
                }
                TargetMsg::Timeout { .. } => self.timeouts += 1,
                _ => {}
            }
        }
    }

    /// Waits until the firmware reports a link timeout (after an outage:
    /// it went to the safe state by itself).
    ///
    /// # Errors
    /// None within [`REPLY_WAIT_S`].
    pub fn await_timeout(&mut self) -> Result<()> {
        match self.recv()? {
            m @ TargetMsg::Timeout { .. } => {
                self.timeouts += 1;
                self.last_timeout = Some(m);
                Ok(())
            }
            other => bail!("expected the firmware's link timeout, got {other:?}"),
        }
    }

    /// One step over a link that may corrupt frames ([`Target::corruption`]):
    /// a rejected step frame is sent again (up to [`STEP_ATTEMPTS`]); a
    /// corrupted reply is reported as [`StepResult::ReplyLost`].
    ///
    /// # Errors
    /// Link failures, an unexpected reply.
    pub fn step_faulty(&mut self, inputs: &Inputs) -> Result<StepResult> {
        let seq = self.take_seq();
        let msg = HostMsg::Step {
            seq,
            inputs: *inputs,
        };
        let mut frame = [0u8; MAX_FRAME_LEN];
        let n = encode(&msg, &mut frame).map_err(|e| anyhow!("{e}"))?;
        for attempt in 0..STEP_ATTEMPTS {
            self.attempt = attempt;
            let mut f = frame[..n].to_vec();
            if let Some(c) = self.corruption {
                if corrupts(c.seed, c.probability, seq, attempt, false) {
                    corrupt_frame(&mut f);
                    self.frames_corrupted += 1;
                }
            }
            self.send_raw(&f)?;
            loop {
                match self.recv_rx()? {
                    Rx::Lost(s) if s == seq => return Ok(StepResult::ReplyLost),
                    Rx::Lost(_) => {}
                    Rx::Msg(m @ TargetMsg::Timeout { .. }) => {
                        self.timeouts += 1;
                        self.last_timeout = Some(m);
                    }
                    Rx::Msg(TargetMsg::Outputs {
                        seq: s,
                        outputs,
                        step_count,
                    }) if s == seq => return Ok(StepResult::Outputs(outputs, step_count)),
                    Rx::Msg(TargetMsg::Error { expected_seq, .. })
                        if expected_seq == seq && self.corruption.is_some() =>
                    {
                        break
                    }
                    Rx::Msg(TargetMsg::Panicked { .. }) => {
                        bail!("the firmware panicked (debug build)")
                    }
                    Rx::Msg(other) => bail!("step {seq}: unexpected reply {other:?}"),
                }
            }
        }
        // The firmware did not step: the next frame reuses this number.
        self.next_seq = seq;
        Ok(StepResult::Rejected)
    }

    /// Sends raw bytes (for fault injection).
    ///
    /// # Errors
    /// The socket is closed.
    pub fn send_raw(&mut self, bytes: &[u8]) -> Result<()> {
        self.bytes_sent += bytes.len() as u64;
        match &mut self.pipe {
            Pipe::Uart(stream) => stream
                .write_all(bytes)
                .context("writing to the firmware link"),
            Pipe::Ethernet(sock) => {
                for chunk in bytes.chunks(ethernet::MAX_PAYLOAD_LEN) {
                    sock.send(&link_packet(chunk))
                        .context("sending to the firmware link")?;
                }
                Ok(())
            }
        }
    }

    /// Sends one raw Ethernet packet (for fault injection on the Ethernet link).
    ///
    /// # Errors
    /// The link is not Ethernet, or the socket is closed.
    pub fn send_packet(&mut self, packet: &[u8]) -> Result<()> {
        match &mut self.pipe {
            Pipe::Ethernet(sock) => {
                sock.send(packet).context("sending to the firmware link")?;
                Ok(())
            }
            Pipe::Uart(_) => bail!("send_packet needs the Ethernet link"),
        }
    }

    /// Feeds the bytes of one received link packet to the receiver.
    fn take_packet(&mut self, packet: &[u8]) {
        if let Some(payload) = ethernet::payload(packet) {
            let payload = payload.to_vec();
            self.take_bytes(&payload);
        }
    }

    fn take_bytes(&mut self, bytes: &[u8]) {
        self.bytes_received += bytes.len() as u64;
        for &b in bytes {
            self.rx_raw.push(b);
            if b == 0 {
                let mut frame = std::mem::take(&mut self.rx_raw);
                let lost = self.corrupt_reply(&mut frame);
                for &x in &frame {
                    match self.rx.push::<TargetMsg>(x) {
                        Some(Ok(m)) => {
                            if std::env::var_os("PMA_PIL_TRACE").is_some() {
                                eprintln!("{:?} <- {m:?}", Instant::now());
                            }
                            self.queue.push_back(Rx::Msg(m))
                        }
                        Some(Err(e)) => self.host_counters.count(e),
                        None => {}
                    }
                }
                if let Some(seq) = lost {
                    self.queue.push_back(Rx::Lost(seq));
                }
            }
        }
    }

    /// Under [`Target::corruption`], corrupts a step reply when its
    /// decision says so; returns the step's sequence number then.
    fn corrupt_reply(&mut self, frame: &mut [u8]) -> Option<u32> {
        let c = self.corruption?;
        let mut peek = FrameDecoder::new();
        let seq = frame
            .iter()
            .find_map(|&x| match peek.push::<TargetMsg>(x) {
                Some(Ok(TargetMsg::Outputs { seq, .. })) => Some(seq),
                _ => None,
            })?;
        if !corrupts(c.seed, c.probability, seq, self.attempt, true) {
            return None;
        }
        corrupt_frame(frame);
        self.frames_corrupted += 1;
        Some(seq)
    }

    /// Sends one message as a frame, as it is (its sequence number included).
    ///
    /// # Errors
    /// The message does not fit a frame, or the socket is closed.
    pub fn send_msg(&mut self, msg: &HostMsg) -> Result<()> {
        let mut frame = [0u8; MAX_FRAME_LEN];
        let n = encode(msg, &mut frame).map_err(|e| anyhow!("{e}"))?;
        self.send_raw(&frame[..n])
    }

    /// The next sequence number the host will use.
    pub fn next_seq(&self) -> u32 {
        self.next_seq
    }

    /// Takes the next sequence number.
    pub fn take_seq(&mut self) -> u32 {
        let s = self.next_seq;
        self.next_seq = self.next_seq.wrapping_add(1);
        s
    }

    /// The next message from the firmware (blocking, up to [`REPLY_WAIT_S`]).
    ///
    /// # Errors
    /// The link closed or stayed silent.
    pub fn recv(&mut self) -> Result<TargetMsg> {
        loop {
            if let Rx::Msg(m) = self.recv_rx()? {
                return Ok(m);
            }
        }
    }

    fn recv_rx(&mut self) -> Result<Rx> {
        let mut buf = [0u8; 4096];
        loop {
            if let Some(m) = self.queue.pop_front() {
                return Ok(m);
            }
            let r = match &mut self.pipe {
                Pipe::Uart(stream) => stream.read(&mut buf),
                Pipe::Ethernet(sock) => sock.recv(&mut buf),
            };
            let n = match r {
                Ok(0) if self.link == LinkKind::Uart => {
                    bail!("QEMU closed the link: {}", tail(&self.stderr_path))
                }
                Ok(n) => n,
                Err(e) => {
                    return Err(e).context(format!(
                        "no frame from the firmware within {REPLY_WAIT_S} s (host receiver: {:?})",
                        self.host_counters
                    ))
                }
            };
            let data = buf[..n].to_vec();
            match self.link {
                LinkKind::Uart => self.take_bytes(&data),
                LinkKind::Ethernet => self.take_packet(&data),
            }
        }
    }

    /// The next message that is not a [`TargetMsg::Timeout`] (those are counted).
    ///
    /// # Errors
    /// As [`Target::recv`]; a [`TargetMsg::Panicked`] frame.
    pub fn recv_reply(&mut self) -> Result<TargetMsg> {
        loop {
            match self.recv()? {
                m @ TargetMsg::Timeout { .. } => {
                    self.timeouts += 1;
                    self.last_timeout = Some(m);
                }
                TargetMsg::Panicked { .. } => bail!("the firmware panicked (debug build)"),
                m => return Ok(m),
            }
        }
    }

    fn transact(&mut self, make: impl FnOnce(u32) -> HostMsg) -> Result<(u32, TargetMsg)> {
        let seq = self.take_seq();
        self.send_msg(&make(seq))?;
        let reply = self.recv_reply()?;
        if let TargetMsg::Error { code, expected_seq } = reply {
            bail!("the firmware rejected frame {seq}: {code} (it expects {expected_seq})");
        }
        Ok((seq, reply))
    }

    /// One controller step on the target: its outputs and step count.
    ///
    /// # Errors
    /// Link failures, a rejected frame, an unexpected reply.
    pub fn step(&mut self, inputs: &Inputs) -> Result<(Outputs, u32)> {
        let inputs = *inputs;
        match self.transact(|seq| HostMsg::Step { seq, inputs })? {
            (
                seq,
                TargetMsg::Outputs {
                    seq: s,
                    outputs,
                    step_count,
                },
            ) if s == seq => Ok((outputs, step_count)),
            (seq, other) => bail!("step {seq}: unexpected reply {other:?}"),
        }
    }

    /// Sends the controller parameters; true when the firmware accepted them.
    ///
    /// # Errors
    /// Link failures or an unexpected reply.
    pub fn configure(&mut self, params: &Params) -> Result<bool> {
        let params = *params;
        match self.transact(|seq| HostMsg::Configure { seq, params })? {
            (seq, TargetMsg::Configured { seq: s, accepted }) if s == seq => Ok(accepted),
            (seq, other) => bail!("configure {seq}: unexpected reply {other:?}"),
        }
    }

    /// Sets the firmware's route mode ([`HostMsg::RouteMode`]); true when it
    /// reports route mode on.
    ///
    /// # Errors
    /// Link failures or an unexpected reply.
    pub fn set_route_mode(&mut self, config: Option<RouteConfig>) -> Result<bool> {
        match self.transact(|seq| HostMsg::RouteMode { seq, config })? {
            (seq, TargetMsg::RouteMode { seq: s, enabled }) if s == seq => Ok(enabled),
            (seq, other) => bail!("route mode {seq}: unexpected reply {other:?}"),
        }
    }

    /// Sends a route preview ([`HostMsg::Route`]); returns the firmware's
    /// planner status after it ([`RouteStatus::Planned`] or
    /// [`RouteStatus::Refused`]) and the count of `update_route` alone (in
    /// the unit of the step counter).
    ///
    /// # Errors
    /// Link failures or an unexpected reply.
    pub fn update_route(&mut self, preview: &RoutePreview) -> Result<(RouteStatus, u32)> {
        let preview = *preview;
        match self.transact(|seq| HostMsg::Route { seq, preview })? {
            (
                seq,
                TargetMsg::Route {
                    seq: s,
                    status,
                    update_count,
                },
            ) if s == seq => Ok((status, update_count)),
            (seq, other) => bail!("route preview {seq}: unexpected reply {other:?}"),
        }
    }

    /// Runs the calibration loop of `2 · iterations` instructions; returns the
    /// measured count (in the unit of the step counter).
    ///
    /// # Errors
    /// Link failures or an unexpected reply.
    pub fn calibrate(&mut self, iterations: u32) -> Result<u32> {
        match self.transact(|seq| HostMsg::Calibrate { seq, iterations })? {
            (seq, TargetMsg::Calibration { seq: s, count, .. }) if s == seq => Ok(count),
            (seq, other) => bail!("calibrate {seq}: unexpected reply {other:?}"),
        }
    }

    /// The firmware's statistics.
    ///
    /// # Errors
    /// Link failures or an unexpected reply.
    pub fn stats(&mut self) -> Result<FirmwareStats> {
        match self.transact(|seq| HostMsg::Stats { seq })? {
            (seq, TargetMsg::Stats { seq: s, stats }) if s == seq => Ok(stats),
            (seq, other) => bail!("stats {seq}: unexpected reply {other:?}"),
        }
    }

    /// Ends the session: the firmware answers and QEMU exits.
    ///
    /// # Errors
    /// Link failures, an unexpected reply, QEMU not exiting with success.
    pub fn shutdown(mut self) -> Result<()> {
        match self.transact(|seq| HostMsg::Shutdown { seq })? {
            (_, TargetMsg::Bye { .. }) => {}
            (seq, other) => bail!("shutdown {seq}: unexpected reply {other:?}"),
        }
        let t0 = Instant::now();
        loop {
            if let Some(status) = self.child.try_wait()? {
                if status.success() {
                    return Ok(());
                }
                bail!("QEMU exited with {status}: {}", tail(&self.stderr_path));
            }
            if t0.elapsed() > Duration::from_secs(REPLY_WAIT_S) {
                bail!("QEMU did not exit after shutdown");
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// Instructions per counter tick (the resolution of the step count), or 1
    /// for a cycle counter.
    pub fn resolution(&self) -> u32 {
        match self.hello.counter {
            StepCounter::QemuInstructions {
                instructions_per_tick,
            } => instructions_per_tick,
            StepCounter::CpuCycles { .. } => 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use pma_core::wire::LinkError;

    #[test]
    fn link_error_is_displayed() {
        assert_eq!(LinkError::Crc.to_string(), "CRC mismatch");
    }
}
