#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| plantstereo_fuzz::launch_yaml(data));
