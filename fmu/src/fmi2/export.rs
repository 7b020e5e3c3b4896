//! [`export_fmu!`]: emits every `fmi2*` function of FMI 2.0 (the common API, Co-Simulation and
//! Model Exchange: the whole of `fmi2Functions.h`) for one model type, with the standard's
//! unprefixed names, so that importers that bind the full API load every FMU. A cdylib invokes
//! it once. For a model without an ODE form the Model Exchange functions answer fmi2Error with a
//! message (see `Instance::admit`).

/// `export_fmu!(ModelType, GUID)` — `GUID` is the `&'static str` the build derived from the model
/// description (see `fmu::fmi2::description`).
#[macro_export]
macro_rules! export_fmu {
    ($model:ty, $guid:expr) => {
        const _: () = {
            use $crate::fmi2::capi;
            use $crate::fmi2::ffi::*;
            use $crate::fmi2::state::Call;
            use ::std::os::raw::c_char;

            /// Frees the model's variable table when the loader unloads the library (dlclose
            /// or process exit): an ELF finalizer, so that an importer that loads and unloads
            /// the FMU repeatedly does not leak a table per cycle. (Other targets keep the table
            /// until the process ends.)
            #[cfg(target_os = "linux")]
            #[used]
            #[link_section = ".fini_array"]
            static RELEASE_VARIABLES_ON_UNLOAD: extern "C" fn() = {
                extern "C" fn release_variables_on_unload() {
                    // SAFETY: the loader runs finalizers once no code of this library runs and
                    // none will: no reference into the table is used afterwards (importers hold
                    // only instances, which FMI 2.0 has them free before unloading).
                    unsafe { <$model as $crate::fmi2::FmuModel>::release_variables() }
                }
                release_variables_on_unload
            };

            #[no_mangle]
            pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
                capi::TYPES_PLATFORM.as_ptr()
            }

            #[no_mangle]
            pub extern "C" fn fmi2GetVersion() -> *const c_char {
                capi::VERSION.as_ptr()
            }

            /// # Safety
            /// Called by an FMI importer with arguments as the FMI 2.0 standard defines them.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Instantiate(
                instance_name: fmi2String,
                fmu_type: fmi2Type,
                fmu_guid: fmi2String,
                fmu_resource_location: fmi2String,
                functions: *const fmi2CallbackFunctions,
                visible: fmi2Boolean,
                logging_on: fmi2Boolean,
            ) -> fmi2Component {
                // SAFETY: arguments as the standard defines them (checked inside).
                unsafe {
                    capi::instantiate::<$model>(
                        $guid,
                        instance_name,
                        fmu_type,
                        fmu_guid,
                        fmu_resource_location,
                        functions,
                        visible,
                        logging_on,
                    )
                }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
                // SAFETY: `c` is NULL or an instance of this library (checked inside).
                unsafe { capi::free_instance::<$model>(c) }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetDebugLogging(
                c: fmi2Component,
                logging_on: fmi2Boolean,
                n_categories: usize,
                categories: *const fmi2String,
            ) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe { capi::set_debug_logging::<$model>(c, logging_on, n_categories, categories) }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetupExperiment(
                c: fmi2Component,
                tolerance_defined: fmi2Boolean,
                tolerance: fmi2Real,
                start_time: fmi2Real,
                stop_time_defined: fmi2Boolean,
                stop_time: fmi2Real,
            ) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe {
                    capi::setup_experiment::<$model>(
                        c,
                        tolerance_defined,
                        tolerance,
                        start_time,
                        stop_time_defined,
                        stop_time,
                    )
                }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe { capi::enter_initialization_mode::<$model>(c) }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe { capi::exit_initialization_mode::<$model>(c) }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe { capi::terminate::<$model>(c) }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe { capi::reset::<$model>(c) }
            }

            $crate::export_fmu!(@accessors $model,
                fmi2GetReal get_real *mut fmi2Real,
                fmi2GetInteger get_integer *mut fmi2Integer,
                fmi2GetBoolean get_boolean *mut fmi2Boolean,
                fmi2GetString get_string *mut fmi2String,
                fmi2SetReal set_real *const fmi2Real,
                fmi2SetInteger set_integer *const fmi2Integer,
                fmi2SetBoolean set_boolean *const fmi2Boolean,
                fmi2SetString set_string *const fmi2String
            );

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetFMUstate(
                c: fmi2Component,
                state: *mut fmi2FMUstate,
            ) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe { capi::get_fmu_state::<$model>(c, state) }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetFMUstate(
                c: fmi2Component,
                state: fmi2FMUstate,
            ) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe { capi::set_fmu_state::<$model>(c, state) }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeFMUstate(
                c: fmi2Component,
                state: *mut fmi2FMUstate,
            ) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe { capi::free_fmu_state::<$model>(c, state) }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
                c: fmi2Component,
                state: fmi2FMUstate,
                size: *mut usize,
            ) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe { capi::serialized_fmu_state_size::<$model>(c, state, size) }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(
                c: fmi2Component,
                state: fmi2FMUstate,
                serialized_state: *mut fmi2Byte,
                size: usize,
            ) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe { capi::serialize_fmu_state::<$model>(c, state, serialized_state, size) }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
                c: fmi2Component,
                serialized_state: *const fmi2Byte,
                size: usize,
                state: *mut fmi2FMUstate,
            ) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe { capi::deserialize_fmu_state::<$model>(c, serialized_state, size, state) }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
                c: fmi2Component,
                unknown: *const fmi2ValueReference,
                n_unknown: usize,
                known: *const fmi2ValueReference,
                n_known: usize,
                dv_known: *const fmi2Real,
                dv_unknown: *mut fmi2Real,
            ) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe {
                    capi::get_directional_derivative::<$model>(
                        c, unknown, n_unknown, known, n_known, dv_known, dv_unknown,
                    )
                }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
                c: fmi2Component,
                _vr: *const fmi2ValueReference,
                _nvr: usize,
                _order: *const fmi2Integer,
                _value: *const fmi2Real,
            ) -> fmi2Status {
                // SAFETY: only the instance pointer is used (checked inside).
                unsafe {
                    capi::not_provided::<$model>(
                        c,
                        Call::SetRealInputDerivatives,
                        "canInterpolateInputs=\"false\"",
                    )
                }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
                c: fmi2Component,
                _vr: *const fmi2ValueReference,
                _nvr: usize,
                _order: *const fmi2Integer,
                _value: *mut fmi2Real,
            ) -> fmi2Status {
                // SAFETY: only the instance pointer is used (checked inside).
                unsafe {
                    capi::not_provided::<$model>(
                        c,
                        Call::GetRealOutputDerivatives,
                        "maxOutputDerivativeOrder=\"0\"",
                    )
                }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DoStep(
                c: fmi2Component,
                current_communication_point: fmi2Real,
                communication_step_size: fmi2Real,
                no_set_fmu_state_prior_to_current_point: fmi2Boolean,
            ) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe {
                    capi::do_step::<$model>(
                        c,
                        current_communication_point,
                        communication_step_size,
                        no_set_fmu_state_prior_to_current_point,
                    )
                }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
                // SAFETY: only the instance pointer is used (checked inside).
                unsafe {
                    capi::not_provided::<$model>(
                        c,
                        Call::CancelStep,
                        "canRunAsynchronuously=\"false\"",
                    )
                }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                value: *mut fmi2Status,
            ) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe { capi::get_status::<$model>(c, kind, value) }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                value: *mut fmi2Real,
            ) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe { capi::get_real_status::<$model>(c, kind, value) }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                value: *mut fmi2Integer,
            ) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe { capi::get_integer_status::<$model>(c, kind, value) }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                value: *mut fmi2Boolean,
            ) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe { capi::get_boolean_status::<$model>(c, kind, value) }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStringStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                value: *mut fmi2String,
            ) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe { capi::get_string_status::<$model>(c, kind, value) }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2EnterEventMode(c: fmi2Component) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe { capi::enter_event_mode::<$model>(c) }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2NewDiscreteStates(
                c: fmi2Component,
                event_info: *mut fmi2EventInfo,
            ) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe { capi::new_discrete_states::<$model>(c, event_info) }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2EnterContinuousTimeMode(c: fmi2Component) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe { capi::enter_continuous_time_mode::<$model>(c) }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2CompletedIntegratorStep(
                c: fmi2Component,
                no_set_fmu_state_prior_to_current_point: fmi2Boolean,
                enter_event_mode: *mut fmi2Boolean,
                terminate_simulation: *mut fmi2Boolean,
            ) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe {
                    capi::completed_integrator_step::<$model>(
                        c,
                        no_set_fmu_state_prior_to_current_point,
                        enter_event_mode,
                        terminate_simulation,
                    )
                }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetTime(c: fmi2Component, time: fmi2Real) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe { capi::set_time::<$model>(c, time) }
            }

            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetContinuousStates(
                c: fmi2Component,
                x: *const fmi2Real,
                nx: usize,
            ) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe { capi::set_continuous_states::<$model>(c, x, nx) }
            }

            $crate::export_fmu!(@vectors $model,
                fmi2GetDerivatives get_derivatives,
                fmi2GetEventIndicators get_event_indicators,
                fmi2GetContinuousStates get_continuous_states,
                fmi2GetNominalsOfContinuousStates get_nominals_of_continuous_states
            );
        };
    };

    // The four Model Exchange getters of a vector share one shape: (instance, value[], n).
    (@vectors $model:ty, $($name:ident $function:ident),*) => {
        $(
            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn $name(
                c: fmi2Component,
                values: *mut fmi2Real,
                n: usize,
            ) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe { capi::$function::<$model>(c, values, n) }
            }
        )*
    };

    // The eight getters and setters share one shape: (instance, vr[], nvr, value[]).
    (@accessors $model:ty, $($name:ident $function:ident $value:ty),*) => {
        $(
            /// # Safety
            /// See fmi2Instantiate.
            #[no_mangle]
            pub unsafe extern "C" fn $name(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                nvr: usize,
                value: $value,
            ) -> fmi2Status {
                // SAFETY: as the standard defines the arguments (checked inside).
                unsafe { capi::$function::<$model>(c, vr, nvr, value) }
            }
        )*
    };
}
