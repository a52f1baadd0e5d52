//! `cargo xtask …`: the tasks a developer or CI repeats. CI only ever calls
//! `cargo xtask ci`, so a developer's run and CI's are the same run.

mod bench;
mod ci;
mod codegen;
mod dp_table;
mod dt_study;
mod firmware;
mod flash;
mod fmu;
mod pil;
mod py;
mod python;
mod smoke;
mod util;
mod wcet;

use std::process::ExitCode;

const USAGE: &str = "\
usage: cargo xtask <task>

tasks:
  ci        everything CI checks: toolchain setup, fmt, clippy, tests,
            thumbv7em builds, PiL, WCET/size budgets, CLI smoke runs,
            the Python package's tests
  bench     criterion benches of pma-host-sim against their real-time budgets
            and the DP's scaling table (--no-run: only read the last
            estimates; --no-dp: without the DP table, a few minutes of CPU)
  dt-study  FC_Cor, end SOC, SOC at halts and violations of `run --dt` at 20, 50, 100,
            200 ms against 10 ms, as a Markdown table (--tracks a,b --strategies a,b
            --dt 0.02,0.05; release CLI; not in CI, minutes)
  smoke     build pma-host-sim and smoke-run every CLI subcommand
  py        build the pma Python package into target/py-venv (maturin develop
            --release) and run its pytest suite pma-py/tests (extra args go to pytest)
  firmware  build pma-firmware for QEMU mps2-an386 and the NUCLEO-F446RE (release,
            no-panic proof and its self-check, fmt, clippy); --diagnose lists panic paths
  pil       build the firmware and run it in QEMU as the controller of the default
            journey (~2 min), every output compared with the host core (--short: CI
            line; --track T; --link uart|ethernet, default ethernet;
            --ci: the QEMU link tests and the short line on both links, as CI runs them)
  wcet      step instructions (journey + adversarial), stack, flash, RAM of the
            firmware against the DESIGN §9 budgets, as a table (--track T)
  flash     build for the NUCLEO-F446RE and flash/run it with probe-rs
  codegen   write pma-core/src/maps/vt642.rs (the firmware's default component maps)
            from the vt642-hybrid preset's vehicle data (--check: fail when stale)
  fmu       the FMI 2.0 co-simulation FMUs pma.fmu (controller) and pma_plant.fmu
            (train on a track) into target/fmu/ (--out DIR); --check: FMPy's
            validate_fmu on both, the default journey as a closed loop of the two
            under a Python master, compared bit for bit with pma-host-sim run
  dp-table  pma-host-sim compare on every embedded line with start/stop off, halt
            and always, as one Markdown table (target/dp-table/table.md;
            --track T, --start-stop S repeatable, --out DIR; --tabulate: no runs, the
            table from the JSONs in --out), then the findings against the DP
  setup     install the thumbv7em-none-eabihf target and qemu-system-arm if missing,
            and the Python venv target/py-venv (maturin, pytest, fmpy, dask, pandas)
";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(task) = args.first() else {
        eprint!("{USAGE}");
        return ExitCode::from(2);
    };
    let rest = &args[1..];
    let result = match task.as_str() {
        "ci" => ci::run_ci(rest),
        "setup" => ci::setup(),
        "codegen" => codegen::run_codegen(rest),
        "bench" => bench::run_bench(rest),
        "dt-study" => dt_study::run_dt_study(rest),
        "smoke" => smoke::run_smoke(rest),
        "py" => py::run_py(rest),
        "firmware" => firmware::run_firmware(rest),
        "pil" => pil::run_pil(rest),
        "wcet" => wcet::run_wcet(rest),
        "flash" => flash::run_flash(rest),
        "fmu" => fmu::run_fmu(rest),
        "dp-table" => dp_table::run_dp_table(rest),
        "help" | "-h" | "--help" => {
            print!("{USAGE}");
            Ok(())
        }
        other => Err(format!("unknown task `{other}`\n{USAGE}")),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: error: {e}");
            ExitCode::FAILURE
        }
    }
}
