"""The law block of a control instant: the nominal model's terms and the control law (eqs. 30-35,
or any registered or plugged-in law, called through its function pointer) on the law's input
rows, into ws.y_law; and its call in C (the law itself is exported by :mod:`fxsmc.export`)."""

from __future__ import annotations

import functools

from .._jit import bound_kernel, inline_kernel, inlined, kernel
from .._kinds import STATUS_LAW_FAILED, STATUS_OK
from ..plants._dispatch import TERMS_FORMS, plant_terms, terms_form
from ..plugins import IN, SPLIT_A, SPLIT_B, SPLIT_YA, SPLIT_YB
from ._lane_law import arm_law as law_lanes_arm  # noqa: F401 (the block's lane forms, registered in blocks.py)
from ._lane_law import robot_law as law_lanes_robot  # noqa: F401


@kernel
def split_law(sys_, t, ws):
    """The law in two parts around the model's terms (plugins.LawFunctions): a robot's
    M0 q̈_d + C0 q̇ + G0 and M0 v of eqs. (31)-(32) by two RNEA passes, M0 not formed. Out of
    line: one copy for the loop's three control sites."""
    law, model, x, W = sys_.law, sys_.model, ws.x_law, ws.W
    if law.begin(law.par, law.gains, law.state, t, x, ws.M0, ws.y_law, W) != STATUS_OK:
        return STATUS_LAW_FAILED
    model.model_terms(model.par, x[IN.q], x[IN.dq], W[SPLIT_A], W[SPLIT_B], W[SPLIT_YA], W[SPLIT_YB], ws.model_work)
    return law.finish(law.par, law.gains, law.state, t, x, ws.M0, ws.y_law, W)


@inline_kernel
def law_whole(sys_, cfg, k, j, t, q, dq, ws):
    """The block with the whole law: the nominal model's M0(q), C0(q, q̇) q̇, G0(q) into the law's
    input, then the law."""
    x = ws.x_law
    law_ = sys_.law
    plant_terms(sys_.model, x[IN.q], x[IN.dq], ws.M0, x[IN.cq0], x[IN.g0], ws.model_work)
    if law_.fn(law_.par, law_.gains, law_.state, t, x, ws.M0, ws.y_law, ws.W) != STATUS_OK:
        return STATUS_LAW_FAILED
    return STATUS_OK


@inline_kernel
def law_split(sys_, cfg, k, j, t, q, dq, ws):
    """The block with the split law (:func:`split_law`)."""
    if split_law(sys_, t, ws) != STATUS_OK:
        return STATUS_LAW_FAILED
    return STATUS_OK


@inline_kernel
def law(sys_, cfg, k, j, t, q, dq, ws):
    """The block: the law at time t on ws.x_law (rows q, q̇ measured, q_d, q̇_d, q̈_d), its command
    and parts into ws.y_law; split where the law is and its model has the model terms."""
    if sys_.law.split and sys_.model.has_model_terms:
        return law_split(sys_, cfg, k, j, t, q, dq, ws)
    return law_whole(sys_, cfg, k, j, t, q, dq, ws)


def law_form(law_data, model) -> str:
    """The :func:`law_of_form` key of a run's law (``LawData``) on its nominal model
    (``PlantData``): "split", else the model's terms form (``plants._dispatch.terms_form``)."""
    return "split" if law_data.split and model.has_model_terms else terms_form(model)


@functools.lru_cache(maxsize=None)
def law_of_form(form: str):
    """The block for one law form (:func:`law_form`): :func:`law_split`, or :func:`law_whole` with
    the model's terms of that form only (``plants._dispatch.TERMS_FORMS``), for a loop compiled
    per form: the same statements as the branch :func:`law` takes."""
    if form == "split":
        return law_split
    if form == "general":
        return law_whole
    return bound_kernel(law_whole.py_func, f"law_whole_{form}", f"{law_whole.py_func.__doc__} (the model's terms: {form})",
                        compile_with=inlined, plant_terms=TERMS_FORMS[form])


def law_call_c(c) -> list[str]:
    """The exported law's call (``P_control``, fxsmc.export.law_file) on the measured state in the
    law's precision."""
    P, M = c.prefix, c.macro
    return ["for (i = 0; i < N; ++i) {",
            f"    rq[i] = ({M}_REAL)qm[i];",
            f"    rdq[i] = ({M}_REAL)dqm[i];",
            f"    rqd[i] = ({M}_REAL)qd[i];",
            f"    rdqd[i] = ({M}_REAL)dqd[i];",
            f"    rddqd[i] = ({M}_REAL)ddqd[i];",
            "}",
            f"code = {P}_control(({M}_REAL)t, rq, rdq, rqd, rdqd, rddqd, rtau);",
            "for (i = 0; i < N; ++i)",
            "    tau[i] = rtau[i];",
            f"if (code != {M}_OK) {{",
            '    failure = "the law rejected its input";',
            "    break;",
            "}"]


# the block's lane forms (.blocks.LaneForm): FCFSMC and Fixed TSMC (controllers.fcfsmc), from
# their per-joint kernels (._lane_law)

def law_lanes_refuses(controller, prep) -> str:
    """Why the lane forms cannot run the scenario's law ("" if they can)."""
    from ..controllers.fcfsmc import FixedTimeSMC, fixed_time_smc_law

    ok = (isinstance(controller, FixedTimeSMC) and type(controller).kernel is fixed_time_smc_law
          and controller.state_size == 0)
    return "" if ok else "the law is not FCFSMC or Fixed TSMC"
