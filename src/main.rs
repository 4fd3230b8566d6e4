//! The `ease-gltf` binary: a thin layer over the library. The first argument picks the
//! subcommand; anything else is the single-file command (`ease-gltf in.glb -o out.glb`).

mod cli;

use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<std::ffi::OsString> = std::env::args_os().collect();
    match args.get(1).and_then(|a| a.to_str()) {
        _ => cli::ease::main(args),
    }
}
