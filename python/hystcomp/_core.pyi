"""Type stubs of the compiled core (private: use the hystcomp namespace)."""

import numpy as np
import numpy.typing as npt

__version__: str

_F = npt.NDArray[np.float64]

class Operator:
    @staticmethod
    def play(r: float, initial: float) -> Operator: ...
    @staticmethod
    def prandtl_ishlinskii(
        thresholds: _F, weights: _F, k: float, g0: float, g1: float, offset: float, initial: _F
    ) -> Operator: ...
    @staticmethod
    def inverse_play(thresholds: _F, weights: _F, k: float, g0: float, g1: float) -> Operator: ...
    def pi_inverse_parameters(
        self,
    ) -> tuple[list[float], list[float], float, float, float, float]: ...
    @property
    def state_len(self) -> int: ...
    def initial_state(self) -> _F: ...
    def simulate(self, u: _F) -> _F: ...
    def stepper(self) -> Stepper: ...

class Stepper:
    def step(self, x: float) -> float: ...
    def simulate(self, u: _F) -> _F: ...
    def reset(self) -> None: ...
    state: _F

def preisach(
    weights: _F,
    levels: int,
    u_min: float,
    u_max: float,
    density_name: str,
    initial_name: str,
    capacity: int | None,
    tolerance: float | None,
    strict: bool,
    state: _F | None = None,
) -> Operator: ...
def preisach_inverse(op: Operator) -> Operator: ...
def preisach_properties(op: Operator) -> tuple[float, float, float, int, float, float, float]: ...
def preisach_everett(op: Operator, alpha: _F, beta: _F) -> _F: ...
def preisach_gaussian_weights(
    levels: int,
    u_min: float,
    u_max: float,
    output_range: float,
    hysteresis_percent: float,
    density_name: str,
    center: float | None = None,
    center_spread: float | None = None,
) -> _F: ...
def inverse_saturation(stepper: Stepper) -> int: ...
