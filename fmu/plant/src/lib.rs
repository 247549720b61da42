//! The SpmsmPlant FMU binary: every FMI 2.0 Co-Simulation function, nothing else.
#![allow(non_snake_case)]
ifsmo_fmu::export_fmi2!(ifsmo_fmu::model::plant::PlantModel);
