//! The committed C header must equal a fresh cbindgen generation.
//!
//! `HYSTCOMP_BLESS_HEADER=1 cargo test -p hystcomp-capi --test header`
//! (`make header`) rewrites it.
use std::path::Path;

#[test]
fn committed_header_is_fresh() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).expect("cbindgen.toml");
    let bindings = cbindgen::Builder::new()
        .with_crate(dir)
        .with_config(config)
        .generate()
        .expect("cbindgen could not generate the header");
    let mut fresh = Vec::new();
    bindings.write(&mut fresh);
    let path = dir.join("include/hystcomp.h");
    if std::env::var_os("HYSTCOMP_BLESS_HEADER").is_some() {
        std::fs::write(&path, &fresh).expect("write include/hystcomp.h");
        return;
    }
    let committed = std::fs::read(&path).unwrap_or_default();
    assert!(
        committed == fresh,
        "include/hystcomp.h is stale: run `make header` and commit the result"
    );
}
