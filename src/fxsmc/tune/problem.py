"""One tuning problem: a scenario's loop, a law, its fixed parameters and the starts; and the
evaluation of one set of gains on them (one :func:`~fxsmc.simulate_batch`)."""

from __future__ import annotations

import dataclasses
import inspect
from dataclasses import dataclass

import numpy as np

from ..controllers import CONTROLLERS, Controller
from ..simulation import simulate, simulate_batch
from . import objectives as obj


@dataclass(frozen=True)
class Evaluation:
    """One gain set on one set of starts."""

    params: dict
    objectives: dict
    constraints: dict
    message: str = ""

    @property
    def feasible(self) -> bool:
        return obj.feasible(self.constraints)

    def to_dict(self) -> dict:
        return dict(params=self.params, objectives=self.objectives, constraints=self.constraints,
                    feasible=self.feasible, message=self.message)


def law_parameters(controller_table: dict, law: str) -> dict:
    """The scenario's [controller] keys that ``law`` accepts (its fixed parameters).

    For another law than the scenario's, the shared keys (b0, b1, m1, m2, M0, s0, ...) carry over
    and the rest are the law's defaults; SFSMC runs with its boundary layer (Remark 12), as in
    the Section 5 experiment, since its printed sign switching cannot be made smooth by gains.
    """
    fields = {f.name for f in dataclasses.fields(CONTROLLERS[law])} - {"model"}
    own = controller_table.get("type", "fcfsmc") == law
    params = {k: (tuple(v) if isinstance(v, list) else v) for k, v in controller_table.items()
              if k != "type" and k in fields}
    if law == "sfsmc" and not own:
        params.setdefault("switching", "boundary-layer")
    return params


@dataclass(frozen=True)
class Problem:
    """Everything a trial shares: the loop of the scenario and the law's fixed parameters."""

    law: str
    plant: object
    model: object
    reference: object
    disturbance: object
    sensor: object
    run: dict  # simulate's settings, without q0/dq0
    fixed: dict  # the law's parameters that are not tuned
    torque_limit: np.ndarray
    objectives: tuple
    threads: int | None = None
    actuator: object = None  # fxsmc.Actuator of the scenario ([actuator]), None: ideal

    def controller(self, params: dict) -> Controller:
        """The law with ``params`` over the fixed parameters; raises ValueError (ParameterError)
        for a combination outside the paper's ranges."""
        return CONTROLLERS[self.law](model=self.model, **{**self.fixed, **params})

    def settings(self) -> dict:
        """``run`` completed with simulate's defaults."""
        defaults = {k: v.default for k, v in inspect.signature(simulate).parameters.items()}
        return {**defaults, **self.run}

    def own_params(self, names) -> dict:
        """The scenario's own values of the tuned gains (the hand-picked point)."""
        c = CONTROLLERS[self.law](model=self.model, **self.fixed)
        return {k: getattr(c, k) for k in names}

    def evaluate(self, params: dict, starts) -> Evaluation:
        """The law through the scenario's loop from every start; an invalid gain set is
        infeasible (no run)."""
        try:
            controller = self.controller(params)
        except ValueError as exc:
            return Evaluation(dict(params), dict.fromkeys(obj.OBJECTIVES, obj.UNKNOWN), obj.infeasible_constraints(),
                              f"gains rejected: {exc}")
        q0s, dq0s = starts
        batch = simulate_batch(self.plant, controller, self.reference, self.disturbance, q0s=q0s, dq0s=dq0s,
                               sensor=self.sensor, actuator=self.actuator, threads=self.threads, **self.run)
        run = self.settings()
        by = obj.deadline(run["t0"], run["t_final"])
        values = obj.aggregate(batch, by)  # all of them: the held-out tables show every one
        cons = obj.constraints(batch, self.torque_limit, by)
        bad = [str(m) for s, m in zip(batch.status, batch.message) if s != "ok"]
        message = f"{len(bad)} of {batch.runs} runs stopped: {bad[0]}" if bad else ""
        return Evaluation(dict(params), values, cons, message)
