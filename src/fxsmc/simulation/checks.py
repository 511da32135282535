"""The one validation of a run's arguments, shared by :func:`~fxsmc.simulate` and the scenario
builder, so that both reject the same inputs with the same words.

Every message starts with the argument's name as the caller spells it: ``simulate()`` passes
the Python names (``dt must be > 0, got -1``), the scenario builder its table and key
(``[simulation] dt must be > 0, got -1``). Arguments that the chosen integrator would ignore
are errors, not silently dropped (python-control's rule), and the memory the stored trajectory
needs is estimated before anything is allocated.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from .._validation import ParameterError
from ._system import record_width
from .actuator import Actuator
from .sensors import Sensor

#: integrator names; the loop's codes for them live in ``simulate.INTEGRATORS``
INTEGRATOR_NAMES = ("euler", "rk4", "dopri5")
#: defaults of the adaptive integrator's arguments (used only by "dopri5")
DOPRI5_DEFAULTS = {"rtol": 1e-8, "atol": 1e-10, "max_steps": 2_000_000}
#: the largest stored trajectory a run may allocate; raise ``keep_every`` ([output] every) to
#: store fewer samples: the metrics use every step whatever is stored
MAX_TRAJECTORY_BYTES = 2 * 1024**3
#: points at which a reference or disturbance is checked to be finite (besides t0 and t_final)
SIGNAL_CHECK_POINTS = 16

Names = Callable[[str], str]


def python_names(key: str) -> str:
    return key


class RunArguments(NamedTuple):
    """The validated arguments, normalised: float arrays of length n, resolved defaults."""

    q0: np.ndarray
    dq0: np.ndarray
    t0: float
    t_final: float
    dt: float
    integrator: str
    control_period: float
    ctrl_every: int
    tau_max: np.ndarray
    sensor: Sensor
    settling_threshold: float
    keep_every: int
    rtol: float
    atol: float
    max_steps: int
    divergence_limit: float
    n_samples: int
    actuator: Actuator


def check_run(
    n: int,
    *,
    q0,
    dq0=None,
    t0=0.0,
    t_final=5.0,
    dt=1e-5,
    integrator="rk4",
    control_period=None,
    torque_limit=None,
    sensor: Sensor | None = None,
    settling_threshold=1e-4,
    keep_every=1,
    rtol=None,
    atol=None,
    max_steps=None,
    divergence_limit=1e6,
    actuator: Actuator | None = None,
    continuous_law: bool = True,
    law_name: str = "the law",
    name: Names = python_names,
) -> RunArguments:
    """Validate the arguments of a run of an ``n``-joint plant; see :func:`~fxsmc.simulate`.

    ``continuous_law`` says whether the controller's torque is continuous in the state (the
    adaptive integrator needs it); ``name`` maps an argument's Python name to the name shown.
    """
    t0 = real(name("t0"), t0)
    t_final = positive(name("t_final"), t_final)
    dt = positive(name("dt"), dt)
    horizon = t_final - t0
    if not horizon > 0:
        raise ParameterError(f"{name('t_final')} must be > t0 = {t0:g} s, got {t_final:g}")
    if dt > horizon * (1 + 1e-12):
        raise ParameterError(f"{name('dt')} must be <= the horizon t_final - t0 = {horizon:g} s, got {dt:g}")
    if not isinstance(integrator, str) or integrator not in INTEGRATOR_NAMES:
        raise ParameterError(f"{name('integrator')} must be one of {', '.join(map(repr, INTEGRATOR_NAMES))}, got {integrator!r}")
    adaptive = integrator == "dopri5"

    divergence_limit = positive(name("divergence_limit"), divergence_limit)
    q0 = vector(name("q0"), q0, n)
    dq0 = np.zeros(n) if dq0 is None else vector(name("dq0"), dq0, n)
    for key, x in (("q0", q0), ("dq0", dq0)):
        if np.any(np.abs(x) >= divergence_limit):
            raise ParameterError(f"{name(key)} must lie inside the divergence limit |x| < "
                                 f"{name('divergence_limit')} = {divergence_limit:g}, got {x.tolist()}")

    if control_period is not None and adaptive:
        raise ParameterError(f"{name('control_period')} is not used by integrator 'dopri5', which runs the law in "
                             "continuous time: remove it, or use 'rk4'/'euler' for a sampled law")
    period = dt if control_period is None else positive(name("control_period"), control_period)
    if not period / dt < 2.0**53:  # dt = 5e-324 overflows the ratio: no whole number of steps to count
        raise ParameterError(f"{name('control_period')} / {name('dt')} = {period:g} / {dt:g} = {period / dt:.3g} steps "
                             f"per control period, above 2^53: raise {name('dt')}")
    ctrl_every = int(round(period / dt))
    if ctrl_every < 1 or abs(ctrl_every * dt - period) > 1e-9 * period:
        raise ParameterError(f"{name('control_period')} must be a positive multiple of {name('dt')} = {dt:g} s, got {period:g} s")
    if period > horizon * (1 + 1e-12):
        raise ParameterError(f"{name('control_period')} must be <= the horizon t_final - t0 = {horizon:g} s, got {period:g}")

    tau_max = _torque_limit(name("torque_limit"), torque_limit, n)
    sensor = _sensor(name("sensor"), sensor, adaptive, law_name)
    actuator = check_actuator(name("actuator"), actuator, adaptive, dt, law_name)
    settling_threshold = positive(name("settling_threshold"), settling_threshold)
    keep_every = integer(name("keep_every"), keep_every, 1)

    given = {"rtol": rtol, "atol": atol, "max_steps": max_steps}
    if not adaptive:
        for key, value in given.items():
            if value is not None:
                raise ParameterError(f"{name(key)} is used only by integrator 'dopri5', not by {integrator!r}: remove it")
    resolved = {k: DOPRI5_DEFAULTS[k] if v is None else v for k, v in given.items()}
    rtol = positive(name("rtol"), resolved["rtol"])
    atol = positive(name("atol"), resolved["atol"])
    max_steps = integer(name("max_steps"), resolved["max_steps"], 1)
    if adaptive and not continuous_law:
        raise ParameterError(f"{name('integrator')} 'dopri5' needs a continuous law; {law_name} as configured is "
                             "discontinuous (give it a boundary layer s0 > 0, or use 'rk4'/'euler')")

    n_samples = _samples(horizon, dt, keep_every, n, name)
    return RunArguments(q0, dq0, t0, t_final, dt, integrator, period, ctrl_every, tau_max, sensor,
                        settling_threshold, keep_every, rtol, atol, max_steps, divergence_limit, n_samples, actuator)


def check_signal(what: str, signal, n: int, t0: float, t_final: float) -> None:
    """A reference or disturbance has one channel per joint and is finite over the run
    (checked at t0, t_final and a uniform grid between): a NaN reference would make every
    error NaN, which no threshold can judge."""
    if signal.n != n:
        raise ParameterError(f"{what} has {signal.n} channels but the plant has {n} joints")
    times = np.linspace(t0, t_final, SIGNAL_CHECK_POINTS + 1)
    values = signal.sample(times)
    finite = np.all([np.isfinite(v).all(axis=1) for v in values], axis=0)
    if not finite.all():
        k = int(np.argmin(finite))  # the first time at which it is not
        raise ParameterError(f"{what} is not finite at t = {times[k]:g} s: y, dy, ddy = {[v[k].tolist() for v in values]}")


def _samples(horizon: float, dt: float, keep_every: int, n: int, name: Names) -> int:
    """Samples of the run, after checking that the stored ones fit in MAX_TRAJECTORY_BYTES."""
    steps = horizon / dt  # may be inf for dt = 1e-300: compared as a float first
    stored_bytes = (steps / keep_every + 1) * record_width(n) * 8.0
    if not stored_bytes <= MAX_TRAJECTORY_BYTES:
        raise ParameterError(
            f"{name('t_final')} / {name('dt')} = {steps:.3g} steps, stored every {name('keep_every')} = {keep_every}, "
            f"would need {_size(stored_bytes)} for the trajectory ({record_width(n)} columns of 8 bytes a sample), "
            f"above the {_size(MAX_TRAJECTORY_BYTES)} cap: raise {name('keep_every')} (the metrics still use every "
            f"step), or lengthen {name('dt')} / shorten {name('t_final')}"
        )
    return int(math.floor(steps + 1e-9)) + 1


def _size(nbytes: float) -> str:
    if not math.isfinite(nbytes):
        return "more than any memory"
    for unit in ("bytes", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if nbytes < 1024 or unit == "PiB":
            return f"{nbytes:.3g} {unit}"
        nbytes /= 1024
    raise AssertionError  # unreachable


def _torque_limit(key: str, value, n: int) -> np.ndarray:
    """A scalar applies to every joint; inf means no limit on that joint."""
    if value is None:
        return np.full(n, np.inf)
    if np.ndim(value) == 0:
        value = [value] * n
    arr = vector(key, value, n, allow_inf=True)
    if not np.all(arr > 0):
        raise ParameterError(f"{key} must be > 0 on every joint (inf: no limit), got {arr.tolist()}")
    return arr


def _sensor(key: str, sensor, adaptive: bool, law_name: str) -> Sensor:
    if sensor is None:
        return Sensor()
    if not isinstance(sensor, Sensor):
        raise ParameterError(f"{key} must be a fxsmc.Sensor or None, got {type(sensor).__name__}")
    cutoff = sensor.velocity_cutoff_hz
    if cutoff is not None:
        positive(f"{key} velocity_cutoff_hz", cutoff)
        if sensor.velocity != "difference":
            raise ParameterError(f"{key} velocity_cutoff_hz filters the differenced velocity and is not used with "
                                 f"velocity = {sensor.velocity!r}: set velocity = 'difference' or remove it")
    if adaptive and not sensor.is_ideal:
        raise ParameterError(f"{key} is not used by integrator 'dopri5', which runs {law_name} in continuous time "
                             "on the exact state: remove it, or use 'rk4'/'euler'")
    return sensor


#: the torque loop must be resolved by the step: 2πf·dt at most this (RK4's stability interval on
#: the real axis is 2.78, explicit Euler's 2; at 0.5 RK4 follows exp(-2πf t) to 3e-4 a step)
MAX_LAG_STEP = 0.5


def check_actuator(key: str, actuator, adaptive: bool, dt: float, law_name: str) -> Actuator:
    """The actuator of a run at step ``dt`` (None: the ideal one)."""
    if actuator is None:
        return Actuator()
    if not isinstance(actuator, Actuator):
        raise ParameterError(f"{key} must be a fxsmc.Actuator or None, got {type(actuator).__name__}")
    if adaptive and (actuator.delay or actuator.torque_noise):
        raise ParameterError(f"{key} delay and torque_noise act per control period and are not used by integrator "
                             f"'dopri5', which runs {law_name} in continuous time: remove them, or use 'rk4'/'euler'")
    if actuator.lag_rate * dt > MAX_LAG_STEP:
        raise ParameterError(f"{key} bandwidth_hz = {actuator.bandwidth_hz:g} Hz needs a step that resolves the torque "
                             f"loop dτa/dt = 2πf (τc − τa): 2πf·dt <= {MAX_LAG_STEP}, i.e. dt <= "
                             f"{MAX_LAG_STEP / actuator.lag_rate:.3g} s, got dt = {dt:g} s")
    return actuator


# ---------------------------------------------------------------------------------------------
# Scalar and vector checks with the caller's spelling of the name
# ---------------------------------------------------------------------------------------------


def real(key: str, value) -> float:
    """A finite real number (bool and strings are refused: ``True`` is not a step size)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(f"{key} must be a number, got {type(value).__name__} {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(f"{key} must be finite, got {value}")
    return value


def positive(key: str, value) -> float:
    value = real(key, value)
    if not value > 0:
        raise ParameterError(f"{key} must be > 0, got {value:g}")
    return value


def integer(key: str, value, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ParameterError(f"{key} must be an integer >= {lo}, got {type(value).__name__} {value!r}")
    if value < lo:
        raise ParameterError(f"{key} must be an integer >= {lo}, got {value}")
    return int(value)


def vector(key: str, value, n: int, allow_inf: bool = False) -> np.ndarray:
    """A float array of n entries, one per joint, every one finite (or +-inf if allowed)."""
    items = np.ravel(value) if isinstance(value, np.ndarray) else value
    if isinstance(items, (str, bytes)) or not hasattr(items, "__len__"):
        raise ParameterError(f"{key} must be a list of {n} numbers, one per joint, got {type(value).__name__} {value!r}")
    if any(isinstance(v, bool) or not isinstance(v, numbers.Real) for v in items):
        raise ParameterError(f"{key} must be a list of {n} numbers, one per joint, got {_short(value)}")
    arr = np.asarray(items, dtype=float)
    if np.ndim(value) != 1 or arr.shape != (n,):
        raise ParameterError(f"{key} must have {n} entries, one per joint, got {np.size(value)}: {_short(value)}")
    bad = np.isnan(arr) if allow_inf else ~np.isfinite(arr)
    if np.any(bad):
        raise ParameterError(f"{key} must be finite, got {arr.tolist()}")
    return arr


def _short(value) -> str:
    text = repr(value.tolist() if isinstance(value, np.ndarray) else value)
    return text if len(text) <= 80 else text[:77] + "..."
