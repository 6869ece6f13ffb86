//! Fuzz target 1: the problem-file parser and validation (`Problem::from_toml_str`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    advobs_fuzz::harness::problem_file(data);
});
