"""The loop as declared blocks (fxsmc.simulation.blocks): the declaration is what every engine
runs, and a new block is its own kernel plus one registry line."""

import numpy as np
import pytest

from fxsmc import FCFSMC, Sensor, TwoLinkArm, paper_reference
from fxsmc._kinds import STATUS_LAW_FAILED, STATUS_TORQUE_NONFINITE
from fxsmc.plugins import IN
from fxsmc.simulation import _loop, blocks
from fxsmc.simulation._system import HELD, new_workspace
from fxsmc.simulation.simulate import prepare_run

HD = HELD.index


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
