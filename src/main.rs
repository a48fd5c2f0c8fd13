//! The `rewardbias` binary: a thin shell over the library.

use std::process::ExitCode;

#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

// mimalloc's C API, linked in by the `mimalloc` crate (whose Rust bindings of it need a
// feature and one more dependency). `mi_option_purge_delay` is 15 in its v2 and v3 enums.
unsafe extern "C" {
    fn mi_option_set(option: std::ffi::c_int, value: std::ffi::c_long);
}
const MI_OPTION_PURGE_DELAY: std::ffi::c_int = 15;

fn main() -> ExitCode {
    // Freed pages stay with the process: with mimalloc's default delayed purge, a training
    // run's per-update buffers went back to the kernel and came back as fresh pages, faulted
    // in and zeroed again (init_pages_in_batches, 5.5 % of a 1M-frame DoorKey run; 0.04 %
    // without the purge). No output depends on it.
    // SAFETY: sets an integer option; callable at any time.
    unsafe { mi_option_set(MI_OPTION_PURGE_DELAY, -1) };
    match rewardbias::cli::run(std::env::args_os()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let msg = e.to_string();
            if !msg.is_empty() {
                eprintln!("error: {msg}");
            }
            ExitCode::from(e.exit_code())
        }
    }
}
