//! The committed header `include/gyrofuse.h` is what cbindgen generates from the sources now.
//! Regenerate it with `GYROFUSE_BLESS=1 cargo test -p gyrofuse-ffi --test header`.

use std::path::Path;

#[test]
fn header_is_up_to_date() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).unwrap();
    let bindings = cbindgen::Builder::new().with_crate(dir).with_config(config).generate().unwrap();
    let mut generated = Vec::new();
    bindings.write(&mut generated);
    let path = dir.join("include/gyrofuse.h");
    if std::env::var_os("GYROFUSE_BLESS").is_some() {
        std::fs::write(&path, &generated).unwrap();
    }
    let committed = std::fs::read(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "{} is out of date: regenerate it with GYROFUSE_BLESS=1 cargo test -p gyrofuse-ffi --test header",
        path.display()
    );
}
