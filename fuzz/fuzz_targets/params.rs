//! See `brakeval_fuzz::params`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| brakeval_fuzz::params(data));
