//! The `slipc` binary: hands its arguments to the library's CLI and exits with its status.

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let status = slipc::cli::main_with(args, &mut std::io::stdout(), &mut std::io::stderr());
    std::process::exit(status);
}
