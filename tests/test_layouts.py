"""Declared layouts: every packed vector matches its declaration, kind codes are unique, and
the package has no import circle."""

import ast
import dataclasses
from pathlib import Path

import numpy as np
import pytest

import fxsmc
from fxsmc import _kinds
from fxsmc._layout import Layout, LayoutError, Rows
from fxsmc.controllers import CONTROLLERS, FCFSMC, NFTSMC, SFSMC, FixedTSMC, PDGravity
from fxsmc.metrics import ACCUMULATOR_BLOCKS, ACCUMULATOR_SCALARS, new_accumulator
from fxsmc.paper import TABLE1
from fxsmc.plants import TwoLinkArm
from fxsmc.references import paper_reference
from fxsmc.signals import SERIES_HEADER, TABLE_HEADER, TERM, TabulatedSignal
from fxsmc.simulation._system import RECORD, record_width


def test_kind_codes_are_unique_within_each_family():
    for family, (prefix,) in _kinds.FAMILIES.items():
        codes = {name: value for name, value in vars(_kinds).items() if name.startswith(prefix)}
        assert codes, family
        assert len(set(codes.values())) == len(codes), f"{family} codes collide: {codes}"


def test_layout_packs_by_name_and_rejects_missing_or_unknown_names():
    lay = Layout("a", "b")
    assert lay.index.a == 0 and lay.index.b == 1
    assert lay.pack(b=2.0, a=1.0).tolist() == [1.0, 2.0]
    assert lay.unpack(np.array([1.0, 2.0])) == {"a": 1.0, "b": 2.0}
    with pytest.raises(LayoutError, match="missing"):
        lay.pack(a=1.0)
    with pytest.raises(LayoutError, match="unknown"):
        lay.pack(a=1.0, b=2.0, c=3.0)
    rows = Rows("K0", "K1")
    assert rows.pack(K0=[1, 2, 3], K1=[4, 5, 6], n=3).shape == (2, 3)
    with pytest.raises(LayoutError, match="3 entries"):
        rows.pack(K0=[1, 2], K1=[4, 5, 6], n=3)


#: every registered law as defaulted, and some non-default options
PACKED = [cls() for cls in CONTROLLERS.values()] + [FCFSMC(K1=(1.0, 3.0)), FixedTSMC(include_b1=True),
                                                     SFSMC(K4=(4.0, 6.0)), NFTSMC(M0="scalar"), PDGravity(kp=(3.0, 4.0))]


@pytest.mark.parametrize("controller", PACKED, ids=lambda c: c.name)
def test_every_law_packs_what_it_declares(controller):
    par, gains = controller.pack()
    cls = type(controller)
    assert par.shape == (cls.parameters.size,)
    assert gains.shape == (cls.gain_rows.size, controller.n)
    named = cls.parameters.unpack(par)
    fields = {f.name for f in dataclasses.fields(controller)}
    for name, value in named.items():  # a slot named like a dataclass field carries that field
        if name in fields and isinstance(getattr(controller, name), (int, float)) and not isinstance(getattr(controller, name), bool):
            if not (name == "b1" and isinstance(controller, FixedTSMC)):
                assert value == pytest.approx(getattr(controller, name)), name
    for name, row in cls.gain_rows.unpack(gains).items():
        assert row == pytest.approx(np.broadcast_to(np.asarray(getattr(controller, name), float), (controller.n,))), name


def test_fixed_tsmc_drops_b1_unless_asked_and_m0_scalar_is_eq_41():
    assert FixedTSMC().parameters.unpack(FixedTSMC().pack()[0])["b1"] == 0.0
    par = FCFSMC(M0="scalar").pack()[0]
    assert FCFSMC.parameters.unpack(par)["M0_scalar"] == pytest.approx(2.0 / (TABLE1["m1"] + TABLE1["m2"]))
    assert FCFSMC.parameters.unpack(FCFSMC().pack()[0])["M0_scalar"] == 0.0


