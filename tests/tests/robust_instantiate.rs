//! fmi2Instantiate with hostile arguments, for every FMU of the suite (issue 5): wrong GUIDs,
//! odd resource URIs, instance names full of printf directives or not UTF-8, out-of-range
//! fmuType values. A refusal answers NULL with an error message (when a logger exists); an odd
//! resource location is tolerated with a notice (status fmi2OK, category `logNotices`: no FMU of
//! the project reads resources); every message goes through the logger with the format "%s", so
//! no directive is ever interpreted.

use std::ffi::CString;
use std::sync::Arc;

use fmu_tests::fmi2::{self, Status};
use fmu_tests::logger::{self, LogBuffer};
use fmu_tests::robust::SUBJECTS;
use fmu_tests::{Fmu, InstantiateArgs};

/// Instantiate with `args`: the instance (if any) and the log; asserts "%s" formats only.
fn attempt(
    fmu: &Arc<Fmu>,
    args: &InstantiateArgs,
) -> (Option<fmu_tests::Instance>, Vec<logger::LogMessage>) {
    let attempt = fmu.try_instantiate(args);
    let messages = attempt.log.messages();
    assert!(
        messages.iter().all(|m| m.format == "%s"),
        "logger called without \"%s\": {messages:?}"
    );
    (attempt.instance, messages)
}

fn assert_refused(fmu: &Arc<Fmu>, args: &InstantiateArgs, needle: &str) {
    let (instance, messages) = attempt(fmu, args);
    assert!(
        instance.is_none(),
        "{}: accepted {args:?}",
        fmu.description.model_identifier
    );
    let error = messages
        .iter()
        .find(|m| m.status >= Status::Error as i32)
        .unwrap_or_else(|| panic!("{args:?}: refused without an error message"));
    assert!(
        error.text.to_lowercase().contains(needle),
        "{args:?}: {:?} does not mention {needle}",
        error.text
    );
}

#[test]
fn wrong_guids_are_refused_with_a_message() {
    for subject in SUBJECTS {
        let fmu = subject.open();
        let right = fmu.description.guid.clone();
        let other = if subject.name() == "Probe" {
            fmu_tests::robust::Subject::Packaged(fmu_tests::LUFFING_WHEEL_LEG)
                .open()
                .description
                .guid
                .clone()
        } else {
            fmu_tests::robust::probe_description().guid.clone()
        };
        let wrong = [
            String::new(),
            "{}".to_owned(),
            right.to_uppercase().replace(['{', '}'], ""),
            right[..right.len() - 1].to_owned(),
            format!("{right} "),
            format!(" {right}"),
            right.replace('-', ""),
            other,
            "%s%s%s%n".to_owned(),
            "x".repeat(100_000),
        ];
        for guid in wrong {
            if guid == right {
                continue;
            }
            let mut args = fmu.default_args("wrong guid");
            args.guid = Some(guid);
            assert_refused(&fmu, &args, "guid");
        }
    }
}

#[test]
fn odd_resource_locations_are_tolerated() {
    for subject in SUBJECTS {
        let fmu = subject.open();
        let odd = [
            "http://example.com/resources".to_owned(),
            "file://remotehost/share/resources".to_owned(),
            "file:".to_owned(),
            "file://".to_owned(),
            "file:///".to_owned(),
            "file:///%".to_owned(),
            "file:///%zz%0".to_owned(),
            "file:///%00hidden".to_owned(),
            "file:///%ff%fe".to_owned(),
            "/no/scheme/at/all".to_owned(),
            "relative/path".to_owned(),
            "%s%n%x".to_owned(),
            "file:///no/such/folder/anywhere".to_owned(),
            format!("file:///{}", "a/".repeat(20_000)),
            "C:\\Windows\\resources".to_owned(),
            "file:///tmp/with space and ünïcödé".to_owned(),
        ];
        for location in odd {
            let mut args = fmu.default_args("odd resources");
            args.resource_location = Some(location.clone());
            let (instance, messages) = attempt(&fmu, &args);
            let mut instance = instance.unwrap_or_else(|| {
                panic!("{}: refused {location:?}: {messages:?}", subject.name())
            });
            // Not needed, so nothing the user must look at: notices at most, never a warning.
            assert!(
                messages
                    .iter()
                    .all(|m| m.status == Status::Ok as i32 && m.category == "logNotices"),
                "{}: {location:?}: {messages:?}",
                subject.name()
            );
            instance.initialize(None);
            assert_eq!(
                instance.do_step(0.0, 0.01),
                Status::Ok,
                "{}: {location:?}",
                subject.name()
            );
        }
    }
}

#[test]
fn a_resource_location_that_is_no_local_folder_is_noted() {
    for subject in SUBJECTS {
        let fmu = subject.open();
        let mut args = fmu.default_args("remote resources");
        args.resource_location = Some("http://example.com/resources".to_owned());
        let (instance, messages) = attempt(&fmu, &args);
        assert!(instance.is_some(), "{}: {messages:?}", subject.name());
        let notice = messages
            .iter()
            .find(|m| m.category == "logNotices")
            .unwrap_or_else(|| panic!("{}: no notice: {messages:?}", subject.name()));
        assert_eq!(notice.status, Status::Ok as i32);
        assert!(notice.text.contains("resources"), "{}", notice.text);
    }
}

