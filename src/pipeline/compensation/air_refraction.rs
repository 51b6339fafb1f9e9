//! The environment corrections of a laser interferometer reading, as an
//! interferometer's software makes them: the refractive index of air
//! (which sets the wavelength the fringes are counted in) and the thermal
//! expansion of the measured part to the reference temperature 20 °C
//! (ISO 1).
//!
//! # Refractive index: the updated Edlén equation
//!
//! Birch & Downs, "An updated Edlén equation for the refractive index of
//! air", *Metrologia* 30 (1993) 155–162, with the correction in *Metrologia*
//! 31 (1994) 315–316. With σ = 1/λ_vac in µm⁻¹, t in °C, p in Pa and f the
//! partial pressure of water vapour in Pa:
//!
//! (n − 1)_s · 10⁸ = 8342.54 + 2406147 / (130 − σ²) + 15998 / (38.9 − σ²)
//! (n − 1)_tp = p (n − 1)_s / 96095.43 · [1 + 10⁻⁸ (0.601 − 0.00972 t) p]
//!              / (1 + 0.0036610 t)
//! n_tpf = n_tp − f (3.7345 − 0.0401 σ²) · 10⁻¹⁰
//!
//! f from the relative humidity h (%) and the saturation vapour pressure
//! over water by the Magnus formula, p_sv = 611.2 exp(17.62 t / (243.12 + t))
//! Pa (WMO Guide to Meteorological Instruments, 2008, annex 4.B), good to
//! 0.1 % between 0 and 40 °C — a 10⁻⁹ effect on n. The equation holds for
//! 350–650 nm and ordinary laboratory air (uncertainty 3 · 10⁻⁸,
//! Birch & Downs).
//!
//! # Reading
//!
//! The interferometer counts fringes of the wavelength λ_vac / n, so a raw
//! reading computed with λ_vac is the optical path n · d; the displacement
//! is d = raw / n. The measured part (the stage and the fixture, steel)
//! was at temperature T_m, so its displacement at 20 °C is
//! d₂₀ = d / (1 + α (T_m − 20)), α the expansion coefficient.

use serde::{Deserialize, Serialize};

/// Vacuum wavelength of a stabilised He-Ne laser (µm).
pub const HENE_VACUUM_WAVELENGTH_UM: f64 = 0.632_991;
/// Expansion coefficient of the stage's steel (1/K).
pub const STEEL_EXPANSION_PER_K: f64 = 11.5e-6;

/// The environment recorded with a session.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Environment {
    /// Air temperature (°C).
    pub air_temperature_c: f64,
    /// Air pressure (Pa).
    pub pressure_pa: f64,
    /// Relative humidity (%).
    pub humidity_percent: f64,
    /// Temperature of the measured part (°C).
    pub material_temperature_c: f64,
}

impl Environment {
    /// The reference conditions: 20 °C, 101 325 Pa, 50 % RH.
    pub fn reference() -> Self {
        Self {
            air_temperature_c: 20.0,
            pressure_pa: 101_325.0,
            humidity_percent: 50.0,
            material_temperature_c: 20.0,
        }
    }

    /// Whether every reading is finite and physically plausible for a
    /// laboratory (the Edlén equation's domain).
    pub fn is_plausible(&self) -> bool {
        (-10.0..=50.0).contains(&self.air_temperature_c)
            && (50_000.0..=120_000.0).contains(&self.pressure_pa)
            && (0.0..=100.0).contains(&self.humidity_percent)
            && (-10.0..=50.0).contains(&self.material_temperature_c)
    }
}

/// Saturation vapour pressure over water (Pa), Magnus formula.
pub fn saturation_vapour_pressure_pa(t_c: f64) -> f64 {
    611.2 * (17.62 * t_c / (243.12 + t_c)).exp()
}

