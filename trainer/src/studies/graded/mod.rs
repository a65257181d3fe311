//! Gains that adapt to the track (`docs/model.md` 5.10): the `graded` study.
//!
//! The paper's pipeline (Sections 5.3-5.4) learns (Kp, Ki) from (v, a_v, a_g) on one track;
//! under `ems` that pair barely moves a_v,max. This study keeps the paper's pipeline and asks it
//! a question with a lever in it:
//! - the **gain box** ([`gain_box`]): settings of the comfort gain vectors of `ems` and `lqr`
//!   (`maglev_env::control::gains`), from robust to comfortable;
//! - the **track** graded by `irregularity.av_scale` over the levels
//!   [`maglev_env::benchmark::AV_SCALE_LEVELS`], and sensed by the roughness index;
//! - the **database** ([`database`]): one passage per (speed, level, seed, setting), with the
//!   features of each case measured by the reference run (the paper's constant PI, Section 5.4:
//!   a_g,max and the roughness index);
//! - the **choices** ([`choice`]): feasibility, the database's target per case and a_rst, the
//!   schedules (best constant, level-only, oracle);
//! - the **models** ([`models`]): the paper's BPN, an MLP, a forward surrogate and a database
//!   table, mapping (v, a_g, roughness index, a_rst) to a setting of the box;
//! - the **benchmark** ([`bench`]): every method on hold-out seeds at every level, the rows of
//!   `neuro_pi.csv` with their `settings`, the goals.

pub mod bench;
pub mod choice;
pub mod database;
pub mod files;
pub mod models;
pub mod report;
pub mod risk;
pub mod run;

use maglev_env::control::gains::{gain_vector, settings};
use maglev_env::{ConfigError, ControlLaw};
use serde::{Deserialize, Serialize};

/// One setting of the gain box: a law and its gain vector (`maglev_env::control::gains`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Setting {
    /// The control law.
    pub law: ControlLaw,
    /// Its gain vector, in the order of `gain_vector(law)`.
    pub values: Vec<f64>,
}

/// The number of joint coordinates of a setting ([`Setting::coordinates`]).
pub const COORDINATES: usize = 7;

impl Setting {
    /// The `section.key=value` overrides of the setting ([`settings`]).
    pub fn settings(&self) -> Result<String, ConfigError> {
        settings(self.law, &self.values)
    }

    /// A short label: `ems ki=2.28 track_wavelength=40 body_feedback=0.02`.
    pub fn label(&self) -> String {
        let mut s = self.law.name().to_string();
        for (c, x) in gain_vector(self.law).iter().zip(&self.values) {
            s.push_str(&format!(" {}={x}", c.name));
        }
        s
    }

    /// The joint coordinates the models learn: [lqr?, the `ems` vector's unit coordinates,
    /// the `lqr` vector's], the other law's at 0 (the middle of its box).
    pub fn coordinates(&self) -> [f64; COORDINATES] {
        let mut out = [0.0; COORDINATES];
        let (flag, at) = match self.law {
            ControlLaw::Lqr => (1.0, 4),
            _ => (0.0, 1),
        };
        out[0] = flag;
        for (j, (c, &x)) in gain_vector(self.law).iter().zip(&self.values).enumerate() {
            out[at + j] = c.to_unit(x);
        }
        out
    }
}

/// The default gain box: `ems` Ki {0.56, 2.28, 10} x lambda_c {20, 40, 100} m x beta
/// {0.02, 0.05} s (18) and `lqr` q_a {1e6, 1e8, 1e9, 1e10} x q_h {1e6, 1e7} x lambda_c
/// {20, 40, 100} m (24): 42 settings from the robust (`ems`, short filter) to the comfortable
/// (`lqr` q_a 1e10, long filter). Ki 2.28, lambda_c 20 m, beta 0.02 s is the `resonance`
/// preset's law; Ki 10, lambda_c 20 m, beta 0.02 s the paper pipeline's earlier best constant.
pub fn gain_box() -> Vec<Setting> {
    let mut out = Vec::new();
    for ki in [0.56, 2.28, 10.0] {
        for wavelength in [20.0, 40.0, 100.0] {
            for beta in [0.02, 0.05] {
                out.push(Setting {
                    law: ControlLaw::Ems,
                    values: vec![ki, wavelength, beta],
                });
            }
        }
    }
    for q_a in [1e6, 1e8, 1e9, 1e10] {
        for q_h in [1e6, 1e7] {
            for wavelength in [20.0, 40.0, 100.0] {
                out.push(Setting {
                    law: ControlLaw::Lqr,
                    values: vec![q_a, q_h, wavelength],
                });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_box_is_inside_the_gain_vectors_and_distinct() {
        let b = gain_box();
        assert_eq!(b.len(), 42);
        for s in &b {
            assert!(s.settings().is_ok(), "{}", s.label());
        }
        let coords: Vec<[f64; COORDINATES]> = b.iter().map(Setting::coordinates).collect();
        for i in 0..coords.len() {
            for j in 0..i {
                assert_ne!(coords[i], coords[j], "{} {}", b[i].label(), b[j].label());
            }
        }
        assert_eq!(coords[0][0], 0.0);
        assert_eq!(coords[41][0], 1.0);
        assert_eq!(coords[41][4], 1.0, "q_a 1e10 at the top of its range");
    }
}
