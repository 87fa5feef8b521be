//! The integration tests of the sim-plant process: the binary itself. The plant library's
//! tests are in `shared/plant`; the emulated devices read back through can-io's cycle are
//! in `processes/can-io` (`plant_emulation`, `plant_cia402`).

mod process;
