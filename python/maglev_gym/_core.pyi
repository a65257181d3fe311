"""Type stub of the native module ``maglev_gym._core`` (checked against it by the tests)."""

from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt
from typing_extensions import final

__all__ = [
    "AV_SCALE_LEVELS",
    "CASES",
    "CONDITIONS",
    "ConfigError",
    "Core",
    "DEFAULT_A_RST",
    "EFFORT_COLUMNS",
    "EVALUATION_A_RST",
    "EXTERNAL_COLUMNS",
    "GAP_BAND",
    "GRADED_DATABASE_SEEDS",
    "GRADED_SEEDS",
    "KI_RANGE",
    "LINE_COMPONENTS",
    "LINE_CONFIRMATION_SEEDS",
    "LINE_HOLDOUT_SEEDS",
    "LINE_QUALITY_CHANGE",
    "LINE_SPANS",
    "LINE_SPEEDS",
    "LINE_TUNING_SEEDS",
    "LINE_WINDOW_M",
    "MemoryLimitError",
    "NEURO_PI_COLUMNS",
    "OPTIONS",
    "PRESETS",
    "PSD_AV",
    "PSD_SEEDS",
    "PSD_SPEEDS",
    "STATUS_NAMES",
    "STAT_NAMES",
    "STUDY_COLUMNS",
    "TRAINING_SPEEDS",
    "UNSEEN_SPEEDS",
    "ZETA_RANGE",
    "__version__",
    "action_of_gains",
    "choose_constant",
    "evaluation_cases",
    "gains_from_action",
    "is_feasible",
    "params",
    "simulate",
    "simulate_batch",
]
__version__: str
KI_RANGE: Tuple[float, float]
ZETA_RANGE: Tuple[float, float]
PRESETS: List[str]
STAT_NAMES: List[str]
STATUS_NAMES: List[str]
OPTIONS: Dict[str, Any]
# The study's lists and defaults (maglev_env::benchmark and the row types; python/src/catalog.rs).
DEFAULT_A_RST: float
EVALUATION_A_RST: Tuple[float, ...]
TRAINING_SPEEDS: Tuple[float, ...]
UNSEEN_SPEEDS: Tuple[float, ...]
PSD_SPEEDS: Tuple[float, ...]
PSD_SEEDS: Tuple[int, ...]
PSD_AV: float
AV_SCALE_LEVELS: Tuple[float, ...]
GRADED_SEEDS: Tuple[int, ...]
GRADED_DATABASE_SEEDS: Tuple[int, ...]
LINE_SPANS: int
LINE_QUALITY_CHANGE: float
LINE_WINDOW_M: float
LINE_COMPONENTS: int
LINE_SPEEDS: Tuple[float, ...]
LINE_TUNING_SEEDS: Tuple[int, ...]
LINE_HOLDOUT_SEEDS: Tuple[int, ...]
LINE_CONFIRMATION_SEEDS: Tuple[int, ...]
CONDITIONS: Tuple[str, ...]
CASES: Dict[str, Tuple[Tuple[float, ...], Tuple[Optional[int], ...]]]
NEURO_PI_COLUMNS: Tuple[str, ...]
EXTERNAL_COLUMNS: Tuple[str, ...]
EFFORT_COLUMNS: Tuple[str, ...]
STUDY_COLUMNS: Tuple[str, ...]

class ConfigError(ValueError):
    """An invalid option or configuration: ``field``, the ``value`` given, what is ``allowed``."""

    field: str
    value: str
    allowed: str

class MemoryLimitError(ConfigError, MemoryError):
    """The estimated memory of the environments exceeds the bound (MAGLEV_GYM_MAX_MEMORY,
    default 8 GiB): a ConfigError (field 'memory') and a MemoryError."""

