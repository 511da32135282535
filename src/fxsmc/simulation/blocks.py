"""The closed loop as a declared block diagram, from which every engine is built.

One **control instant** (at each sample of the zero-order hold) runs the blocks of
:data:`CONTROL_INSTANT` in order::

    measure → reference → law → saturate → actuate

each a module ``_block_*.py`` holding the block's compiled kernel, its continuous-time form (the
adaptive DOPRI5 loop evaluates the law inside the right-hand side: no sampled sensor, no per-period
actuator) and its C. Between instants, every integrator **stage** evaluates the right-hand side
of :data:`STAGE` (``_block_stage.py``) with the actuator input held: the disturbance, the true
plant and the torque loop's row.

Built from this declaration: the compiled control instant of :func:`._loop.run_fixed` and its
continuous variant in :func:`._loop.run_dopri5` (:func:`control_instant`); the MuJoCo driver,
which calls the same compiled instant once per control period
(:func:`._loop.control_instant`); and the control instant and stage functions of the exported C
example loop (:func:`c_definitions`, :func:`c_instant`, in the same block order).

A block's kernel has the signature ``block(sys_, cfg, k, j, t, q, dq, ws) -> status``: k the
sample, j the control instant, t the time, q and q̇ the true state; it reads and writes the run's
buffers (:class:`~._system.Workspace`: the law's input and output rows, the held torques and
the sensor memory) and returns ``STATUS_OK`` or the code that stops the run. Adding a block is
its own module plus one :func:`register` line and its name in :data:`CONTROL_INSTANT` (see
docs/hardware.md, "How to add a block").

The instant is generated as source from the declared order (as :mod:`._stages` generates an
integrator's step from its tableau) and inlined into the loops, so it costs what the blocks
written out by hand in the loop did; a block whose status is constant (``STATUS_OK``) leaves no
test behind.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from .._jit import generated_kernel
from .._kinds import STATUS_OK
from . import _block_actuator, _block_law, _block_reference, _block_saturate, _block_sensor, _block_stage


#: the batch engine's lane engines (:mod:`._lanes`: the two-link arm; :mod:`._robot_lanes`: a
#: robot with straight-line lane kernels)
LANE_ENGINES = ("two-link", "robot")


@dataclass(frozen=True)
class LaneForm:
    """A block over 8 lanes (runs side by side), for the lane engines.

    ``kernels``: per lane engine (:data:`LANE_ENGINES`), ``(ctx, k, j, t) -> status``, inlined into
    the engine's lane loop: ``ctx`` is the engine's context (:class:`._lane_tables.ArmLanes`,
    :class:`._lane_tables.RobotLanes`: its lane tables, rows at declared offsets); a status other
    than ``STATUS_OK`` stops every lane, a lane's own stop is its code in the ``stop`` row.
    ``refuses``: ``(controller, prep) -> str``, why the form cannot run a scenario's settings ("":
    it can; None: it runs every setting)."""

    kernels: Mapping[str, Callable]
    refuses: Callable | None = None


@dataclass(frozen=True)
class Block:
    """One block of the control instant.

    ``kernel``: ``(sys_, cfg, k, j, t, q, dq, ws) -> status``, compiled (``inline_kernel``).
    ``continuous``: the block in continuous time (the adaptive loop), or None to leave it out there.
    ``c_definitions``: ``(context) -> str``, the block's C at file scope (None: none).
    ``c_call``: ``(context) -> list of C statements`` inside the C control instant (None: none).
    ``lanes``: the block over 8 lanes (:class:`LaneForm`), or None: a batch with this block in its
    instant runs on the generic engine.
    """

    name: str
    kernel: Callable
    continuous: Callable | None = None
    c_definitions: Callable | None = None
    c_call: Callable | None = None
    lanes: LaneForm | None = None


#: the blocks of a control instant, by name
BLOCKS: dict[str, Block] = {}


def register(block: Block, registry: dict[str, Block] = BLOCKS) -> Block:
    """Add ``block`` to ``registry`` (the package's by default) under its name."""
    if block.name in registry:
        raise ValueError(f"a block named {block.name!r} is registered already")
    registry[block.name] = block
    return block


register(Block("measure", _block_sensor.measure, _block_sensor.measure_continuous, _block_sensor.measure_c,
               _block_sensor.measure_call_c,
               LaneForm({"two-link": _block_sensor.measure_lanes_arm, "robot": _block_sensor.measure_lanes_robot},
                        _block_sensor.measure_lanes_refuses)))
register(Block("reference", _block_reference.reference, _block_reference.reference, _block_reference.reference_c,
               _block_reference.reference_call_c,
               LaneForm({"two-link": _block_reference.reference_lanes, "robot": _block_reference.reference_lanes})))
register(Block("law", _block_law.law, _block_law.law, None, _block_law.law_call_c,
               LaneForm({"two-link": _block_law.law_lanes_arm, "robot": _block_law.law_lanes_robot},
                        _block_law.law_lanes_refuses)))
register(Block("saturate", _block_saturate.saturate, _block_saturate.saturate, None, _block_saturate.saturate_call_c,
               LaneForm({"two-link": _block_saturate.saturate_lanes_arm, "robot": _block_saturate.saturate_lanes_robot})))
register(Block("actuate", _block_actuator.actuate, _block_actuator.actuate_continuous, None,
               _block_actuator.actuate_call_c,
               LaneForm({"two-link": _block_actuator.actuate_lanes_arm, "robot": _block_actuator.actuate_lanes_robot},
                        _block_actuator.actuate_lanes_refuses)))

#: the blocks of one control instant, in the order they run
CONTROL_INSTANT = ("measure", "reference", "law", "saturate", "actuate")

#: the stage right-hand side, in the order its C is defined: the disturbance τ_d(t), the true
#: plant's q̈ under τ + τ_d, the torque loop's row (compiled: :mod:`._block_stage`)
STAGE = (("disturbance", _block_stage.disturbance_c), ("plant", _block_stage.plant_accel_c),
         ("torque_loop", _block_stage.slopes_c))
#: the compiled stage right-hand sides, without and with the torque loop's row
STAGE_SLOPES = _block_stage.slopes_ideal
STAGE_SLOPES_TORQUE_LOOP = _block_stage.slopes_torque_loop


def _sequence_source(name: str, arguments: str, blocks) -> str:
    """Python source of ``name(arguments)`` calling ``block_<b>(arguments)`` for each of ``blocks``
    in order, returning the first status that is not ``STATUS_OK``."""
    lines = [f"def {name}({arguments}):"]
    for block in blocks:
        lines += [f"    status = block_{block}({arguments})",
                  "    if status != STATUS_OK:",
                  "        return status"]
    lines.append("    return STATUS_OK")
    return "\n".join(lines) + "\n"


def _check_known(order, registry: dict[str, Block]) -> None:
    unknown = [b for b in order if b not in registry]
    if unknown:
        raise ValueError(f"unknown block(s) {unknown}; registered: {sorted(registry)}")


def instant_source(order=CONTROL_INSTANT, registry: dict[str, Block] | None = None, continuous: bool = False,
                   name: str = "control_instant") -> str:
    """Python source of the control instant running ``order``'s blocks (from ``registry``)."""
    registry = BLOCKS if registry is None else registry
    blocks = [b for b in order if not (continuous and registry[b].continuous is None)]
    return _sequence_source(name, "sys_, cfg, k, j, t, q, dq, ws", blocks)


def control_instant(order=CONTROL_INSTANT, registry: dict[str, Block] | None = None, continuous: bool = False,
                    inline: bool = True):
    """The compiled control instant of ``order`` (``continuous``: each block's continuous form);
    ``inline`` inlines it into its caller at Numba's level, else it is a call."""
    registry = BLOCKS if registry is None else registry
    _check_known(order, registry)
    name = "control_instant_continuous" if continuous else "control_instant"
    source = instant_source(order, registry, continuous, name)
    namespace = {"STATUS_OK": STATUS_OK}
    namespace.update({f"block_{b}": (registry[b].continuous if continuous else registry[b].kernel)
                      for b in order if not (continuous and registry[b].continuous is None)})
    return generated_kernel(source, name, namespace, "fxsmc.simulation.blocks", f"The control instant of blocks {order}",
                            inline)


def lane_instant_source(order=CONTROL_INSTANT, name: str = "lane_instant") -> str:
    """Python source of the control instant of ``order``'s blocks over 8 lanes."""
    return _sequence_source(name, "ctx, k, j, t", order)


def lanes_missing(engine: str, order=CONTROL_INSTANT, registry: dict[str, Block] | None = None) -> str:
    """Why ``engine`` cannot run ``order``'s blocks at all ("" if every block has its lane form)."""
    registry = BLOCKS if registry is None else registry
    missing = [b for b in order if registry[b].lanes is None or engine not in registry[b].lanes.kernels]
    return f"the block(s) {', '.join(missing)} have no lane form for the {engine} lanes" if missing else ""


def lanes_refusal(engine: str, controller, prep, order=CONTROL_INSTANT, registry: dict[str, Block] | None = None) -> str:
    """Why the lanes of ``engine`` cannot run this scenario's blocks ("" if they can): a block with
    no lane form, or the settings a lane form refuses, in block order."""
    registry = BLOCKS if registry is None else registry
    missing = lanes_missing(engine, order, registry)
    if missing:
        return missing
    why = [registry[b].lanes.refuses(controller, prep) for b in order if registry[b].lanes.refuses is not None]
    return "; ".join(w for w in why if w)


def lane_instant(engine: str, order=CONTROL_INSTANT, registry: dict[str, Block] | None = None):
    """The compiled control instant of ``order`` over 8 lanes of ``engine`` (each block's lane
    form), inlined into the engine's loop as :func:`control_instant` is into the generic one."""
    registry = BLOCKS if registry is None else registry
    _check_known(order, registry)
    missing = lanes_missing(engine, order, registry)
    if missing:
        raise ValueError(missing)
    name = "lane_instant"
    namespace = {"STATUS_OK": STATUS_OK}
    namespace.update({f"block_{b}": registry[b].lanes.kernels[engine] for b in order})
    return generated_kernel(lane_instant_source(order, name), name, namespace, "fxsmc.simulation.blocks",
                            f"The control instant of blocks {order} over the {engine} lanes", True)


@dataclass(frozen=True)
class CContext:
    """What the blocks' C emitters read: the scenario's blocks and run settings, and the targets
    (``t``: the plant's double precision; ``prefix``, ``macro``: the exported law's names)."""

    t: object
    prefix: str
    macro: str
    sensor: object
    reference: object
    disturbance: object
    has_disturbance: bool
    dt: float
    period: float
    ctrl_every: int
    delay: int
    torque_noise: float
    lag: float


def c_definitions(c: CContext, order=CONTROL_INSTANT, registry: dict[str, Block] | None = None) -> str:
    """The C at file scope of the instant's blocks, in block order, then of the stage's."""
    registry = BLOCKS if registry is None else registry
    parts = [registry[b].c_definitions(c) for b in order if registry[b].c_definitions is not None]
    parts += [emit(c) for _, emit in STAGE]
    return "\n\n".join(parts)


def c_instant(c: CContext, order=CONTROL_INSTANT, registry: dict[str, Block] | None = None,
              indent: str = " " * 12) -> str:
    """The C statements of one control instant (inside the sample loop of ``main``), in block order."""
    registry = BLOCKS if registry is None else registry
    lines = []
    for b in order:
        if registry[b].c_call is not None:
            lines += registry[b].c_call(c)
    return "\n".join(indent + line for line in lines)
