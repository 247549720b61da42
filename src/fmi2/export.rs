//! The exported symbols. `export_fmi2!(Model)` in a cdylib crate defines all 25 common and 9
//! Co-Simulation functions of FMI 2.0 and nothing else.

/// Define the FMI 2.0 Co-Simulation C ABI for a model type.
#[macro_export]
macro_rules! export_fmi2 {
    ($model:ty) => {
        use $crate::fmi2::glue as __g;
        use $crate::fmi2::state::Func as __F;
        use $crate::fmi2::types::*;

        #[no_mangle]
        pub extern "C" fn fmi2GetTypesPlatform() -> fmi2String {
            c"default".as_ptr()
        }

        #[no_mangle]
        pub extern "C" fn fmi2GetVersion() -> fmi2String {
            c"2.0".as_ptr()
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2SetDebugLogging(
            c: fmi2Component,
            on: fmi2Boolean,
            n: usize,
            cats: *const fmi2String,
        ) -> fmi2Status {
            unsafe { __g::set_debug_logging::<$model>(c, on, n, cats) }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2Instantiate(
            name: fmi2String,
            ty: fmi2Type,
            guid: fmi2String,
            res: fmi2String,
            f: *const fmi2CallbackFunctions,
            visible: fmi2Boolean,
            logging: fmi2Boolean,
        ) -> fmi2Component {
            unsafe { __g::instantiate::<$model>(name, ty, guid, res, f, visible, logging) }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
            unsafe { __g::free_instance::<$model>(c) }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2SetupExperiment(
            c: fmi2Component,
            tol_def: fmi2Boolean,
            tol: fmi2Real,
            start: fmi2Real,
            stop_def: fmi2Boolean,
            stop: fmi2Real,
        ) -> fmi2Status {
            unsafe { __g::setup_experiment::<$model>(c, tol_def, tol, start, stop_def, stop) }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
            unsafe { __g::enter_initialization_mode::<$model>(c) }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
            unsafe { __g::exit_initialization_mode::<$model>(c) }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
            unsafe { __g::terminate::<$model>(c) }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
            unsafe { __g::reset::<$model>(c) }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2GetReal(
            c: fmi2Component,
            vr: *const fmi2ValueReference,
            n: usize,
            v: *mut fmi2Real,
        ) -> fmi2Status {
            unsafe { __g::get_real::<$model>(c, vr, n, v) }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2GetInteger(
            c: fmi2Component,
            vr: *const fmi2ValueReference,
            n: usize,
            v: *mut fmi2Integer,
        ) -> fmi2Status {
            unsafe { __g::get_integer::<$model>(c, vr, n, v) }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2GetBoolean(
            c: fmi2Component,
            vr: *const fmi2ValueReference,
            n: usize,
            v: *mut fmi2Boolean,
        ) -> fmi2Status {
            unsafe { __g::get_boolean::<$model>(c, vr, n, v) }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2GetString(
            c: fmi2Component,
            vr: *const fmi2ValueReference,
            n: usize,
            v: *mut fmi2String,
        ) -> fmi2Status {
            unsafe { __g::get_string::<$model>(c, vr, n, v) }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2SetReal(
            c: fmi2Component,
            vr: *const fmi2ValueReference,
            n: usize,
            v: *const fmi2Real,
        ) -> fmi2Status {
            unsafe { __g::set_real::<$model>(c, vr, n, v) }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2SetInteger(
            c: fmi2Component,
            vr: *const fmi2ValueReference,
            n: usize,
            v: *const fmi2Integer,
        ) -> fmi2Status {
            unsafe { __g::set_integer::<$model>(c, vr, n, v) }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2SetBoolean(
            c: fmi2Component,
            vr: *const fmi2ValueReference,
            n: usize,
            v: *const fmi2Boolean,
        ) -> fmi2Status {
            unsafe { __g::set_boolean::<$model>(c, vr, n, v) }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2SetString(
            c: fmi2Component,
            vr: *const fmi2ValueReference,
            n: usize,
            v: *const fmi2String,
        ) -> fmi2Status {
            unsafe { __g::set_string::<$model>(c, vr, n, v) }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2GetFMUstate(
            c: fmi2Component,
            s: *mut fmi2FMUstate,
        ) -> fmi2Status {
            unsafe { __g::get_fmu_state::<$model>(c, s) }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, s: fmi2FMUstate) -> fmi2Status {
            unsafe { __g::set_fmu_state::<$model>(c, s) }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2FreeFMUstate(
            c: fmi2Component,
            s: *mut fmi2FMUstate,
        ) -> fmi2Status {
            unsafe { __g::free_fmu_state::<$model>(c, s) }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
            c: fmi2Component,
            s: fmi2FMUstate,
            size: *mut usize,
        ) -> fmi2Status {
            unsafe { __g::serialized_fmu_state_size::<$model>(c, s, size) }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2SerializeFMUstate(
            c: fmi2Component,
            s: fmi2FMUstate,
            bytes: *mut fmi2Byte,
            size: usize,
        ) -> fmi2Status {
            unsafe { __g::serialize_fmu_state::<$model>(c, s, bytes, size) }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
            c: fmi2Component,
            bytes: *const fmi2Byte,
            size: usize,
            s: *mut fmi2FMUstate,
        ) -> fmi2Status {
            unsafe { __g::deserialize_fmu_state::<$model>(c, bytes, size, s) }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
            c: fmi2Component,
            _vu: *const fmi2ValueReference,
            _nu: usize,
            _vk: *const fmi2ValueReference,
            _nk: usize,
            _dvk: *const fmi2Real,
            _dvu: *mut fmi2Real,
        ) -> fmi2Status {
            unsafe {
                __g::unsupported::<$model>(
                    c,
                    __F::GetDirectionalDerivative,
                    "fmi2GetDirectionalDerivative",
                    "not provided (providesDirectionalDerivative = false)",
                )
            }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
            c: fmi2Component,
            _vr: *const fmi2ValueReference,
            _n: usize,
            _order: *const fmi2Integer,
            _v: *const fmi2Real,
        ) -> fmi2Status {
            unsafe {
                __g::unsupported::<$model>(
                    c,
                    __F::SetRealInputDerivatives,
                    "fmi2SetRealInputDerivatives",
                    "not supported (canInterpolateInputs = false)",
                )
            }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
            c: fmi2Component,
            _vr: *const fmi2ValueReference,
            _n: usize,
            _order: *const fmi2Integer,
            _v: *mut fmi2Real,
        ) -> fmi2Status {
            unsafe {
                __g::unsupported::<$model>(
                    c,
                    __F::GetRealOutputDerivatives,
                    "fmi2GetRealOutputDerivatives",
                    "not supported (maxOutputDerivativeOrder = 0)",
                )
            }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2DoStep(
            c: fmi2Component,
            t: fmi2Real,
            h: fmi2Real,
            no_set_prior: fmi2Boolean,
        ) -> fmi2Status {
            unsafe { __g::do_step::<$model>(c, t, h, no_set_prior) }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
            unsafe { __g::cancel_step::<$model>(c) }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2GetStatus(
            c: fmi2Component,
            _k: fmi2StatusKind,
            _v: *mut fmi2Status,
        ) -> fmi2Status {
            unsafe { __g::get_other_status::<$model>(c, "fmi2GetStatus") }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2GetRealStatus(
            c: fmi2Component,
            k: fmi2StatusKind,
            v: *mut fmi2Real,
        ) -> fmi2Status {
            unsafe { __g::get_real_status::<$model>(c, k, v) }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2GetIntegerStatus(
            c: fmi2Component,
            _k: fmi2StatusKind,
            _v: *mut fmi2Integer,
        ) -> fmi2Status {
            unsafe { __g::get_other_status::<$model>(c, "fmi2GetIntegerStatus") }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2GetBooleanStatus(
            c: fmi2Component,
            k: fmi2StatusKind,
            v: *mut fmi2Boolean,
        ) -> fmi2Status {
            unsafe { __g::get_boolean_status::<$model>(c, k, v) }
        }

        /// # Safety
        /// FMI 2.0 contract.
        #[no_mangle]
        pub unsafe extern "C" fn fmi2GetStringStatus(
            c: fmi2Component,
            _k: fmi2StatusKind,
            _v: *mut fmi2String,
        ) -> fmi2Status {
            unsafe { __g::get_other_status::<$model>(c, "fmi2GetStringStatus") }
        }
    };
}
