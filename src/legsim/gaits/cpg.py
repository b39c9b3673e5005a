"""Central pattern generator: coupled Hopf oscillators in the Righetti-Ijspeert form.

One oscillator per leg, state ``z_i = (x_i, y_i)`` (dimensionless)::

    dx_i/dt = alpha (mu - r_i^2) x_i - omega_i y_i + k sum_j [R(theta_ij) z_j - z_i]_x
    dy_i/dt = alpha (mu - r_i^2) y_i + omega_i x_i + k sum_j [R(theta_ij) z_j - z_i]_y
    omega_i = omega_st / (exp(-b y_i) + 1) + omega_sw / (exp(b y_i) + 1)

with ``r_i^2 = x_i^2 + y_i^2``. The limit cycle is the circle ``r = sqrt(mu)``
run counter-clockwise. The half with ``y > 0`` runs at ``omega_st`` and is the
stance phase, the half with ``y < 0`` runs at ``omega_sw`` and is swing, so for a
stride frequency ``f`` (Hz) and duty factor ``beta``::

    omega_st = pi f / beta,   omega_sw = pi f / (1 - beta)   (rad/s)

Stance starts at ``x = +sqrt(mu), y = 0`` (the foot forward) and ends at
``x = -sqrt(mu)``. ``R(theta)`` is the 2-D rotation and ``theta_ij =
-2 pi (phi_i - phi_j)``, where ``phi_i`` is leg i's phase lag as a fraction of
the cycle (the gait's footfall pattern): the coupling pulls each oscillator to
the point its neighbours say it should be at, and it vanishes once the pattern
is reached, so the locked network keeps exactly the frequency ``f``, duty
factor ``beta`` and amplitude ``sqrt(mu)`` of a single oscillator. Because every coupling weight is
the same ``k``, a footfall pattern that is a cyclic symmetry of the legs (walk,
trot, pace, bound) is an exact time shift of the solution even though the
phase speed is not uniform.

Everything here is a pure function of explicit state; the gait that drives the
joints from the oscillators is :class:`legsim.gaits.cpg.CPGGait`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from legsim.config import PATTERN_NAMES
from legsim.errors import ConfigError, OutOfReach
from legsim.gait_presets import PATTERN_PRESETS

__all__ = [
    "PATTERNS",
    "DEFAULT_DUTY",
    "commanded_pattern",
    "commanded_parts",
    "CommandedPart",
    "FootPath",
    "leg_heights",
    "PATH_BLEND_TIME",
    "phase_offsets",
    "coupling_matrix",
    "Oscillators",
    "hopf_rhs",
    "heun_step",
    "oscillator_phase",
    "feedback_drive",
    "CPGGait",
    "CPGStepper",
    "cpg_gait",
    "build_cpg",
    "cpg_table",
]


def _walk(n_legs: int) -> np.ndarray:
    # Lateral-sequence wave: each side's legs touch down from the back to the
    # front, 1 / (2 pairs) of a cycle apart; left and right in antiphase.
    pairs = n_legs // 2
    p, s = np.arange(n_legs) // 2, np.arange(n_legs) % 2
    return 0.5 * s + (pairs - 1 - p) / (2 * pairs)


def _trot(n_legs: int) -> np.ndarray:
    p, s = np.arange(n_legs) // 2, np.arange(n_legs) % 2
    return 0.5 * ((p + s) % 2)


def _pace(n_legs: int) -> np.ndarray:
    return 0.5 * (np.arange(n_legs) % 2)


def _bound(n_legs: int) -> np.ndarray:
    return 0.5 * ((np.arange(n_legs) // 2) % 2)


def _gallop(n_legs: int) -> np.ndarray:
    if n_legs != 4:
        raise ValueError("the gallop is defined for 4 legs only")
    # transverse gallop: FL, FR, RL, RR
    return np.array([0.0, 0.1, 0.6, 0.5])


def _ripple(n_legs: int) -> np.ndarray:
    # Each side a metachronal wave from the back to the front, its legs 1 / (pairs) of a
    # cycle apart; left and right half a cycle apart (for four legs: the trot).
    pairs = n_legs // 2
    p, s = np.arange(n_legs) // 2, np.arange(n_legs) % 2
    return np.mod((pairs - 1 - p) / pairs + 0.5 * s, 1.0)


#: name -> function n_legs -> (n_legs,) phase lags in cycles (leg order 1, 2, ...). For more
#: legs: ``tripod`` is the trot's alternation (legs 1, 4, 5 against 2, 3, 6 on a hexapod),
#: ``wave`` the walk's lateral-sequence wave (one leg at a time, back to front, left then right)
PATTERNS = {
    "walk": _walk,
    "trot": _trot,
    "pace": _pace,
    "bound": _bound,
    "gallop": _gallop,
    "tripod": _trot,
    "wave": _walk,
    "ripple": _ripple,
}
assert tuple(PATTERNS) == PATTERN_NAMES  # the configuration's vocabulary

#: duty factor of each pattern when the configuration gives none
DEFAULT_DUTY = {pattern: preset["duty_factor"] for pattern, preset in PATTERN_PRESETS.items()}


def phase_offsets(pattern: str, n_legs: int) -> np.ndarray:
    """Phase lag of every leg for a gait pattern, cycles in [0, 1), leg 1 at 0.

    Raises:
        ConfigError: unknown pattern (the message lists the valid ones), or a
            pattern not defined for this number of legs.
    """
    if pattern not in PATTERNS:
        raise ConfigError(f"unknown gait pattern {pattern!r}; valid patterns: {', '.join(PATTERNS)}")
    if n_legs < 2 or n_legs % 2:
        raise ConfigError(f"gait pattern {pattern!r} needs an even number of legs, got {n_legs}")
    try:
        phi = PATTERNS[pattern](n_legs)
    except ValueError as e:
        raise ConfigError(f"gait pattern {pattern!r} with {n_legs} legs: {e}") from None
    return np.mod(phi - phi[0], 1.0)


def coupling_matrix(offsets: np.ndarray, strength: float) -> np.ndarray:
    """(2n, 2n) coupling: block (i, j) is ``k R(-2 pi (phi_i - phi_j))``, block (i, i) is ``-k (n - 1) I``.

    Args:
        offsets: (n,) phase lags, cycles.
        strength: coupling weight ``k``, 1/s.
    """
    n = offsets.size
    K = np.zeros((2 * n, 2 * n))
    for i in range(n):
        for j in range(n):
            if i != j:
                a = -2 * math.pi * (offsets[i] - offsets[j])
                c, s = math.cos(a), math.sin(a)
                K[2 * i : 2 * i + 2, 2 * j : 2 * j + 2] = strength * np.array([[c, -s], [s, c]])
        K[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] = -strength * (n - 1) * np.eye(2)
    return K


@dataclass(frozen=True)
class Oscillators:
    """Parameters of the oscillator network.

    Attributes:
        frequency: stride frequency f, Hz.
        duty_factor: fraction beta of the cycle in stance, (0, 1).
        coupling: (2n, 2n) matrix from :func:`coupling_matrix`, 1/s.
        mu: squared limit-cycle radius (1 gives unit amplitude).
        alpha: rate of convergence to the limit cycle, 1/s.
        b: steepness of the stance/swing frequency switch.
    """

    frequency: float
    duty_factor: float
    coupling: np.ndarray
    mu: float = 1.0
    alpha: float = 10.0
    b: float = 50.0

    @property
    def omega_stance(self) -> float:
        """rad/s"""
        return math.pi * self.frequency / self.duty_factor

    @property
    def omega_swing(self) -> float:
        """rad/s"""
        return math.pi * self.frequency / (1.0 - self.duty_factor)


def hopf_rhs(z: np.ndarray, osc: Oscillators, drive: np.ndarray | None = None) -> np.ndarray:
    """dz/dt of the network, (n, 2), 1/s, for state ``z`` (n, 2).

    Args:
        drive: optional (n, 2) extra terms added to dz/dt (sensory feedback).
    """
    x, y = z[:, 0], z[:, 1]
    r2 = x * x + y * y
    by = np.clip(osc.b * y, -500, 500)
    omega = osc.omega_stance / (np.exp(-by) + 1) + osc.omega_swing / (np.exp(by) + 1)
    g = osc.alpha * (osc.mu - r2)
    dz = np.stack([g * x - omega * y, g * y + omega * x], axis=1)
    dz += (osc.coupling @ z.ravel()).reshape(z.shape)
    if drive is not None:
        dz += drive
    return dz


def heun_step(z: np.ndarray, dt: float, osc: Oscillators) -> np.ndarray:
    """One step of Heun's method (second order), dt in s."""
    k1 = hopf_rhs(z, osc)
    k2 = hopf_rhs(z + dt * k1, osc)
    return z + 0.5 * dt * (k1 + k2)


