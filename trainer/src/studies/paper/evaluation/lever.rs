//! The lever of the PI gains: a_v,max, the gap margin, the coil voltage and ride comfort
//! against Ki at the configured (resonant) speed, on the smooth guideway and on the paper's
//! irregular guideway (Eq. 26 as printed) with seeds the database never used.

use crate::results::{GainLeverRow, Guideway};
use maglev_env::benchmark::ZETA;
use maglev_env::params::kp_from_zeta;
use maglev_env::{batch, ConfigError, IrregularityKind, Params};

/// The Ki values of the lever study (V m/A/s): the grid's ends and the reference 2.28.
pub const LEVER_KIS: [f64; 10] = [0.25, 0.5, 1.0, 1.5, 2.28, 3.0, 4.0, 5.0, 7.0, 10.0];

/// Run every Ki of `kis` (Kp by the zeta rule) on the smooth guideway and on the irregular
/// one for each of `seeds`, at `base`'s speed; rows in (guideway, seed, Ki) order.
pub fn gain_lever(
    base: &Params,
    kis: &[f64],
    seeds: &[u64],
) -> Result<Vec<GainLeverRow>, ConfigError> {
    let mut cases = Vec::new();
    for &ki in kis {
        cases.push((Guideway::Smooth, 0, ki));
    }
    for &seed in seeds {
        for &ki in kis {
            cases.push((Guideway::Irregular, seed, ki));
        }
    }
    let params: Vec<Params> = cases
        .iter()
        .map(|&(guideway, seed, ki)| {
            let mut p = base.clone();
            p.control.ki = ki;
            p.control.kp = Some(kp_from_zeta(ZETA, p.gamma0_inductance(), ki));
            p.irregularity.kind = match guideway {
                Guideway::Smooth => IrregularityKind::None,
                Guideway::Irregular => IrregularityKind::Psd,
            };
            p.irregularity.seed = seed;
            p
        })
        .collect();
    let options = batch::Options {
        history: true,
        ..batch::Options::default()
    };
    let summaries = batch::run(&params, options, &|_| {});
    let rows = cases.iter().zip(&params).zip(summaries);
    rows.map(|((&(guideway, seed, ki), p), s)| {
        let s = s?;
        let outcome = maglev_env::Outcome::of(&s, p.vehicle.h0);
        let comfort = s.comfort;
        Ok(GainLeverRow {
            guideway,
            seed,
            speed_kmh: p.train.speed_kmh,
            kp: p.kp(),
            ki,
            status: s.status,
            a_v_max: s.a_v_max,
            gap_min_ratio: outcome.gap_min_ratio,
            gap_max_ratio: outcome.gap_max_ratio,
            v_max_used: s.v_max_used.unwrap_or(f64::NAN),
            saturated_fraction: s.saturated_fraction,
            sperling_wz: comfort.map_or(f64::NAN, |c| c.sperling_wz),
            iso2631_awk_rms: comfort.map_or(f64::NAN, |c| c.iso2631_awk_rms),
        })
    })
    .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use maglev_env::Status;

    /// Under the default law the gains have a lever at resonance: a larger Ki keeps a larger
    /// gap margin on the irregular guideway, and every run keeps levitation.
    #[test]
    fn larger_ki_keeps_a_larger_gap_margin_on_the_irregular_guideway() {
        let rows = gain_lever(&Params::resonance(), &[0.25, 10.0], &[1001]).unwrap();
        assert_eq!(rows.len(), 4);
        assert!(rows.iter().all(|r| r.status == Status::Ok));
        let irregular: Vec<&GainLeverRow> = rows
            .iter()
            .filter(|r| r.guideway == Guideway::Irregular)
            .collect();
        assert!(irregular[1].gap_min_ratio > irregular[0].gap_min_ratio);
        assert!(rows
            .iter()
            .all(|r| r.sperling_wz.is_finite() && r.v_max_used > 0.0));
    }
}
