//! Log categories and the bridge to the importer's logger callback.
//!
//! The logger is always called with the format `"%s"` and the message as its one argument, so an
//! instance name or a message containing `%` can never be read as a printf directive.
//!
//! Filtering: `logStatusError` and `logStatusFatal` messages are always delivered (a refused call
//! must say why). The other categories are delivered when enabled: at instantiation with
//! `loggingOn = true` all are on; with `loggingOn = false` the notices (`logNotices`: conditions
//! handled as designed, answered `fmi2OK`) and the status categories (`logStatusWarning`,
//! `logStatusDiscard`) stay on, so neither a notice nor a warning is silent by default.
//! `fmi2SetDebugLogging` switches the categories it names (or all when it names none).

use std::ffi::CString;

use modeldescription::LogCategoryDecl;

use super::ffi::{fmi2CallbackLogger, fmi2ComponentEnvironment, fmi2Status};
use super::model::{Diagnostics, Severity};

/// The log categories of every FMU of this project.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Category {
    Events,
    Notices,
    StatusWarning,
    StatusDiscard,
    StatusError,
    StatusFatal,
    Calls,
}

impl Category {
    pub const ALL: [Category; 7] = [
        Category::Events,
        Category::Notices,
        Category::StatusWarning,
        Category::StatusDiscard,
        Category::StatusError,
        Category::StatusFatal,
        Category::Calls,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Category::Events => "logEvents",
            Category::Notices => "logNotices",
            Category::StatusWarning => "logStatusWarning",
            Category::StatusDiscard => "logStatusDiscard",
            Category::StatusError => "logStatusError",
            Category::StatusFatal => "logStatusFatal",
            Category::Calls => "logCalls",
        }
    }

    pub fn description(self) -> &'static str {
        match self {
            Category::Events => {
                "Model events: stroke stops reached, contacts made and lost, schedule phases"
            }
            Category::Notices => {
                "Conditions handled as designed, answered fmi2OK (stroke stops, ignored inputs, \
                 the tolerance used; on by default)"
            }
            Category::StatusWarning => "Messages of calls that answer fmi2Warning",
            Category::StatusDiscard => "Messages of steps that answer fmi2Discard",
            Category::StatusError => "Messages of calls that answer fmi2Error (always logged)",
            Category::StatusFatal => "Messages of calls that answer fmi2Fatal (always logged)",
            Category::Calls => "Every FMI function call with its arguments",
        }
    }

    fn index(self) -> usize {
        match self {
            Category::Events => 0,
            Category::Notices => 1,
            Category::StatusWarning => 2,
            Category::StatusDiscard => 3,
            Category::StatusError => 4,
            Category::StatusFatal => 5,
            Category::Calls => 6,
        }
    }

    fn for_status(status: fmi2Status) -> Category {
        match status {
            fmi2Status::OK | fmi2Status::Pending => Category::Events,
            fmi2Status::Warning => Category::StatusWarning,
            fmi2Status::Discard => Category::StatusDiscard,
            fmi2Status::Error => Category::StatusError,
            fmi2Status::Fatal => Category::StatusFatal,
        }
    }

    /// The `<LogCategories>` of the model description, plus the pseudo-category `logAll` accepted
    /// by fmi2SetDebugLogging.
    pub fn declarations() -> Vec<LogCategoryDecl> {
        Category::ALL
            .iter()
            .map(|c| LogCategoryDecl {
                name: c.name().to_owned(),
                description: c.description().to_owned(),
            })
            .chain(std::iter::once(LogCategoryDecl {
                name: LOG_ALL.to_owned(),
                description: "All of the above".to_owned(),
            }))
            .collect()
    }
}

/// fmi2SetDebugLogging's name for all categories at once.
pub const LOG_ALL: &str = "logAll";

/// A copy of the importer's logger with the instance's name and category switches.
pub struct Logger {
    callback: fmi2CallbackLogger,
    environment: fmi2ComponentEnvironment,
    instance_name: CString,
    /// One bit per [`Category`], by its index.
    enabled: u8,
}

// SAFETY: the environment pointer is only handed back to the importer's own callback, as the
// standard requires; the importer guarantees that an instance is not used by two threads at once.
unsafe impl Send for Logger {}

