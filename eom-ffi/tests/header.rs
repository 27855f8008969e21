//! The checked-in header is what cbindgen generates from the source: a changed signature that
//! was not re-generated fails here (`SLOSHGEN_BLESS=1 cargo test -p eom-ffi --test header`
//! writes it).

#[test]
fn the_checked_in_header_is_what_cbindgen_generates() {
    let dir = env!("CARGO_MANIFEST_DIR");
    let config = cbindgen::Config::from_file(format!("{dir}/cbindgen.toml")).unwrap();
    let mut out = Vec::new();
    cbindgen::generate_with_config(dir, config)
        .expect("cbindgen reads the crate")
        .write(&mut out);
    let generated = String::from_utf8(out).unwrap();
    let path = format!("{dir}/include/slosh.h");
    if std::env::var_os("SLOSHGEN_BLESS").is_some() {
        std::fs::write(&path, &generated).unwrap();
    }
    let checked = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        checked == generated,
        "include/slosh.h is not what cbindgen generates: run SLOSHGEN_BLESS=1 cargo test -p eom-ffi --test header"
    );
}
