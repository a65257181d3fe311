//! What a run reports: the status, the response maxima of Section 5, and optional histories
//! (with the ride comfort of [`crate::comfort`] computed from them).

use crate::comfort::Comfort;
use serde::{Deserialize, Serialize};
use std::io::Write;

/// How a run ended (or stands).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Running, or finished with every gap inside (0, 2 h0).
    Ok,
    /// A gap left (0, 2 h0) or a state became non-finite.
    LevitationLost,
    /// The equilibrium iteration did not reach the tolerance within `max_iterations`.
    NotConverged,
}

impl Status {
    /// The status word used in JSON and CSV.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::LevitationLost => "levitation_lost",
            Status::NotConverged => "not_converged",
        }
    }
}

/// Where and when a run failed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Failure {
    /// Time of the failure (s).
    pub time: f64,
    /// Vehicle index (0-based, 0 = first into the span), when one vehicle is to blame.
    pub vehicle: Option<usize>,
    /// What happened, in words.
    pub reason: String,
}

/// What the run-in before the window did (`train.run_in`, `docs/model.md` 4, "Start"),
/// reported apart from the passage's window maxima.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunIn {
    /// Distance the lead vehicle ran before the span (m): R + (N - 1) d, to whole steps.
    pub distance: f64,
    /// Newmark steps taken in the run-in.
    pub steps: usize,
    /// Largest |y2''| of any vehicle during the run-in (m/s^2).
    pub a_v_max: f64,
    /// Smallest gap of any vehicle during the run-in (m); `None` without a gap.
    pub gap_min: Option<f64>,
    /// Largest gap of any vehicle during the run-in (m); `None` without a gap.
    pub gap_max: Option<f64>,
    /// Set when the passage failed in the run-in (its time negative).
    pub failure: Option<Failure>,
    /// Share of the run-in's vehicle-steps in which the gap guard acted
    /// (`docs/model.md` 5.16; the lead vehicle's when the run-in steps it alone); `None`
    /// without the guard.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub guard_interventions: Option<f64>,
}

/// Running maxima over vehicles and time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// `ok`, `levitation_lost` or `not_converged`.
    pub status: Status,
    /// a_v,max: max over vehicles and time of |car-body acceleration y2''| (m/s^2).
    pub a_v_max: f64,
    /// a_g,max: max over time of |mid-span guideway acceleration| (m/s^2).
    pub a_g_max: f64,
    /// Max over time of |mid-span deflection| (m).
    pub u_mid_max: f64,
    /// Smallest gap of any vehicle (m); `None` for vehicle models without a gap.
    pub gap_min: Option<f64>,
    /// Largest gap of any vehicle (m); `None` for vehicle models without a gap.
    pub gap_max: Option<f64>,
    /// Simulated time reached (s).
    pub t_end: f64,
    /// Newmark steps taken.
    pub steps: usize,
    /// Mean equilibrium iterations per step.
    pub mean_iterations: f64,
    /// Per-vehicle max |y2''| (m/s^2), vehicle 0 first into the span.
    pub a_v_max_per_vehicle: Vec<f64>,
    /// a_v,max of the first vehicle (m/s^2).
    pub a_v_max_first: f64,
    /// a_v,max of the last vehicle (m/s^2).
    pub a_v_max_last: f64,
    /// Largest |coil voltage| of any vehicle over the run (V); `None` without a coil.
    pub v_max_used: Option<f64>,
    /// Share of vehicle-steps with the coil amplifier at its limit (0 without a coil).
    pub saturated_fraction: f64,
    /// Share of the window's vehicle-steps in which the gap guard acted
    /// (`control.guard = band`, `docs/model.md` 5.16); `None` without the guard.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub guard_interventions: Option<f64>,
    /// Electrical energy delivered to the magnets, sum over vehicles of int V_k i_k dt (J), by the
    /// trapezoidal rule over the committed states; `None` without a coil. At rest each magnet
    /// takes R0 i0^2 (W).
    pub energy_j: Option<f64>,
    /// RMS over vehicles and committed states of the coil voltage's deviation V_k - R0 i0 from
    /// its static value (V); `None` without a coil.
    pub v_rms_dev: Option<f64>,
    /// Roughness index (m/s^2): the RMS over vehicles and committed states of the second time
    /// difference of the rail position the magnets sense, rho = y1 - (h - h0)
    /// ([`crate::Maxima::roughness_index`], `docs/model.md` 5.10).
    #[serde(default)]
    pub roughness_index: f64,
    /// Ride comfort (Sperling Wz, ISO 2631-1 a_w), when the history was recorded.
    #[serde(flatten)]
    pub comfort: Option<Comfort>,
    /// Set when status is not `ok`.
    pub failure: Option<Failure>,
    /// The run-in before the window, when the passage had one; every other field is over the
    /// window (t = 0 to t_end) alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run_in: Option<RunIn>,
    /// MPC solves (vehicles x control periods) so far; `None` without MPC
    /// (`docs/model.md` 5.14).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mpc_solves: Option<u64>,
    /// MPC solves that failed and fell back to the plain `lqr` action; `None` without MPC.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mpc_fallbacks: Option<u64>,
}

