//! See `brakeval_fuzz::ros2_cdr`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| brakeval_fuzz::ros2_cdr(data));
