//! The sections of the report written by other steps and pasted in: how the RL rows were
//! trained (`results/rl/README.md`) and the rough-track study (`results/rough/rough.md`).

use std::fmt::Write as _;

use super::inputs::Inputs;
use super::ReportSummary;
use crate::results::EXTRA_DIR;
use crate::rough::files::{DIR, SECTION_FILE};

macro_rules! md {
    ($dst:expr) => { $dst.push('\n') };
    ($dst:expr, $($arg:tt)*) => {{ let _ = writeln!($dst, $($arg)*); }};
}

/// How the RL rows were trained (budgets, seeds, wall times: `results/rl/README.md`), and the
/// one command that makes them.
pub fn rl_training(inputs: &Inputs, _summary: &ReportSummary, s: &mut String) {
    md!(s, "## Reinforcement learning rows");
    md!(s);
    md!(
        s,
        "`trainer reproduce` runs everything but RL (which needs Python and torch) and merges \
         every `{EXTRA_DIR}/*.csv` it finds (a file `<method>-seed<N>.csv` is training seed N). \
         To make them: `bash scripts/rl-benchmark.sh` (stable-baselines3 PPO and SAC on the \
         graded track `MaglevGraded-v0`, the `lqr` gain vector as the action, three training \
         seeds, with the learning curves, the best constant action and the oracle schedule), \
         then `trainer reproduce` again."
    );
    md!(s);
    match &inputs.rl_readme {
        None => md!(
            s,
            "No `{EXTRA_DIR}/README.md`: no RL rows were trained for this report."
        ),
        Some(text) => {
            md!(s, "From `{EXTRA_DIR}/README.md`:");
            md!(s);
            for line in text.lines() {
                // Demote the headings below this section's; the README's relative links
                // (the learning-curve figure) point into its folder.
                let line = rebase_links(line, EXTRA_DIR);
                if line.starts_with('#') {
                    md!(s, "###{line}");
                } else {
                    md!(s, "{line}");
                }
            }
            md!(s);
        }
    }
}

/// The rough-track study (`results/rough/rough.md`, written by `trainer rough`): the bound,
/// `lqr` with preview and the best constant feedback setting on hold-out seeds.
pub fn rough_track(inputs: &Inputs, _summary: &ReportSummary, s: &mut String) {
    match &inputs.rough {
        None => {
            md!(
                s,
                "## The rough track: the bound, preview and the best constant feedback"
            );
            md!(s);
            md!(
                s,
                "No `{DIR}/{SECTION_FILE}`: run `trainer rough --bound` (about 10 minutes on 2 \
                 cores) and `trainer report` again."
            );
        }
        Some(text) => {
            for line in text.lines() {
                md!(s, "{}", rebase_links(line, DIR));
            }
        }
    }
    md!(s);
}

/// `line` with every relative Markdown link target `](file)` rebased to `](dir/file)` (targets
/// with a scheme, an absolute path or an anchor are left).
fn rebase_links(line: &str, dir: &str) -> String {
    let mut out = String::with_capacity(line.len());
    let mut rest = line;
    while let Some(i) = rest.find("](") {
        out.push_str(&rest[..i + 2]);
        rest = &rest[i + 2..];
        let keep = rest.starts_with('#')
            || rest.starts_with('/')
            || rest.starts_with("../")
            || rest.split(')').next().is_some_and(|t| t.contains("://"));
        if !keep {
            out.push_str(dir);
            out.push('/');
        }
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn readme_links_are_rebased_into_its_folder() {
        assert_eq!(
            rebase_links(
                "![curves](learning_curves.png) and [x](https://a.b/c) [y](#z)",
                "rl"
            ),
            "![curves](rl/learning_curves.png) and [x](https://a.b/c) [y](#z)"
        );
        assert_eq!(rebase_links("no link", "rl"), "no link");
    }
}
