//! The sections of the report written by other steps and pasted in: how the RL rows were
//! trained (`results/rl/README.md`) and every study's section (`results/<study>/<section>`).

use std::fmt::Write as _;

use super::inputs::Inputs;
use super::ReportSummary;
use crate::studies::paper::files::EXTRA_DIR;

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

/// Every study's section (`results/<study>/<section>`, written by the study's command), in
/// the order of [`crate::studies::ALL`], each pasted the same way: its relative links rebased
/// into its folder; a missing one says how to make it.
pub fn studies(inputs: &Inputs, _summary: &ReportSummary, s: &mut String) {
    for (study, text) in &inputs.studies {
        match text {
            None => {
                md!(s, "## {}", study.title);
                md!(s);
                md!(
                    s,
                    "No `{}/{}`: run {} and `trainer report` again.",
                    study.dir,
                    study.section,
                    study.make
                );
            }
            Some(text) => {
                for line in text.lines() {
                    md!(s, "{}", rebase_links(line, study.dir));
                }
            }
        }
        md!(s);
    }
}

/// The notes of the studies whose section is missing, for the list of skipped items.
pub fn skip_notes(inputs: &Inputs) -> Vec<String> {
    inputs
        .studies
        .iter()
        .filter(|(_, text)| text.is_none())
        .map(|(st, _)| {
            format!(
                "{} section: missing {}/{} (run {})",
                st.dir, st.dir, st.section, st.make
            )
        })
        .collect()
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
