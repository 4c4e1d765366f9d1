//! The `scan2twin` command line. Parsing, reporting and exit codes only; the work
//! is in the library crate.

mod cli;

fn main() {
    std::process::exit(cli::run());
}
