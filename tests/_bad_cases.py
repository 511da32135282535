"""Bad scenario inputs, by family: each is (id, document, what the message must contain).

A document is a dict merged table by table over ``BASE`` (a 100-step run), or raw bytes of a
scenario file. The expected text names the table and key. No fxsmc import here, so the list
also serves to measure the code of any revision.
"""

from __future__ import annotations

NAN, INF = float("nan"), float("inf")

BASE = {"simulation": {"t_final": 0.01, "dt": 1e-4}, "output": {"every": 10}}


def merged(doc: dict) -> dict:
    out = {k: dict(v) for k, v in BASE.items()}
    for table, keys in doc.items():
        if isinstance(keys, dict) and isinstance(out.get(table), dict):
            out[table].update(keys)
        else:
            out[table] = keys
    return out


def _sim(key, values, expect=None):
    return [(f"simulation.{key}={v!r}", {"simulation": {key: v}}, expect or f"[simulation] {key}") for v in values]


CASES: list[tuple[str, object, str]] = [
    # lengths and finiteness of the initial state
    *_sim("q0", [[1.0], [1.0, 2.0, 3.0], [NAN, 1.0], [INF, 0.0], [], [1e300, 1.5]]),
    *_sim("dq0", [[0.0], [0.0, 0.0, 0.0], [NAN, 0.0], [0.0, -INF]]),
    # step and horizon
    *_sim("dt", [NAN, INF, 0.0, -1.0, 0, 1e-300]),
    *_sim("t_final", [NAN, INF, 0.0, -1.0, 1e6]),
    ("dt > t_final", {"simulation": {"t_final": 1e-3, "dt": 1e-2}}, "[simulation] dt"),
    # the fuzzer's: 1 / 5e-324 steps per control period overflowed int() (an internal error)
    ("dt=5e-324 with a control period", {"simulation": {"dt": 5e-324, "control_period": 1.0}}, "[simulation] dt"),
    # control period
    *_sim("control_period", [1.5e-4, 0.0, -1e-3, NAN, INF, 1.0, 1e-5]),
    # saturation
    *_sim("torque_limit", [-1.0, 0.0, [1.0, 2.0, 3.0], NAN, [1.0, -1.0], [1.0, NAN], "x", []]),
    # integrator tolerances and limits
    ("rtol=0 atol=0", {"simulation": {"integrator": "dopri5", "rtol": 0.0, "atol": 0.0}}, "[simulation] rtol"),
    ("rtol=-1", {"simulation": {"integrator": "dopri5", "rtol": -1.0}}, "[simulation] rtol"),
    ("atol=nan", {"simulation": {"integrator": "dopri5", "atol": NAN}}, "[simulation] atol"),
    ("rtol=inf", {"simulation": {"integrator": "dopri5", "rtol": INF}}, "[simulation] rtol"),
    ("max_steps=0", {"simulation": {"integrator": "dopri5", "max_steps": 0}}, "[simulation] max_steps"),
    ("max_steps=-5", {"simulation": {"integrator": "dopri5", "max_steps": -5}}, "[simulation] max_steps"),
    ("max_steps=1.5", {"simulation": {"integrator": "dopri5", "max_steps": 1.5}}, "[simulation] max_steps"),
    *_sim("divergence_limit", [NAN, 0.0, -1.0, INF]),
    *_sim("settling_threshold", [0.0, -1.0, NAN, INF]),
    *_sim("integrator", ["rk45", 5, ""]),
    # arguments an integrator ignores
    ("rtol with rk4", {"simulation": {"integrator": "rk4", "rtol": 1e-6}}, "[simulation] rtol"),
    ("atol with euler", {"simulation": {"integrator": "euler", "atol": 1e-6}}, "[simulation] atol"),
    ("max_steps with rk4", {"simulation": {"max_steps": 10}}, "[simulation] max_steps"),
    ("control_period with dopri5", {"simulation": {"integrator": "dopri5", "control_period": 2e-4}}, "[simulation] control_period"),
    ("sensor with dopri5", {"simulation": {"integrator": "dopri5"}, "sensor": {"encoder_bits": 17}}, "[sensor]"),
    ("discontinuous law with dopri5", {"simulation": {"integrator": "dopri5"}, "controller": {"s0": 0.0}}, "[simulation] integrator"),
    # memory of the stored trajectory
    ("every=1, 1e9 samples", {"simulation": {"t_final": 1e4, "dt": 1e-5}, "output": {"every": 1}}, "[output] every"),
    ("dt=1e-12", {"simulation": {"t_final": 1.0, "dt": 1e-12}}, "[simulation] dt"),
    # output
    *[(f"output.every={v!r}", {"output": {"every": v}}, "[output] every") for v in (0, -1, 1.5, "x", True)],
    ("output unknown key", {"output": {"evry": 1}}, "[output] unknown key 'evry'"),
    # reference
    ("reference constant short", {"reference": {"type": "constant", "value": [1.0]}}, "[reference] value"),
    ("reference constant long", {"reference": {"type": "constant", "value": [1.0, 2.0, 3.0]}}, "[reference] value"),
    ("reference constant nan", {"reference": {"type": "constant", "value": [NAN, 1.0]}}, "[reference] value"),
    ("reference constant inf", {"reference": {"type": "constant", "value": [INF, 1.0]}}, "[reference] value"),
    ("reference constant strings", {"reference": {"type": "constant", "value": ["a", 1.0]}}, "[reference] value"),
    ("reference constant no value", {"reference": {"type": "constant"}}, "[reference] value"),
    ("reference value with paper", {"reference": {"type": "paper", "value": [1.0, 1.0]}}, "[reference] unknown key 'value'"),
    ("reference type int", {"reference": {"type": 3}}, "[reference] type"),
    ("reference type unknown", {"reference": {"type": "chirp"}}, "[reference] type"),
    ("reference sine without offset", {"reference": {"type": "sine"}}, "[reference] offset is required"),
    # disturbance
    ("disturbance type", {"disturbance": {"type": "white"}}, "[disturbance] type"),
    ("disturbance frequency", {"disturbance": {"type": "paper", "frequency": "100"}}, "[disturbance] frequency"),
    ("disturbance frequency number", {"disturbance": {"type": "paper", "frequency": 200}}, "[disturbance] frequency"),
    ("disturbance frequency with none", {"disturbance": {"type": "none", "frequency": "200"}}, "[disturbance] unknown key 'frequency'"),
    # controller
    *[(f"controller.p={v!r}", {"controller": {"p": v}}, "[controller] p") for v in (NAN, INF, 0.0, 1.0, -0.5, "half", True)],
    ("controller.delta=1e-200", {"controller": {"delta": 1e-200}}, "[controller] delta"),
    ("controller.delta=nan", {"controller": {"delta": NAN}}, "[controller] delta"),
    ("controller.delta=2", {"controller": {"delta": 2.0}}, "[controller] delta"),
    ("controller.K0 length 3", {"controller": {"K0": [1.0, 2.0, 3.0]}}, "[controller] K0"),
    ("controller.K0 nested", {"controller": {"K0": [[1.0, 0.0], [0.0, 1.0]]}}, "[controller] K0"),
    ("controller.K0 negative", {"controller": {"K0": -1.0}}, "[controller] K0"),
    ("controller.K0 nan", {"controller": {"K0": [NAN, 1.0]}}, "[controller] K0"),
    ("controller.K1 empty", {"controller": {"K1": []}}, "[controller] K1"),
    ("controller.k=inf", {"controller": {"k": INF}}, "[controller] k"),
    ("controller.r=1", {"controller": {"r": 1.0}}, "[controller] r"),
    ("controller.q=nan", {"controller": {"q": NAN}}, "[controller] q"),
    ("controller.s0=nan", {"controller": {"s0": NAN}}, "[controller] s0"),
    ("controller.s0=-1", {"controller": {"s0": -1.0}}, "[controller] s0"),
    ("controller.b0=-1", {"controller": {"b0": -1.0}}, "[controller] b0"),
    ("controller m1 > m2", {"controller": {"m1": 0.5, "m2": 0.2}}, "[controller] m1"),
    ("controller m1=m2", {"controller": {"m1": 0.2, "m2": 0.2}}, "[controller] m1"),
    ("controller.M0", {"controller": {"M0": "diagonal"}}, "[controller] M0"),
    ("controller.M0 int", {"controller": {"M0": 1}}, "[controller] M0"),
    ("controller type markup", {"controller": {"type": "[bold]fcfsmc"}}, "[controller] type"),
    ("controller type closing markup", {"controller": {"type": "[/red]"}}, "[controller] type"),
    ("controller M0 closing markup", {"controller": {"M0": "[/red]x"}}, "[controller] M0"),
    ("controller type list", {"controller": {"type": ["fcfsmc"]}}, "[controller] type"),
    ("controller unknown key", {"controller": {"pp": 0.5}}, "[controller] unknown key 'pp'"),
    ("controller key of another law", {"controller": {"type": "sfsmc", "delta": 0.1}}, "[controller] unknown key 'delta'"),
    ("sfsmc delta2", {"controller": {"type": "sfsmc", "delta2": 0.5}}, "[controller] delta2"),
    ("sfsmc switching", {"controller": {"type": "sfsmc", "switching": "[/]"}}, "[controller] switching"),
    ("sfsmc K3 bool list", {"controller": {"type": "sfsmc", "K3": [True, 1.0]}}, "[controller] K3"),
    ("nftsmc Gamma2", {"controller": {"type": "nftsmc", "Gamma2": 2.5}}, "[controller] Gamma2"),
    ("nftsmc Gamma1 < Gamma2", {"controller": {"type": "nftsmc", "Gamma1": 1.2, "Gamma2": 1.5}}, "[controller] Gamma1"),
    ("nftsmc M1 nan", {"controller": {"type": "nftsmc", "M1": NAN}}, "[controller] M1"),
    ("pd kp length", {"controller": {"type": "pd-gravity", "kp": [1.0, 2.0, 3.0]}}, "[controller] kp"),
    ("pd kd zero", {"controller": {"type": "pd-gravity", "kd": 0.0}}, "[controller] kd"),
    ("pd sign", {"controller": {"type": "pd-gravity", "sign": "negative"}}, "[controller] sign"),
    ("open-loop torque nan", {"controller": {"type": "open-loop", "torque": NAN}}, "[controller] torque"),
    ("open-loop torque length", {"controller": {"type": "open-loop", "torque": [1.0, 2.0, 3.0]}}, "[controller] torque"),
    ("fixed-tsmc delta1", {"controller": {"type": "fixed-tsmc", "delta1": 0.0}}, "[controller] delta1"),
    ("fixed-tsmc include_b1 int", {"controller": {"type": "fixed-tsmc", "include_b1": 1}}, "[controller] include_b1"),
    ("controller table is a number", {"controller": 5}, "controller"),
    # plant
    ("plant model markup", {"plant": {"model": "[/red]"}}, "[plant] model"),
    ("plant model unknown", {"plant": {"model": "ur5"}}, "[plant] model"),
    ("plant true m1=0", {"plant": {"true": {"m1": 0.0}}}, "[plant.true] m1"),
    ("plant true m2=nan", {"plant": {"true": {"m2": NAN}}}, "[plant.true] m2"),
    ("plant true l1=-1", {"plant": {"true": {"l1": -1.0}}}, "[plant.true] l1"),
    ("plant true I1=-1", {"plant": {"true": {"I1": -1.0}}}, "[plant.true] I1"),
    ("plant true g=inf", {"plant": {"true": {"g": INF}}}, "[plant.true] g"),
    ("plant nominal l2 string", {"plant": {"nominal": {"l2": "long"}}}, "[plant.nominal] l2"),
    ("plant true is a number", {"plant": {"true": 5}}, "[plant] true"),
    ("plant unknown key", {"plant": {"mass": 1.0}}, "[plant] unknown key 'mass'"),
    # sensor
    *[(f"sensor.encoder_bits={v!r}", {"sensor": {"encoder_bits": v}}, "[sensor] encoder_bits") for v in (0, 100, 1.5, -3)],
    ("sensor velocity", {"sensor": {"velocity": "estimated"}}, "[sensor] velocity"),
    *[(f"sensor.velocity_cutoff_hz={v!r}", {"sensor": {"velocity": "difference", "velocity_cutoff_hz": v}},
       "[sensor] velocity_cutoff_hz") for v in (0.0, -1.0, NAN, INF)],
    ("sensor cutoff without difference", {"sensor": {"velocity_cutoff_hz": 50.0}}, "[sensor] velocity_cutoff_hz"),
    # document level
    ("unknown table", {"outputs": {}}, "unknown table [outputs]"),
    ("table is a number", {"simulation": 5}, "simulation"),
    ("simulation unknown key", {"simulation": {"tfinal": 5.0}}, "[simulation] unknown key 'tfinal'"),
    ("TOML syntax", b"[simulation\nt_final = 1\n", "line 1"),
    ("TOML bad value", b"[simulation]\nt_final = 0.01\ndt = \n", "line 3"),
    ("TOML duplicate key", b"[simulation]\ndt = 1e-4\ndt = 1e-4\n", "line 3"),
    ("not UTF-8", b"[simulation]\nt_final = 0.01 # \xff\xfe\n", "byte 30 (line 2)"),
    ("Latin-1 comment", b"# r\xe9glage\n[simulation]\nt_final = 0.01\n", "UTF-8"),
    ("binary", bytes(range(256)), "UTF-8"),
    ("NUL bytes", b"\x00\x00\x00", "line 1"),
]