/// Refractive index of air (updated Edlén equation, Birch & Downs 1993/94).
pub fn refractive_index(wavelength_um: f64, env: &Environment) -> f64 {
    let s2 = 1.0 / (wavelength_um * wavelength_um);
    let ns = (8342.54 + 2_406_147.0 / (130.0 - s2) + 15_998.0 / (38.9 - s2)) * 1e-8;
    let t = env.air_temperature_c;
    let p = env.pressure_pa;
    let ntp =
        p * ns / 96_095.43 * (1.0 + 1e-8 * (0.601 - 0.009_72 * t) * p) / (1.0 + 0.003_661_0 * t);
    let f = env.humidity_percent / 100.0 * saturation_vapour_pressure_pa(t);
    1.0 + ntp - f * (3.7345 - 0.0401 * s2) * 1e-10
}

/// The displacement at 20 °C from a raw reading (optical path computed
/// with the vacuum wavelength) and the environment.
pub fn corrected_displacement_mm(raw_mm: f64, wavelength_um: f64, env: &Environment) -> f64 {
    let n = refractive_index(wavelength_um, env);
    raw_mm / n / (1.0 + STEEL_EXPANSION_PER_K * (env.material_temperature_c - 20.0))
}

/// The raw reading a displacement at 20 °C produces (the inverse of
/// [`corrected_displacement_mm`], what a virtual interferometer reports).
pub fn raw_reading_mm(displacement_20_mm: f64, wavelength_um: f64, env: &Environment) -> f64 {
    let n = refractive_index(wavelength_um, env);
    displacement_20_mm * (1.0 + STEEL_EXPANSION_PER_K * (env.material_temperature_c - 20.0)) * n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_published_values_of_the_updated_edlen_equation() {
        // Birch & Downs (1994 correction), table: 633 nm (He-Ne), 20 °C,
        // 101 325 Pa, dry air → (n − 1) = 2.71800e-4; the NIST engineering
        // metrology toolbox gives 2.714e-4 at 50 % RH.
        let dry = Environment {
            humidity_percent: 0.0,
            ..Environment::reference()
        };
        let n = refractive_index(0.633, &dry);
        assert!(
            ((n - 1.0) - 2.718e-4).abs() < 0.3e-7,
            "dry n − 1 = {:e}",
            n - 1.0
        );
        let wet = refractive_index(0.633, &Environment::reference());
        assert!(
            ((wet - 1.0) - 2.7138e-4).abs() < 0.3e-7,
            "50 % RH n − 1 = {:e}",
            wet - 1.0
        );
        // Sensitivities (the interferometrist's rules of thumb): about
        // −0.93 ppm/K, +2.7 ppm/kPa, −0.01 ppm/%RH.
        let warm = Environment {
            air_temperature_c: 21.0,
            ..Environment::reference()
        };
        let dt = (refractive_index(0.633, &warm) - wet) * 1e6;
        assert!((dt + 0.93).abs() < 0.03, "{dt} ppm/K");
        let high = Environment {
            pressure_pa: 102_325.0,
            ..Environment::reference()
        };
        let dp = (refractive_index(0.633, &high) - wet) * 1e6;
        assert!((dp - 2.68).abs() < 0.05, "{dp} ppm/kPa");
    }

    #[test]
    fn the_correction_inverts_the_raw_reading() {
        let env = Environment {
            air_temperature_c: 22.4,
            pressure_pa: 98_700.0,
            humidity_percent: 35.0,
            material_temperature_c: 21.3,
        };
        assert!(env.is_plausible());
        let raw = raw_reading_mm(35.0, HENE_VACUUM_WAVELENGTH_UM, &env);
        // 35 mm: the air adds ~9 µm, the 1.3 K of steel ~0.5 µm.
        assert!((raw - 35.0 - 9.5e-3).abs() < 1.0e-3, "{raw}");
        let d = corrected_displacement_mm(raw, HENE_VACUUM_WAVELENGTH_UM, &env);
        assert!((d - 35.0).abs() < 1e-12, "{d}");
        assert!(!Environment {
            pressure_pa: f64::NAN,
            ..env
        }
        .is_plausible());
    }
}
