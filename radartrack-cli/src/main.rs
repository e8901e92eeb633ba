//! `radartrack`: ego-speed from a TI IWR1843 radar, phase-based and Doppler-based.

fn main() -> std::process::ExitCode {
    radartrack_cli::main()
}
