"""cdpr_guard: cable-driven parallel robots after a cable failure, from numpy.

The robot model, the wrench-exertion capability (WEC), the wrench zonotope and both
recovery planners (elliptical natural-frequency recovery, linear recovery) of the
cdpr-guard Rust workspace, for analysis, plots and tooling (never the real-time path).

Arrays in and out are float64 numpy arrays (C or Fortran order). Every error is a
subclass of :class:`CdprGuardError`; bad arguments raise :class:`ArgumentError`
subclasses (:class:`ShapeError`, :class:`DtypeError`, :class:`NonFiniteError`) naming
the argument and the expected shape. Cables are numbered from 0 in config order.
Figures live in :mod:`cdpr_guard.plot` (matplotlib).
"""

from __future__ import annotations

from cdpr_guard._log import read_log
from cdpr_guard._native import (
    ArgumentError,
    CdprGuardError,
    ConfigError,
    DtypeError,
    EllipseLimits,
    EllipsePlan,
    EllipsePlanner,
    InternalError,
    LinearRecovery,
    LogError,
    MarginResult,
    ModelError,
    NonFiniteError,
    PlanError,
    RecoveryError,
    Robot,
    ShapeError,
    VerifyReport,
    WecError,
    WecResult,
    WrenchZonotope,
    __version__,
    capacity_margin,
    tension_distribution,
    wec,
    wrench_zonotope,
)

__all__ = [
    "ArgumentError",
    "CdprGuardError",
    "ConfigError",
    "DtypeError",
    "EllipseLimits",
    "EllipsePlan",
    "EllipsePlanner",
    "InternalError",
    "LinearRecovery",
    "LogError",
    "MarginResult",
    "ModelError",
    "NonFiniteError",
    "PlanError",
    "RecoveryError",
    "Robot",
    "ShapeError",
    "VerifyReport",
    "WecError",
    "WecResult",
    "WrenchZonotope",
    "__version__",
    "capacity_margin",
    "read_log",
    "tension_distribution",
    "wec",
    "wrench_zonotope",
]