#[test]
fn resource_locations_that_are_not_utf8_are_tolerated() {
    for subject in SUBJECTS {
        let fmu = subject.open();
        let log = LogBuffer::new();
        let callbacks = Box::new(logger::callbacks(&log));
        let name = CString::new("bytes").expect("no NUL");
        let guid = CString::new(fmu.description.guid.clone()).expect("no NUL");
        let location = CString::new(b"file:///\xff\xfe\x80/resources".to_vec()).expect("no NUL");
        // SAFETY: valid NUL-terminated strings and callbacks that outlive the instance.
        let component = unsafe {
            (fmu.library.instantiate)(
                name.as_ptr(),
                fmi2::CO_SIMULATION,
                guid.as_ptr(),
                location.as_ptr(),
                &*callbacks,
                0,
                0,
            )
        };
        assert!(
            !component.is_null(),
            "{}: refused: {}",
            subject.name(),
            log.dump()
        );
        // SAFETY: the component just made.
        unsafe { (fmu.library.free_instance)(component) };
    }
}

const PRINTF_NAMES: [&str; 6] = [
    "%s",
    "%n%n%n%n",
    "%x %x %x %x %p %p",
    "%999999999s",
    "%s%s%s%s%s%s%s%s%s%s%s%s",
    "leg %1$s %*d %.*f %%",
];

#[test]
fn instance_names_with_printf_directives_reach_the_logger_verbatim() {
    for subject in SUBJECTS {
        let fmu = subject.open();
        for name in PRINTF_NAMES {
            // An instance that logs errors naming itself ...
            let mut args = fmu.default_args(name);
            args.logging_on = true;
            let (instance, _) = attempt(&fmu, &args);
            let mut instance = instance.expect("instantiated");
            assert_eq!(instance.set_debug_logging(true, &["logAll"]), Status::Ok);
            instance.initialize(None);
            let status = instance.do_step(0.0, -1.0);
            instance.assert_error(status, &["fmi2DoStep"]);
            let messages = instance.messages();
            assert!(!messages.is_empty());
            for message in &messages {
                assert_eq!(message.instance_name, name, "{}", subject.name());
                assert_eq!(message.format, "%s", "{}", subject.name());
            }
            // ... and a refused instantiation that names it.
            let mut args = fmu.default_args(name);
            args.guid = Some("{wrong}".to_owned());
            let (refused, messages) = attempt(&fmu, &args);
            assert!(refused.is_none());
            assert!(
                messages.iter().all(|m| m.instance_name == name),
                "{messages:?}"
            );
        }
    }
}

#[test]
fn empty_null_and_non_utf8_instance_names_are_refused_without_crashing() {
    for subject in SUBJECTS {
        let fmu = subject.open();
        let mut args = fmu.default_args("");
        assert_refused(&fmu, &args, "instancename");
        args.instance_name = None;
        assert_refused(&fmu, &args, "instancename");
        let log = LogBuffer::new();
        let callbacks = Box::new(logger::callbacks(&log));
        let name = CString::new(b"\xc3\x28 bad utf-8".to_vec()).expect("no NUL");
        let guid = CString::new(fmu.description.guid.clone()).expect("no NUL");
        // SAFETY: valid NUL-terminated strings and callbacks that outlive the call.
        let component = unsafe {
            (fmu.library.instantiate)(
                name.as_ptr(),
                fmi2::CO_SIMULATION,
                guid.as_ptr(),
                std::ptr::null(),
                &*callbacks,
                0,
                0,
            )
        };
        assert!(
            component.is_null(),
            "{}: a non-UTF-8 name was accepted",
            subject.name()
        );
        assert!(
            log.messages()
                .iter()
                .any(|m| m.status >= Status::Error as i32),
            "no message"
        );
    }
}

#[test]
fn fmu_types_an_fmu_does_not_offer_are_refused() {
    // fmi2ModelExchange only where the model description has <ModelExchange> (issue 15).
    for subject in SUBJECTS {
        let fmu = subject.open();
        let offers_me = fmu.description.root.child("ModelExchange").is_some();
        for fmu_type in [fmi2::MODEL_EXCHANGE, 2, -1, i32::MAX, i32::MIN] {
            let mut args = fmu.default_args("type");
            args.fmu_type = fmu_type;
            if fmu_type == fmi2::MODEL_EXCHANGE && offers_me {
                let (instance, messages) = attempt(&fmu, &args);
                assert!(instance.is_some(), "{}: {messages:?}", subject.name());
            } else {
                assert_refused(&fmu, &args, "fmutype");
            }
        }
    }
}

#[test]
fn visible_and_logging_flags_of_any_value_are_accepted() {
    for subject in SUBJECTS {
        let fmu = subject.open();
        for (visible, logging_on) in [(true, true), (true, false), (false, true)] {
            let mut args = fmu.default_args("flags");
            args.visible = visible;
            args.logging_on = logging_on;
            let (instance, messages) = attempt(&fmu, &args);
            let mut instance = instance.unwrap_or_else(|| panic!("{messages:?}"));
            instance.initialize(None);
        }
    }
}
