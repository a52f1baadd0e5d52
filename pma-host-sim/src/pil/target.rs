//! The firmware in QEMU at the other end of the link: where the ELF and
//! QEMU are found, QEMU's command line, the two pipes ([`LinkKind`]) and the
//! [`Target`] that speaks the frames of [`pma_core::wire`] over them.

use super::link::{link_packet, LinkKind};
use anyhow::{anyhow, bail, Context, Result};
use pma_core::params::Params;
use pma_core::signals::{Inputs, Outputs};
use pma_core::wire::ethernet;
use pma_core::wire::{
    encode, FirmwareStats, FrameDecoder, Hello, HostMsg, LinkCounters, StepCounter, TargetMsg,
    MAX_FRAME_LEN, PROTOCOL_VERSION,
};
use std::collections::VecDeque;
use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream, UdpSocket};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Environment variable naming the firmware ELF.
pub const FIRMWARE_ENV: &str = "PMA_FIRMWARE_ELF";
/// Environment variable naming the QEMU binary.
pub const QEMU_ENV: &str = "PMA_QEMU";
/// Environment variable with extra QEMU arguments (e.g. `-d int -D qemu.log`
/// to debug the firmware), split at whitespace.
pub const QEMU_EXTRA_ARGS_ENV: &str = "PMA_QEMU_ARGS";
/// QEMU binary used when neither `--qemu` nor [`QEMU_ENV`] is given.
pub const DEFAULT_QEMU: &str = "qemu-system-arm";
/// Wall-clock time the host waits for QEMU to connect or for one reply, s.
/// A hang guard only; nothing is asserted on wall-clock time.
pub const REPLY_WAIT_S: u64 = 20;

/// The release firmware ELF as `cargo xtask firmware` builds it.
pub fn default_firmware_elf() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("pma-firmware/target/thumbv7em-none-eabihf/release/pma-firmware")
}

/// The firmware ELF to use: `explicit`, else [`FIRMWARE_ENV`], else the default.
pub fn firmware_elf(explicit: Option<&Path>) -> PathBuf {
    explicit
        .map(Path::to_path_buf)
        .or_else(|| std::env::var_os(FIRMWARE_ENV).map(PathBuf::from))
        .unwrap_or_else(default_firmware_elf)
}

/// The QEMU binary to use: `explicit`, else [`QEMU_ENV`], else [`DEFAULT_QEMU`].
pub fn qemu_binary(explicit: Option<&Path>) -> PathBuf {
    explicit
        .map(Path::to_path_buf)
        .or_else(|| std::env::var_os(QEMU_ENV).map(PathBuf::from))
        .unwrap_or_else(|| PathBuf::from(DEFAULT_QEMU))
}

/// True when `qemu` can be started (`qemu --version` succeeds).
pub fn qemu_available(qemu: &Path) -> bool {
    Command::new(qemu)
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false)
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
    queue: VecDeque<TargetMsg>,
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
            next_seq: 0,
            stderr_path,
            link,
            hello: Hello {
                version: 0,
                schema: 0,
                candidates: 0,
                counter: StepCounter::CpuCycles { core_hz: 0 },
                link_timeout_ms: 0,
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
        match t.recv()? {
            TargetMsg::Hello(hello) => {
                let Hello {
                    version, schema, ..
                } = hello;
                if version != PROTOCOL_VERSION {
                    bail!("firmware speaks protocol {version}, the host {PROTOCOL_VERSION}: rebuild the firmware (cargo xtask firmware)");
                }
                if schema != pma_core::wire::schema_fingerprint() {
                    bail!(
                        "firmware {} was built from another pma-core (wire schema {schema:#x}, host {:#x}): rebuild it (cargo xtask firmware)",
                        elf.display(),
                        pma_core::wire::schema_fingerprint()
                    );
                }
                t.hello = hello;
            }
            other => bail!("expected the firmware's hello frame, got {other:?}"),
        }
        Ok(t)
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
            match self.rx.push::<TargetMsg>(b) {
                Some(Ok(m)) => {
                    if std::env::var_os("PMA_PIL_TRACE").is_some() {
                        eprintln!("{:?} <- {m:?}", Instant::now());
                    }
                    self.queue.push_back(m)
                }
                Some(Err(e)) => self.host_counters.count(e),
                None => {}
            }
        }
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

fn qemu_common_args(link_args: [String; 4]) -> Vec<String> {
    let mut v: Vec<String> = [
        "-machine",
        "mps2-an386",
        "-cpu",
        "cortex-m4",
        "-display",
        "none",
        "-monitor",
        "none",
        "-semihosting-config",
        "enable=on,target=native",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    v.extend(link_args);
    v.extend(["-icount".to_string(), "shift=0".to_string()]);
    v.push("-kernel".to_string());
    v
}

/// QEMU arguments for the firmware on the UART link: mps2-an386,
/// instruction counting (`-icount shift=0`: 1 ns of virtual time per
/// instruction), semihosting for defmt and exit, UART0 connected to
/// `127.0.0.1:port` (this process listens), no network. Ends with
/// `-kernel`: the ELF comes next.
pub fn qemu_args(port: u16) -> Vec<String> {
    let mut v = qemu_common_args([
        "-chardev".into(),
        format!("socket,id=link,host=127.0.0.1,port={port},nodelay=on"),
        "-serial".into(),
        "chardev:link".into(),
    ]);
    let k = v.len() - 1;
    v.splice(k..k, ["-nic".to_string(), "none".to_string()]);
    v
}

/// QEMU arguments for the firmware on the Ethernet link: as [`qemu_args`],
/// but UART0 unconnected and the LAN9118 on a UDP socket that sends to
/// `127.0.0.1:port` (this process) from an ephemeral port of QEMU's.
pub fn qemu_args_ethernet(port: u16) -> Vec<String> {
    qemu_common_args([
        "-serial".into(),
        "null".into(),
        "-nic".into(),
        format!("socket,model=lan9118,udp=127.0.0.1:{port},localaddr=127.0.0.1:0"),
    ])
}

fn tail(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let t = text.trim();
    if t.is_empty() {
        "(no message on stderr)".to_string()
    } else {
        t.lines().rev().take(3).collect::<Vec<_>>().join(" | ")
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
