//! The episode draws of the environment: the quantities an episode start sets besides the PSD
//! seed, each with its name, unit and bounds, declared once ([`DRAWS`]).
//!
//! - `speed_kmh`: the train speed v (km/h), in the range of `train.speed_kmh`;
//! - `a_rst`: the prescribed car-body acceleration (m/s^2): the `a_rst` observation channel
//!   (a_rst / 0.2 m/s^2, bounds [0, 10]) holds every value unclipped;
//! - `av_scale`: the track quality, the factor on Av of Eq. 26 (`irregularity.av_scale`; used
//!   on a PSD guideway only).
//!
//! The options give each a fixed value, a `(low, high)` range drawn uniformly per episode or
//! levels of which one is drawn ([`DrawOption`]); [`EpisodeDraw::resolve`] checks them into
//! the [`DrawSpec`] of the environment's spec (`spec["draws"]` in the bindings, which draw
//! the values per episode from each environment's generator in table order, then the seed).
//! An [`EpisodeStart`] holds one value per draw, indexed as the table, and
//! [`crate::rl::Env::reset`] checks each against its bounds.

use crate::params::{finite_in, ConfigError};
use serde::ser::{SerializeMap, Serializer};
use serde::{Deserialize, Serialize};

/// One episode draw: what it is, in which unit, which values a start may hold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeDraw {
    /// Its place in [`DRAWS`] and in [`EpisodeStart::draws`].
    pub index: usize,
    /// Name of the option, of the reset option and of the `info` key (`a_rst`).
    pub name: &'static str,
    /// Stem of the spec's keys `<stem>_range` and `<stem>_levels` (`speed` for `speed_kmh`).
    pub stem: &'static str,
    /// Unit of the value (empty: a pure number).
    pub unit: &'static str,
    /// The values a start may hold, fixed, at either end of a range, as a level or given at
    /// reset: [low, high].
    pub bounds: (f64, f64),
}

/// The values the train speed may take (km/h): the range of `train.speed_kmh`.
pub const SPEED_KMH_BOUNDS: (f64, f64) = (1.0, 2000.0);
/// The values a_rst may take (m/s^2), fixed, at either end of a range or given at reset: the
/// `a_rst` observation channel (a_rst / 0.2 m/s^2, bounds [0, 10]) holds them unclipped.
pub const A_RST_BOUNDS: (f64, f64) = (1e-3, 2.0);
/// The values av_scale may take (the range of `irregularity.av_scale`).
pub const AV_SCALE_BOUNDS: (f64, f64) = (0.0, 1000.0);

/// The train speed v of the episode (km/h).
pub const SPEED_KMH: EpisodeDraw = EpisodeDraw {
    index: 0,
    name: "speed_kmh",
    stem: "speed",
    unit: "km/h",
    bounds: SPEED_KMH_BOUNDS,
};

/// The prescribed car-body acceleration a_rst of the episode (m/s^2).
pub const A_RST: EpisodeDraw = EpisodeDraw {
    index: 1,
    name: "a_rst",
    stem: "a_rst",
    unit: "m/s^2",
    bounds: A_RST_BOUNDS,
};

/// The track quality av_scale of the episode (the factor on Av, Eq. 26).
pub const AV_SCALE: EpisodeDraw = EpisodeDraw {
    index: 2,
    name: "av_scale",
    stem: "av_scale",
    unit: "",
    bounds: AV_SCALE_BOUNDS,
};

/// Number of episode draws.
pub const N_DRAWS: usize = 3;

/// The episode draws, in the order the bindings draw them (then the PSD seed).
pub const DRAWS: [EpisodeDraw; N_DRAWS] = [SPEED_KMH, A_RST, AV_SCALE];

/// What the options ask of one draw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DrawOption<'a> {
    /// Every episode with this value.
    Fixed(f64),
    /// Each episode with a value drawn uniformly from [low, high] by the caller.
    Range(f64, f64),
    /// Each episode with one of these values, drawn with equal probability by the caller.
    Levels(&'a [f64]),
}

/// One draw of an environment: the table's entry with the range and levels of its options
/// (an entry of `spec["draws"]`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DrawSpec {
    /// The name ([`EpisodeDraw::name`]).
    pub name: &'static str,
    /// The unit ([`EpisodeDraw::unit`]).
    pub unit: &'static str,
    /// The values a start may hold ([`EpisodeDraw::bounds`]).
    pub bounds: (f64, f64),
    /// The range (low, high) of the episodes; equal ends for a fixed value, the extremes of
    /// the levels for levels.
    pub range: (f64, f64),
    /// The levels drawn from (empty: the range is drawn uniformly).
    pub levels: Vec<f64>,
}

/// How an episode starts: its PSD seed and the value of each draw.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EpisodeStart {
    /// Seed of the PSD realisation (used only when [`crate::rl::EnvSpec::psd`]).
    pub seed: u64,
    /// The value of each draw, indexed as [`DRAWS`] (speed km/h, a_rst m/s^2, av_scale),
    /// normally drawn from the spec's [`DrawSpec`]s; any value within each draw's bounds.
    pub draws: [f64; N_DRAWS],
}

impl EpisodeStart {
    /// The value of `draw`.
    pub fn value(&self, draw: &EpisodeDraw) -> f64 {
        self.draws[draw.index]
    }
}

