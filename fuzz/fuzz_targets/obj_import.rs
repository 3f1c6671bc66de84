//! OBJ/MTL import must never panic: arbitrary bytes are split at the first
//! NUL byte into OBJ text and MTL text (lossily decoded) and imported.
//!
//! Run: `cargo fuzz run obj_import` (nightly) or `cargo fuzz run -s none
//! obj_import` on stable. Crashes found are frozen as named tests in
//! `tests/it/obj.rs`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let (obj, mtl) = match data.iter().position(|&b| b == 0) {
        Some(i) => (&data[..i], Some(&data[i + 1..])),
        None => (data, None),
    };
    let obj = String::from_utf8_lossy(obj);
    let mtl = mtl.map(String::from_utf8_lossy);
    // Errors are fine; panics (outside the tobj guard) and hangs are not.
    let _ = penumbra::scene::obj::load_obj_from_str(&obj, mtl.as_deref(), "fuzz");
});
