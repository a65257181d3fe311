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
    /// cost_t of the last step.
    Cost,
    /// w_acc r^2 of the last step.
    CostAcceleration,
    /// w_exceed max(0, r - 1) of the last step.
    CostExceedance,
    /// w_effort E_t of the last step.
    CostEffort,
    /// loss_penalty + cost_cap * remaining steps if the last step failed, else 0.
    Failure,
}

/// Number of statistics.
pub const STATS: usize = Stat::ALL.len();

impl Stat {
    /// Every statistic, in the order of the statistics row.
    pub const ALL: [Stat; 15] = [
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
        Stat::Cost,
        Stat::CostAcceleration,
        Stat::CostExceedance,
        Stat::CostEffort,
        Stat::Failure,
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
            Stat::Cost => "cost",
            Stat::CostAcceleration => "cost_acceleration",
            Stat::CostExceedance => "cost_exceedance",
            Stat::CostEffort => "cost_effort",
            Stat::Failure => "failure_penalty",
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
