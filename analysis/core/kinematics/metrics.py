"""Agreement metrics between a reference and an estimated angle (McGrath et al. 2018, eq. 4).

``delta_k = theta_ref,k - theta_est,k`` (eq. 4a); absolute RMSE ``sqrt(mean(delta^2))``
(eq. 4b); zero-mean RMSE ``sqrt(mean((delta - mean(delta))^2))`` (eq. 4c), which removes the
static datum offset between the two signals. NaN-aware: a pair where either value is NaN is
dropped and the number of pairs used, N, is reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["RMSE", "rmse"]


@dataclass(frozen=True)
class RMSE:
    """Result of :func:`rmse`, in the unit of the inputs (degrees in this project).

    absolute : eq. 4b. zero_mean : eq. 4c. mean_offset : mean(delta) = mean(ref - est).
    n : number of finite pairs used (eq. 4's N).
    """

    absolute: float
    zero_mean: float
    mean_offset: float
    n: int


def rmse(reference: np.ndarray, estimate: np.ndarray) -> RMSE:
    """Absolute and zero-mean RMSE of ``reference - estimate`` (eq. 4a-c).

    Parameters
    ----------
    reference, estimate : equal-shape arrays (e.g. knee flexion in degrees, one per frame).

    Returns
    -------
    :class:`RMSE`; all fields NaN and ``n == 0`` when no finite pair exists.
    """
    ref = np.asarray(reference, dtype=float).ravel()
    est = np.asarray(estimate, dtype=float).ravel()
    if ref.shape != est.shape:
        raise ValueError(f"shape mismatch: reference {ref.shape} vs estimate {est.shape}")
    ok = np.isfinite(ref) & np.isfinite(est)
    n = int(ok.sum())
    if n == 0:
        return RMSE(np.nan, np.nan, np.nan, 0)
    delta = ref[ok] - est[ok]
    mean = float(delta.mean())
    return RMSE(
        absolute=float(np.sqrt(np.mean(delta**2))),
        zero_mean=float(np.sqrt(np.mean((delta - mean) ** 2))),
        mean_offset=mean,
        n=n,
    )
