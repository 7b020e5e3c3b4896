//! The C boundary's helpers in isolation. The C-ABI suite (`tests/tests/robust_panic.rs`) checks
//! the same through a packaged FMU, which `cargo mutants` on this crate cannot see (issue 20,
//! docs/testing.md "Mutation testing").

use std::any::Any;

use super::panic_reason;

/// A panic's message reaches the log whichever payload type `panic!` chose: a `&str` for a
/// literal message, a `String` for a formatted one; any other payload is still named a panic.
#[test]
fn the_panic_reason_carries_the_message_of_either_payload_type() {
    let literal: Box<dyn Any + Send> = Box::new("index out of bounds");
    assert_eq!(panic_reason(literal.as_ref()), "panic: index out of bounds");
    let formatted: Box<dyn Any + Send> = Box::new(format!("step {} failed", 3));
    assert_eq!(panic_reason(formatted.as_ref()), "panic: step 3 failed");
    let other: Box<dyn Any + Send> = Box::new(42_u32);
    assert_eq!(panic_reason(other.as_ref()), "panic");
}
