"""The loop as declared blocks (fxsmc.simulation.blocks): the declaration is what every engine
runs, and a new block is its own kernel plus one registry line."""

import numpy as np
import pytest
from numba import njit

from fxsmc import FCFSMC, Actuator, Sensor, TwoLinkArm, paper_reference, simulate
from fxsmc._kinds import STATUS_LAW_FAILED, STATUS_OK, STATUS_TORQUE_NONFINITE
from fxsmc.plugins import IN
from fxsmc.simulation import _loop, blocks
from fxsmc.simulation._system import HELD, new_workspace
from fxsmc.simulation.simulate import prepare_run

HD = HELD.index
OFFSET = np.array([0.25, -0.5])


@njit(_nrt=False, inline="always")
def torque_offset(sys_, cfg, k, j, t, q, dq, ws):
    """A trivial block: a constant torque added to the actuator's input."""
    for i in range(ws.held.shape[1]):
        ws.held[HD.tau_in, i] += OFFSET[i]
    return STATUS_OK


def _prepared(**kw):
    run = prepare_run(TwoLinkArm.paper_true(), FCFSMC(s0=0.05), paper_reference(), q0=[1.0, 1.5], t_final=0.1,
                      dt=1e-4, control_period=1e-3, **kw)
    return run, new_workspace(2, 1, 1, run.cfg.delay)


def test_the_loops_run_the_declared_instant_in_its_order():
    assert blocks.CONTROL_INSTANT == ("measure", "reference", "law", "saturate", "actuate")
    assert set(blocks.CONTROL_INSTANT) <= set(blocks.BLOCKS)
    for continuous, fn in ((False, _loop._instant), (True, _loop._instant_continuous)):
        calls = [line.split("=")[1].split("(")[0].strip() for line in fn.py_func.__doc__.splitlines()
                 if "status = block_" in line]
        assert calls == [f"block_{b}" for b in blocks.CONTROL_INSTANT]
        for b in blocks.CONTROL_INSTANT:
            block = blocks.BLOCKS[b]
            assert fn.py_func.__globals__[f"block_{b}"] is (block.continuous if continuous else block.kernel)


def test_the_c_instant_is_emitted_in_block_order():
    c = blocks.CContext(t=_Lit(), prefix="fx", macro="FX", sensor=Sensor(encoder_bits=17, velocity="difference"),
                        reference=paper_reference(), disturbance=None, has_disturbance=False, dt=1e-4, period=1e-3,
                        ctrl_every=10, delay=1, torque_noise=0.0, lag=0.0)
    text = blocks.c_instant(c)
    where = [text.index(s) for s in ("measure(k, j", "reference(t, qd", "fx_control(", "line[j % (DELAY + 1)]")]
    assert where == sorted(where)


class _Lit:
    def lit(self, v):
        return repr(float(v))


def test_a_new_block_is_one_registry_line_and_the_instant_runs_it():
    """A scratch registry: the package's blocks plus a constant torque offset after the actuator.
    The instant generated from it runs every declared block as the package's does, then the new
    one: the actuator's input carries the offset exactly, nothing else changes."""
    scratch = dict(blocks.BLOCKS)
    blocks.register(blocks.Block("torque_offset", torque_offset, None, None, lambda c: ["/* offset */"]), scratch)
    order = (*blocks.CONTROL_INSTANT, "torque_offset")
    instant = blocks.control_instant(order, scratch, inline=False)
    with pytest.raises(ValueError, match="registered already"):
        blocks.register(blocks.Block("torque_offset", torque_offset), scratch)
    assert "torque_offset" not in blocks.BLOCKS  # the package's registry is untouched
    run, ws_pkg = _prepared(sensor=Sensor(encoder_bits=14, noise_q=1e-4, seed=2), actuator=Actuator(torque_noise=0.1))
    _, ws_new = _prepared(sensor=Sensor(encoder_bits=14, noise_q=1e-4, seed=2), actuator=Actuator(torque_noise=0.1))
    q, dq = np.array([1.0, 1.5]), np.array([0.2, -0.1])
    for j in range(5):
        t = j * 1e-3
        assert _loop.control_instant_call(run.system, run.cfg, 10 * j, j, t, q, dq, ws_pkg) == STATUS_OK
        assert instant(run.system, run.cfg, 10 * j, j, t, q, dq, ws_new) == STATUS_OK
        assert np.array_equal(ws_new.x_law, ws_pkg.x_law) and np.array_equal(ws_new.y_law, ws_pkg.y_law)
        assert np.array_equal(ws_new.held[HD.tau], ws_pkg.held[HD.tau])
        assert np.array_equal(ws_new.held[HD.tau_in], ws_pkg.held[HD.tau_in] + OFFSET)
        q = q + 1e-3 * dq
    # and the C instant of the scratch declaration has the new block's statement last
    c = blocks.CContext(t=_Lit(), prefix="fx", macro="FX", sensor=None, reference=paper_reference(), disturbance=None,
                        has_disturbance=False, dt=1e-4, period=1e-3, ctrl_every=10, delay=0, torque_noise=0.0, lag=0.0)
    assert blocks.c_instant(c, order, scratch).rstrip().endswith("/* offset */")


