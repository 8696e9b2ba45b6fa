//! Regenerates the Rust of every bundled model (`models/*.rotor`) with
//! rotor-gen. Edit a model file and `cargo build` picks it up.

fn main() {
    rotor_gen::Builder::new()
        .models_in("models")
        .compile_or_exit();
}
