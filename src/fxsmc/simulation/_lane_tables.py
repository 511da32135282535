"""The declared data of the lane engines (8 runs side by side, quantity k of lane l at
``T[k * LANES + l]``): the two-link arm's lane table, the law's scalars and gains as named tuples
(passed to the compiled engines as arguments: registers in the lane loops, no loads that need
alias checks against the stores into the tables), and the contexts through which the blocks'
lane forms (:class:`.blocks.LaneForm`) reach an engine's tables."""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from .._layout import Block, Blocks, Layout
from ._lane_stages import LANES

#: the arm parameters of eq. (68), in the order plants.two_link_kernel takes them
ARM = Layout("l1", "l2", "m1", "m2", "I1", "I2", "g")
#: the law's scalars as the lanes read them (:func:`law_scalars` packs them)
LANE_LAW = Layout("fcfsm", "p", "q", "delta", "r", "l1", "l2", "l3", "gamma", "s0", "M0_scalar", "k", "b0", "b1", "b2",
                  "half", "chord")
LW = LANE_LAW.index
#: the law's scalars, by name (the compiled lanes read ``law.delta``, ...)
LaneLaw = namedtuple("LaneLaw", LANE_LAW.names)
#: the two-link law's gains K0, K1, K2 of joints 1 and 2, by name
ARM_GAINS = Layout("K0_1", "K0_2", "K1_1", "K1_2", "K2_1", "K2_2")
ArmGains = namedtuple("ArmGains", ARM_GAINS.names)
#: the law's nominal arm (eq. 11), by name
ArmModel = namedtuple("ArmModel", ARM.names)

#: the two-link engine's lane table: one array, its rows at compile-time offsets (``AT.x``, ...),
#: so LLVM sees that rows do not overlap and needs no run-time alias checks; the metrics
#: accumulator (fxsmc.metrics' layout) follows from row ``ARM_TABLE.size`` on
ARM_TABLE = Blocks(
    Block("arm", ARM.size, "the run's true arm, in the order of ARM"),
    Block("x", 4, "the state q1, q2, q̇1, q̇2 (one row group of ._lane_stages)"),
    Block("tau", 2, "the saturated command, held: what the metrics see"),
    Block("tau_in", 2, "the actuator's output: what the plant receives"),
    Block("cmd", 2, "the law's command"),
    Block("stage", 4, "the stage state"),
    Block("k", 16, "the stage slopes, 4 stages of 4 rows"),
    Block("ok", 1, "1.0 while M(q) stayed positive definite"),
    Block("stop", 1, "the status that stops this lane, set by a block of the control instant (0: none)"),
)
AT = ARM_TABLE.index

#: what a block's lane form of the two-link engine reads: the lane table Z, the reference's
#: buffer and signal, the law (nominal arm, scalars, gains; ``half``: p = 0.5, q = 1.5; ``fcfsm``:
#: the surface (25)) and the torque limits
ArmLanes = namedtuple("ArmLanes", "Z ref ref_kind ref_par nom law gains tau_max half fcfsm")
#: what a block's lane form of the robot engine reads: the state X, the model terms' lane table Zt
#: (rows tt) and kernel kt, the reference, the law (scalars, gains (3, n), M0_scalar, its scratch
#: table LAW and acc), the command, held and actuator rows (n each) and a stop code per lane
RobotLanes = namedtuple("RobotLanes", "X Zt tt kt ref ref_kind ref_par law gains m0s half fcfsm LAW acc CMD HELD TAU_IN "
                                      "tau_max stop")


def law_scalars(controller) -> LaneLaw:
    """The law's scalars (:data:`LANE_LAW`) from its public values."""
    v = controller.parameter_values()
    half = v["p"] == 0.5 and v["q"] == 1.5
    chord = v["delta"] ** (v["p"] - 1.0)  # delta1^(p-1) of eq. (26), as functions._fixed_tsm computes it
    return LaneLaw(*LANE_LAW.pack(fcfsm=1.0 if v["surface"] == 1.0 else 0.0, p=v["p"], q=v["q"], delta=v["delta"],
                                  r=v["r"], l1=v["l1"], l2=v["l2"], l3=v["l3"], gamma=v["gamma"], s0=v["s0"],
                                  M0_scalar=v["M0_scalar"], k=v["k"], b0=v["b0"], b1=v["b1"], b2=v["b2"],
                                  half=1.0 if half else 0.0, chord=chord).tolist())


def arm_gains(G: np.ndarray) -> ArmGains:
    """The two-link gains (:data:`ARM_GAINS`) from the (3, 2) array of K0, K1, K2."""
    return ArmGains(*ARM_GAINS.pack({f"K{a}_{i + 1}": G[a, i] for a in range(3) for i in range(2)}).tolist())


def arm_model(model) -> ArmModel:
    """The nominal arm (:data:`ARM`) of the law's model."""
    return ArmModel(*(float(getattr(model, k)) for k in ARM.names))


__all__ = ["LANES", "ARM", "ARM_TABLE", "AT", "LANE_LAW", "LW", "LaneLaw", "ArmGains", "ArmModel", "ArmLanes",
           "RobotLanes", "law_scalars", "arm_gains", "arm_model"]
