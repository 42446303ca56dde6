//! Puts `memory.x` where the linker finds it (cortex-m-rt's `link.x` includes it) and rebuilds
//! when it changes; tells `wire_loop` which bundle to embed (`MARC_WIRE_BUNDLE`, default the
//! shipped bolt pick-and-place bundle) as `MARC_WIRE_BUNDLE_PATH`, an absolute path.

use std::path::PathBuf;
use std::{env, fs};

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    fs::write(out.join("memory.x"), include_bytes!("memory.x")).expect("write memory.x");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-changed=build.rs");

    let manifest = PathBuf::from(env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let bundle = match env::var_os("MARC_WIRE_BUNDLE") {
        Some(path) => manifest.join(path),
        None => manifest.join("../../policy-export/bundles/bolt-pick-place.bundle"),
    };
    let bundle =
        bundle.canonicalize().unwrap_or_else(|e| panic!("MARC_WIRE_BUNDLE {}: {e}", bundle.display()));
    println!("cargo:rustc-env=MARC_WIRE_BUNDLE_PATH={}", bundle.display());
    println!("cargo:rerun-if-env-changed=MARC_WIRE_BUNDLE");
    println!("cargo:rerun-if-changed={}", bundle.display());
}
