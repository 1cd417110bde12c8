//! The knobs of the study, the settings each is turned to, and which stages its clock covers.
//!
//! A [`Knob`] is one thing varied on its own; a [`Setting`] is one position of it (one row of the
//! table). Each knob's variants come from [`Knob::settings`], in table order, and its reference
//! (the most expensive variant, against which the others' errors are measured) from
//! [`Knob::reference`].
use std::fmt;

use serde::{Deserialize, Serialize};

use super::pipeline::{Stage, Stages};
use super::settings::TradeoffConfig;
use crate::camera::mla::MicrolensModel;
use crate::lightfield::{FocusMeasure, Interpolation, RefocusMethod};
use crate::optics::batch::Precision;
use crate::optics::diffraction::DiffractionMode;

/// One knob of the simulation or the measurement. Serialised (JSON cache, `--json`) by its table
/// name ([`Knob::name`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Knob {
    /// Samples per pixel of the star images.
    #[serde(rename = "spp")]
    Spp,
    /// Refocusing method × focus measure of the shift search.
    #[serde(rename = "refocus · focus measure")]
    RefocusFocusMeasure,
    /// Resampling of the decoder.
    #[serde(rename = "decode interpolation")]
    DecodeInterpolation,
    /// Thin or thick microlenses.
    #[serde(rename = "MLA model")]
    MlaModel,
    /// f32 or f64 main-lens trace in the renderer.
    #[serde(rename = "trace precision")]
    TracePrecision,
    /// Paraxial Eq. 6 or the exact trace.
    #[serde(rename = "main-lens model")]
    MainLensModel,
    /// Diffraction off, Airy or HURB at the stop and the microlenses (550 nm).
    #[serde(rename = "diffraction")]
    Diffraction,
}

/// The main-lens model: Eq. 6 or rendering through the traced lens.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MainLensModel {
    /// S from the paraxial Eq. 6.
    Paraxial,
    /// S measured on images rendered through the exact lens trace.
    ExactTrace,
}

/// One position of one knob: one row of the study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Setting {
    /// Star images at this many samples per pixel.
    Spp(u32),
    /// Shift search with this refocusing method and focus measure.
    Refocus {
        /// Refocusing method.
        method: RefocusMethod,
        /// Focus measure.
        measure: FocusMeasure,
    },
    /// Decoder with this interpolation.
    Decode(Interpolation),
    /// Camera with this microlens model.
    Mla(MicrolensModel),
    /// Renderer with the main-lens trace in this precision.
    TracePrecision(Precision),
    /// This main-lens model.
    MainLens(MainLensModel),
    /// Renderer with this diffraction mode ([`crate::experiments::diffraction`]).
    Diffraction(DiffractionMode),
}

impl Knob {
    /// Every knob, in the order of the study and its table.
    pub const ALL: [Knob; 7] = [
        Knob::Spp,
        Knob::RefocusFocusMeasure,
        Knob::DecodeInterpolation,
        Knob::MlaModel,
        Knob::TracePrecision,
        Knob::MainLensModel,
        Knob::Diffraction,
    ];

    /// The name in the table, the chart's legend and the JSON.
    pub fn name(self) -> &'static str {
        match self {
            Knob::Spp => "spp",
            Knob::RefocusFocusMeasure => "refocus · focus measure",
            Knob::DecodeInterpolation => "decode interpolation",
            Knob::MlaModel => "MLA model",
            Knob::TracePrecision => "trace precision",
            Knob::MainLensModel => "main-lens model",
            Knob::Diffraction => "diffraction",
        }
    }

    /// The variants, in table order.
    pub fn settings(self, cfg: &TradeoffConfig) -> Vec<Setting> {
        match self {
            Knob::Spp => cfg.spp.iter().map(|&n| Setting::Spp(n)).collect(),
            Knob::RefocusFocusMeasure => RefocusMethod::ALL
                .iter()
                .flat_map(|&method| {
                    FocusMeasure::ALL
                        .iter()
                        .map(move |&measure| Setting::Refocus { method, measure })
                })
                .collect(),
            Knob::DecodeInterpolation => [
                Interpolation::Auto,
                Interpolation::Bilinear,
                Interpolation::Bicubic,
            ]
            .map(Setting::Decode)
            .to_vec(),
            Knob::MlaModel => [MicrolensModel::Thin, MicrolensModel::Thick]
                .map(Setting::Mla)
                .to_vec(),
            Knob::TracePrecision => [Precision::F32, Precision::F64]
                .map(Setting::TracePrecision)
                .to_vec(),
            Knob::MainLensModel => [MainLensModel::Paraxial, MainLensModel::ExactTrace]
                .map(Setting::MainLens)
                .to_vec(),
            Knob::Diffraction => crate::experiments::diffraction::MODES
                .map(Setting::Diffraction)
                .to_vec(),
        }
    }

    /// The reference variant: the most expensive one (phase-shift + Laplacian is also the
    /// harness's own choice).
    pub fn reference(self, cfg: &TradeoffConfig) -> Setting {
        match self {
            Knob::Spp => Setting::Spp(cfg.reference_spp()),
            Knob::RefocusFocusMeasure => Setting::Refocus {
                method: RefocusMethod::PhaseShift,
                measure: FocusMeasure::Laplacian,
            },
            Knob::DecodeInterpolation => Setting::Decode(Interpolation::Bicubic),
            Knob::MlaModel => Setting::Mla(MicrolensModel::Thick),
            Knob::TracePrecision => Setting::TracePrecision(Precision::F64),
            Knob::MainLensModel => Setting::MainLens(MainLensModel::ExactTrace),
            // Airy samples the aperture's Fraunhofer pattern exactly; HURB (costlier) approximates it.
            Knob::Diffraction => Setting::Diffraction(DiffractionMode::Airy),
        }
    }

    /// The star images' spp of the knob's variants (for [`Knob::Spp`], its reference's).
    pub fn spp(self, cfg: &TradeoffConfig) -> u32 {
        match self {
            Knob::MlaModel | Knob::TracePrecision | Knob::Diffraction => cfg.base_spp,
            _ => cfg.reference_spp(),
        }
    }

    /// The reference as the table names it, with its spp (e.g. `bicubic (16 spp)`).
    pub fn reference_name(self, cfg: &TradeoffConfig) -> String {
        match self {
            Knob::Spp => format!("{} spp", cfg.reference_spp()),
            _ => format!("{} ({} spp)", self.reference(cfg).name(), self.spp(cfg)),
        }
    }

    /// The stages the knob's clock covers: a knob is timed on what it changes, from its first
    /// stage on (a decoder knob does not pay for the renders it shares).
    pub fn timed(self) -> Stages {
        let (first, last) = match self {
            Knob::Spp | Knob::MlaModel | Knob::MainLensModel | Knob::Diffraction => {
                (Stage::Render, Stage::Search)
            }
            Knob::RefocusFocusMeasure => (Stage::Search, Stage::Search),
            Knob::DecodeInterpolation => (Stage::Decode, Stage::Search),
            Knob::TracePrecision => (Stage::Render, Stage::Render),
        };
        Stages { first, last }
    }

    /// What `time_s` covers, as the table says it. The paraxial variant of the main-lens model
    /// times Eq. 6 instead.
    pub fn timed_label(self) -> String {
        match self {
            Knob::MainLensModel => format!("Eq. 6 evaluations / {}", self.timed().label()),
            _ => self.timed().label(),
        }
    }
}

