//! Build script. The `intel_tex_2` peer encoder (a dev-dependency used by the BC6H
//! benchmark and comparison tests) is ISPC code compiled against libstdc++; the linker
//! needs to be told so explicitly on this platform.
fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        println!("cargo:rustc-link-lib=stdc++");
    }
}