/// Time histories recorded each step: t, u_mid, a_mid, the running roughness index, then per
/// vehicle (gap, a_v, e), and with the gap guard the number of coils it acts on.
#[derive(Debug, Clone, Default)]
pub struct History {
    /// Number of vehicles.
    pub vehicles: usize,
    /// Whether each row ends with the number of coils the gap guard acts on (`guarded`,
    /// `docs/model.md` 5.16): with `control.guard = band` only.
    pub guard_column: bool,
    /// Row-major values, `GLOBAL + 3 vehicles` (+ 1 with the guard column) per row.
    pub data: Vec<f64>,
    /// The first row of the window (t = 0); the rows before it are the run-in (t < 0).
    pub window_start: usize,
}

impl History {
    /// Values per row before the vehicles' (t, u_mid, a_mid, roughness_index).
    pub const GLOBAL: usize = 4;

    /// An empty history of `vehicles` vehicles with room for `rows` rows.
    /// An empty history of `vehicles` vehicles with room for `rows` rows, its rows ending with
    /// the guard's count when `guard_column`.
    pub fn new(vehicles: usize, rows: usize, guard_column: bool) -> History {
        History {
            vehicles,
            guard_column,
            data: Vec::with_capacity(rows * (Self::GLOBAL + 3 * vehicles + 1)),
            window_start: 0,
        }
    }

    /// Values per row.
    pub fn width(&self) -> usize {
        Self::GLOBAL + 3 * self.vehicles + usize::from(self.guard_column)
    }

    /// Number of rows recorded.
    pub fn rows(&self) -> usize {
        self.data.len() / self.width()
    }

    /// Column names: `t, u_mid, a_mid, roughness_index, gap_1, a_v_1, flux_error_1, ...`
    /// (1-based vehicles; the roughness index is the running value, m/s^2), then `guarded`
    /// with the guard column.
    pub fn header(&self) -> Vec<String> {
        let mut h: Vec<String> = ["t", "u_mid", "a_mid", "roughness_index"]
            .map(String::from)
            .to_vec();
        for k in 1..=self.vehicles {
            h.push(format!("gap_{k}"));
            h.push(format!("a_v_{k}"));
            h.push(format!("flux_error_{k}"));
        }
        if self.guard_column {
            h.push("guarded".to_string());
        }
        h
    }

    /// One column by name.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.header().iter().position(|h| h == name)?;
        Some(self.data.chunks(self.width()).map(|r| r[j]).collect())
    }

    /// Ride comfort of every vehicle from the recorded car-body accelerations a_v_k, sampled
    /// every `dt` (s); `None` without vehicles or with fewer than 16 rows.
    pub fn comfort(&self, dt: f64) -> Option<Comfort> {
        let width = self.width();
        let start = self.window_start.min(self.rows());
        Comfort::of_columns(self.vehicles, self.rows() - start, dt, |k| {
            self.data[start * width..]
                .chunks(width)
                .map(move |r| r[Self::GLOBAL + 3 * k + 1])
        })
    }

    /// Write as CSV (header first).
    pub fn write_csv<W: Write>(&self, mut w: W) -> std::io::Result<()> {
        writeln!(w, "{}", self.header().join(","))?;
        for row in self.data.chunks(self.width()) {
            let line: Vec<String> = row.iter().map(|x| format!("{x:e}")).collect();
            writeln!(w, "{}", line.join(","))?;
        }
        Ok(())
    }
}
