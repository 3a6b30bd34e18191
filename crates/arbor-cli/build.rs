//! With the `peers` feature, link Intel Embree 3 (Debian's libembree-dev; scripts/install-peers).
fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if std::env::var_os("CARGO_FEATURE_PEERS").is_some() {
        println!("cargo:rustc-link-lib=embree3");
    }
}
