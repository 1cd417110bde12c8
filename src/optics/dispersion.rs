//! Dispersion: the refractive index at any visible wavelength from a medium's index at the design line
//! and its Abbe number, and lens states resolved at a wavelength.
//!
//! Model: the two-term Cauchy formula n(λ) = A + B / λ², fitted to the two numbers a prescription gives:
//! n(λ_line) = n_line exactly, and the principal dispersion n_short − n_long = (n_line − 1) / V, where
//! (short, long) are the Abbe number's Fraunhofer lines: F and C for `index_line = "d"` (V_d), F′ and C′
//! for `"e"` (V_e). So
//!
//! ```text
//! B = (n_line − 1) / V / (λ_short⁻² − λ_long⁻²),   n(λ) = n_line + B (λ⁻² − λ_line⁻²)
//! ```
//!
//! At the design line the index is `n_line` bit for bit (the correction term is exactly zero), so a
//! dispersive render's design-line channel equals the non-dispersive render. Against Schott's Sellmeier
//! data the model is within ~1·10⁻⁴ at F and C for crown and flint glasses (tests/render_dispersion.rs),
//! far below the spread of catalogue melts; outside 450–700 nm Cauchy's two terms drift and a Sellmeier
//! fit would be needed (no prescription here gives one). Air (n = 1, no Abbe number) does not disperse.
use super::error::OpticsError;
use super::lens::{Lens, LensState};

/// Fraunhofer F line (hydrogen), nm.
pub const LINE_F_NM: f64 = 486.1327;
/// Fraunhofer d line (helium), nm.
pub const LINE_D_NM: f64 = 587.5618;
/// Fraunhofer C line (hydrogen), nm.
pub const LINE_C_NM: f64 = 656.2725;
/// Mercury e line, nm.
pub const LINE_E_NM: f64 = 546.0740;
/// Cadmium F′ line, nm.
pub const LINE_F_PRIME_NM: f64 = 479.9914;
/// Cadmium C′ line, nm.
pub const LINE_C_PRIME_NM: f64 = 643.8469;

/// The wavelengths behind a prescription's indices and Abbe numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IndexLine {
    /// Wavelength of the tabulated indices, nm.
    pub line_nm: f64,
    /// Short wavelength of the Abbe number's principal dispersion (F or F′), nm.
    pub short_nm: f64,
    /// Long wavelength of the principal dispersion (C or C′), nm.
    pub long_nm: f64,
}

impl IndexLine {
    /// The line of `Lens::index_line`: its first word, `"d"` or `"e"` (a remark may follow, as in
    /// the Sironar's `"e (patent lists n_e, nu_e)"`); `None` for anything else. Case matters: D is
    /// the sodium line, not helium's d.
    pub fn named(name: &str) -> Option<IndexLine> {
        match name.split_whitespace().next()? {
            "d" => Some(IndexLine {
                line_nm: LINE_D_NM,
                short_nm: LINE_F_NM,
                long_nm: LINE_C_NM,
            }),
            "e" => Some(IndexLine {
                line_nm: LINE_E_NM,
                short_nm: LINE_F_PRIME_NM,
                long_nm: LINE_C_PRIME_NM,
            }),
            _ => None,
        }
    }

    /// The wavelengths of a dispersive render's red, green and blue channels: (long, line, short),
    /// i.e. C, d, F for d-line data.
    pub fn rgb_nm(&self) -> [f64; 3] {
        [self.long_nm, self.line_nm, self.short_nm]
    }

    /// Index at `lambda_nm` of a medium with index `n_line` at this line and Abbe number `abbe`.
    pub fn index_at(&self, n_line: f64, abbe: f64, lambda_nm: f64) -> f64 {
        let inv2 = |l: f64| 1.0 / (l * l);
        let b = (n_line - 1.0) / abbe / (inv2(self.short_nm) - inv2(self.long_nm));
        n_line + b * (inv2(lambda_nm) - inv2(self.line_nm))
    }
}

