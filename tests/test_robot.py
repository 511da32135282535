"""RobotArm and its compiled kernels against Pinocchio, the identities of eq. (9), and the
two-link closed form of eq. (68) through a URDF."""

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")
pytest.importorskip("example_robot_data")

from fxsmc import TwoLinkArm  # noqa: E402
from fxsmc._validation import ParameterError  # noqa: E402
from fxsmc.plants import robot_model as layout  # noqa: E402
from fxsmc.plants.rigid_body import (  # noqa: E402
    WORK, WORK_STRIDE, robot_forward, robot_inverse, robot_mass_matrix, robot_terms, robot_workspace_size,
)  # noqa: E402
from fxsmc.plants.robot import EXAMPLES, RobotArm, canonical_model, example_urdf, load_urdf  # noqa: E402

TOL = 1e-10
VARIANTS = {
    "urdf": {},
    "uncertain": dict(armature=0.1, payload_mass=1.5, payload_com=(0.01, -0.02, 0.1), mass_scale=1.2),
}


@pytest.fixture(scope="module")
def robots():
    return {(name, v): RobotArm.example(name, **opts) for name in EXAMPLES for v, opts in VARIANTS.items()}


def rel(x, y):
    return np.max(np.abs(x - y)) / max(np.max(np.abs(y)), 1e-300)


def random_state(robot, rng):
    lo, hi = robot.position_limits
    q = rng.uniform(np.where(np.isfinite(lo), lo, -np.pi), np.where(np.isfinite(hi), hi, np.pi))
    return q, rng.normal(0, 2, robot.n), rng.normal(0, 3, robot.n), rng.normal(0, 20, robot.n)


# --- the declared layout ------------------------------------------------------------------------
def test_packed_array_follows_the_declaration():
    robot = RobotArm.example("panda", armature=[0.1 * (i + 1) for i in range(7)], friction_viscous=0.5,
                             friction_coulomb=[1, 2, 3, 4, 5, 6, 7], friction_smoothing=0.02)
    model, par = robot.pinocchio_model(), robot.params()
    n = robot.n
    assert par.shape == (layout.packed_size(n),) == (sum(b.size for b in layout.HEADER) + n * sum(b.size for b in layout.JOINT),)
    names = [b.name for b in layout.HEADER + layout.JOINT]
    assert len(names) == len(set(names))
    assert layout.block_view(par, "n")[0] == n
    assert layout.block_view(par, "gravity") == pytest.approx([0.0, 0.0, -9.81])
    assert layout.block_view(par, "friction_smoothing")[0] == 0.02
    for i in range(n):
        j = i + 1
        inertia, placement = model.inertias[j], model.jointPlacements[j]
        assert layout.block_view(par, "parent", i)[0] == model.parents[j] - 1
        assert layout.block_view(par, "type", i)[0] == layout.REVOLUTE
        assert layout.block_view(par, "axis", i) == pytest.approx([0, 0, 1])  # the Panda's joints are all about z
        assert layout.block_view(par, "rotation", i) == pytest.approx(np.asarray(placement.rotation).ravel())
        assert layout.block_view(par, "translation", i) == pytest.approx(placement.translation)
        assert layout.block_view(par, "mass", i)[0] == inertia.mass
        assert layout.block_view(par, "com", i) == pytest.approx(inertia.lever)
        assert layout.block_view(par, "inertia", i) == pytest.approx(np.asarray(inertia.inertia).ravel())
        assert layout.block_view(par, "armature", i)[0] == pytest.approx(0.1 * (i + 1))
        assert layout.block_view(par, "friction_viscous", i)[0] == 0.5
        assert layout.block_view(par, "friction_coulomb", i)[0] == i + 1
    assert robot_workspace_size(n) == n * sum(b.size for b in WORK) == n * WORK_STRIDE


def test_docs_describe_every_block():
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "robots.md").read_text()
    for block in layout.HEADER + layout.JOINT:
        assert f"`{block.name}`" in text, block.name


