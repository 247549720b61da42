//! The closed loop of the drive with the switched-inverter plant (core pieces, in process),
//! shared by the integration tests that use it: duty cycles from the controller into the
//! carrier, currents sampled at the period boundaries back, one sample of computation delay, as
//! between the two FMUs.

use ifsmo_fmu::numeric::control::params::{LossOfLockAction, StartupMode, TuningMode};
use ifsmo_fmu::numeric::{
    Drive, DriveInputs, DriveOutputs, DriveParams, InverterModel, InverterParams, InverterPlant,
    PlantParams, SensorParams,
};

/// Run `samples` controller samples at `speed_ref` (rad/s) with the load torque `load(t)` (N·m); `each(k, out,
/// sys)` sees every sample's controller outputs and the plant after the sample.
#[allow(clippy::too_many_arguments)]
pub fn run(
    p: DriveParams,
    plant: PlantParams,
    inv: InverterParams,
    sensor: SensorParams,
    samples: usize,
    speed_ref: f64,
    load: impl Fn(f64) -> f64,
    mut each: impl FnMut(usize, &DriveOutputs, &InverterPlant),
) {
    let t_s = p.control.t_s;
    let mut drive = Drive::new(p).unwrap();
    let mut sys = InverterPlant::new(plant, inv, sensor).unwrap();
    let mut inp = DriveInputs {
        u_dc: inv.u_dc,
        speed_ref,
        ..Default::default()
    };
    let (mut duty, mut u_abc, mut pwm) = ([0.5; 3], [0.0; 3], true);
    for k in 0..samples {
        inp.i_abc = sys.i_meas();
        let out = *drive.step(&inp).unwrap();
        sys.set_pwm_enable(pwm);
        sys.step(u_abc, duty, load(k as f64 * t_s), t_s);
        (duty, u_abc, pwm) = (out.duty, out.u_abc, out.pwm_enable);
        each(k, &out, &sys);
    }
}

/// The paper's motor tuned from its nameplate at 100 µs: auto tuning, I/f start, restart on loss
/// of lock.
#[allow(dead_code)] // not every test that includes the loop uses it
pub fn auto_paper_motor() -> DriveParams {
    let mut p = DriveParams::default();
    p.motor.j = 0.0015;
    p.tuning.mode = TuningMode::Auto;
    p.control.t_s = 100e-6;
    p.startup.mode = StartupMode::IfRamp;
    p.startup.on_loss_of_lock = LossOfLockAction::Restart;
    p
}

/// The switched inverter with a blanking time (s).
#[allow(dead_code)] // not every test that includes the loop uses it
pub fn switched(dead_time: f64) -> InverterParams {
    InverterParams {
        model: InverterModel::Switched,
        dead_time,
        ..Default::default()
    }
}
