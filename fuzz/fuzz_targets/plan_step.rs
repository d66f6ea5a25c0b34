#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| leeway::fuzzing::plan_step(data));
