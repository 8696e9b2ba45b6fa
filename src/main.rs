//! The `rotor` command line.
fn main() {
    for n in rotor::bundled_names() {
        println!("{n}");
    }
}
