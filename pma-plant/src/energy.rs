//! Energy bookkeeping over a journey.
//!
//! Every flow is integrated once, with the same forces, torques and mid-step
//! speeds that move the states, so the balance
//!
//! `fuel + battery_chemical = engine_loss + pto + aux_generator_loss +
//!  aux_electric + mg_loss + battery_internal_loss + driveline_loss +
//!  resistance + potential + kinetic + friction_brake + shaft_events`
//!
//! closes up to round-off and the time discretisation of what is not linear
//! over a step (see [`EnergyLedger::residual_j`]). Definitions:
//! * `fuel_chemical_j = ∫ ṁ H_u dt`; `engine_loss_j` = fuel − gross brake work
//!   (the brake work includes the PTO and the diesel's aux generator);
//! * `battery_chemical_j = ∫ U_OC I dt` (+ out of the cells),
//!   `battery_terminal_j = ∫ U_BAT I dt`, `battery_internal_loss_j = ∫ R_i I² dt`;
//! * `mg_loss_j = ∫ (Pe − P_mech) dt` (MG and inverter, both quadrants);
//! * `driveline_loss_j` = gearbox + converter + differential + wheel slip;
//! * `resistance_j` = rolling + aerodynamic work; `potential_j = ∫ m g sin α dx`;
//! * `kinetic_j` = kinetic energy now minus at the start (vehicle with its
//!   rotating mass factor, the gearbox input/MG shafts and the engines);
//! * `friction_brake_j` = work of the friction (and holding) brakes;
//! * `shaft_events_j` = kinetic energy of the engine/MG shafts removed (+) or
//!   added (−) by instantaneous events: clutch engagement, gear shift, engine
//!   start (spun up to idle by the starter, not modelled) and stop.

/// Running energy totals of a journey, J.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnergyLedger {
    /// Fuel chemical energy burnt, J.
    pub fuel_chemical_j: f64,
    /// Fuel burnt, kg.
    pub fuel_kg: f64,
    /// Chemical energy taken out of the batteries, `∫ U_OC I dt`, J (+ discharge).
    pub battery_chemical_j: f64,
    /// Energy at the battery terminals, `∫ U_BAT I dt`, J (+ discharge).
    pub battery_terminal_j: f64,
    /// Battery internal (ohmic) loss, J.
    pub battery_internal_loss_j: f64,
    /// Engine gross brake work (PTO and aux generator included), J.
    pub engine_brake_j: f64,
    /// Engine loss: fuel energy − gross brake work, J.
    pub engine_loss_j: f64,
    /// Mechanical auxiliaries (PTO), J.
    pub pto_j: f64,
    /// Loss of the engine-driven auxiliary generators (diesel), J.
    pub aux_generator_loss_j: f64,
    /// Electric auxiliary energy served, J.
    pub aux_electric_j: f64,
    /// Electric auxiliary energy demanded but not served (no source), J.
    pub aux_unserved_j: f64,
    /// MG mechanical work, J (+ motor).
    pub mg_mechanical_j: f64,
    /// MG electric energy drawn from the DC link, J (+ motor).
    pub mg_electric_j: f64,
    /// MG + inverter losses, J.
    pub mg_loss_j: f64,
    /// MG electric energy fed into the DC link while braking (v̇ < 0 request), J, `>= 0`.
    pub recuperated_j: f64,
    /// Gearbox losses, J.
    pub gearbox_loss_j: f64,
    /// Torque-converter losses, J.
    pub converter_loss_j: f64,
    /// Differential losses, J.
    pub differential_loss_j: f64,
    /// Wheel-slip losses at the adhesion limit, J.
    pub wheel_slip_j: f64,
    /// Gearbox + converter + differential + slip, J.
    pub driveline_loss_j: f64,
    /// Rolling-resistance work, J.
    pub rolling_resistance_j: f64,
    /// Aerodynamic drag work, J.
    pub aero_drag_j: f64,
    /// Rolling + drag, J.
    pub resistance_j: f64,
    /// Work against gravity `∫ m g sin α dx`, J.
    pub potential_j: f64,
    /// Kinetic energy now minus at the start, J.
    pub kinetic_j: f64,
    /// Friction-brake work, J.
    pub friction_brake_j: f64,
    /// Shaft kinetic energy removed by instantaneous events, J (signed).
    pub shaft_events_j: f64,
}

impl EnergyLedger {
    /// Sources minus sinks, J (zero when the balance closes).
    pub fn residual_j(&self) -> f64 {
        let sources = self.fuel_chemical_j + self.battery_chemical_j;
        let sinks = self.engine_loss_j
            + self.pto_j
            + self.aux_generator_loss_j
            + self.aux_electric_j
            + self.mg_loss_j
            + self.battery_internal_loss_j
            + self.driveline_loss_j
            + self.resistance_j
            + self.potential_j
            + self.kinetic_j
            + self.friction_brake_j
            + self.shaft_events_j;
        sources - sinks
    }

    /// `|residual| / fuel chemical energy` (or / the largest source when no
    /// fuel was burnt; 0 when nothing flowed).
    pub fn relative_error(&self) -> f64 {
        let scale = if self.fuel_chemical_j > 0.0 {
            self.fuel_chemical_j
        } else {
            self.battery_chemical_j
                .abs()
                .max(self.battery_internal_loss_j)
        };
        if scale > 0.0 {
            self.residual_j().abs() / scale
        } else {
            0.0
        }
    }

    /// The balance as `(name, J)` rows for reports (sources positive, sinks negative).
    pub fn rows(&self) -> [(&'static str, f64); 14] {
        [
            ("fuel_chemical", self.fuel_chemical_j),
            ("battery_chemical", self.battery_chemical_j),
            ("engine_loss", -self.engine_loss_j),
            ("pto", -self.pto_j),
            ("aux_generator_loss", -self.aux_generator_loss_j),
            ("aux_electric", -self.aux_electric_j),
            ("mg_loss", -self.mg_loss_j),
            ("battery_internal_loss", -self.battery_internal_loss_j),
            ("driveline_loss", -self.driveline_loss_j),
            ("resistance", -self.resistance_j),
            ("potential", -self.potential_j),
            ("kinetic", -self.kinetic_j),
            ("friction_brake", -self.friction_brake_j),
            ("shaft_events", -self.shaft_events_j),
        ]
    }
}
