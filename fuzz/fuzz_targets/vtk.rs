#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = leeway_sitl::wind::vtk::parse(data, "fuzz.vtk");
});
