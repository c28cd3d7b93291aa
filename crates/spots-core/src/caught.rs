//! Panics that SPOTS catches inside the libraries it calls (parry's VHACD, the mesh
//! readers, mujoco-rs) and turns into errors that name the input.
//!
//! [`catch`] is `std::panic::catch_unwind` that also marks the panic as expected. Rust's
//! default panic hook still prints every panic with its backtrace, even one that is caught;
//! a binary that wants its users to see only the error (`spots-cli` does) installs
//! [`install_quiet_hook`], which stays silent for panics inside [`catch`] and prints all
//! others as before. The libraries never install it themselves: the panic hook is the
//! process's, and an embedding controller keeps its own.

use std::cell::Cell;
use std::panic::UnwindSafe;

thread_local! {
    /// How many [`catch`] calls this thread is inside.
    static DEPTH: Cell<u32> = const { Cell::new(0) };
}

/// Runs `f`, catching a panic (as `std::panic::catch_unwind`), with the panic marked as
/// expected for [`install_quiet_hook`].
///
/// # Errors
/// The panic's payload, when `f` panicked.
///
/// ```
/// let r = spots_core::caught::catch(|| -> u32 { panic!("inside a library") });
/// assert!(r.is_err());
/// ```
pub fn catch<R>(f: impl FnOnce() -> R + UnwindSafe) -> std::thread::Result<R> {
    struct Leave;
    impl Drop for Leave {
        fn drop(&mut self) {
            DEPTH.with(|d| d.set(d.get().saturating_sub(1)));
        }
    }
    DEPTH.with(|d| d.set(d.get() + 1));
    let _leave = Leave;
    std::panic::catch_unwind(f)
}

/// Whether this thread is inside [`catch`].
#[must_use]
pub fn catching() -> bool {
    DEPTH.with(Cell::get) > 0
}

/// Replaces the process's panic hook with one that prints nothing for a panic inside
/// [`catch`] (it becomes an error that names the input) and calls the previous hook for
/// every other panic. For binaries; call it once, at the start of `main`.
pub fn install_quiet_hook() {
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if !catching() {
            previous(info);
        }
    }));
}