def oscillator_phase(z: np.ndarray) -> np.ndarray:
    """Angle of each oscillator, rad in [0, 2 pi): 0 = stance starts, pi = swing starts."""
    z = np.asarray(z)
    return np.mod(np.arctan2(z[..., 1], z[..., 0]), 2 * math.pi)


def feedback_drive(z: np.ndarray, contact: np.ndarray, osc: Oscillators, gain: float, slowdown: float) -> np.ndarray:
    """Sensory feedback as an extra term of dz/dt, (n, 2), 1/s.

    * Touchdown in late swing (``y < 0, x > 0`` and the foot in contact): ``dy/dt += gain``,
      which drives the oscillator into stance (a phase reset).
    * Early stance (``y > 0, x > 0``) while the foot is not yet in contact: the phase
      rotation is scaled by ``slowdown`` (the oscillator waits for the ground).

    Args:
        z: (n, 2) oscillator states.
        contact: (n,) bool, foot in the soil.
    """
    x, y = z[:, 0], z[:, 1]
    contact = np.asarray(contact, dtype=bool)
    drive = np.zeros_like(z)
    reset = contact & (y < 0) & (x > 0)
    drive[reset, 1] = gain
    wait = ~contact & (y > 0) & (x > 0)
    by = np.clip(osc.b * y, -500, 500)
    omega = osc.omega_stance / (np.exp(-by) + 1) + osc.omega_swing / (np.exp(by) + 1)
    f = (slowdown - 1.0) * omega
    drive[wait, 0] = -f[wait] * y[wait]
    drive[wait, 1] = f[wait] * x[wait]
    return drive


