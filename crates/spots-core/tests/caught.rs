//! The quiet panic hook: silent for panics inside `caught::catch`, the previous hook for all
//! others. Its own test binary, since the panic hook is the process's.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use spots_core::caught;

#[test]
fn only_caught_panics_are_silent() {
    let printed = Arc::new(AtomicUsize::new(0));
    let seen = Arc::clone(&printed);
    std::panic::set_hook(Box::new(move |_| {
        seen.fetch_add(1, Ordering::SeqCst);
    }));
    caught::install_quiet_hook();
    assert!(caught::catch(|| -> u8 { panic!("expected") }).is_err());
    assert_eq!(printed.load(Ordering::SeqCst), 0, "a caught panic printed");
    assert!(!caught::catching(), "the mark is cleared after the panic");
    assert_eq!(caught::catch(|| 7).ok(), Some(7));
    // Nested, then a panic outside any `catch`: the previous hook prints it.
    assert!(caught::catch(|| caught::catch(|| -> u8 { panic!("inner") }).is_err()).unwrap());
    assert_eq!(printed.load(Ordering::SeqCst), 0);
    assert!(std::panic::catch_unwind(|| -> u8 { panic!("unexpected") }).is_err());
    assert_eq!(
        printed.load(Ordering::SeqCst),
        1,
        "an uncaught panic was silenced"
    );
    let _ = std::panic::take_hook();
}
