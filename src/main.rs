//! The `rideopt` binary: parse the command line, run it, map errors to exit code 2.

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