def test_a_failing_block_stops_the_instant_before_the_next():
    run, ws = _prepared()
    ws.held[HD.tau_in] = 3.0
    q = np.array([np.nan, 1.5])
    code = _loop.control_instant_call(run.system, run.cfg, 0, 0, 0.0, q, np.zeros(2), ws)
    assert code in (STATUS_LAW_FAILED, STATUS_TORQUE_NONFINITE)
    assert np.isnan(ws.x_law[IN.q, 0]) and np.isfinite(ws.x_law[IN.q_d]).all()  # the sensor and reference ran
    assert np.all(ws.held[HD.tau_in] == 3.0)  # the actuator did not


def test_unknown_blocks_are_named():
    with pytest.raises(ValueError, match="unknown block.*observer"):
        blocks.control_instant(("measure", "observer"))


# the scratch block both scripts below register: a constant torque offset after the actuator
_OFFSET_BLOCK = '''
from numba import njit

from fxsmc._kinds import STATUS_OK
from fxsmc.simulation._system import HELD

TAU_IN = HELD.index.tau_in


@njit(_nrt=False, inline="always")
def torque_offset(sys_, cfg, k, j, t, q, dq, ws):
    ws.held[TAU_IN, 0] += 0.5
    ws.held[TAU_IN, 1] -= 0.25
    return STATUS_OK
'''

_ADDED_BLOCK = '''
import sys

import numpy as np

from fxsmc import TwoLinkArm, simulate
from fxsmc.controllers import OpenLoop
from fxsmc.simulation import _loop, blocks
''' + _OFFSET_BLOCK + '''


blocks.register(blocks.Block("torque_offset", torque_offset, torque_offset))  # the registry line
# what importing _loop does once blocks.py declares the block, before anything is compiled
_loop._instant = blocks.control_instant((*blocks.CONTROL_INSTANT, "torque_offset"))
r = simulate(TwoLinkArm.paper_true(), OpenLoop(torque=[1.0, 2.0]), q0=[1.0, 1.5], t_final=0.05, dt=1e-4)
np.save(sys.argv[1], np.stack([r.q, r.tau]))
'''


@pytest.mark.slow
def test_the_compiled_loop_runs_a_block_added_to_the_declaration(tmp_path):
    """A new block in a fresh process with its own empty compiled cache (the loop is compiled
    against the declaration, so a new block takes one compile, as an edit of blocks.py does): the
    loop runs it after the actuator, the plant receives the command plus the offset, bitwise the
    run of a law that commands that sum, and the metrics still see the law's command."""
    import os
    import subprocess
    import sys

    script, out = tmp_path / "added_block.py", tmp_path / "run.npy"
    script.write_text(_ADDED_BLOCK)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}  # never the package's cache
    subprocess.run([sys.executable, str(script), str(out)], env=env, check=True, timeout=900)
    q, tau = np.load(out)
    from fxsmc.controllers import OpenLoop

    same_torque = simulate(TwoLinkArm.paper_true(), OpenLoop(torque=[1.5, 1.75]), q0=[1.0, 1.5], t_final=0.05, dt=1e-4)
    assert np.array_equal(q, same_torque.q)
    assert np.all(tau == [1.0, 2.0])  # the held command, before the new block


# -- the lanes (simulation._lanes, simulation._robot_lanes): built from the same declaration

def test_the_lane_engines_run_the_declared_instant_in_its_order():
    from fxsmc.simulation import _lanes, _robot_lanes

    for engine, fn in (("two-link", _lanes._instant), ("robot", _robot_lanes._instant)):
        calls = [line.split("=")[1].split("(")[0].strip() for line in fn.py_func.__doc__.splitlines()
                 if "status = block_" in line]
        assert calls == [f"block_{b}" for b in blocks.CONTROL_INSTANT]
        for b in blocks.CONTROL_INSTANT:
            assert fn.py_func.__globals__[f"block_{b}"] is blocks.BLOCKS[b].lanes.kernels[engine]


