"""Parameter studies: the cartesian product of swept configuration keys, one constant-gain
passage per point, run locally (rayon in the Rust core) or as Ray tasks, streamed to one CSV.

    python -m maglev_gym.study STUDY.toml --out FILE.csv [--ray] [--ray-address ADDRESS]
        [--chunk-size N] [--ray-cpus N] [--restart] [--no-progress]

The study file (TOML)::

    preset = "resonance"                  # one of maglev_gym.PRESETS (default resonance)
    chunk_size = 128                      # optional: passages per chunk (also --chunk-size)

    [overrides]                           # applied to every passage, in order
    "irregularity.kind" = "psd"

    [sweep]                               # the study: the cartesian product, first key outermost
    "irregularity.seed" = [1, 2, 3]
    "train.speed_kmh" = { start = 100, stop = 600, step = 50 }   # inclusive, as `trainer database`
    "control.ki" = [0.5, 2.28, 10.0]

Keys are those of the configuration file (``trainer simulate --config``), quoted
(``"train.speed_kmh"``) or as nested tables. The CSV has one row per passage in study order:
``passage`` (its index), the override keys, the swept keys, then :data:`RESULT_COLUMNS` (the
gains in force and the summary of ``maglev_gym.simulate``; a passage that loses levitation is a
row with its status and failure). Floats are written with ``repr``, which round-trips, so the
same study gives the same file byte for byte however it is chunked and wherever it runs.

The study is cut into chunks of ``chunk_size`` passages. Locally each chunk is one call of
``maglev_gym._core.simulate_batch`` (the GIL released, rayon over the cores); on Ray each chunk
is one Ray task (1 CPU, one passage after the other), retried by Ray when its worker dies. Done
chunks are recorded in ``FILE.csv.progress`` (JSON lines, keyed by chunk index, with the hash
of the study): a rerun of the same command skips them, so a study can be stopped (Ctrl-C) and
resumed. Chunks that finish out of order are kept in the progress file until the rows before
them are written, so the CSV is always in study order.

Bad input (unknown preset or key, bad value, empty sweep, malformed TOML) raises
:class:`maglev_gym.ConfigError` naming the key and the value; the command exits with 2.

The package: :mod:`.spec` (the study file and its passages), :mod:`.sink` (the CSV, its
progress file and the progress bar), :mod:`.run` (the chunks, locally or on Ray) and
:mod:`.cli` (the command line).
"""

from .cli import main
from .run import DEFAULT_CHUNK_SIZE, FAIL_ONCE_ENV, StudyResult, chunk_rows, run_study
from .spec import RESULT_COLUMNS, Study, load_study, parse_study

__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "FAIL_ONCE_ENV",
    "RESULT_COLUMNS",
    "Study",
    "StudyResult",
    "chunk_rows",
    "load_study",
    "main",
    "parse_study",
    "run_study",
]