# ---------------------------------------------------------------------------
# The gait driven by the oscillators
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class FootPath:
    """The foot output's stride shape in one part of the schedule (lengths in m)."""

    half: float  # half the step length
    clearance: float  # lift at mid-swing
    depth: float  # stance dip at mid-stance
    heights: np.ndarray  # (n_legs,) hip height above the stance foot of each leg
    x0: float  # foot x ahead of the hip at mid-stride

    def blend(self, other: FootPath, w: float) -> FootPath:
        """``(1 - w) self + w other``."""
        return FootPath(*(a + w * (b - a) for a, b in zip(self.values(), other.values())))

    def values(self) -> tuple:
        return self.half, self.clearance, self.depth, self.heights, self.x0


def leg_heights(body_height: float, front_rise: float, n_legs: int) -> np.ndarray:
    """(n_legs,) hip heights above the stance feet, m: ``body_height`` on average, the front pair
    ``front_rise`` higher than the rear one, linear over the pairs in between."""
    pairs = max(n_legs // 2, 1)
    rise = np.linspace(0.5, -0.5, pairs) if pairs > 1 else np.zeros(1)
    return body_height + front_rise * np.repeat(rise, 2)[:n_legs]


#: s: a schedule change blends the foot path from the old part's to the new one's over this time
PATH_BLEND_TIME = 1.0


@dataclass(frozen=True)
class _Segment:
    start: float  # s
    pattern: str
    osc: Oscillators
    offsets: np.ndarray  # (n,) phase lags, cycles
    coupling: float  # strength k, 1/s
    path: FootPath


def _segments(cfg, n_legs: int) -> list[_Segment]:
    """The oscillator parameters of each part of the schedule."""
    out = []
    keys = (
        "frequency",
        "duty_factor",
        "coupling",
        "step_length",
        "clearance",
        "body_height",
        "front_rise",
        "foot_offset",
    )
    values = {key: getattr(cfg, key) for key in keys}  # a schedule entry changes those it gives
    entries = [(0.0, cfg.pattern, dict(values), "gait.cpg.pattern")]
    for k, e in enumerate(cfg.schedule):
        values = {key: getattr(e, key) if getattr(e, key) is not None else values[key] for key in keys}
        if e.duty_factor is None:
            values["duty_factor"] = cfg.duty_factor
        entries.append((e.time, e.pattern, dict(values), f"gait.cpg.schedule[{k}].pattern"))
    for start, pattern, v, field in entries:
        try:
            phi = phase_offsets(pattern, n_legs)
        except ConfigError as e:
            raise ConfigError(f"{field}: {e}") from None
        beta = DEFAULT_DUTY[pattern] if v["duty_factor"] is None else v["duty_factor"]
        osc = Oscillators(
            v["frequency"], beta, coupling_matrix(phi, v["coupling"]), 1.0, cfg.convergence, cfg.switch_steepness
        )
        path = FootPath(
            v["step_length"] / 2,
            v["clearance"],
            cfg.stance_depth,
            leg_heights(v["body_height"], v["front_rise"], n_legs),
            v["foot_offset"],
        )
        out.append(_Segment(start, pattern, osc, phi, v["coupling"], path))
    return out


@dataclass(frozen=True)
class CommandedPart:
    """One part of a CPG's schedule as commanded."""

    start: float  # s
    pattern: str
    phase_lag: np.ndarray  # (n_legs,) cycles
    duty_factor: float
    frequency: float  # Hz


def commanded_parts(cfg, n_legs: int) -> list[CommandedPart]:
    """The parts of the schedule of ``cfg`` (a :class:`legsim.config.CPGConfig`), the first at t = 0."""
    return [
        CommandedPart(seg.start, seg.pattern, seg.offsets.copy(), float(seg.osc.duty_factor), float(seg.osc.frequency))
        for seg in _segments(cfg, n_legs)
    ]


def commanded_pattern(cfg, n_legs: int) -> tuple[np.ndarray, float]:
    """The phase lags (n_legs,), cycles, and duty factor the CPG of ``cfg`` (a
    :class:`legsim.config.CPGConfig`) commands at the end of its schedule."""
    last = _segments(cfg, n_legs)[-1]
    return last.offsets.copy(), float(last.osc.duty_factor)


class CPGGait:
    """Joint references produced online by a CPG network (``gait.type = "cpg"``).

    Output mapping, with ``a(t)`` the smooth 0 -> 1 ramp over ``ramp_time``,
    ``x, y`` a leg's oscillator state and ``y- = min(y, 0)`` (swing only):

    * ``output = "joint"``: ``hip = hip0 + a A x``,
      ``knee = knee0 + sigma a A_lift (y-)^2`` (``sigma = -1`` for a forward knee);
    * ``output = "foot"``: the foot target relative to the hip is
      ``x_f = x0 + a (S / 2) x``, ``z_f = -H + a (C (y-)^2 - D (y+)^2)`` (step
      length S, clearance C, stance depth D, body height H, ``y+ = max(y, 0)``),
      turned into joint angles by
      :func:`legsim.robots.kinematics.inverse`; on three-joint legs also
      ``y_f = +-W`` (``stance_width``, outward), by
      :func:`legsim.robots.kinematics.inverse_3d`. Legs without closed-form
      kinematics (an imported robot's of another form) are solved by ``solver``
      (:class:`legsim.robots.numeric_legs.NumericLegs`), their targets relative to
      where each foot stands at the leg's zero pose, laterally.

    A three-joint leg's abduction is held at ``abd0`` by the joint output.

    Stance (``y > 0``) moves the foot from front to back. The oscillator state is
    explicit: :meth:`stepper` returns an object that owns it and advances it one
    simulation step at a time (Heun's method), optionally with contact feedback;
    :meth:`reference` integrates it offline without feedback.

    Args:
        joint_names: hip_1, knee_1, ...
        cfg: :class:`legsim.config.CPGConfig`.
        geometry: :class:`legsim.robots.kinematics.LegGeometry` of every leg.
        hip0, knee0: nominal posture of the joint output, rad (gait.posture).
        timestep: integration step of :meth:`reference`, s.
        abd0: three-joint legs: the abduction the joint output holds, rad.
        solver: legs without closed-form kinematics (``geometry`` None): their numeric
            inverse kinematics, for the foot output.
    """

    period = None  # (its phases are its own: control.feedback.timing does not apply)

    def __init__(
        self, joint_names, cfg, geometry, hip0: float, knee0: float, timestep: float, abd0: float = 0.0, solver=None
    ):
        from legsim.robots.kinematics import count_legs

        self.joint_names = tuple(joint_names)
        self.cfg = cfg
        # Only contact feedback makes the references depend on the run: without it the
        # offline :meth:`reference` is the stepper's sequence exactly (same steps, read at
        # the grid points), so the run can take it whole and step compiled.
        self.online = bool(cfg.feedback)
        self.n_legs = count_legs(self.joint_names)
        self.dof = len(self.joint_names) // self.n_legs
        self.geometry = geometry
        self.solver = solver
        self.hip0, self.knee0, self.abd0 = hip0, knee0, abd0
        self.timestep = timestep
        self.segments = _segments(cfg, self.n_legs)
        # (stepper, angles, rates) of the offline integration so far
        self._offline_run: tuple[CPGStepper, np.ndarray, np.ndarray] | None = None
        self.knee_sign = -1.0 if geometry is None or geometry.knee == "forward" else 1.0
        #: three-joint legs: each foot's lateral target from the hip, m (outward: left legs +y)
        self.lateral = [(1.0 if i % 2 == 0 else -1.0) * cfg.stance_width for i in range(self.n_legs)]
        from legsim.gaits.cpg_kernel import cpg_tables

        #: the compiled stepper's tables (:mod:`legsim.gaits.cpg_kernel`)
        self.tables = cpg_tables(
            self.segments,
            cfg,
            self.n_legs,
            self.dof,
            geometry,
            hip0,
            knee0,
            abd0,
            self.knee_sign,
            self.lateral,
            PATH_BLEND_TIME,
        )
        if cfg.output == "foot":
            if cfg.stance_width != 0.0 and self.dof != 3:
                raise ConfigError(
                    f"gait.cpg.stance_width = {cfg.stance_width}: a lateral foot target needs "
                    "three-joint legs (robot.legs.dof = 3); set it to 0"
                )
            if geometry is None and solver is None:
                raise ConfigError(
                    'gait.cpg.output = "foot": this robot\'s legs have no closed-form kinematics '
                    'and no numeric solver was given; use output = "joint"'
                )
            if solver is not None:  # the numeric solve starts from the posture (and so picks its knee branch)
                solver.last[:] = ([abd0] if self.dof == 3 else []) + [hip0, knee0]
            self._check_reach()

    @property
    def compiled(self) -> bool:
        """Whether the compiled stepper gives the joint references itself (no numeric solver):
        an online run then steps the CPG inside the engine."""
        return self.cfg.output == "joint" or self.geometry is not None

    @property
    def settle_time(self) -> float:
        """Time after which the gait is steady (ramp done, last transition settled), s."""
        last = self.segments[-1].start
        return max(self.cfg.ramp_time, last + 2.0 if last > 0 else 0.0)

    def initial_state(self) -> np.ndarray:
        """(n, 2) oscillator states at t = 0: on the pattern, or at seeded random phases."""
        seg = self.segments[0]
        if self.cfg.initial_phases == "random":
            theta = np.random.default_rng(self.cfg.seed).uniform(0, 2 * math.pi, self.n_legs)
        else:
            theta = -2 * math.pi * seg.offsets
        return math.sqrt(seg.osc.mu) * np.stack([np.cos(theta), np.sin(theta)], axis=1)

    def _check_reach(self) -> None:
        """Every foot target of the stride must be reachable: checked before a run.

        The full-amplitude path (the ramp only shortens it) is checked for every leg;
        if a target is out of reach, the network is run offline (no feedback) through
        the ramp, the schedule and two more strides, so that the error names the first
        time it is asked for. Transients beyond the limit cycle stop a run with
        status "error" (see :meth:`legsim.physics.simulation.Simulation.run`).
        """
        from legsim.robots.kinematics import inverse, inverse_3d

        theta = np.linspace(0.0, 2 * math.pi, 721)
        x, y = np.cos(theta), np.sin(theta)
        try:
            for seg in self.segments:  # (a blend between two parts is checked as it runs)
                path = seg.path
                xs = path.x0 + x * path.half
                zs = path.clearance * np.minimum(y, 0) ** 2 - path.depth * np.maximum(y, 0) ** 2
                for leg in range(1, self.n_legs + 1):
                    if self.geometry is None:
                        self.solver.check_reach(leg - 1, xs, self.cfg.stance_width, zs - path.heights[leg - 1])
                    elif self.dof == 3:
                        inverse_3d(self.geometry, xs, self.lateral[leg - 1], zs - path.heights[leg - 1], leg=leg)
                    else:
                        inverse(self.geometry, xs, zs - path.heights[leg - 1], leg=leg)
        except OutOfReach:
            horizon = self.settle_time + 2.0 / min(seg.osc.frequency for seg in self.segments)
            st = self.stepper(max(self.timestep, 1e-3))
            while st.time <= horizon:
                st.step()  # raises OutOfReach with the leg, time and target
            raise

    def stepper(self, dt: float, z0: np.ndarray | None = None) -> CPGStepper:
        """A fresh integrator of the network from :meth:`initial_state` (or ``z0``) at t = 0."""
        return CPGStepper(self, dt, self.initial_state() if z0 is None else z0)

    def reference(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """References at times ``t`` (k,), s, from an offline run without feedback.

        The network is integrated at ``timestep`` from 0 to ``max(t)``; samples
        between grid points are interpolated linearly. The integration is kept and
        continued by later calls (a run asks for its references chunk by chunk), so each
        step of the network is taken once.
        """
        t = np.asarray(t, dtype=float)
        nj = len(self.joint_names)
        if t.size == 0:
            return np.zeros((0, nj)), np.zeros((0, nj))
        n = int(math.ceil(max(float(t.max()), 0.0) / self.timestep - 1e-9)) + 1
        q, dq = self._offline(n)
        grid = np.arange(q.shape[0]) * self.timestep
        qi = np.stack([np.interp(t, grid, q[:, j]) for j in range(nj)], axis=1)
        dqi = np.stack([np.interp(t, grid, dq[:, j]) for j in range(nj)], axis=1)
        return qi, dqi

    def _offline(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """(angles, rates), (>= n, J): the offline run's first steps, integrated once and kept."""
        from legsim.gaits.cpg_kernel import OK, OUT_OF_REACH, cpg_run

        nj = len(self.joint_names)
        stepper, q, dq = (
            self._offline_run
            if self._offline_run is not None
            else (self.stepper(self.timestep), np.empty((0, nj)), np.empty((0, nj)))
        )
        if q.shape[0] < n:
            more = n - q.shape[0]
            qn, dqn = np.zeros((more, nj)), np.zeros((more, nj))
            code, done = cpg_run(stepper.tables, stepper.st, stepper.dt, more, qn, dqn)
            if code == OUT_OF_REACH:
                stepper.step()  # raises OutOfReach with the leg, time and target
            if code != OK:  # foot targets for a numeric solver: its steps one by one
                qn[done], dqn[done] = stepper._solve((stepper.k - 1) * stepper.dt)
                for k in range(done + 1, more):
                    qn[k], dqn[k] = stepper.step()
            q, dq = np.concatenate([q, qn]), np.concatenate([dq, dqn])
            self._offline_run = (stepper, q, dq)
        return q, dq

    def table(self, cycles: int, dt: float, steady: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Joint reference table of the network without feedback.

        Args:
            cycles: number of strides (of the first pattern's frequency).
            dt: sample spacing, s (a multiple of ``timestep`` is exact).
            steady: False: from t = 0 as a run commands it (ramp included), for
                ``cycles / f`` seconds. True: ``cycles`` whole strides of the
                settled network, from one stance onset of leg 1 to another, with
                time starting at 0, so that ``gait.table.repeat = true`` replays it.

        Returns:
            time (k,) in s and angles (k, n_joints) in rad (legsim convention).
        """
        if cycles < 1:
            raise ConfigError(f"cycles must be >= 1, got {cycles}")
        f = self.segments[0].osc.frequency
        if not steady:
            t = np.arange(int(round(cycles / f / dt)) + 1) * dt
            return t, self.reference(t)[0]
        h = self.timestep
        st = self.stepper(h)
        settle = self.settle_time + 10.0  # s: the coupling has locked by then
        n = int(math.ceil((settle + (cycles + 2) / (f * 0.8)) / h))
        q = np.empty((n, len(self.joint_names)))
        y = np.empty(n)
        x = np.empty(n)
        for k in range(n):
            x[k], y[k] = st.Z[0].real, st.Z[0].imag
            q[k] = st.step()[0]
        grid = np.arange(n) * h
        on = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0) & (x[1:] > 0))
        t_on = grid[on] + h * (-y[on]) / (y[on + 1] - y[on])  # crossing times, between steps
        t_on = t_on[t_on >= settle]
        if t_on.size < cycles + 1:
            raise ConfigError("the oscillators did not settle into a periodic gait; check gait.cpg")
        t0, span = t_on[0], t_on[cycles] - t_on[0]
        t = np.arange(0.0, span - 0.25 * dt, dt)
        t = np.append(t, span)  # the last row closes the stride
        out = np.stack([np.interp(t + t0, grid, q[:, j]) for j in range(q.shape[1])], axis=1)
        return t, out


class CPGStepper:
    """Explicit integration state of a :class:`CPGGait`: oscillators, time, schedule position.

    The steps are those of the compiled stepper (:func:`legsim.gaits.cpg_kernel.cpg_step`,
    which the run core also steps inside its loop); this object drives it from Python and
    solves the foot targets of legs without a closed form (``gait.solver``). The tests check
    it against :func:`heun_step` and :func:`feedback_drive`.
    """

    def __init__(self, gait: CPGGait, dt: float, z0: np.ndarray):
        from legsim.gaits.cpg_kernel import cpg_state

        self.gait, self.dt = gait, float(dt)
        self.tables = gait.tables
        self.st = cpg_state(self.tables, np.asarray(z0, dtype=float))
        nj = len(gait.joint_names)
        self._q, self._dq = np.zeros(nj), np.zeros(nj)
        self._none = np.zeros(gait.n_legs, dtype=np.bool_)

    @property
    def k(self) -> int:
        """Steps taken: the time is ``k dt``."""
        return int(self.st.ints[0])

    @property
    def time(self) -> float:
        return self.k * self.dt

    @property
    def Z(self) -> list[complex]:
        return [complex(z) for z in self.st.z]

    @property
    def X(self) -> list[float]:
        return [float(z.real) for z in self.st.z]

    @property
    def Y(self) -> list[float]:
        return [float(z.imag) for z in self.st.z]

    @property
    def state(self) -> np.ndarray:
        """(n, 2) oscillator states at :attr:`time`."""
        return np.stack([self.st.z.real, self.st.z.imag], axis=1)

    @property
    def pattern(self) -> str:
        """The footfall pattern of the schedule part the network is in."""
        return self.gait.segments[max(0, int(self.st.ints[1]))].pattern

    def step(self, contact=None) -> tuple[list[float], list[float]]:
        """References at the current time, then advance one step.

        Args:
            contact: per-leg contact flags at the current time, used only when
                ``gait.cpg.feedback`` is on.

        Returns:
            (angles, rates): lists in joint order, rad and rad/s.

        Raises:
            OutOfReach: a foot target is outside its leg's workspace (the state is not advanced).
        """
        from legsim.gaits.cpg_kernel import FOOT_TARGETS, OUT_OF_REACH, cpg_step_entry

        flags = self._none if contact is None else np.asarray(contact, dtype=np.bool_)
        code = cpg_step_entry(self.tables, self.st, self.dt, flags, self._q, self._dq)
        if code == OUT_OF_REACH:
            leg, t, x, z, lo, hi = self.st.err
            raise OutOfReach(int(leg), float(t), (float(x), float(z)), float(lo), float(hi))
        if code == FOOT_TARGETS:
            return self._solve((self.k - 1) * self.dt)
        return self._q.tolist(), self._dq.tolist()

    def _solve(self, t: float) -> tuple[list[float], list[float]]:
        """The numeric solver's angles and rates for the foot targets of the step just taken."""
        q, dq = [], []
        for i, row in enumerate(self.st.foot):
            qi, dqi = self.gait.solver.solve(i, t, tuple(row[:3]), tuple(row[3:]))
            q += qi
            dq += dqi
        return q, dq


def cpg_gait(config) -> CPGGait:
    """The CPG gait of a configuration's ``[gait.cpg]`` section, whatever ``gait.type`` says."""
    from legsim.gaits.base import leg_kinematics, nominal_posture

    names, geometry, solver = leg_kinematics(config)
    hip0, knee0 = nominal_posture(config.gait.posture, geometry)
    return build_cpg(config, names, hip0, knee0, (geometry, solver))


def build_cpg(config, joint_names, hip0: float, knee0: float, legs) -> CPGGait:
    """The CPG gait of ``config.gait.cpg`` for the joints ``joint_names`` about the posture
    ``hip0``, ``knee0`` (rad), with ``legs`` = (geometry, solver) of
    :func:`legsim.gaits.base.leg_kinematics` (a :data:`legsim.gaits.registry.GAIT_BUILDERS` entry)."""
    geometry, solver = legs
    return CPGGait(
        joint_names,
        config.gait.cpg,
        geometry,
        hip0,
        knee0,
        config.simulation.timestep,
        abd0=config.gait.posture.abduction,
        solver=solver,
    )


def cpg_table(config, cycles: int = 4, dt: float | None = None, steady: bool = False):
    """Joint tables of a configuration's CPG gait (see :meth:`CPGGait.table`).

    Args:
        config: :class:`legsim.config.Config`; its ``[gait.cpg]`` section is used.
        cycles: number of strides.
        dt: sample spacing, s; default ``simulation.record_interval``.
        steady: whole strides of the settled gait, for ``gait.table.repeat``.

    Returns:
        (time (k,) s, angles (k, n_joints) rad, joint names).
    """
    gait = cpg_gait(config)
    t, q = gait.table(cycles, config.simulation.record_interval if dt is None else dt, steady)
    return t, q, gait.joint_names
