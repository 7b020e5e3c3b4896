//! The category switches of the module docs, without a callback (the filter decides before the
//! callback is looked at). The C-ABI suite checks the delivered messages through packaged FMUs,
//! which `cargo mutants` on this crate cannot see (issue 20, docs/testing.md "Mutation testing").

use std::ptr;

use super::{Category, Logger, LOG_ALL};

fn logger(logging_on: bool) -> Logger {
    Logger::new(None, ptr::null_mut(), "instance", logging_on)
}

fn enabled(logger: &Logger) -> Vec<Category> {
    Category::ALL
        .into_iter()
        .filter(|category| logger.is_enabled(*category))
        .collect()
}

/// Errors and fatal errors are always delivered; the notices and the warning and discard
/// statuses stay on with `loggingOn = false`; events and calls only with `loggingOn = true`.
#[test]
fn logging_on_switches_every_category_and_off_keeps_the_default_ones() {
    assert_eq!(enabled(&logger(true)), Category::ALL.to_vec());
    assert_eq!(
        enabled(&logger(false)),
        [
            Category::Notices,
            Category::StatusWarning,
            Category::StatusDiscard,
            Category::StatusError,
            Category::StatusFatal,
        ]
    );
}

/// `fmi2SetDebugLogging` switches the named category alone, `logAll` every one; errors stay on
/// whatever it says, and an unknown name is refused without changing anything.
#[test]
fn set_debug_logging_switches_the_named_categories() {
    let mut log = logger(false);
    assert!(log.set_category("logCalls", true));
    assert!(log.is_enabled(Category::Calls));
    assert!(!log.is_enabled(Category::Events));

    assert!(log.set_category("logNotices", false));
    assert!(!log.is_enabled(Category::Notices));
    assert!(log.is_enabled(Category::Calls));
    assert!(log.is_enabled(Category::StatusWarning));

    assert!(!log.set_category("logNothing", true));
    assert!(!log.set_category("", false));
    assert_eq!(
        enabled(&log),
        [
            Category::StatusWarning,
            Category::StatusDiscard,
            Category::StatusError,
            Category::StatusFatal,
            Category::Calls,
        ]
    );

    assert!(log.set_category(LOG_ALL, true));
    assert_eq!(enabled(&log), Category::ALL.to_vec());
    assert!(log.set_category(LOG_ALL, false));
    assert_eq!(
        enabled(&log),
        [Category::StatusError, Category::StatusFatal]
    );

    log.set_all(true);
    assert_eq!(enabled(&log), Category::ALL.to_vec());
    log.set_all(false);
    assert_eq!(enabled(&logger(false)), enabled(&log));
}

/// Every category answers to its own name (the names are the model description's
/// `<LogCategories>`, and `fmi2SetDebugLogging` is matched against them).
#[test]
fn each_category_is_switched_by_its_own_name_alone() {
    for category in Category::ALL {
        let mut log = logger(false);
        log.set_category(LOG_ALL, false);
        assert!(log.set_category(category.name(), true), "{category:?}");
        let always = [Category::StatusError, Category::StatusFatal];
        let expected: Vec<Category> = Category::ALL
            .into_iter()
            .filter(|c| *c == category || always.contains(c))
            .collect();
        assert_eq!(enabled(&log), expected, "{category:?}");
    }
}

/// The declarations are the seven categories by name, then `logAll`.
#[test]
fn the_declarations_name_every_category_then_log_all() {
    let names: Vec<String> = Category::declarations()
        .into_iter()
        .map(|declaration| declaration.name)
        .collect();
    assert_eq!(
        names,
        [
            "logEvents",
            "logNotices",
            "logStatusWarning",
            "logStatusDiscard",
            "logStatusError",
            "logStatusFatal",
            "logCalls",
            "logAll",
        ]
    );
    assert!(Category::declarations()
        .iter()
        .all(|declaration| !declaration.description.is_empty()));
}

/// A call answers `fmi2Warning` when its model warned: the call's log counts the warnings, and
/// only them (events and notices answer `fmi2OK`).
#[test]
fn the_call_log_counts_the_warnings_alone() {
    use crate::fmi2::model::Diagnostics;
    let log = logger(true);
    let mut call = super::CallLog::new(&log, "fmi2DoStep");
    call.event("contact made");
    call.notice("held on the stroke stop");
    assert_eq!(call.warnings, 0);
    call.warning("outside the validated range");
    call.warning("outside the validated range again");
    assert_eq!(call.warnings, 2);
}
