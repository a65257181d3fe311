"""Type stub of the native module ``maglev_gym._core`` (checked against it by the tests)."""

from typing import Any, Dict, List, Mapping, Optional, Tuple

import numpy as np
import numpy.typing as npt
from typing_extensions import final

__all__ = [
    "Core",
    "KI_RANGE",
    "PRESETS",
    "STATS",
    "ZETA_RANGE",
    "__version__",
    "gains_from_action",
    "params",
    "simulate",
]
__version__: str
KI_RANGE: Tuple[float, float]
ZETA_RANGE: Tuple[float, float]
STATS: int
PRESETS: List[str]

def simulate(
    preset: str = "resonance", overrides: Optional[Mapping[str, Any]] = None
) -> Dict[str, Any]: ...
def params(
    preset: str = "resonance", overrides: Optional[Mapping[str, Any]] = None
) -> Dict[str, Any]: ...
def gains_from_action(a0: float, a1: float) -> Tuple[float, float]: ...

@final
class Core:
    def __new__(
        cls,
        num_envs: int,
        preset: str = "resonance",
        overrides: Optional[Mapping[str, Any]] = None,
        *,
        speed_range: Optional[Tuple[float, float]] = None,
        psd: bool = False,
        control_period: float = 0.01,
        action_mode: str = "gains",
        voltage_limit: float = 5.0,
        a_rst: float = 0.1,
        w_acc: float = 1.0,
        w_exceed: float = 1.0,
        w_effort: float = 0.1,
        cost_cap: float = 10.0,
        loss_penalty: float = 100.0,
    ) -> "Core": ...
    @property
    def num_envs(self) -> int: ...
    @property
    def obs_dim(self) -> int: ...
    @property
    def act_dim(self) -> int: ...
    @property
    def count(self) -> int: ...
    @property
    def substeps(self) -> int: ...
    @property
    def dt(self) -> float: ...
    @property
    def speed_range(self) -> Tuple[float, float]: ...
    @property
    def psd(self) -> bool: ...
    @property
    def action_mode(self) -> str: ...
    @property
    def voltage_limit(self) -> float: ...
    @property
    def a_rst(self) -> float: ...
    @property
    def law(self) -> str: ...
    @property
    def span_length(self) -> float: ...
    @property
    def h0(self) -> float: ...
    @property
    def u_ref(self) -> float: ...
    @property
    def obs_names(self) -> List[str]: ...
    def obs_bounds(self) -> Tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]: ...
    def max_episode_steps(self) -> int: ...
    def episode_params(self, i: int) -> Dict[str, Any]: ...
    def reset1(
        self,
        speed_kmh: float,
        seed: int,
        obs: npt.NDArray[np.float32],
        stats: npt.NDArray[np.float64],
    ) -> None: ...
    def step1(
        self,
        action: npt.NDArray[np.float32],
        obs: npt.NDArray[np.float32],
        stats: npt.NDArray[np.float64],
    ) -> Tuple[float, bool]: ...
    def reset(
        self,
        mask: npt.NDArray[np.bool_],
        speeds: npt.NDArray[np.float64],
        seeds: npt.NDArray[np.uint64],
        obs: npt.NDArray[np.float32],
        stats: npt.NDArray[np.float64],
    ) -> None: ...
    def step(
        self,
        actions: npt.NDArray[np.float32],
        reset_mask: npt.NDArray[np.bool_],
        speeds: npt.NDArray[np.float64],
        seeds: npt.NDArray[np.uint64],
        obs: npt.NDArray[np.float32],
        rewards: npt.NDArray[np.float64],
        terminated: npt.NDArray[np.bool_],
        stats: npt.NDArray[np.float64],
    ) -> None: ...
    def summary(self, i: int) -> Dict[str, Any]: ...
    def voltages(self, i: int) -> npt.NDArray[np.float64]: ...
    def render_data(
        self, i: int, points: int
    ) -> Tuple[
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
    ]: ...
