//! Corrected fuel consumption (§4.1, eqs. 17–19).
//!
//! `FC_Cor = m_fuel + λ·(SOC(t_0) − SOC(t_end))` (17, 18) with the fuel
//! equivalent factor `λ = E_BAT^100 / (H_u · η_chrg^op)` (19): the fuel
//! needed to restore one unit of SOC by charging at the standstill
//! operating point. SOC here is a fraction, so λ is in kg per unit SOC
//! (the publication's kg/% is `λ/100`, [`lambda_kg_per_percent`]).

/// λ of eq. (19), kg of fuel per unit SOC (fraction): `energy_100_j` is
/// E_BAT^100 of all batteries together, J; `lhv_jpkg` H_u, J/kg;
/// `eta_charge_op` η_chrg^op, -. 0 when the inputs are not positive.
pub fn lambda_kg_per_soc(energy_100_j: f32, lhv_jpkg: f32, eta_charge_op: f32) -> f32 {
    let d = lhv_jpkg * eta_charge_op;
    if energy_100_j > 0.0 && d > 0.0 {
        energy_100_j / d
    } else {
        0.0
    }
}

/// λ in the publication's unit, kg per percent SOC.
pub fn lambda_kg_per_percent(energy_100_j: f32, lhv_jpkg: f32, eta_charge_op: f32) -> f32 {
    lambda_kg_per_soc(energy_100_j, lhv_jpkg, eta_charge_op) / 100.0
}

/// φ of eq. (18): the SOC correction, kg (positive when the battery ended
/// lower than it started).
pub fn soc_correction_kg(lambda_kg_per_soc: f32, soc_start: f32, soc_end: f32) -> f32 {
    lambda_kg_per_soc * (soc_start - soc_end)
}

/// FC_Cor of eq. (17), kg.
pub fn fc_cor_kg(fuel_kg: f32, lambda_kg_per_soc: f32, soc_start: f32, soc_end: f32) -> f32 {
    fuel_kg + soc_correction_kg(lambda_kg_per_soc, soc_start, soc_end)
}

/// FC_Cor in litres at `density_kgpl`.
pub fn fc_cor_l(
    fuel_kg: f32,
    lambda_kg_per_soc: f32,
    soc_start: f32,
    soc_end: f32,
    density_kgpl: f32,
) -> f32 {
    if density_kgpl > 0.0 {
        fc_cor_kg(fuel_kg, lambda_kg_per_soc, soc_start, soc_end) / density_kgpl
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lambda_and_fc_cor_by_hand() {
        // 2 × 60.8 kWh = 437.9 MJ, H_u 42.8 MJ/kg, η 0.38:
        // λ = 437.9/(42.8·0.38) = 26.925 kg per unit SOC = 0.269 kg/%
        let l = lambda_kg_per_soc(437.9e6, 42.8e6, 0.38);
        assert!((l - 26.925).abs() < 0.01, "{l}");
        assert!((lambda_kg_per_percent(437.9e6, 42.8e6, 0.38) - 0.269_25).abs() < 1e-4);
        // 20 kg burnt, SOC 0.55 → 0.53: +0.02·26.925 = 0.5385 kg
        assert!((fc_cor_kg(20.0, l, 0.55, 0.53) - 20.5385).abs() < 1e-3);
        // ended higher: credit
        assert!((fc_cor_kg(20.0, l, 0.55, 0.56) - 19.730_75).abs() < 1e-3);
        assert!((fc_cor_l(20.0, l, 0.55, 0.55, 0.84) - 23.8095).abs() < 1e-3);
        assert_eq!(lambda_kg_per_soc(1.0, 0.0, 0.4), 0.0);
    }
}