/// `state` (a focus/zoom state of `lens`) with every glass index replaced by its value at `lambda_nm`.
/// Geometry (vertices, thicknesses, apertures) is unchanged. Fails when the lens's index line is not
/// `d` or `e`, when a glass has no Abbe number, or when `lambda_nm` is outside 380–780 nm.
pub fn state_at_wavelength(
    lens: &Lens,
    state: &LensState,
    lambda_nm: f64,
) -> Result<LensState, OpticsError> {
    if !(380.0..=780.0).contains(&lambda_nm) {
        return Err(OpticsError::Argument {
            name: "wavelength_nm".into(),
            reason: format!("{lambda_nm} nm is outside the visible range 380–780 nm"),
        });
    }
    let line = IndexLine::named(&lens.index_line).ok_or_else(|| OpticsError::FirstOrder {
        lens: lens.name.clone(),
        reason: format!(
            "dispersion needs indices at the d or e line; the lens file gives index_line = {:?}",
            lens.index_line
        ),
    })?;
    if lens.surfaces.len() != state.surfaces.len() {
        return Err(OpticsError::Argument {
            name: "state".into(),
            reason: format!(
                "has {} surfaces, lens {:?} has {}",
                state.surfaces.len(),
                lens.name,
                lens.surfaces.len()
            ),
        });
    }
    let mut out = state.clone();
    let mut n_before = 1.0;
    for (s, src) in out.surfaces.iter_mut().zip(&lens.surfaces) {
        let n = src.medium.n;
        let n_after = match src.medium.abbe {
            _ if n == 1.0 => 1.0,
            Some(v) => line.index_at(n, v, lambda_nm),
            None => {
                return Err(OpticsError::Geometry {
                    lens: lens.name.clone(),
                    label: src.label.clone(),
                    reason: format!(
                        "glass n = {n} has no Abbe number (field `abbe`), so it cannot be dispersed"
                    ),
                })
            }
        };
        s.n_before = n_before;
        s.n_after = n_after;
        n_before = n_after;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cauchy_fit_reproduces_its_two_constraints() {
        let line = IndexLine::named("d").unwrap();
        let (n, v) = (1.8052, 25.36);
        assert_eq!(line.index_at(n, v, LINE_D_NM), n);
        let df = line.index_at(n, v, LINE_F_NM) - line.index_at(n, v, LINE_C_NM);
        assert!((df - (n - 1.0) / v).abs() < 1e-15, "{df}");
        assert!(IndexLine::named("g").is_none());
    }

    /// A line name with a remark after it names the line; other first words do not.
    #[test]
    fn line_names_may_carry_a_remark() {
        assert_eq!(
            IndexLine::named("e (patent lists n_e, nu_e)"),
            IndexLine::named("e")
        );
        assert_eq!(IndexLine::named(" d ").unwrap().line_nm, LINE_D_NM);
        for bad in ["", "D", "e-line", "(e)", "g e"] {
            assert!(IndexLine::named(bad).is_none(), "{bad:?}");
        }
    }

    /// The Sironar's file gives e-line indices with a remark: its state at the C′ line has
    /// every index the Cauchy fit gives from the file's n_e and ν_e.
    #[test]
    fn the_sironar_disperses_at_the_e_line() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("lenses/rodenstock-sironar-n-100mm-f5.6.toml");
        let lens = crate::optics::file::load_lens(&path).unwrap();
        let st = lens.design_state().unwrap();
        let red = state_at_wavelength(&lens, &st, LINE_C_PRIME_NM).unwrap();
        let mut glasses = 0;
        for (s, r) in lens.surfaces.iter().zip(&red.surfaces) {
            if let Some(v) = s.medium.abbe {
                let n = s.medium.n;
                let want = n
                    - (n - 1.0) / v * (LINE_E_NM.powi(-2) - LINE_C_PRIME_NM.powi(-2))
                        / (LINE_F_PRIME_NM.powi(-2) - LINE_C_PRIME_NM.powi(-2));
                assert!(
                    (r.n_after - want).abs() < 1e-12,
                    "{}: {} vs {want}",
                    s.label,
                    r.n_after
                );
                glasses += 1;
            }
        }
        assert!(glasses >= 4, "{glasses} glasses");
    }
}
