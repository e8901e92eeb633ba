//! The `radartrack` binary, built inside this package so its end-to-end tests can run it as a real process.

fn main() -> std::process::ExitCode {
    radartrack_cli::main()
}