def simulate(
    preset: str = "resonance", overrides: Optional[Mapping[str, Any]] = None
) -> Dict[str, Any]: ...
def simulate_batch(
    preset: str, overrides: Sequence[Mapping[str, Any]], parallel: bool = True
) -> List[Dict[str, Any]]: ...
def params(
    preset: str = "resonance", overrides: Optional[Mapping[str, Any]] = None
) -> Dict[str, Any]: ...
def gains_from_action(a0: float, a1: float) -> Tuple[float, float]: ...
def action_of_gains(law: str, values: Sequence[float]) -> List[float]:
    """The gains action in [-1, 1]^n of the gain vector ``values`` of ``law`` (ems, lqr)."""

def evaluation_cases(conditions: Sequence[str]) -> List[Dict[str, Any]]:
    """The benchmark's guideways of ``conditions`` (names of CASES), one dict each: condition,
    speeds (km/h), seed (None: smooth), av_scale and config (the overrides)."""

# How a passage is judged (maglev_env::outcome; python/src/outcome.rs).
GAP_BAND: Tuple[float, float]
"""The band (lower, upper) of a feasible passage's gaps, fractions of h0: (0.3, 1.7)."""

def is_feasible(
    status: str, gap_min_ratio: Optional[float], gap_max_ratio: Optional[float]
) -> bool:
    """Status ok and every gap strictly inside GAP_BAND (None: not recorded, not feasible)."""

def choose_constant(outcomes: Sequence[Sequence[Tuple[bool, float]]]) -> Optional[Dict[str, Any]]:
    """The feasibility-first choice: outcomes[j] lists setting j's (feasible, a_v_max) pairs;
    the fewest infeasible, then the least mean a_v_max, then the lowest index, as a dict with
    index, infeasible, mean_a_v_max and feasible_settings; None without outcomes."""

@final
class Core:
    def __new__(cls, num_envs: int, options: Mapping[str, Any]) -> "Core": ...
    @property
    def num_envs(self) -> int: ...
    @property
    def spec(self) -> Dict[str, Any]: ...
    @property
    def options(self) -> Dict[str, Any]: ...
    @property
    def obs(self) -> npt.NDArray[np.float32]:
        """(num_envs, 6 + 7 N) observations: 6 train channels, then per vehicle gap_deviation,
        car_body_acceleration, flux_error, on_span, car_body_velocity, suspension_stroke,
        magnet_velocity (names and bounds in ``spec["observation"]``)."""
        ...
    @property
    def stats(self) -> npt.NDArray[np.float64]: ...
    @property
    def rewards(self) -> npt.NDArray[np.float64]: ...
    @property
    def terminated(self) -> npt.NDArray[np.bool_]: ...
    def reset1(self, seed: int, draws: Sequence[float]) -> None:
        """Reset environment 0 with the PSD seed and a value per ``spec["draws"]`` entry."""
        ...
    def step1(self, action: npt.NDArray[np.float32]) -> Tuple[float, bool]: ...
    def reset(
        self,
        mask: npt.NDArray[np.bool_],
        seeds: npt.NDArray[np.uint64],
        draws: npt.NDArray[np.float64],
    ) -> None:
        """Reset the masked environments: ``seeds`` (num_envs,), ``draws`` (num_envs,
        len(spec["draws"])), a column per draw (speed_kmh, a_rst, av_scale)."""
        ...
    def step(
        self,
        actions: npt.NDArray[np.float32],
        reset_mask: npt.NDArray[np.bool_],
        seeds: npt.NDArray[np.uint64],
        draws: npt.NDArray[np.float64],
    ) -> None: ...
    def summary(self, i: int) -> Dict[str, Any]: ...
    def episode_params(self, i: int) -> Dict[str, Any]: ...
    def voltages(self, i: int) -> npt.NDArray[np.float64]: ...
    def side_view(self, i: int, points: int) -> Dict[str, Any]: ...
    @staticmethod
    def memory_estimate(num_envs: int, options: Mapping[str, Any]) -> Dict[str, int]: ...
    def __copy__(self) -> "Core": ...
    def __deepcopy__(self, _memo: Any) -> "Core": ...
    def __getnewargs__(self) -> Tuple[int, Dict[str, Any]]: ...
    def __getstate__(self) -> Dict[str, Any]: ...
    def __setstate__(self, state: Dict[str, Any]) -> None: ...
