//! The floodsph command line: `run`, `validate` (and `serve`, `bench`).

mod bench;
mod cli;
mod report;

fn main() -> std::process::ExitCode {
    cli::main()
}
