//! See `brakeval_fuzz::vbo_ingest`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| brakeval_fuzz::vbo_ingest(data));
