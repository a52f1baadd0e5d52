//! # pma-plant
//!
//! Std physics of the hybrid power units, the vehicle, the driver and the
//! track that the controller is tested against. It knows nothing of
//! `pma-core`.
