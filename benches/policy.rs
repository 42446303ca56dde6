//! Policy forward-pass benchmarks (work in progress).
fn main() {}
