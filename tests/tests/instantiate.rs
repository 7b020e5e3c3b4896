//! `fmi2Instantiate`: argument checks, resource URIs, logging (issue 2).

use fmu_tests::fmi2::{self, Status};
use fmu_tests::fmu::percent_encode_path;
use fmu_tests::{Callbacks, Fmu, LUFFING_WHEEL_LEG};

/// Assert NULL, an error message mentioning one of `needles` and "%s" formats only.
fn assert_refused(args: &fmu_tests::InstantiateArgs, needles: &[&str]) {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let attempt = fmu.try_instantiate(args);
    assert!(
        attempt.instance.is_none(),
        "fmi2Instantiate accepted {args:?}"
    );
    let messages = attempt.log.messages();
    let error = messages
        .iter()
        .find(|m| m.status >= Status::Error as i32)
        .unwrap_or_else(|| {
            panic!(
                "refused without an error message; log:\n{}",
                attempt.log.dump()
            )
        });
    let lower = error.text.to_lowercase();
    assert!(
        needles.iter().any(|n| lower.contains(n)),
        "the message {:?} mentions none of {needles:?}",
        error.text
    );
    assert!(
        messages.iter().all(|m| m.format == "%s"),
        "logger called without \"%s\""
    );
}

#[test]
fn ordinary_arguments_give_an_instance_that_runs() {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let mut instance = fmu.instantiate("ordinary");
    instance.initialize(Some(1.0));
    assert_eq!(
        instance.do_step(0.0, 0.5),
        Status::Ok,
        "{}",
        instance.log().dump()
    );
    assert_eq!(instance.terminate(), Status::Ok);
}

#[test]
fn a_wrong_guid_is_refused_with_a_message() {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let mut args = fmu.default_args("wrong guid");
    args.guid = Some("{00000000-0000-0000-0000-000000000000}".to_owned());
    assert_refused(&args, &["guid"]);
    let mut args = fmu.default_args("changed guid");
    args.guid = Some(format!("{}x", fmu.description.guid));
    assert_refused(&args, &["guid"]);
}

#[test]
fn a_null_guid_is_refused_with_a_message() {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let mut args = fmu.default_args("null guid");
    args.guid = None;
    assert_refused(&args, &["guid"]);
}

#[test]
fn model_exchange_is_accepted_by_the_leg_and_the_chassis_and_refused_by_the_controller() {
    // Issue 15: the leg and the chassis offer both interfaces; the controller says why not.
    for id in [LUFFING_WHEEL_LEG, "ForestryChassis"] {
        let fmu = Fmu::open(id);
        let mut args = fmu.default_args("model exchange");
        args.fmu_type = fmi2::MODEL_EXCHANGE;
        let attempt = fmu.try_instantiate(&args);
        assert!(attempt.instance.is_some(), "{id}: {}", attempt.log.dump());
    }
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    {
        let id = "LevelingController";
        let fmu = Fmu::open(id);
        let mut args = fmu.default_args("model exchange");
        args.fmu_type = fmi2::MODEL_EXCHANGE;
        let attempt = fmu.try_instantiate(&args);
        assert!(
            attempt.instance.is_none(),
            "{id} accepted fmi2ModelExchange"
        );
        let log = attempt.log.dump().to_lowercase();
        for needle in ["fmutype", "fmi2modelexchange", "co-simulation only"] {
            assert!(log.contains(needle), "{id}: {log}");
        }
    }
    let mut args = fmu.default_args("bad type");
    args.fmu_type = 7;
    let attempt = fmu.try_instantiate(&args);
    assert!(attempt.instance.is_none(), "fmuType 7 accepted");
}

#[test]
fn a_null_callback_structure_gives_null_without_crashing() {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let mut args = fmu.default_args("no callbacks");
    args.callbacks = Callbacks::NullPointer;
    assert!(fmu.try_instantiate(&args).instance.is_none());
}

/// FMI 2.0 does not say outright that a NULL logger must be refused; our shell accepts it and
/// then must never call it. Either answer is fine, a crash is not.
#[test]
fn a_null_logger_is_refused_or_never_called() {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let mut args = fmu.default_args("no logger");
    args.callbacks = Callbacks::NoLogger;
    if let Some(mut instance) = fmu.try_instantiate(&args).instance {
        // Calls that log an error.
        assert_eq!(instance.do_step(0.0, 0.1), Status::Error);
        assert_eq!(
            instance.set_debug_logging(true, &["noSuchCategory"]),
            Status::Ok
        );
    }
}

