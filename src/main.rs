//! The `ease-gltf` binary: a thin layer over the library. The first argument picks the
//! subcommand; anything else is the single-file command (`ease-gltf in.glb -o out.glb`).

mod cli;

use std::process::ExitCode;

/// mimalloc: keeps freed memory for reuse across tracks, where glibc's allocator returned it to
/// the system and page-faulted it back in for every track (~9% of a large file's time).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> ExitCode {
    let args: Vec<std::ffi::OsString> = std::env::args_os().collect();
    // one arm per subcommand; anything else is a file to ease
    match args.get(1).and_then(|a| a.to_str()) {
        Some("analyze") => cli::analyze::main(args),
        Some("chart") => cli::chart::main(args),
        Some("plot") => cli::plot::main(args),
        Some("batch") => cli::batch::main(args),
        Some("model") => cli::model::main(args),
        Some("fit") => cli::fit::main(args),
        Some("preview") => cli::preview::main(args),
        _ => cli::ease::main(args),
    }
}
