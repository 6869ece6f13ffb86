//! The `advobs` binary; everything lives in [`advobs::cli`].
#![forbid(unsafe_code)]

fn main() -> std::process::ExitCode {
    advobs::cli::main()
}
