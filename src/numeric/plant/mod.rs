//! The reference plant: what the SpmsmPlant FMU integrates. The motor with its mechanics and
//! integration methods ([`motor`]), the inverter in front of it ([`inverter`]: averaged,
//! switched with blanking, or textbook; with its gates off the diode bridge of [`bridge`]), the
//! current sensors ([`sensor`]) and their assembly ([`InverterPlant`]). Nothing here knows the
//! controller: it stands on [`crate::numeric::check`] and [`crate::numeric::math`] alone.

pub mod bridge;
pub mod integrators;
pub mod inverter;
pub mod motor;
mod salient;
pub mod sensor;

pub use bridge::{Diode, DiodeBridge};
pub use inverter::{Inverter, InverterModel, InverterParams, PwmState};
pub use motor::{IntegrationMethod, Plant, PlantMemo, PlantParams, PlantState};
pub use sensor::{Rng, Sensor, SensorParams};

use crate::numeric::check::ParamError;
use crate::numeric::math::fastmath;

/// Plant, inverter and sensors together: what the SpmsmPlant FMU integrates, usable on its own
/// (the in-process closed loop).
#[derive(Clone, Debug)]
pub struct InverterPlant {
    pub plant: Plant,
    pub inverter: Inverter,
    pub sensor: Sensor,
    /// The diode bridge the currents flow through while the gates are off.
    pub bridge: DiodeBridge,
    /// The last current sample (A).
    i_meas: [f64; 3],
    /// Gates enabled (true: the inverter model applies its commands; false: all six switches
    /// open). An input, held until changed.
    pwm_enable: bool,
}

impl InverterPlant {
    pub fn new(
        plant: PlantParams,
        inverter: InverterParams,
        sensor: SensorParams,
    ) -> Result<Self, ParamError> {
        let plant = Plant::new(plant)?;
        let mut sensor = Sensor::new(sensor)?;
        // the first sample: at the start, the first carrier peak
        let i_meas = sensor.measure(plant.i_abc());
        Ok(Self {
            plant,
            inverter: Inverter::new(inverter)?,
            sensor,
            bridge: DiodeBridge::default(),
            i_meas,
            pwm_enable: true,
        })
    }

    /// Enable (true, the default) or disable the gates. Disabled, every switch of every
    /// inverter model is open and the currents flow only through the free-wheeling diodes
    /// ([`bridge`]); the commands are ignored (the switched model's carrier keeps running and
    /// its samples stay at the period boundaries). A change resets the diode states, which the
    /// next gates-off step resolves from the currents.
    pub fn set_pwm_enable(&mut self, on: bool) {
        if on != self.pwm_enable {
            self.pwm_enable = on;
            self.bridge.reset();
        }
    }

    /// Are the gates enabled?
    pub fn pwm_enable(&self) -> bool {
        self.pwm_enable
    }

    /// Advance by `h` seconds: averaged with the phase voltages `u_abc`, switched with the duty
    /// cycles `duty`, both with the load torque `t_load` (N·m).
    /// With the gates disabled ([`InverterPlant::set_pwm_enable`]) the commands are ignored and
    /// the diode bridge carries the currents.
    pub fn step(&mut self, u_abc: [f64; 3], duty: [f64; 3], t_load: f64, h: f64) {
        if !self.pwm_enable {
            return self.step_gates_off(duty, t_load, h);
        }
        match self.inverter.params().model {
            InverterModel::Averaged => {
                self.plant.step(u_abc, t_load, h);
                self.i_meas = self.sensor.measure(self.plant.i_abc());
            }
            InverterModel::Switched => {
                if let Some(i) = self.inverter.step(&mut self.plant, duty, t_load, h) {
                    self.i_meas = self.sensor.measure(i);
                }
            }
            InverterModel::Textbook => {
                let p = self.inverter.params();
                let i = self.plant.i_abc();
                let e = p.u_dc * p.dead_time * p.f_pwm;
                let u =
                    [0, 1, 2].map(|x| duty[x].clamp(0.0, 1.0) * p.u_dc - e * fastmath::sgn(i[x]));
                self.plant.step(u, t_load, h);
                self.i_meas = self.sensor.measure(self.plant.i_abc());
            }
        }
    }

    /// A step with the gates off: the diode bridge, sampled as the inverter model samples (the
    /// switched model at its period boundaries, the others at the end of the step).
    #[cold]
    #[inline(never)]
    fn step_gates_off(&mut self, duty: [f64; 3], t_load: f64, h: f64) {
        let p = *self.inverter.params();
        match p.model {
            InverterModel::Switched => {
                let (plant, bridge) = (&mut self.plant, &mut self.bridge);
                if let Some(i) = self.inverter.step_gates_off(plant, bridge, duty, t_load, h) {
                    self.i_meas = self.sensor.measure(i);
                }
            }
            InverterModel::Averaged | InverterModel::Textbook => {
                self.bridge
                    .step(&mut self.plant, p.u_dc, p.v_drop, t_load, h);
                self.i_meas = self.sensor.measure(self.plant.i_abc());
            }
        }
    }

    /// The measured phase currents (A): the last sample.
    pub fn i_meas(&self) -> [f64; 3] {
        self.i_meas
    }

    pub fn set_i_meas(&mut self, i: [f64; 3]) {
        self.i_meas = i;
    }

    /// The true phase currents now (A).
    pub fn i_true(&self) -> [f64; 3] {
        self.plant.i_abc()
    }
}