def test_plant_signal_metric_and_record_layouts():
    arm = TwoLinkArm.paper_true()
    assert TwoLinkArm.layout.unpack(arm.params()) == {f.name: getattr(arm, f.name) for f in dataclasses.fields(arm)}
    ref = paper_reference().pack()
    assert ref.size == SERIES_HEADER.size + 2 + TERM.size * 4
    assert SERIES_HEADER.unpack(ref[: SERIES_HEADER.size]) == {"channels": 2.0, "terms": 4.0}
    tab = TabulatedSignal(0.0, 0.1, np.zeros((5, 3, 3))).pack()
    assert TABLE_HEADER.unpack(tab[: TABLE_HEADER.size]) == {"channels": 3.0, "samples": 5.0, "t0": 0.0, "h": 0.1}
    assert tab.size == TABLE_HEADER.size + 5 * 3 * 3
    assert new_accumulator(7).size == ACCUMULATOR_BLOCKS.size * 7 + ACCUMULATOR_SCALARS.size
    assert record_width(7) == 1 + RECORD.size * 7


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_every_registered_law_is_a_scenario_type_and_runs_in_the_loop(name):
    """The registry is what the scenario reader offers: [controller] type = NAME builds that class,
    and its kernel closes the compiled loop (a short run ends "ok" with finite torques)."""
    from fxsmc.scenario import build

    sc = build({"controller": {"type": name}, "simulation": {"t_final": 0.01, "dt": 1e-4}})
    assert type(sc.controller) is CONTROLLERS[name]
    result = sc.run(keep_every=1)
    assert result.status == "ok" and np.all(np.isfinite(result.tau)) and result.tau.shape == (101, 2)


def _module_imports(path: Path, root: Path) -> set[str]:
    """Modules of the package that ``path`` imports at module level (not inside functions)."""
    module = ".".join(path.relative_to(root.parent).with_suffix("").parts).removesuffix(".__init__")
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    found = set()
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                target = f"{base}.{node.module}" if node.module else base
            else:
                target = node.module or ""
            if target.startswith("fxsmc"):
                if node.module:  # "from .a import x" runs a (and x may be a's submodule)
                    found.add(target)
                for alias in node.names:  # "from . import x" runs only the submodule x
                    found.add(f"{target}.{alias.name}")
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.startswith("fxsmc"))
    return found


def test_no_import_circle():
    root = Path(fxsmc.__file__).parent
    files = {".".join(p.relative_to(root.parent).with_suffix("").parts).removesuffix(".__init__"): p
             for p in root.rglob("*.py")}
    graph = {m: {t for t in _module_imports(p, root) if t in files and t != m} for m, p in files.items()}
    state: dict[str, int] = {}

    def visit(m, stack):
        state[m] = 1
        for t in graph[m]:
            if state.get(t) == 1:
                # a package importing its own submodules is not a circle; a submodule importing
                # back into a module that imports it is
                cycle = stack[stack.index(t):] + [t]
                if not all(a.startswith(b + ".") or b.startswith(a + ".") for a, b in zip(cycle, cycle[1:])):
                    raise AssertionError("import circle: " + " -> ".join(cycle))
            elif state.get(t) is None:
                visit(t, stack + [t])
        state[m] = 2

    for m in sorted(graph):
        if state.get(m) is None:
            visit(m, [m])


def test_blocks_give_offsets_views_and_refuse_duplicates():
    from fxsmc._layout import Block, Blocks
    from fxsmc.plants.robot_model import HEADER_SIZE, JOINT, JOINT_STRIDE

    rec = Blocks(Block("n", 1), Block("axis", 3), Block("rotation", 9))
    assert rec.offsets == {"n": 0, "axis": 1, "rotation": 4} and rec.size == 13
    assert rec.index.rotation == 4
    arr = np.arange(30.0)
    assert rec.view(arr, "axis", base=13).tolist() == [14.0, 15.0, 16.0]
    with pytest.raises(LayoutError, match="duplicate"):
        Blocks(Block("a", 1), Block("a", 2))
    # the robot's per-joint record is declared this way: its stride is the sum of its blocks
    assert JOINT_STRIDE == sum(b.size for b in JOINT) and HEADER_SIZE == 5
