//! `pma-host-sim` command-line interface (DESIGN §7).
fn main() {
    eprintln!("error: no subcommand implemented yet");
    std::process::exit(2);
}
