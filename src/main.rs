//! The `slipc` binary: hands its arguments to the library's CLI and exits with its status.

fn main() {
    // Temporary files older than this run were left by an earlier one (swept on the next
    // write of the same output); SIGTERM or SIGINT during a write removes its own.
    slipc::commands::files::mark_process_start();
    slipc::commands::signals::install();
    // `args_os`: an argument that is not UTF-8 is refused by the CLI with a message (exit 2),
    // where `std::env::args` would panic.
    let args: Vec<std::ffi::OsString> = std::env::args_os().collect();
    let status = slipc::cli::main_with_os(args, &mut std::io::stdout(), &mut std::io::stderr());
    std::process::exit(status);
}