#: valid but extreme inputs: no traceback, exit 0 or 1, and exit 0 only with finite results
STRESS: list[tuple[str, dict]] = [
    ("controller.k=1e300", {"controller": {"k": 1e300}}),
    ("controller.q=1e300", {"controller": {"q": 1e300}}),
    ("controller.K0=1e300", {"controller": {"K0": 1e300}}),
    ("plant true m1=1e300", {"plant": {"true": {"m1": 1e300}}}),
    ("plant true m1=1e-300", {"plant": {"true": {"m1": 1e-300}}}),
    ("q0 near the divergence limit", {"simulation": {"q0": [9e5, 1.5], "divergence_limit": 1e6}}),
    ("divergence_limit tiny", {"simulation": {"divergence_limit": 1.6}}),
    ("pd printed sign", {"controller": {"type": "pd-gravity", "sign": "printed"}, "simulation": {"divergence_limit": 10.0}}),
    ("torque_limit tiny", {"simulation": {"torque_limit": 1e-300}}),
    ("torque_limit inf", {"simulation": {"torque_limit": INF}}),
    ("delta at its minimum", {"controller": {"delta": 1e-100}}),
    ("fixed-tsmc delta1 tiny", {"controller": {"type": "fixed-tsmc", "delta1": 1e-300}}),
    ("dopri5 max_steps=1", {"simulation": {"integrator": "dopri5", "max_steps": 1}}),
]
