//! See `brakeval_fuzz::protobuf_message`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| brakeval_fuzz::protobuf_message(data));
