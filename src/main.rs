//! The `scan2twin` command line. Parsing and reporting only; the work is in the library.

fn main() {
    println!("scan2twin");
}