impl fmt::Display for Knob {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.name())
    }
}

impl Setting {
    /// The knob this setting belongs to.
    pub fn knob(self) -> Knob {
        match self {
            Setting::Spp(_) => Knob::Spp,
            Setting::Refocus { .. } => Knob::RefocusFocusMeasure,
            Setting::Decode(_) => Knob::DecodeInterpolation,
            Setting::Mla(_) => Knob::MlaModel,
            Setting::TracePrecision(_) => Knob::TracePrecision,
            Setting::MainLens(_) => Knob::MainLensModel,
            Setting::Diffraction(_) => Knob::Diffraction,
        }
    }

    /// Short name (`16`, `bilinear · laplacian`, `auto`, `thin`, `f32`, `exact trace`).
    pub fn name(self) -> String {
        match self {
            Setting::Spp(n) => n.to_string(),
            Setting::Refocus { method, measure } => {
                format!("{} · {}", method.name(), measure.name())
            }
            Setting::Decode(Interpolation::Auto) => "auto".into(),
            Setting::Decode(Interpolation::Bilinear) => "bilinear".into(),
            Setting::Decode(Interpolation::Bicubic) => "bicubic".into(),
            Setting::Mla(MicrolensModel::Thin) => "thin".into(),
            Setting::Mla(MicrolensModel::Thick) => "thick".into(),
            Setting::TracePrecision(Precision::F32) => "f32".into(),
            Setting::TracePrecision(Precision::F64) => "f64".into(),
            Setting::MainLens(MainLensModel::Paraxial) => "paraxial (Eq. 6)".into(),
            Setting::MainLens(MainLensModel::ExactTrace) => "exact trace".into(),
            Setting::Diffraction(mode) => mode.name().into(),
        }
    }

    /// The row's variant text when nothing was resolved at run time (the decoder's interpolation
    /// adds the extraction mode it chose, see the study).
    pub fn label(self) -> String {
        match self {
            Setting::MainLens(MainLensModel::ExactTrace) => "exact trace (rendered)".into(),
            _ => self.name(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The names and `timed` texts are those of the CSV and the cached JSON written before the
    /// knobs were an enum: old caches still load, old tables still compare.
    #[test]
    fn names_and_timed_texts_are_the_tables() {
        let expected = [
            ("spp", "star renders + decodes + searches"),
            ("refocus · focus measure", "searches"),
            ("decode interpolation", "decodes + searches"),
            ("MLA model", "star renders + decodes + searches"),
            ("trace precision", "star renders"),
            (
                "main-lens model",
                "Eq. 6 evaluations / star renders + decodes + searches",
            ),
            ("diffraction", "star renders + decodes + searches"),
        ];
        for (knob, (name, timed)) in Knob::ALL.iter().zip(expected) {
            assert_eq!(knob.name(), name);
            assert_eq!(knob.timed_label(), timed);
            let json = serde_json::to_string(knob).unwrap();
            assert_eq!(json, format!("\"{name}\""));
            assert_eq!(serde_json::from_str::<Knob>(&json).unwrap(), *knob);
        }
    }

    #[test]
    fn every_knob_has_its_reference_among_its_settings() {
        let cfg = TradeoffConfig::quick();
        for knob in Knob::ALL {
            let settings = knob.settings(&cfg);
            assert!(settings.contains(&knob.reference(&cfg)), "{knob}");
            assert!(settings.iter().all(|s| s.knob() == knob), "{knob}");
        }
        assert_eq!(Knob::RefocusFocusMeasure.settings(&cfg).len(), 2 * 3);
        assert_eq!(
            Knob::DecodeInterpolation.reference_name(&cfg),
            "bicubic (16 spp)"
        );
        assert_eq!(Knob::MlaModel.reference_name(&cfg), "thick (4 spp)");
        assert_eq!(Knob::Spp.reference_name(&cfg), "16 spp");
        assert_eq!(Knob::Diffraction.reference_name(&cfg), "airy (4 spp)");
    }
}
