//! The `apsis` command-line tool.

fn main() {
    println!("apsis {}", env!("CARGO_PKG_VERSION"));
}
