//! The committed C header must equal a fresh cbindgen generation.
//!
//! `make header` (`cargo test -p hystcomp-capi --test header -- --ignored
//! regenerate`) rewrites it.
use std::path::{Path, PathBuf};

fn generate() -> Vec<u8> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).expect("cbindgen.toml");
    let bindings = cbindgen::Builder::new()
        .with_crate(dir)
        .with_config(config)
        .generate()
        .expect("cbindgen could not generate the header");
    let mut fresh = Vec::new();
    bindings.write(&mut fresh);
    fresh
}

fn header_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("include/hystcomp.h")
}

#[test]
fn committed_header_is_fresh() {
    let committed = std::fs::read(header_path()).unwrap_or_default();
    assert!(
        committed == generate(),
        "include/hystcomp.h is stale: run `make header` and commit the result"
    );
}

/// Not a check: rewrites the committed header (`make header`).
#[test]
#[ignore]
fn regenerate() {
    std::fs::write(header_path(), generate()).expect("write include/hystcomp.h");
}