# --- agreement with Pinocchio -----------------------------------------------------------------
@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("name", EXAMPLES)
def test_kernels_agree_with_pinocchio(robots, name, variant):
    robot = robots[(name, variant)]
    model = robot.pinocchio_model()
    data = model.createData()
    rng = np.random.default_rng(hash(name) % 2**32)
    for _ in range(20):
        q, dq, ddq, tau = random_state(robot, rng)
        M, cq, g = robot.terms(q, dq)
        M_pin = pin.crba(model, data, q).copy()
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        assert rel(M, M_pin) < TOL
        M_alone = np.empty_like(M)
        robot_mass_matrix(robot.params(), q, M_alone, np.empty(robot_workspace_size(robot.n)))
        assert rel(M_alone, M_pin) < TOL
        assert rel(cq + g, pin.nonLinearEffects(model, data, q, dq)) < TOL
        assert rel(g, pin.computeGeneralizedGravity(model, data, q)) < TOL
        assert rel(robot.inverse_dynamics(q, dq, ddq), pin.rnea(model, data, q, dq, ddq)) < TOL
        assert rel(robot.forward_dynamics(q, dq, tau), pin.aba(model, data, q, dq, tau)) < TOL


@pytest.mark.parametrize("variant", VARIANTS)
def test_tree_with_prismatic_joints_agrees_with_pinocchio(variant, tmp_path):
    """The Panda with its fingers free: 9 joints, two prismatic ones (one about a general axis)
    on the same parent, a tree. (Its URDF couples the fingers by a <mimic>, which fxsmc refuses
    (plants/urdf_check.py): the copy here drops it, making the fingers truly independent.)"""
    free = tmp_path / "panda_free_fingers.urdf"
    free.write_text(open(example_urdf("panda")[0]).read().replace('<mimic joint="panda_finger_joint1"/>', ""))
    robot = RobotArm.from_urdf(free, locked_joints=(), name="panda", **VARIANTS[variant])
    model = robot.pinocchio_model()
    assert robot.n == 9 and model.parents[8] == model.parents[9] == 7
    assert {model.joints[i].shortname() for i in (8, 9)} == {"JointModelPY", "JointModelPrismaticUnaligned"}
    data = model.createData()
    rng = np.random.default_rng(8)
    for _ in range(20):
        q, dq, ddq, tau = random_state(robot, rng)
        M, cq, g = robot.terms(q, dq)
        M_pin = pin.crba(model, data, q).copy()
        assert rel(M, np.triu(M_pin) + np.triu(M_pin, 1).T) < TOL
        assert rel(cq + g, pin.nonLinearEffects(model, data, q, dq)) < TOL
        assert rel(robot.inverse_dynamics(q, dq, ddq), pin.rnea(model, data, q, dq, ddq)) < TOL
        assert rel(robot.forward_dynamics(q, dq, tau), pin.aba(model, data, q, dq, tau)) < TOL
    # every entry is written, the two fingers' coupling (different branches) as 0
    from fxsmc.plants import rigid_body

    M = np.full((9, 9), np.nan)
    rigid_body.robot_terms(robot.params(), q, dq, M, np.empty(9), np.empty(9), np.empty(rigid_body.robot_workspace_size(9)))
    assert np.all(np.isfinite(M)) and M[7, 8] == 0.0 and M[8, 7] == 0.0


def test_true_plant_carries_the_uncertainty_and_nominal_drops_it(robots):
    true = robots[("panda", "uncertain")]
    plain = robots[("panda", "urdf")].pinocchio_model()
    model = true.pinocchio_model()
    for j in range(1, 7):
        assert model.inertias[j].mass == pytest.approx(1.2 * plain.inertias[j].mass)
    assert model.inertias[7].mass == pytest.approx(1.2 * plain.inertias[7].mass + 1.5)
    assert true.armature == pytest.approx(np.full(7, 0.1))
    nominal = true.nominal().pinocchio_model()
    for j in range(1, 8):
        assert nominal.inertias[j].mass == pytest.approx(plain.inertias[j].mass)
    assert np.asarray(nominal.armature) == pytest.approx(np.full(7, 0.1))


