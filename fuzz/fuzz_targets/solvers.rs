//! Fuzz target 2: the solver entry points on small matrices decoded from the bytes.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    advobs_fuzz::harness::solvers_fuzz(data);
});