fn instantiate_with_resource(resource: Option<String>) {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let mut args = fmu.default_args("resources");
    args.resource_location = resource.clone();
    let attempt = fmu.try_instantiate(&args);
    let mut instance = attempt.instance.unwrap_or_else(|| {
        panic!(
            "resource location {resource:?} refused; log:\n{}",
            attempt.log.dump()
        )
    });
    instance.initialize(None);
    assert_eq!(instance.do_step(0.0, 0.01), Status::Ok);
}

#[test]
fn resource_uris_in_every_file_form_are_accepted() {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let path = fmu.tree.join("resources");
    let plain = path.to_string_lossy().into_owned();
    instantiate_with_resource(Some(format!("file://{plain}")));
    instantiate_with_resource(Some(format!("file:{plain}")));
    instantiate_with_resource(Some(format!("file://localhost{plain}")));
    instantiate_with_resource(Some(format!("{}/", fmu.resource_uri())));
}

#[test]
fn percent_encoded_resource_uris_are_accepted() {
    let dir = std::env::temp_dir().join(format!("fmu tests %{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let encoded = percent_encode_path(&dir);
    assert!(encoded.contains("%20") && encoded.contains("%25"));
    instantiate_with_resource(Some(format!("file://{encoded}")));
    instantiate_with_resource(Some(format!("file:{encoded}")));
    std::fs::remove_dir_all(&dir).expect("remove temp dir");
}

#[test]
fn a_missing_resource_location_is_tolerated() {
    instantiate_with_resource(None);
    instantiate_with_resource(Some(String::new()));
}

#[test]
fn instance_names_with_printf_directives_are_logged_verbatim() {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let name = "leg %s %d %n %% %x";
    let mut instance = fmu.instantiate(name);
    // An illegal call makes the shell log an error naming the instance.
    let status = instance.do_step(0.0, 0.1);
    assert_eq!(status, Status::Error);
    let messages = instance.messages();
    assert!(
        !messages.is_empty(),
        "no message logged for an illegal call"
    );
    for message in &messages {
        assert_eq!(message.instance_name, name);
        assert_eq!(message.format, "%s");
    }
}

/// An unknown category switches nothing: fmi2OK with a notice naming it (docs/fmi-shell.md).
#[test]
fn set_debug_logging_accepts_declared_categories_and_notes_unknown_ones() {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let categories: Vec<String> = fmu
        .description
        .root
        .child("LogCategories")
        .map(|c| {
            c.children_named("Category")
                .filter_map(|e| e.attribute("name").map(str::to_owned))
                .collect()
        })
        .unwrap_or_default();
    assert!(!categories.is_empty(), "no <LogCategories> declared");
    let mut instance = fmu.instantiate("logging");
    let names: Vec<&str> = categories.iter().map(String::as_str).collect();
    assert_eq!(
        instance.set_debug_logging(true, &names),
        Status::Ok,
        "{}",
        instance.log().dump()
    );
    assert_eq!(instance.set_debug_logging(true, &[]), Status::Ok);
    assert_eq!(
        instance.set_debug_logging(true, &["noSuchCategory"]),
        Status::Ok
    );
    let notice = instance
        .messages()
        .into_iter()
        .rev()
        .find(|m| m.category == "logNotices")
        .expect("a notice");
    assert_eq!(notice.status, Status::Ok as i32);
    assert!(notice.text.contains("noSuchCategory"), "{:?}", notice.text);
    // Still noted with logging off (the notices stay on with `loggingOn = false`).
    assert_eq!(instance.set_debug_logging(false, &[]), Status::Ok);
    let before = instance.messages().len();
    assert_eq!(
        instance.set_debug_logging(false, &["alsoUnknown"]),
        Status::Ok
    );
    let after = instance.messages();
    assert!(
        after[before..]
            .iter()
            .any(|m| m.category == "logNotices" && m.text.contains("alsoUnknown")),
        "{}",
        instance.log().dump()
    );
}