impl EpisodeDraw {
    /// Whether `value` may start an episode: finite and within the bounds.
    pub fn contains(&self, value: f64) -> bool {
        let (lo, hi) = self.bounds;
        value.is_finite() && (lo..=hi).contains(&value)
    }

    /// What a start may hold, in words (`a finite number in [0.001, 2] m/s^2`).
    pub fn allowed(&self) -> String {
        let (lo, hi) = self.bounds;
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        format!("a finite number in [{lo}, {hi}]{unit}")
    }

    /// Check the value of a start against the bounds; the error names the draw, its bounds
    /// and the configured `range`.
    pub fn check(&self, value: f64, range: (f64, f64)) -> Result<(), ConfigError> {
        if self.contains(value) {
            return Ok(());
        }
        let (lo, hi) = range;
        Err(ConfigError::new(
            self.name,
            value,
            format!("{}, configured range [{lo}, {hi}]", self.allowed()),
        ))
    }

    /// The draw `option` asks for, checked: every value within the bounds (an error names
    /// `name`, `name (low)`, `name (high)` or `name (level)`), low <= high, at least one level.
    pub fn resolve(&self, option: DrawOption<'_>) -> Result<DrawSpec, ConfigError> {
        let (lo, hi) = self.bounds;
        let name = self.name;
        let check = |field: &str, v: f64| finite_in(field, v, lo, hi).map(|_| v);
        let (range, levels) = match option {
            DrawOption::Fixed(v) => ((check(name, v)?, v), Vec::new()),
            DrawOption::Range(a, b) => {
                check(&format!("{name} (low)"), a)?;
                check(&format!("{name} (high)"), b)?;
                if b < a {
                    return Err(ConfigError::new(
                        name,
                        format!("({a}, {b})"),
                        "a (low, high) range with low <= high",
                    ));
                }
                ((a, b), Vec::new())
            }
            DrawOption::Levels(levels) => {
                if levels.is_empty() {
                    return Err(ConfigError::new(
                        name,
                        "{levels = []}",
                        "at least one level",
                    ));
                }
                for &v in levels {
                    check(&format!("{name} (level)"), v)?;
                }
                let low = levels.iter().copied().fold(f64::INFINITY, f64::min);
                let high = levels.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                ((low, high), levels.to_vec())
            }
        };
        Ok(DrawSpec {
            name,
            unit: self.unit,
            bounds: self.bounds,
            range,
            levels,
        })
    }
}

/// Serialise the draws of a spec (flattened into it): `draws`, the list of [`DrawSpec`], and
/// for each draw `<stem>_range` and `<stem>_levels` (`speed_range`, `a_rst_range`,
/// `av_scale_levels`, ...), the keys the spec had before the table.
pub(crate) fn serialize_draws<S: Serializer>(draws: &[DrawSpec], s: S) -> Result<S::Ok, S::Error> {
    let mut m = s.serialize_map(Some(1 + 2 * draws.len()))?;
    m.serialize_entry("draws", draws)?;
    for (d, spec) in DRAWS.iter().zip(draws) {
        m.serialize_entry(&format!("{}_range", d.stem), &spec.range)?;
        m.serialize_entry(&format!("{}_levels", d.stem), &spec.levels)?;
    }
    m.end()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_is_indexed_in_order() {
        for (i, d) in DRAWS.iter().enumerate() {
            assert_eq!(d.index, i, "{}", d.name);
            assert!(d.bounds.0 <= d.bounds.1 && d.contains(d.bounds.0) && d.contains(d.bounds.1));
            assert!(!d.contains(f64::NAN) && !d.contains(d.bounds.1 * 2.0 + 1.0));
        }
        let start = EpisodeStart {
            seed: 3,
            draws: [360.0, 0.1, 0.3],
        };
        assert_eq!(start.value(&A_RST), 0.1);
    }

    #[test]
    fn options_are_checked_against_the_bounds() {
        let e = A_RST.resolve(DrawOption::Fixed(-1.0)).unwrap_err();
        assert_eq!((e.field.as_str(), e.value.as_str()), ("a_rst", "-1"));
        assert!(e.allowed.contains("[0.001, 2]"), "{}", e.allowed);
        let e = AV_SCALE
            .resolve(DrawOption::Levels(&[0.1, 2000.0]))
            .unwrap_err();
        assert_eq!(e.field, "av_scale (level)");
        let e = SPEED_KMH
            .resolve(DrawOption::Range(600.0, 100.0))
            .unwrap_err();
        assert_eq!(
            (e.field.as_str(), e.value.as_str()),
            ("speed_kmh", "(600, 100)")
        );
        let d = AV_SCALE
            .resolve(DrawOption::Levels(&[1.0, 0.0, 0.1]))
            .unwrap();
        assert_eq!((d.range, d.levels.len()), ((0.0, 1.0), 3));
        let e = SPEED_KMH.check(0.0, (100.0, 600.0)).unwrap_err();
        assert_eq!(e.field, "speed_kmh");
        assert_eq!(
            e.allowed,
            "a finite number in [1, 2000] km/h, configured range [100, 600]"
        );
        assert_eq!(
            AV_SCALE.check(-1.0, (0.0, 1.0)).unwrap_err().allowed,
            "a finite number in [0, 1000], configured range [0, 1]"
        );
    }
}
