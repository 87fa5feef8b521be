//! The integration tests of the sim-plant process: the binary itself, and the emulated
//! devices read back through can-io's decoders. The plant library's own tests are in
//! `shared/plant`.

mod cia402_can_io;
mod emulation;
mod process;
