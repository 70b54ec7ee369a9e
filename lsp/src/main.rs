//! The `slipc-lsp` binary (also reached as `slipc lsp`): the language server over stdio.
//! Arguments are ignored (editors pass `--stdio`). Exit 0 after `shutdown` and `exit`, 1 on
//! a protocol error.

fn main() {
    if let Err(e) = slipc_lsp::run_stdio() {
        eprintln!("slipc-lsp: {e}");
        std::process::exit(1);
    }
}
