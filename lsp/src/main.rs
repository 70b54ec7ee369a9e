//! The `slipc-lsp` binary (also reached as `slipc lsp`): the language server over stdio.
//! `--version` and `--help` print and exit 0; every other argument is ignored (editors pass
//! `--stdio`). Exit 0 after `shutdown` and `exit`, 1 on a protocol error.

const HELP: &str = "\
slipc-lsp: the language server of .slip specs (Language Server Protocol over stdio)

Usage: slipc-lsp [--stdio]    (what an editor runs; `slipc lsp` runs it too)
       slipc-lsp --version | --help

Editors: docs/editor.md (VS Code, Neovim, Helix).
";

fn main() {
    for arg in std::env::args().skip(1) {
        match arg.as_str() {
            "--version" | "-V" => {
                println!("slipc-lsp {}", env!("CARGO_PKG_VERSION"));
                return;
            }
            "--help" | "-h" => {
                print!("{HELP}");
                return;
            }
            _ => {}
        }
    }
    if let Err(e) = slipc_lsp::run_stdio() {
        eprintln!("slipc-lsp: {e}");
        std::process::exit(1);
    }
}
