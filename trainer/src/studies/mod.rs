//! The studies beside each other, each on the frame of [`crate::study`]: [`paper`] (the
//! paper's: the learning database, the neural gain models and the neuro-PI evaluation, its
//! results in `results/paper/`), [`graded`] (gains that adapt to the track,
//! `results/graded/`) and [`rough`] (the rough track: the bound, preview and the best constant
//! feedback, `results/rough/`) [`guard`] (the gap guard under every setting of the box,
//! `results/guard/`) and [`line`] (a line of spans: support settlement and schedules,
//! `results/line/`, and the RL task on it, `results/rl/line.md`). Each holds its cases, rows,
//! choice, report and file names
//! (`files`); the report pastes the section of every study of [`ALL`] (the studies beside the
//! paper's) in that order, after the paper's own sections.

pub mod graded;
pub mod guard;
pub mod line;
pub mod paper;
pub mod rough;

/// What the report needs to know of a study: where its section is and how to make it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Study {
    /// The study's folder inside the results folder.
    pub dir: &'static str,
    /// Its section file inside that folder.
    pub section: &'static str,
    /// The section's title (shown when the section is missing).
    pub title: &'static str,
    /// How to make the section (shown when it is missing).
    pub make: &'static str,
}

/// Every study, in report order.
pub const ALL: [Study; 5] = [
    Study {
        dir: graded::files::DIR,
        section: graded::files::SECTION_FILE,
        title: "Gains that adapt to the track (graded condition)",
        make: "`trainer graded` (in `trainer reproduce`)",
    },
    Study {
        dir: rough::files::DIR,
        section: rough::files::SECTION_FILE,
        title: "The rough track: the bound, preview and the best constant feedback",
        make: "`trainer rough --bound` (about 10 minutes on 2 cores)",
    },
    Study {
        dir: guard::files::DIR,
        section: guard::files::SECTION_FILE,
        title: "Safe by construction: the gap guard",
        make: "`trainer guard` (about 15 minutes on 2 cores)",
    },
    Study {
        dir: line::files::DIR,
        section: line::files::SECTION_FILE,
        title: "A line of spans: support settlement and schedules that follow the track",
        make: "`trainer line` (about 3 minutes on 2 cores)",
    },
    Study {
        dir: line::files::RL_DIR,
        section: line::files::RL_SECTION_FILE,
        title: "MaglevLine-v0: RL on a line of spans",
        make: "`bash scripts/rl-line-benchmark.sh` (after `trainer line`; about 30 minutes on 2 \
               cores)",
    },
];
