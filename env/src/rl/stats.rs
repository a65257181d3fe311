//! The statistics written after each reset and step (one f64 each, in [`Stat::ALL`] order):
//! what `info` carries, with the run status as a code into [`STATUSES`].

use crate::metrics::Status;

/// One statistic of an environment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stat {
    /// a_v,max so far: peak |car-body acceleration| over vehicles and steps (m/s^2).
    AVMax,
    /// a_g,max so far: peak |mid-span guideway acceleration| (m/s^2).
    AGMax,
    /// Integral gain Ki in use (V m/A/s).
    Ki,
    /// Proportional gain Kp in use (V m/A).
    Kp,
    /// Damping ratio zeta of the gains in use.
    Zeta,
    /// Simulated time t (s).
    Time,
    /// Run status, the index of its [`STATUSES`] entry.
    Status,
    /// Train speed v of the episode (km/h).
    SpeedKmh,
    /// Prescribed car-body acceleration a_rst of the episode (m/s^2).
    ARst,
    /// Environment steps taken in the episode.
    Steps,
    /// cost_t of the last step: the reward's cost (reward_t = -cost_t on a completed step).
    RewardCost,
    /// w_acc r^2 of the last step.
    CostAcceleration,
    /// w_exceed max(0, r - 1) of the last step.
    CostExceedance,
    /// w_effort E_t of the last step.
    CostEffort,
    /// loss_penalty + cost_cap * remaining steps if the last step failed, else 0.
    Failure,
    /// w_peak (P_t - P_{t-1}) / a_rst of the last step.
    CostPeak,
    /// w_gap max(0, (G_t - gap_margin) / (gap_limit - gap_margin)) of the last step.
    CostGap,
    /// Track quality av_scale of the episode (the factor on Av, Eq. 26).
    AvScale,
    /// The roughness index so far, or over the last `control.roughness_window` metres (m/s^2):
    /// RMS of the second time difference of the rail position the magnets sense
    /// ([`crate::Simulation::roughness_index`], `docs/model.md` 5.10).
    RoughnessIndex,
    /// Largest |h - h0| / h0 so far over vehicles and steps.
    GapExcursion,
    /// 1 once the gap has left the band (1 -/+ gap_limit) h0 (the episode failed), else 0.
    LeftGapBand,
    /// Rail-filter cut-off wavelength lambda_c in force (m; 0: no filter), `ems` and `lqr`.
    TrackWavelength,
    /// Car-body feedback beta in force (s), `ems`; 0 otherwise.
    BodyFeedback,
    /// LQR car-body acceleration weight q_a in force, `lqr`; 0 otherwise.
    LqrBodyWeight,
    /// LQR gap weight q_h in force, `lqr`; 0 otherwise.
    LqrGapWeight,
    /// The constraint cost c_t of the last step (`docs/model.md` 5.12): the gap margin used
    /// beyond gap_margin (0..1), plus 1 on the step that left the band; not in the reward.
    SafetyCost,
    /// Share of the episode's vehicle-steps (window) in which the gap guard acted
    /// (`control.guard = band`, `docs/model.md` 5.16); 0 without the guard.
    GuardInterventions,
}

/// Number of statistics.
pub const STATS: usize = Stat::ALL.len();

impl Stat {
    /// Every statistic, in the order of the statistics row.
    pub const ALL: [Stat; 27] = [
        Stat::AVMax,
        Stat::AGMax,
        Stat::Ki,
        Stat::Kp,
        Stat::Zeta,
        Stat::Time,
        Stat::Status,
        Stat::SpeedKmh,
        Stat::ARst,
        Stat::Steps,
        Stat::RewardCost,
        Stat::CostAcceleration,
        Stat::CostExceedance,
        Stat::CostEffort,
        Stat::Failure,
        Stat::CostPeak,
        Stat::CostGap,
        Stat::AvScale,
        Stat::RoughnessIndex,
        Stat::GapExcursion,
        Stat::LeftGapBand,
        Stat::TrackWavelength,
        Stat::BodyFeedback,
        Stat::LqrBodyWeight,
        Stat::LqrGapWeight,
        Stat::SafetyCost,
        Stat::GuardInterventions,
    ];

    /// The key of the statistic in `info`.
    pub fn name(self) -> &'static str {
        match self {
            Stat::AVMax => "a_v_max",
            Stat::AGMax => "a_g_max",
            Stat::Ki => "ki",
            Stat::Kp => "kp",
            Stat::Zeta => "zeta",
            Stat::Time => "time",
            Stat::Status => "status",
            Stat::SpeedKmh => "speed_kmh",
            Stat::ARst => "a_rst",
            Stat::Steps => "steps",
            Stat::RewardCost => "reward_cost",
            Stat::CostAcceleration => "cost_acceleration",
            Stat::CostExceedance => "cost_exceedance",
            Stat::CostEffort => "cost_effort",
            Stat::Failure => "failure_penalty",
            Stat::CostPeak => "cost_peak",
            Stat::CostGap => "cost_gap",
            Stat::AvScale => "av_scale",
            Stat::RoughnessIndex => "roughness_index",
            Stat::GapExcursion => "gap_excursion",
            Stat::LeftGapBand => "left_gap_band",
            Stat::TrackWavelength => "track_wavelength",
            Stat::BodyFeedback => "body_feedback",
            Stat::LqrBodyWeight => "lqr_body_weight",
            Stat::LqrGapWeight => "lqr_gap_weight",
            Stat::SafetyCost => "cost",
            Stat::GuardInterventions => "guard_interventions",
        }
    }

    /// Index in the statistics row.
    pub fn index(self) -> usize {
        self as usize
    }
}

/// The names of the statistics, in row order.
pub fn stat_names() -> Vec<&'static str> {
    Stat::ALL.iter().map(|s| s.name()).collect()
}

/// Every run status, indexed by the code written as [`Stat::Status`].
pub const STATUSES: [Status; 3] = [Status::Ok, Status::LevitationLost, Status::NotConverged];

/// The status words, indexed by status code.
pub fn status_names() -> Vec<&'static str> {
    STATUSES.iter().map(|s| s.as_str()).collect()
}

/// The code of `status`: its index in [`STATUSES`].
pub fn status_code(status: Status) -> usize {
    match status {
        Status::Ok => 0,
        Status::LevitationLost => 1,
        Status::NotConverged => 2,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_follow_the_row_order() {
        for (i, s) in Stat::ALL.iter().enumerate() {
            assert_eq!(s.index(), i);
        }
        let names = stat_names();
        assert_eq!(names[Stat::Status.index()], "status");
        let unique: std::collections::BTreeSet<_> = names.iter().collect();
        assert_eq!(unique.len(), STATS);
        assert_eq!(status_names(), ["ok", "levitation_lost", "not_converged"]);
        for (i, s) in STATUSES.iter().enumerate() {
            assert_eq!(status_code(*s), i);
        }
    }
}