def test_a_block_without_a_lane_form_sends_the_batch_to_the_generic_engine():
    """lanes_refusal (what batch._lanes_do_not_apply reads) names a block with no lane form, and
    the settings a lane form refuses, with the messages the batch gives."""
    scratch = dict(blocks.BLOCKS)
    blocks.register(blocks.Block("torque_offset", torque_offset), scratch)
    order = (*blocks.CONTROL_INSTANT, "torque_offset")
    run, _ = _prepared()
    assert blocks.lanes_refusal("two-link", FCFSMC(), run) == ""
    assert "torque_offset" in blocks.lanes_refusal("two-link", FCFSMC(), run, order, scratch)
    with pytest.raises(ValueError, match="no lane form"):
        blocks.lane_instant("two-link", order, scratch)
    noisy, _ = _prepared(sensor=Sensor(encoder_bits=14), actuator=Actuator(delay=1))
    assert blocks.lanes_refusal("robot", FCFSMC(), noisy) == ("the sensor is not exact; an actuator block (delay, "
                                                               "bandwidth, torque noise) is on")
    from fxsmc import NFTSMC

    assert blocks.lanes_refusal("two-link", NFTSMC(), run) == "the law is not FCFSMC or Fixed TSMC"


_ADDED_LANE_BLOCK = '''
import sys

import numpy as np

from fxsmc import FCFSMC, TwoLinkArm, paper_reference, simulate_batch
from fxsmc.simulation import _lanes, _loop, blocks
from fxsmc.simulation._lane_tables import AT, LANES
''' + _OFFSET_BLOCK + '''


@njit(_nrt=False, inline="always")
def torque_offset_lanes(ctx, k, j, t):
    Z = ctx.Z
    for l in range(LANES):
        Z[(AT.tau_in + 0) * LANES + l] += 0.5
        Z[(AT.tau_in + 1) * LANES + l] -= 0.25
    return STATUS_OK


scratch = dict(blocks.BLOCKS)
blocks.register(blocks.Block("torque_offset", torque_offset, torque_offset,
                             lanes=blocks.LaneForm({"two-link": torque_offset_lanes})), scratch)
order = (*blocks.CONTROL_INSTANT, "torque_offset")
# what importing the engines does once blocks.py declares the block, before anything is compiled
_loop._instant = blocks.control_instant(order, scratch)
_lanes._instant = blocks.lane_instant("two-link", order, scratch)
q0s = np.random.default_rng(2).uniform(-1.5, 1.5, (11, 2))
kw = dict(q0s=q0s, t_final=0.2, dt=1e-4, settling_threshold=1e-2)
lanes = simulate_batch(TwoLinkArm.paper_true(), FCFSMC(), paper_reference(), threads=1, **kw)
generic = simulate_batch(TwoLinkArm.paper_true(), FCFSMC(), paper_reference(), fast=False, **kw)
assert lanes.info["path"] == "lanes" and generic.info["path"] == "generic"
names = ("settling_time", "torque_min", "torque_max", "total_variation", "mae", "energy_sum", "chattering")
np.savez(sys.argv[1], **{f"lanes_{k}": getattr(lanes, k) for k in names}, **{f"generic_{k}": getattr(generic, k) for k in names})
'''


@pytest.mark.slow
def test_the_lanes_run_a_block_added_to_the_declaration(tmp_path):
    """A new block with a lane form, in a scratch registry, in a fresh process with its own empty
    compiled cache: the two-link lanes run it after the actuator; the plant receives the command
    plus the offset, bitwise the lanes' run with that offset as a constant disturbance (the metrics
    still see the law's command), and within rounding of the generic batch with the same block."""
    import os
    import subprocess
    import sys

    from fxsmc import simulate_batch
    from fxsmc.disturbances import constant_disturbance

    script, out = tmp_path / "added_lane_block.py", tmp_path / "runs.npz"
    script.write_text(_ADDED_LANE_BLOCK)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}  # never the package's cache
    subprocess.run([sys.executable, str(script), str(out)], env=env, check=True, timeout=1500)
    got = np.load(out)
    q0s = np.random.default_rng(2).uniform(-1.5, 1.5, (11, 2))
    same = simulate_batch(TwoLinkArm.paper_true(), FCFSMC(), paper_reference(), constant_disturbance([0.5, -0.25]),
                          q0s=q0s, t_final=0.2, dt=1e-4, settling_threshold=1e-2, threads=1)
    assert same.info["path"] == "lanes"
    for name in ("settling_time", "torque_min", "torque_max", "total_variation", "mae", "energy_sum", "chattering"):
        assert np.array_equal(got[f"lanes_{name}"], getattr(same, name), equal_nan=True), name
    assert np.array_equal(got["lanes_settling_time"], got["generic_settling_time"], equal_nan=True)
    for name in ("torque_min", "torque_max", "total_variation", "mae", "energy_sum"):
        np.testing.assert_allclose(got[f"lanes_{name}"], got[f"generic_{name}"], rtol=1e-9, atol=0, err_msg=name)
