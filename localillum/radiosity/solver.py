"""The radiosity equation on patches, in radiance units, per RGB channel:

    L_i = L0_i + rho_i * sum_j F_ij L_j

L_i: the radiance leaving patch i (emitted + diffusely reflected) [W m^-2 sr^-1]; B_i = pi L_i is
the classic radiosity. L0_i = L_e,i + rho_i H_direct,i / pi: the emission plus the reflected
direct light of the point, spot and directional lights (``direct.DirectLight``), which therefore
"shoot first", from the light. F_ij: the form factor from i to j (the fraction of the power
leaving i that reaches j), row i from the hemicube at patch i (``formfactors``), made reciprocal
with the other patches' rows by ``reciprocity.ReciprocalRows`` where ``precompute`` can hold the
matrix. Only diffuse reflection is transported: rho = k_d; specular reflection (k_s) is not part
of the solution (the renderer adds it per frame).

Solvers (``RenderSettings.radiosity_solver``):

* ``progressive`` refinement (Cohen et al. 1988): keep an unshot radiance dL; repeatedly take the
  patch with the largest unshot power pi dL_i A_i (summed over channels), and distribute it with
  its hemicube row: patch j receives the power pi dL_i A_i F_ij, of which it reflects rho_j (its
  radiance and unshot radiance grow by rho_j dL_i A_i F_ij / A_j). With raw hemicube rows it
  needs one hemicube per shot only, but a small j then gets what few cells of i's hemicube it
  covers; with reciprocal rows (all rows first) it converges to the gathering solvers' answer.
* ``jacobi`` / ``gauss_seidel`` gathering over the full matrix F (P^2 floats; refused above
  ``MAX_MATRIX_PATCHES``): sweeps of L <- L0 + rho F L, all rows from the previous sweep (Jacobi)
  or each row with the latest values (Gauss-Seidel).

Convergence: the unshot power (progressive) or the residual power pi sum_i A_i |r_i| with
r = L0 + rho F L - L (gathering), as a fraction of the input power, falls below
``radiosity_tolerance``. Energy book-keeping (every shot or sweep): input power = emitted by the
area lights (pi L_e A) + emitted by the other lights into their views (``DirectLight.emitted``);
absorbed = sum_i (1 - rho_i) Phi_in,i plus what hits the back of one-sided patches (from the
lights or from other patches); escaped = power that left a light or a patch towards no patch (open
scenes); input = absorbed + escaped + unshot to rounding, at every step. A scene without patches
has an empty solution (no light is transported; the renderer then draws the background only).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..frozen import lock_arrays
from .direct import DirectLight
from .patches import Patches

__all__ = ["MAX_MATRIX_PATCHES", "SOLVERS", "Solution", "solve"]

#: Largest patch count for which gathering builds the full P x P float64 form-factor matrix
#: (4096^2 * 8 bytes = 128 MiB).
MAX_MATRIX_PATCHES = 4096

#: A row source: i -> (P,) float64 form factors F_ij (hemicube at patch i). It may also have a
#: method ``back(i) -> float``: the fraction of the row that hits back sides (absorbed there).
RowSource = Callable[[int], np.ndarray]


# radiance, received, history, converged, absorbed, escaped, unshot power
_Outcome = tuple[np.ndarray, np.ndarray, list[float], bool, np.ndarray, np.ndarray, np.ndarray]


def _back(rows: RowSource, i: int) -> float:
    method = getattr(rows, "back", None)
    return float(method(i)) if method is not None else 0.0


@dataclass(frozen=True, eq=False)
class Solution:
    """A converged (or capped) radiosity solution on P patches.

    radiance: (P, 3) float64 radiance leaving each patch's front side, emission included
        [W m^-2 sr^-1]. reflected: (P, 3) float64 the diffusely reflected part (radiance minus
        emission): what the renderer displays on lit surfaces.
    incident: (P, 3) float64 irradiance H on each patch [W m^-2] (direct + indirect).
    history: (K,) float64 the convergence measure after each shot or sweep (unshot or residual
        power fraction). iterations: K. converged: the measure fell below the tolerance.
    input_power, absorbed_power, escaped_power, unshot_power: (3,) float64 [W] (module docstring).
    solver: the method's name. seconds: wall time of the solve (hemicubes included).
    """

    radiance: np.ndarray
    reflected: np.ndarray
    incident: np.ndarray
    history: np.ndarray
    iterations: int
    converged: bool
    input_power: np.ndarray
    absorbed_power: np.ndarray
    escaped_power: np.ndarray
    unshot_power: np.ndarray
    solver: str
    seconds: float

    def __post_init__(self) -> None:
        lock_arrays(self)  # value semantics: the arrays are read-only (localillum.frozen)

    @property
    def energy_error(self) -> float:
        """|input - absorbed - escaped - unshot| / input, summed over channels (0 for no input)."""
        total = float(self.input_power.sum())
        if total <= 0.0:
            return 0.0
        lost = self.input_power - self.absorbed_power - self.escaped_power - self.unshot_power
        return float(np.abs(lost).sum()) / total


def _input(patches: Patches, direct: DirectLight) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """L0 (P, 3), input power (3,), absorbed (3,) and escaped (3,) power of the first shot."""
    area = np.asarray(patches.area)[:, None]
    rho = np.asarray(patches.rho)
    irradiance = np.asarray(direct.irradiance)
    l0 = np.asarray(patches.emission) + rho * irradiance / np.pi
    emitted = np.pi * (np.asarray(patches.emission) * area).sum(axis=0)
    absorbed = ((1.0 - rho) * irradiance * area).sum(axis=0) + np.asarray(direct.back)
    return l0, emitted + np.asarray(direct.emitted), absorbed, np.asarray(direct.escaped, dtype=np.float64)


def _progressive(
    patches: Patches,
    rows: RowSource,
    l0: np.ndarray,
    input_power: np.ndarray,
    absorbed: np.ndarray,
    escaped: np.ndarray,
    tolerance: float,
    max_iterations: int,
) -> _Outcome:
    area = np.asarray(patches.area)
    rho = np.asarray(patches.rho)
    radiance = l0.copy()
    unshot = l0.copy()
    received = np.zeros_like(l0)  # power received from other patches [W]
    escaped = escaped.copy()
    history: list[float] = []
    total_in = max(float(input_power.sum()), 1e-300)
    cache: dict[int, np.ndarray] = {}
    converged = False
    while len(history) < max_iterations:
        power = np.pi * unshot.sum(axis=1) * area
        shooter = int(np.argmax(power))  # ties: the lowest index (deterministic)
        if power[shooter] <= 0.0:
            converged = True
            break
        row = cache.get(shooter)
        if row is None:
            row = cache[shooter] = rows(shooter)
        shot = unshot[shooter].copy()
        unshot[shooter] = 0.0
        phi = np.pi * area[shooter] * np.outer(row, shot)  # (P, 3) power reaching each patch
        back = _back(rows, shooter)
        escaped += np.pi * area[shooter] * shot * (1.0 - row.sum() - back)
        absorbed = absorbed + np.pi * area[shooter] * shot * back
        received += phi
        gain = rho * phi / (np.pi * np.where(area > 0, area, 1.0))[:, None]
        radiance += gain
        unshot += gain
        fraction = float((np.pi * unshot * area[:, None]).sum()) / total_in
        history.append(fraction)
        if fraction < tolerance:
            converged = True
            break
    absorbed = absorbed + ((1.0 - rho) * received).sum(axis=0)
    unshot_power = np.pi * (unshot * area[:, None]).sum(axis=0)
    return radiance, received, history, converged, absorbed, escaped, unshot_power


def _gather(
    patches: Patches,
    rows: RowSource,
    l0: np.ndarray,
    input_power: np.ndarray,
    absorbed: np.ndarray,
    escaped_direct: np.ndarray,
    tolerance: float,
    max_iterations: int,
    seidel: bool,
) -> _Outcome:
    count = patches.count
    if count > MAX_MATRIX_PATCHES:
        raise ValueError(
            f"radiosity: gathering needs the full {count} x {count} form-factor matrix; "
            f"at most {MAX_MATRIX_PATCHES} patches (use radiosity_solver = 'progressive')"
        )
    area = np.asarray(patches.area)
    rho = np.asarray(patches.rho)
    matrix = np.stack([rows(i) for i in range(count)]) if count else np.zeros((0, 0))
    back = np.array([_back(rows, i) for i in range(count)])
    radiance = l0.copy()
    total_in = max(float(input_power.sum()), 1e-300)
    history: list[float] = []
    converged = False
    while len(history) < max_iterations:
        if seidel:
            for i in range(count):
                radiance[i] = l0[i] + rho[i] * (matrix[i] @ radiance)
        else:
            radiance = l0 + rho * (matrix @ radiance)
        residual = l0 + rho * (matrix @ radiance) - radiance
        fraction = float((np.pi * np.abs(residual) * area[:, None]).sum()) / total_in
        history.append(fraction)
        if fraction < tolerance:
            converged = True
            break
    # Power leaving each patch, split by the matrix: received by others, or escaped.
    leaving = np.pi * radiance * area[:, None]
    received = matrix.T @ leaving
    escaped = escaped_direct + ((1.0 - matrix.sum(axis=1) - back)[:, None] * leaving).sum(axis=0)
    absorbed = absorbed + (back[:, None] * leaving).sum(axis=0)
    # The power the last sweep has not yet moved (the residual) plays the role of "unshot".
    residual = l0 + rho * (matrix @ radiance) - radiance
    unshot_power = np.pi * (residual * area[:, None]).sum(axis=0)
    absorbed = absorbed + ((1.0 - rho) * received).sum(axis=0)
    return radiance, received, history, converged, absorbed, escaped, unshot_power


SOLVERS = ("progressive", "jacobi", "gauss_seidel")


def solve(
    patches: Patches,
    rows: RowSource,
    direct: DirectLight | np.ndarray | None = None,
    *,
    solver: str = "progressive",
    tolerance: float = 1e-3,
    max_iterations: int = 100000,
) -> Solution:
    """Solve the radiosity equation (module docstring).

    rows: the form-factor row source (``formfactors.HemicubeRows`` or any i -> (P,) F_ij).
    direct: the first shot of the point, spot and directional lights (``direct.direct_light``),
        or a bare (P, 3) float64 irradiance [W m^-2] on each patch (its power then counts as
        emitted, none escaped), or None for none.
    """
    if solver not in SOLVERS:
        raise ValueError(f"radiosity: solver must be one of {', '.join(SOLVERS)}, got {solver!r}")
    start = time.perf_counter()
    first = _first_shot(patches, direct)
    l0, input_power, absorbed, escaped = _input(patches, first)
    if patches.count == 0:
        empty = np.zeros((0, 3))
        out: _Outcome = (empty, empty, [], True, absorbed, escaped, np.zeros(3))
    elif solver == "progressive":
        out = _progressive(patches, rows, l0, input_power, absorbed, escaped, tolerance, max_iterations)
    else:
        out = _gather(
            patches,
            rows,
            l0,
            input_power,
            absorbed,
            escaped,
            tolerance,
            max_iterations,
            seidel=solver == "gauss_seidel",
        )
    radiance, received, history, converged, absorbed, escaped, unshot_power = out
    area = np.asarray(patches.area)[:, None]
    incident = np.asarray(first.irradiance) + received / np.where(area > 0, area, 1.0)
    reflected = radiance - np.asarray(patches.emission)
    return Solution(
        radiance=radiance,
        reflected=reflected,
        incident=incident,
        history=np.asarray(history, dtype=np.float64),
        iterations=len(history),
        converged=converged,
        input_power=input_power,
        absorbed_power=absorbed,
        escaped_power=escaped,
        unshot_power=unshot_power,
        solver=solver,
        seconds=time.perf_counter() - start,
    )


def _first_shot(patches: Patches, direct: DirectLight | np.ndarray | None) -> DirectLight:
    if direct is None:
        return DirectLight.none(patches.count)
    if isinstance(direct, DirectLight):
        irradiance = np.asarray(direct.irradiance)
    else:
        irradiance = np.asarray(direct, dtype=np.float64)
    if irradiance.shape != (patches.count, 3) or not np.isfinite(irradiance).all() or (irradiance < 0).any():
        raise ValueError(f"radiosity: the direct irradiance must be ({patches.count}, 3) finite values >= 0")
    if isinstance(direct, DirectLight):
        return direct
    power = (irradiance * np.asarray(patches.area)[:, None]).sum(axis=0)
    zero = np.zeros(3)
    return DirectLight(irradiance, power, power, zero, zero)
