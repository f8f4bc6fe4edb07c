//! See `brakeval_fuzz::csv_ingest`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| brakeval_fuzz::csv_ingest(data));
