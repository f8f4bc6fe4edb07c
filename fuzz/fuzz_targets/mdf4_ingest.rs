//! See `brakeval_fuzz::mdf4_ingest`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| brakeval_fuzz::mdf4_ingest(data));
