//! See `brakeval_fuzz::mcap_inspect`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| brakeval_fuzz::mcap_inspect(data));
