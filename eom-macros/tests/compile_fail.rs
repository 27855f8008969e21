//! Every class of bad input to `eom!` is a `compile_error!` at the offending span.

#[test]
fn ui() {
    let t = trybuild::TestCases::new();
    t.compile_fail("tests/ui/*.rs");
}
