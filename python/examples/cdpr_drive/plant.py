"""A point-mass platform on rigid (inextensible) cables with torque-driven winches.

Model (thesis 2.10, the same winch model the guard uses): cable i runs from the effective
anchor `a_i = anchor_i - attachment_i` to the platform at `p`; `L_i = |a_i - p|`,
`u_i = (a_i - p) / L_i` (unit vector towards the anchor). The pulley angle is
`beta_i = (L_i0 - L_i) / r_i` with `L_i0` the length at the home pose, so reeling in makes
`beta_i` grow, and `beta_dot_i = (u_i . v) / r_i`. Each winch obeys
`I_i beta_dd_i = tau_i - C_i beta_dot_i - r_i T_i` (positive motor torque `tau_i` winds the
cable in), the platform `m a = sum_i T_i u_i + m g`. With rigid cables
`beta_dd_i = (u_i . a - k_i) / r_i`, `k_i = (|v|^2 - (u_i . v)^2) / L_i`, so the coupled system
is linear in `a`:

    (m 1 + sum_i (I_i / r_i^2) u_i u_i^T) a = sum_i u_i (tau_i - C_i beta_dot_i + I_i k_i / r_i) / r_i + m g

A cable whose tension would come out negative is slack: it is dropped from the coupling and
its tension is 0 (its drum is idealised as following the cable, so angles stay geometric).
Brakes on (`LocalStop`): every drum is locked, so with at least as many taut cables as
degrees of freedom the platform is held where it is.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

Vec = NDArray[np.float64]


@dataclass
class Robot:
    """The parts of a robot description the drive needs (point-mass motion types only)."""

    name: str
    planar: bool
    mass_kg: float
    gravity_m_s2: Vec
    anchors_eff_m: Vec  # (m, 3)
    tension_min_n: Vec
    tension_max_n: Vec
    drum_radius_m: Vec
    winch_inertia_kg_m2: Vec
    winch_damping_nm_s_per_rad: Vec
    home_m: Vec
    length_home_m: Vec = field(init=False)

    def __post_init__(self) -> None:
        self.length_home_m = np.linalg.norm(self.anchors_eff_m - self.home_m, axis=1)

    @property
    def n_cables(self) -> int:
        return int(self.anchors_eff_m.shape[0])

    @staticmethod
    def from_toml(d: dict[str, Any]) -> Robot:
        """From a parsed robot TOML (planar / spatial point mass)."""
        motion = d["motion"]
        if motion not in ("planar_point_mass", "spatial_point_mass"):
            raise ValueError(f"motion {motion!r}: the example drive flies point masses only")
        dim = 2 if motion.startswith("planar") else 3

        def pad(v: list[float]) -> Vec:
            return np.array(list(map(float, v)) + [0.0] * (3 - dim))

        cables = d["cables"]
        col = lambda k: np.array([float(c[k]) for c in cables])  # noqa: E731
        return Robot(
            name=d["name"],
            planar=dim == 2,
            mass_kg=float(d["platform"]["mass_kg"]),
            gravity_m_s2=pad(d["platform"]["gravity_in_world_m_s2"]),
            anchors_eff_m=np.array(
                [pad(c["anchor_in_world_m"]) - pad(c["attachment_in_platform_m"]) for c in cables]
            ),
            tension_min_n=col("tension_min_n"),
            tension_max_n=col("tension_max_n"),
            drum_radius_m=col("drum_radius_m"),
            winch_inertia_kg_m2=col("winch_inertia_kg_m2"),
            winch_damping_nm_s_per_rad=col("winch_damping_nm_s_per_rad"),
            home_m=pad(d["home_pose"]),
        )


def geometry(robot: Robot, p: Vec) -> tuple[Vec, Vec]:
    """Cable lengths (m) and unit vectors towards the anchors (m, 3) at `p`."""
    d = robot.anchors_eff_m - p
    lengths = np.sqrt(np.einsum("ij,ij->i", d, d))
    return lengths, d / lengths[:, None]


def tension_distribution(robot: Robot, u: Vec, force_n: Vec, floor_n: Vec) -> Vec:
    """Cable tensions with `sum_i T_i u_i = force_n`: the least-norm solution plus the
    smallest multiple of the projected all-ones null-space direction that lifts every
    tension to `floor_n` (clipped to the bounds). Works where that direction is positive
    (stadium_camera, the planar / spatial 4-cable robots at their home poses)."""
    dims = 2 if robot.planar else 3
    a = u[:, :dims].T  # (dims, m)
    pinv = a.T @ np.linalg.inv(a @ a.T)  # full row rank (cables span the motion space)
    t0 = pinv @ force_n[:dims]
    dvec = (np.eye(robot.n_cables) - pinv @ a) @ np.ones(robot.n_cables)
    if np.all(dvec > 1e-9):
        lam = float(np.max((floor_n - t0) / dvec))
        t0 = t0 + lam * dvec
    return np.clip(t0, robot.tension_min_n, robot.tension_max_n)


@dataclass
class PlantState:
    """Platform position / velocity in world (m, m/s) and the last motor torques (N m)."""

    p: Vec
    v: Vec
    torque_nm: Vec
    braked: bool = False
    _geom: tuple[Vec, Vec] | None = None
    _geom_p: Vec | None = None

    def geometry(self, robot: Robot) -> tuple[Vec, Vec]:
        """`geometry(robot, p)`, cached until `p` changes."""
        if self._geom is None or self._geom_p is None or not np.array_equal(self._geom_p, self.p):
            self._geom = geometry(robot, self.p)
            self._geom_p = self.p.copy()
        return self._geom


class Plant:
    """Integrates the coupled platform / winch model (semi-implicit Euler, `substeps` per
    period)."""

    def __init__(self, robot: Robot, substeps: int = 1) -> None:
        self.robot = robot
        self.substeps = substeps
        self.state = PlantState(robot.home_m.copy(), np.zeros(3), np.zeros(robot.n_cables))
        self._mass_eye = robot.mass_kg * np.eye(3)
        # cut cables: no tension; their drums turn freely, I beta_dd = tau - C beta_dot
        self.cut = np.zeros(robot.n_cables, dtype=bool)
        self.free_beta = np.zeros(robot.n_cables)
        self.free_rate = np.zeros(robot.n_cables)

    def cut_cable(self, i: int) -> None:
        """Cuts cable `i`: from now on it carries no tension and its drum turns freely from
        its current angle and rate."""
        beta, rate = self.angles_rates()
        self.free_beta[i], self.free_rate[i] = beta[i], rate[i]
        self.cut[i] = True

    def angles_rates(self) -> tuple[Vec, Vec]:
        """Pulley angles beta (rad) and rates (rad/s) of the current state."""
        r = self.robot
        lengths, u = self.state.geometry(r)
        beta = (r.length_home_m - lengths) / r.drum_radius_m
        rate = (u @ self.state.v) / r.drum_radius_m
        if self.state.braked:
            rate = np.zeros(r.n_cables)
        beta = np.where(self.cut, self.free_beta, beta)
        rate = np.where(self.cut, self.free_rate, rate)
        return beta, rate

    def tensions(self, torque_nm: Vec) -> tuple[Vec, Vec]:
        """Platform acceleration (m/s^2) and cable tensions (N) under `torque_nm`."""
        r = self.robot
        v = self.state.v
        lengths, u = self.state.geometry(r)
        udv = u @ v
        k = (v @ v - udv**2) / lengths
        beta_dot = udv / r.drum_radius_m
        taut = ~self.cut
        g = r.gravity_m_s2
        acc = g.copy()
        tension = np.zeros(r.n_cables)
        for _ in range(r.n_cables + 1):
            w = np.where(taut, r.winch_inertia_kg_m2 / r.drum_radius_m**2, 0.0)
            m_eff = self._mass_eye + (u.T * w) @ u
            drive = np.where(
                taut,
                (torque_nm - r.winch_damping_nm_s_per_rad * beta_dot
                 + r.winch_inertia_kg_m2 * k / r.drum_radius_m) / r.drum_radius_m,
                0.0,
            )
            rhs = u.T @ drive + r.mass_kg * g
            if r.planar:
                m_eff[2, :] = 0.0
                m_eff[:, 2] = 0.0
                m_eff[2, 2] = 1.0
                rhs[2] = 0.0
            acc = np.linalg.solve(m_eff, rhs)
            beta_dd = (u @ acc - k) / r.drum_radius_m
            tension = (
                torque_nm
                - r.winch_damping_nm_s_per_rad * beta_dot
                - r.winch_inertia_kg_m2 * beta_dd
            ) / r.drum_radius_m
            slack = taut & (tension < 0.0)
            if not slack.any():
                break
            taut &= ~slack
        return acc, np.where(taut, tension, 0.0)

    def step(self, torque_nm: Vec, dt_s: float) -> Vec:
        """Advances by `dt_s` under `torque_nm` (ignored while braked); returns the tensions
        of the last substep (N)."""
        st = self.state
        st.torque_nm = np.zeros(self.robot.n_cables) if st.braked else torque_nm.copy()
        if st.braked:
            st.v = np.zeros(3)
            _, u = st.geometry(self.robot)
            return tension_distribution(
                self.robot, u, -self.robot.mass_kg * self.robot.gravity_m_s2,
                self.robot.tension_min_n,
            )
        h = dt_s / self.substeps
        tension = np.zeros(self.robot.n_cables)
        r = self.robot
        for _ in range(self.substeps):
            acc, tension = self.tensions(st.torque_nm)
            st.v = st.v + h * acc
            st.p = st.p + h * st.v
            if self.cut.any():
                dd = (st.torque_nm - r.winch_damping_nm_s_per_rad * self.free_rate) / (
                    r.winch_inertia_kg_m2
                )
                self.free_rate = np.where(self.cut, self.free_rate + h * dd, self.free_rate)
                self.free_beta = np.where(self.cut, self.free_beta + h * self.free_rate, self.free_beta)
        return tension


def min_jerk(p0: Vec, p1: Vec, duration_s: float, t_s: float) -> tuple[Vec, Vec, Vec]:
    """Rest-to-rest minimum-jerk reference: position, velocity, acceleration at `t_s`."""
    if duration_s <= 0.0 or t_s >= duration_s:
        return p1.copy(), np.zeros(3), np.zeros(3)
    if t_s <= 0.0:
        return p0.copy(), np.zeros(3), np.zeros(3)
    s = t_s / duration_s
    d = p1 - p0
    pos = 10 * s**3 - 15 * s**4 + 6 * s**5
    vel = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration_s
    acc = (60 * s - 180 * s**2 + 120 * s**3) / duration_s**2
    return p0 + d * pos, d * vel, d * acc


class HoldController:
    """The drive's own controller (`Nominal`): task-space PD with feed-forward, tensions by
    `tension_distribution`, motor torques from the winch model
    `tau_i = r_i T_i + C_i beta_dot_i + I_i beta_dd_i`."""

    def __init__(self, robot: Robot, kp_per_s2: float = 16.0, kd_per_s: float = 8.0) -> None:
        self.robot = robot
        self.kp = kp_per_s2
        self.kd = kd_per_s
        span = robot.tension_max_n - robot.tension_min_n
        self.floor_n = robot.tension_min_n + 0.02 * span

    def torques(self, st: PlantState, p_ref: Vec, v_ref: Vec, a_ref: Vec) -> Vec:
        r = self.robot
        a_cmd = a_ref + self.kp * (p_ref - st.p) + self.kd * (v_ref - st.v)
        if r.planar:
            a_cmd[2] = 0.0
        lengths, u = st.geometry(r)
        force = r.mass_kg * (a_cmd - r.gravity_m_s2)
        tension = tension_distribution(r, u, force, self.floor_n)
        udv = u @ st.v
        k = (st.v @ st.v - udv**2) / lengths
        beta_dot = udv / r.drum_radius_m
        beta_dd = (u @ a_cmd - k) / r.drum_radius_m
        return (
            r.drum_radius_m * tension
            + r.winch_damping_nm_s_per_rad * beta_dot
            + r.winch_inertia_kg_m2 * beta_dd
        )