fn c_string(text: &str) -> CString {
    // Interior NULs cannot travel through a C string: show them instead of failing.
    CString::new(text.replace('\0', "\\0")).unwrap_or_default()
}

impl Logger {
    pub fn new(
        callback: fmi2CallbackLogger,
        environment: fmi2ComponentEnvironment,
        instance_name: &str,
        logging_on: bool,
    ) -> Self {
        let mut logger = Self {
            callback,
            environment,
            instance_name: c_string(instance_name),
            enabled: 0,
        };
        logger.set_all(logging_on);
        logger
    }

    pub fn instance_name(&self) -> &str {
        self.instance_name.to_str().unwrap_or("")
    }

    /// `loggingOn` for every category (`false` keeps notices, warnings and discards on, see
    /// module docs).
    pub fn set_all(&mut self, on: bool) {
        self.enabled = 0;
        for category in Category::ALL {
            let keep = matches!(
                category,
                Category::Notices | Category::StatusWarning | Category::StatusDiscard
            );
            self.switch(category, on || keep);
        }
    }

    /// Switch one category by name; `false` for an unknown name.
    pub fn set_category(&mut self, name: &str, on: bool) -> bool {
        if name == LOG_ALL {
            for category in Category::ALL {
                self.switch(category, on);
            }
            return true;
        }
        match Category::ALL.iter().find(|c| c.name() == name) {
            Some(category) => {
                self.switch(*category, on);
                true
            }
            None => false,
        }
    }

    pub fn is_enabled(&self, category: Category) -> bool {
        matches!(category, Category::StatusError | Category::StatusFatal)
            || self.enabled & (1 << category.index()) != 0
    }

    fn switch(&mut self, category: Category, on: bool) {
        let bit = 1u8 << category.index();
        if on {
            self.enabled |= bit;
        } else {
            self.enabled &= !bit;
        }
    }

    /// Deliver `message` with `status` in the status's own category.
    pub fn log(&self, status: fmi2Status, message: &str) {
        self.log_in(Category::for_status(status), status, message);
    }

    /// Deliver `message` as a notice: a condition handled as designed, in `logNotices` with
    /// status `fmi2OK` (the call that reports it answers `fmi2OK`).
    pub fn notice(&self, message: &str) {
        self.log_in(Category::Notices, fmi2Status::OK, message);
    }

    /// Deliver `message` in `category`, if that category is enabled and a logger exists.
    pub fn log_in(&self, category: Category, status: fmi2Status, message: &str) {
        if !self.is_enabled(category) {
            return;
        }
        let Some(callback) = self.callback else {
            return;
        };
        let category_name = c_string(category.name());
        let text = c_string(message);
        // SAFETY: the callback is the importer's logger, copied at instantiation. Every string
        // argument is a valid NUL-terminated C string that outlives the call, and the format
        // "%s" consumes exactly the one variadic argument that follows it.
        unsafe {
            callback(
                self.environment,
                self.instance_name.as_ptr(),
                status,
                category_name.as_ptr(),
                c"%s".as_ptr(),
                text.as_ptr(),
            );
        }
    }
}

/// The model's [`Diagnostics`] during one FMI call: messages go straight to the logger, prefixed
/// with the call's name, and warnings (not notices) are counted so that the call can answer
/// `fmi2Warning`.
pub struct CallLog<'a> {
    logger: &'a Logger,
    call: &'static str,
    pub warnings: usize,
}

impl<'a> CallLog<'a> {
    pub fn new(logger: &'a Logger, call: &'static str) -> Self {
        Self {
            logger,
            call,
            warnings: 0,
        }
    }
}

impl Diagnostics for CallLog<'_> {
    fn report(&mut self, severity: Severity, message: &str) {
        match severity {
            Severity::Event => {
                if self.logger.is_enabled(Category::Events) {
                    self.logger.log_in(
                        Category::Events,
                        fmi2Status::OK,
                        &format!("{}: {message}", self.call),
                    );
                }
            }
            Severity::Notice => {
                self.logger.notice(&format!("{}: {message}", self.call));
            }
            Severity::Warning => {
                self.warnings += 1;
                self.logger
                    .log(fmi2Status::Warning, &format!("{}: {message}", self.call));
            }
        }
    }
}

#[cfg(test)]
mod tests;
