//! See `brakeval_fuzz::ros2_message`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| brakeval_fuzz::ros2_message(data));