def test_continuous_joints_map_to_revolute_with_the_same_dynamics():
    path, _ = example_urdf("kinova")
    original = load_urdf(path)
    assert any(original.joints[i].shortname().startswith("JointModelRUB") for i in range(1, original.njoints))
    mapped = canonical_model(original)
    assert mapped.nq == mapped.nv == original.nv
    rng = np.random.default_rng(3)
    d0, d1 = original.createData(), mapped.createData()
    for _ in range(10):
        theta, dq, ddq = rng.uniform(-np.pi, np.pi, 6), rng.normal(size=6), rng.normal(size=6)
        q_orig = pin.neutral(original)
        for i in range(1, original.njoints):
            j = original.joints[i]
            if j.nq == 2:
                q_orig[j.idx_q : j.idx_q + 2] = np.cos(theta[i - 1]), np.sin(theta[i - 1])
            else:
                q_orig[j.idx_q] = theta[i - 1]
        assert rel(pin.rnea(mapped, d1, theta, dq, ddq), pin.rnea(original, d0, q_orig, dq, ddq)) < TOL
    lo, hi = RobotArm.example("kinova").position_limits
    assert np.isinf(lo[0]) and np.isinf(hi[0])


def test_one_compiled_kernel_serves_every_robot(robots):
    for key in (("panda", "urdf"), ("ur5", "uncertain"), ("double_pendulum", "urdf")):
        robot = robots[key]
        q = np.zeros(robot.n)
        robot.terms(q, q)
        robot.forward_dynamics(q, q, q)
        robot.inverse_dynamics(q, q, q)
    assert len(robot_terms.signatures) == len(robot_forward.signatures) == len(robot_inverse.signatures) == 1


# --- identities of eq. (9), friction included --------------------------------------------------
@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_identities_with_friction(name):
    robot = RobotArm.example(name, armature=0.05, payload_mass=2.0, friction_viscous=0.7, friction_coulomb=1.3, friction_smoothing=0.05)
    rng = np.random.default_rng(7)
    for _ in range(20):
        q, dq, ddq, tau = random_state(robot, rng)
        M, cq, g = robot.terms(q, dq)
        assert np.allclose(M, M.T, rtol=0, atol=1e-14 * np.abs(M).max())
        assert np.linalg.eigvalsh(M).min() > 0.05 - 1e-12  # M >= armature I
        friction = 0.7 * dq + 1.3 * np.tanh(dq / 0.05)
        model = robot.pinocchio_model()
        assert rel(cq - friction + g, pin.nonLinearEffects(model, model.createData(), q, dq)) < TOL
        assert robot.inverse_dynamics(q, dq, ddq) == pytest.approx(M @ ddq + cq + g, rel=1e-11, abs=1e-9)
        ddq_f = robot.forward_dynamics(q, dq, tau)
        assert rel(robot.inverse_dynamics(q, dq, ddq_f), tau) < TOL
        assert rel(ddq_f, np.linalg.solve(M, tau - cq - g)) < 1e-9


def test_coriolis_matrix_is_pinocchios_factorisation():
    robot = RobotArm.example("ur5", payload_mass=1.0)
    rng = np.random.default_rng(2)
    q, dq, _, _ = random_state(robot, rng)
    assert rel(robot.coriolis_matrix(q, dq) @ dq, robot.coriolis(q, dq)) < TOL


def test_armature_bounds_the_inverse_mass_eigenvalues():
    lo, hi = RobotArm.example("panda").inverse_mass_eigenvalue_range(32)
    lo_a, hi_a = RobotArm.example("panda", armature=0.1).inverse_mass_eigenvalue_range(32)
    assert 0 < lo < hi and 0 < lo_a < hi_a <= 1 / 0.1
    assert hi > 50  # the light wrist: M^-1 reaches the hundreds without armature
    assert hi_a < hi


def test_limits_come_from_the_urdf():
    robot = RobotArm.example("panda")
    assert robot.n == 7 and robot.joint_names == [f"panda_joint{i}" for i in range(1, 8)]
    lo, hi = robot.position_limits
    assert lo[3] == pytest.approx(-3.0718) and hi[3] == pytest.approx(-0.0698)
    assert robot.effort_limits == pytest.approx([87, 87, 87, 87, 12, 12, 12])
    assert robot.velocity_limits[0] == pytest.approx(2.175)
    assert RobotArm.example("ur5").n == 6


# --- the two-link arm of eq. (68) through a URDF -------------------------------------------------
def two_link_urdf(arm: TwoLinkArm) -> str:
    """Point masses at the link ends; joint axes along -y so that q1 rises from the horizontal
    x axis against gravity -z: the arm's vertical plane is x-z."""
    def link(name, mass, x):
        return (f'<link name="{name}"><inertial><origin xyz="{x} 0 0"/><mass value="{mass}"/>'
                '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>')

    def joint(name, parent, child, x):
        return (f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
                f'<origin xyz="{x} 0 0"/><axis xyz="0 -1 0"/><limit lower="-3.2" upper="3.2" effort="100" velocity="10"/></joint>')

    return ('<?xml version="1.0"?><robot name="two_link"><link name="base"/>'
            + joint("joint1", "base", "link1", 0.0) + link("link1", arm.m1, arm.l1)
            + joint("joint2", "link1", "link2", arm.l1) + link("link2", arm.m2, arm.l2) + "</robot>")


def test_two_link_closed_form_through_a_urdf(tmp_path):
    arm = TwoLinkArm.paper_true()
    path = tmp_path / "two_link.urdf"
    path.write_text(two_link_urdf(arm))
    robot = RobotArm.from_urdf(path, armature=[arm.I1, arm.I2])
    assert arm.g == 9.81  # Pinocchio's default gravity, (0, 0, -9.81)
    rng = np.random.default_rng(5)
    for _ in range(50):
        q, dq, tau = rng.uniform(-np.pi, np.pi, 2), rng.normal(0, 3, 2), rng.normal(0, 20, 2)
        for got, want in zip(robot.terms(q, dq), arm.terms(q, dq)):
            assert rel(got, want) < TOL
        assert rel(robot.forward_dynamics(q, dq, tau), arm.forward_dynamics(q, dq, tau)) < TOL


# --- bad input --------------------------------------------------------------------------------------
def test_bad_input_gives_clear_errors(tmp_path):
    with pytest.raises(ParameterError, match="urdf: no such file"):
        RobotArm.from_urdf(tmp_path / "missing.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'><joint>")
    with pytest.raises(ParameterError, match="does not parse"):
        RobotArm.from_urdf(bad)
    with pytest.raises(ParameterError, match="'panda'.*'ur5'.*got 'pr2'"):
        RobotArm.example("pr2")
    with pytest.raises(ParameterError, match="locked_joints: no joint 'elbow'.*panda_joint1"):
        RobotArm.example("panda", locked_joints=["elbow"])
    floating = tmp_path / "floating.urdf"
    floating.write_text('<robot name="f"><link name="a"/><link name="b"><inertial><mass value="1"/>'
                        '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'
                        '<joint name="float" type="floating"><parent link="a"/><child link="b"/></joint></robot>')
    with pytest.raises(ParameterError, match="joint 'float' is a floating base"):
        RobotArm.from_urdf(floating)
    fixed = tmp_path / "fixed.urdf"
    fixed.write_text('<robot name="g"><link name="a"/></robot>')
    with pytest.raises(ParameterError, match="no movable joints.*payload"):
        RobotArm.from_urdf(fixed, payload_mass=1.0)
    with pytest.raises(ParameterError, match="armature must be a scalar or a list of 7"):
        RobotArm.example("panda", armature=[0.1, 0.1])
    with pytest.raises(ParameterError, match="armature must be finite and >= 0"):
        RobotArm.example("panda", armature=-0.1)
    with pytest.raises(ParameterError, match="friction_coulomb must be a scalar or a list of 6"):
        RobotArm.example("ur5", friction_coulomb=[1.0] * 7)
    with pytest.raises(ParameterError, match="payload_mass must satisfy payload_mass >= 0"):
        RobotArm.example("ur5", payload_mass=-1.0)
    with pytest.raises(ParameterError, match="mass_scale must satisfy mass_scale > 0"):
        RobotArm.example("ur5", mass_scale=0.0)
    with pytest.raises(ParameterError, match="payload_com must be 3 finite numbers"):
        RobotArm.example("ur5", payload_mass=1.0, payload_com=(0.0, 0.1))
    with pytest.raises(ParameterError, match="expected 6 values"):
        RobotArm.example("ur5").terms(np.zeros(5), np.zeros(5))
