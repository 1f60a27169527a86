"""The controller's compiled cycle (tracker.control._controller_kernel) against its general route, and the
compiled dynamics against Pinocchio's RNEA and ABA.

The compiled cycle is an implementation of the same six parts; where it applies, every field of
every command must be the general route's, over whole runs (the state it leaves behind included),
on chains and paths of every analytic kind, with an ideal servo and with noise. It must also be
the route actually taken on a regular run, or the speed it buys is not there."""

import collections
import math
import re
import warnings

import numpy as np
import pinocchio as pin
import pytest
from problems import (
    PAPER_Q0,
    in_plane_paths,
    off_plane_paths,
    planar_chain,
    random_chain_urdf,
    random_frame,
    regular_pose,
)

import tracker as tk
import tracker.control._controller_kernel as kernel
from tracker.control._dynamics_kernel import chain_model, forward_dynamics, rnea
from tracker.control.controller import Command, CommandStatus, Controller, RampedSpeed, _urdf_velocities

DT = 1e-3


def _with_inertias(urdf: str, rng) -> str:
    """The URDF with a random body (mass, centre of mass, rotational inertia) on every moving link."""

    def body(match):
        name = match.group(1)
        if name in ("base", "world", "tip"):
            return match.group(0)
        m = rng.uniform(0.5, 3.0)
        c = rng.uniform(-0.3, 0.3, size=3)
        d = rng.uniform(0.01, 0.1, size=3)
        return (
            f"<link name='{name}'><inertial><origin xyz='{c[0]:.9g} {c[1]:.9g} {c[2]:.9g}' rpy='0 0 0'/>"
            f"<mass value='{m:.9g}'/><inertia ixx='{d[0]:.9g}' iyy='{d[1]:.9g}' izz='{d[2]:.9g}' ixy='0' ixz='0' "
            "iyz='0'/></inertial></link>"
        )

    return re.sub(r"<link name='([^']+)'/>", body, urdf)


def _inertial_chain(tmp_path, rng, kinds=None):
    urdf = tmp_path / f"inertial_{rng.integers(1 << 30)}.urdf"
    urdf.write_text(_with_inertias(random_chain_urdf(rng, kinds=kinds), rng))
    return tk.load_chain(urdf)


def _robot(name):
    if name == "spatial_3r":
        return tk.load_chain("spatial_3r")
    if name == "ur5":
        return tk.load_chain("ur5", joints=["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"])
    return tk.load_chain("kinova", joints=["j2s6s200_joint_1", "j2s6s200_joint_2", "j2s6s200_joint_3"])


def _paths(chain, q0, rng):
    point = chain.position(q0)
    t, n = random_frame(rng)
    radius = 0.2 * chain.length_scale
    return [
        tk.Line(point, t),
        tk.Circle(point - radius * n, radius, normal=np.cross(t, n), start=n),
        tk.Helix.from_frenet(point, t, n, 1.0 / radius, 0.3 / radius),
    ]


def _run(chain, path, q0, order, compiled, speed, noise, seed, with_velocity=True, **options):
    """Commands of a run on an ideal servo (measured with noise), and how often the compiled
    cycle made them."""
    rng = np.random.default_rng(seed)
    controller = Controller(chain, path, order, 1e-3, RampedSpeed(speed, 0.05), **options)
    if not compiled:
        controller._compiled = None
    taken = collections.Counter()
    original = kernel.cycle

    def counted(*args):
        out = original(*args)
        taken[int(out[0]) == kernel.DONE] += 1
        return out

    kernel.cycle = counted
    try:
        q, qd, commands = q0.copy(), np.zeros(chain.n_joints), []
        for k in range(300):
            q_m = np.clip(q + rng.normal(0.0, noise, q.shape), chain.lower_limits, chain.upper_limits)
            cmd = controller.command(q_m, k * DT, DT, qd_measured=qd if with_velocity else None)
            commands.append(cmd)
            qd, q = (cmd.q - q) / DT, cmd.q
    finally:
        kernel.cycle = original
    return commands, controller, taken[True] / max(1, sum(taken.values()))


def _same(a, b, state_a, state_b):
    for x, y in zip(a, b, strict=True):
        assert x.status == y.status and x.reason == y.reason
        np.testing.assert_allclose(x.q, y.q, rtol=0, atol=1e-12)
        for name in ("qd", "qd_path"):  # q' = J⁻¹ R': the two routes invert J differently
            value = getattr(y, name)
            np.testing.assert_allclose(getattr(x, name), value, rtol=0, atol=1e-9 * (1.0 + np.abs(value).max()))
        scale = 1.0 + np.abs(y.qdd).max()  # q̈ carries ω² (q_r − q_m): the rounding of q times 1e5
        np.testing.assert_allclose(x.qdd, y.qdd, rtol=0, atol=1e-8 * scale)
        assert abs(x.s - y.s) <= 1e-12 and abs(x.lag - y.lag) <= 1e-12 and abs(x.distance - y.distance) <= 1e-12
        assert abs(x.lam - y.lam) <= 1e-9 * (1 + abs(y.lam))
        assert abs(x.near.s - y.near.s) <= 1e-12 and np.allclose(x.near.point, y.near.point, rtol=0, atol=1e-12)
        assert (x.ratios is None) == (y.ratios is None)
        if x.ratios is not None:
            assert x.ratios.leading == y.ratios.leading
            # the step's ratios are in the parameter u = |C'(0)| τ, with |C'(0)| ~ the cycle's advance:
            # the rounding of the advance's powers shows in the high orders' digits (not in q, above)
            scale = 1.0 + np.abs(y.ratios.ratios).max()
            np.testing.assert_allclose(x.ratios.ratios, y.ratios.ratios, rtol=0, atol=1e-6 * scale)
    np.testing.assert_allclose(state_a, state_b, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("robot", ["spatial_3r", "ur5", "kinova"])
@pytest.mark.parametrize("kind", [0, 1, 2])
def test_the_compiled_cycle_gives_the_general_routes_commands(robot, kind):
    """Robots with continuous joints and with inertias (the hold compensation made compiled), each
    analytic path kind, orders 1–5, with and without noise: the same commands, the same state,
    and the compiled cycle made most of them."""
    chain = _robot(robot)
    rng = np.random.default_rng(7 * kind + len(robot))
    q0 = {"spatial_3r": PAPER_Q0, "ur5": np.array([0.3, -1.0, 1.2]), "kinova": np.array([0.3, 2.5, 2.0])}[robot]
    path = _paths(chain, q0, rng)[kind]
    order = 1 + (kind + len(robot)) % 5
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for noise in (0.0, 1e-4):
            speed = 0.1 * chain.length_scale * float(np.min(_urdf_velocities(chain)))  # within the joints' reach
            a, ca, share = _run(chain, path, q0, order, True, speed, noise, kind)
            b, cb, _ = _run(chain, path, q0, order, False, speed, noise, kind)
            _same(a, b, ca._state, cb._state)
            assert share > 0.9, share
            assert sum(c.status == CommandStatus.ON_PATH for c in a) > 250


@pytest.mark.parametrize("seed", range(6))
def test_random_inertial_chains_take_the_same_route(tmp_path, seed):
    """Random chains with bodies (revolute, prismatic, continuous joints), speeds from slow to past
    the joints' limits, acceleration limits or none, with and without the measured velocity."""
    rng = np.random.default_rng(300 + seed)
    chain = _inertial_chain(tmp_path, rng)
    q0 = rng.uniform(-1.0, 1.0, size=3)
    path = _paths(chain, q0, rng)[seed % 3]
    speed = float(10 ** rng.uniform(-2, 0.5))
    options = {"velocity_limits": 1.0}
    if seed % 2:
        options["acceleration_limits"] = 20.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for noise, velocity in ((0.0, True), (1e-4, True), (1e-4, False)):
            a, ca, share = _run(chain, path, q0, 1 + seed % 4, True, speed, noise, seed, velocity, **options)
            b, cb, _ = _run(chain, path, q0, 1 + seed % 4, False, speed, noise, seed, velocity, **options)
            _same(a, b, ca._state, cb._state)
            assert len(a) == len(b) == 300 and share > 0.0  # the compiled cycle made some of them
            assert ca._compiled[4][kernel.C_DYNAMICS] == 1.0  # with the hold compensation compiled


@pytest.mark.parametrize("seed", range(4))
def test_a_planar_2r_takes_the_compiled_cycle_with_the_general_routes_commands(tmp_path, seed):
    """A 2-joint chain is an instance of the same cycle: random planar 2Rs (and the bundled one) on
    a line and a circle in their plane, orders 1–4, from rest on a ramp (the first cycles advance
    by 1e-8 m, where the rounding of the offset from the path leaves the plane by 1e-8 relative),
    with and without noise: the compiled cycle made most commands, and they are the general
    route's, state included. q' and q'' are the least-squares inverse's (three rows, two
    joints)."""
    rng = np.random.default_rng(900 + seed)
    chain = tk.load_chain("planar_2r") if seed == 0 else planar_chain(tmp_path, rng, seed)
    q0, normal, point = regular_pose(chain, rng)
    paths = in_plane_paths(point, normal, rng)
    for name in ("line", "circle"):
        order = 1 + (seed + len(name)) % 4
        speed = 0.1 * chain.length_scale * float(np.min(_urdf_velocities(chain)))
        for noise in (0.0, 1e-4):
            a, ca, share = _run(chain, paths[name], q0, order, True, speed, noise, seed)
            b, cb, _ = _run(chain, paths[name], q0, order, False, speed, noise, seed)
            _same(a, b, ca._state, cb._state)
            assert share > 0.9, (name, share)
            assert sum(c.status == CommandStatus.ON_PATH for c in a) > 250, name


def test_a_planar_2r_on_a_path_leaving_its_plane_never_claims_to_be_on_it(tmp_path):
    """Where the path leaves the plane P moves in, the controller can follow it only while it is
    within the error limit of the plane: every ON_PATH command's P is within the limit of the path
    (measured here), the rest say why, and no cycle raises. The compiled cycle gives the general
    route's commands there too (its range check of R' and R'' − H sends it to the general
    route where they leave J's range)."""
    rng = np.random.default_rng(950)
    for i in range(3):
        chain = planar_chain(tmp_path, rng, 10 + i)
        q0, normal, point = regular_pose(chain, rng)
        for name, path in off_plane_paths(point, normal, rng).items():
            speed = 0.1 * chain.length_scale * float(np.min(_urdf_velocities(chain)))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                a, ca, _ = _run(chain, path, q0, 3, True, speed, 0.0, i)
                b, cb, _ = _run(chain, path, q0, 3, False, speed, 0.0, i)
            _same(a, b, ca._state, cb._state)
            statuses = collections.Counter(c.status for c in a)
            if name == "tilted circle":  # it leaves the plane at order 2: by 1e-3 m within the run
                assert statuses[CommandStatus.ON_PATH] < len(a), statuses
            for c in a:
                if c.status == CommandStatus.ON_PATH:
                    assert path.closest(chain.position(c.q)).distance <= 1e-3 * (1 + 1e-9), name
                else:
                    assert c.reason, (name, c.status)


def test_a_cycle_the_kernel_leaves_changes_no_state():
    """A glitch (a sample far from the last) is the general route's: the kernel returns GLITCH and
    the state array is as it was, bit for bit."""
    chain = tk.load_chain("spatial_3r")
    path = _paths(chain, PAPER_Q0, np.random.default_rng(0))[1]
    controller = Controller(chain, path, 3, 1e-3, RampedSpeed(0.1, 0.05))
    q = PAPER_Q0.copy()
    for k in range(20):
        q = controller.command(q, k * DT, DT, qd_measured=np.zeros(3)).q
    before = controller._state.copy()
    tensor, prismatic, joints, form, cfg, model = controller._compiled[:6]
    far = q + 0.5
    out = kernel.cycle(
        tensor, prismatic, joints, form, cfg, model, controller._state, far, np.zeros(3), True, 20 * DT, DT,
        controller._law(20 * DT),
    )  # fmt: skip
    assert out[0] == kernel.GLITCH
    assert np.array_equal(controller._state, before, equal_nan=True)
    cmd = controller.command(far, 20 * DT, DT, qd_measured=np.zeros(3))
    assert cmd.status == CommandStatus.REJECTED


def test_reset_forgets_the_run_in_the_state_array():
    chain = tk.load_chain("spatial_3r")
    path = _paths(chain, PAPER_Q0, np.random.default_rng(1))[0]
    controller = Controller(chain, path, 2, 1e-3, RampedSpeed(0.1, 0.05))
    first = controller.command(PAPER_Q0, 0.0, DT, qd_measured=np.zeros(3))
    q = first.q
    for k in range(1, 30):
        q = controller.command(q, k * DT, DT, qd_measured=np.zeros(3)).q
    assert controller._progress is not None and controller._measured is not None
    controller.reset()
    assert controller._progress is None and controller._measured is None and controller._qdd_r is None
    again = controller.command(PAPER_Q0, 0.0, DT, qd_measured=np.zeros(3))
    np.testing.assert_array_equal(again.q, first.q)


def _pinocchio_pair(chain):
    model = chain.model
    return model, model.createData()


@pytest.mark.parametrize("source", ["spatial_3r", "ur5", "kinova", "random"])
def test_compiled_dynamics_is_pinocchios(tmp_path, source):
    """RNEA and forward dynamics (M⁻¹ by n + 1 RNEA passes) against Pinocchio's RNEA and ABA at
    random states, to rounding; prismatic and continuous joints in the random chains."""
    rng = np.random.default_rng(len(source))
    chains = (
        [_inertial_chain(tmp_path, rng, kinds=k) for k in (["prismatic", "revolute", "continuous"], None, None)]
        if source == "random"
        else [tk.load_chain(source) if source in ("spatial_3r", "planar_2r") else _robot(source)]
    )
    for chain in chains:
        model, data = _pinocchio_pair(chain)
        arrays = chain_model(model)
        assert arrays is not None
        n = chain.n_joints
        for _ in range(20):
            q, v, a = rng.uniform(-2, 2, n), rng.normal(size=n), rng.normal(size=n)
            tau = np.zeros(n)
            rnea(*arrays, q, v, a, True, tau, np.empty((n, 12, 3)))
            reference = pin.rnea(model, data, chain.to_pinocchio(q), v, a)
            assert np.abs(tau - reference).max() <= 1e-12 * (1 + np.abs(reference).max())
            torque = rng.normal(size=n) * 10
            out = np.zeros(n)
            assert forward_dynamics(*arrays, q, v, torque, out)
            reference = pin.aba(model, data, chain.to_pinocchio(q), v, torque)
            assert np.abs(out - reference).max() <= 1e-10 * (1 + np.abs(reference).max())


def test_a_model_the_compiled_dynamics_does_not_cover_is_left_to_pinocchio(tmp_path):
    """A model with rotor inertia (armature) or a joint that is not the child of the one before:
    chain_model says None, and the controller's hold compensation is Pinocchio's."""
    chain = tk.load_chain("spatial_3r")
    model = chain.model.copy()
    model.armature = np.full(model.nv, 0.1)
    assert chain_model(model) is None
    assert chain_model(chain.model) is not None


def test_a_sum_of_finite_joint_values_that_overflows_is_still_accepted():
    """check_q's quick finiteness test sums the values: a sum that overflows takes the long way."""
    chain = tk.load_chain("spatial_3r")
    q = np.array([1.5e308, 1.5e308, 0.0])
    assert math.isinf(sum(q.tolist()))
    np.testing.assert_array_equal(chain.check_q(q), q)


def test_making_the_controller_loads_its_compiled_cycle():
    """The compiled cycle is loaded (on a fresh install, compiled: tens of seconds) when the
    controller is made, not in the control loop's first cycles (a fresh interpreter, no command)."""
    import subprocess
    import sys

    code = (
        "import numpy as np, tracker as tk\n"
        "import tracker.control._controller_kernel as kernel\n"
        "from tracker.control.controller import Controller, RampedSpeed\n"
        "chain = tk.load_chain('spatial_3r')\n"
        "line = tk.Line(chain.position(np.array([0.7, 0.2, 1.2])), [0.0, 0.0, 1.0])\n"
        "assert not kernel.cycle.signatures\n"
        "Controller(chain, line, 2, 1e-3, RampedSpeed(0.1, 0.1))\n"
        "print(len(kernel.cycle.signatures))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert int(proc.stdout.split()[-1]) >= 1


# -- what a probe of the compiled cycle found ----------------------------------------------------
def _regular_controller(**options):
    chain = tk.load_chain("spatial_3r")
    circle = _paths(chain, PAPER_Q0, np.random.default_rng(3))[1]
    return chain, Controller(chain, circle, 3, 1e-3, RampedSpeed(0.1, 0.05), **options)


def _drive(controller, q, cycles, start=0):
    for k in range(start, start + cycles):
        q = controller.command(q, k * DT, DT, qd_measured=np.zeros(3)).q
    return q


@pytest.mark.parametrize(
    "name, value",
    [("velocity_limits", np.full(3, 0.05)), ("order", 2), ("bandwidth", 0.0), ("recovery_limit", 1e-6),
     ("path", tk.Line([0, 0, 0], [1, 0, 0])), ("acceleration_limits", 1.0)],
)  # fmt: skip
def test_a_setting_is_fixed_once_the_controller_is_made(name, value):
    """The compiled cycle holds a copy of the settings: assigning one (a tighter velocity limit the
    compiled route kept breaking, a path it kept ignoring) is refused by name."""
    _, controller = _regular_controller()
    with pytest.raises(tk.InvalidParameterError, match=f"Controller.{name} is fixed"):
        setattr(controller, name, value)


def test_the_leading_joint_is_set_by_name_or_index_and_checked():
    _chain, controller = _regular_controller()
    controller.lead = "joint2"
    assert controller.lead == 1
    controller.lead = 2
    assert controller.lead == 2
    with pytest.raises(tk.JointSelectionError):
        controller.lead = "elbow"


def test_copies_run_on_their_own_and_pickle():
    """copy.copy shares nothing a run changes (it shared the state array); deepcopy and pickle
    work with the hold compensation on (it held the pinocchio module)."""
    import copy
    import pickle

    _chain, controller = _regular_controller()
    assert controller._dynamics is not None
    q = _drive(controller, PAPER_Q0.copy(), 20)
    twins = [copy.copy(controller), copy.deepcopy(controller), pickle.loads(pickle.dumps(controller))]
    progress = [twin._progress for twin in twins]
    reference = controller.command(q, 20 * DT, DT, qd_measured=np.zeros(3))
    for twin, before in zip(twins, progress, strict=True):
        assert twin._progress == before  # running the original did not move the copy
        again = twin.command(q, 20 * DT, DT, qd_measured=np.zeros(3))
        np.testing.assert_allclose(again.q, reference.q, rtol=0, atol=1e-15)
        np.testing.assert_allclose(again.qdd, reference.qdd, rtol=1e-12, atol=1e-12)
    twins[0].reset()
    assert controller._progress is not None


def test_a_leading_joint_near_a_dwell_is_warned_on_the_compiled_route_too():
    """A fixed leading joint near a dwell: the general route warns (condition above 1e6); the
    compiled cycle used to leave the warning out, with ratios up to 6e17."""
    chain = tk.load_chain("spatial_3r")
    path = tk.Line(chain.position(PAPER_Q0), [0.18881711923692265, -0.19839032737660414, 0.9617636786063786])
    warned = []
    for compiled in (True, False):
        controller = Controller(chain, path, 3, 1e-4, RampedSpeed(0.5, 0.05), leading=0, fixed_leading=True)
        if not compiled:
            controller._compiled = None
        q, qd = PAPER_Q0.copy(), np.zeros(3)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for k in range(362):
                cmd = controller.command(q, k * DT, DT, qd)
                qd, q = (cmd.q - q) / DT, cmd.q
        warned.append(cmd.ratios.warning)
    assert warned[1] is not None and "dwell" in warned[1]
    assert warned[0] == warned[1]


def test_a_read_only_speed_law_array_does_not_compile_the_cycle_again():
    """A speed law returning a read-only (or strided) array gives the same command, through a copy
    in the layout the cycle is compiled for (it compiled a second version mid-run: 14-21 s)."""
    chain, controller = _regular_controller()
    law = RampedSpeed(0.1, 0.05)

    class ReadOnly(RampedSpeed):
        def rates(self, t):
            out = np.zeros(6)
            out[::2] = law.rates(t)
            view = out[::2]
            view.setflags(write=False)
            return view

    other = Controller(chain, controller.path, 3, 1e-3, ReadOnly(0.1, 0.05))
    compiled = len(kernel.cycle.signatures)
    q = a = b = PAPER_Q0.copy()
    for k in range(30):
        a = controller.command(q, k * DT, DT, qd_measured=np.zeros(3))
        b = other.command(q, k * DT, DT, qd_measured=np.zeros(3))
        np.testing.assert_array_equal(a.q, b.q)
        q = a.q
    assert len(kernel.cycle.signatures) == compiled


@pytest.mark.parametrize(
    "kwargs, match",
    [({"dt": 1e-300}, "dt must be from"), ({"dt": "0.001"}, "text"), ({"t": "0.0"}, "text")],
)
def test_absurd_cycles_and_clocks_are_named_errors(kwargs, match):
    """dt = 1e-300 overflowed ω² = (0.3/dt)² into an OverflowError; text read as numbers."""
    _, controller = _regular_controller()
    call = {"q_measured": PAPER_Q0, "t": 0.0, "dt": DT, "qd_measured": np.zeros(3)} | kwargs
    with pytest.raises(tk.InvalidParameterError, match=match):
        controller.command(**call)
    with pytest.raises(tk.InvalidParameterError, match="bandwidth must be at most"):
        _regular_controller(bandwidth=1e160)


def test_the_speed_law_is_asked_once_a_cycle_whichever_route():
    """A fallback cycle asked the speed law twice (the compiled route, then the general one)."""
    chain, controller = _regular_controller()
    calls = []
    law = RampedSpeed(0.1, 0.05)

    class Counted(RampedSpeed):
        def rates(self, t):
            calls.append(t)
            return law.rates(t)

    counted = Controller(chain, controller.path, 3, 1e-3, Counted(0.1, 0.05))
    q = PAPER_Q0.copy()
    for k in range(10):
        q = counted.command(q, k * DT, DT, qd_measured=np.zeros(3)).q
    counted.command(q + 0.3, 10 * DT, DT, qd_measured=np.zeros(3))  # a glitch: the general route
    assert len(calls) == 11


def test_a_compiled_command_is_a_command_in_every_way():
    """The compiled cycle's Command makes ``near`` and ``ratios`` when first read: they are what
    the fields hold, and it compares, prints, copies and replaces as a Command does."""
    import dataclasses

    _, controller = _regular_controller()
    q = _drive(controller, PAPER_Q0.copy(), 30)
    cmd = controller.command(q, 30 * DT, DT, qd_measured=np.zeros(3))
    assert type(cmd) is not Command and isinstance(cmd, Command)
    assert cmd.near.distance == cmd.distance and cmd.ratios.leading in controller.chain.joint_names
    assert cmd.ratios is cmd.ratios  # made once
    names = {f.name for f in dataclasses.fields(cmd)}
    assert {"near", "ratios"} <= names and "near=" in repr(cmd)
    other = dataclasses.replace(cmd, reason="changed")
    assert other.reason == "changed" and other.near == cmd.near and other.ratios == cmd.ratios
    assert dataclasses.asdict(cmd)["near"]["s"] == cmd.near.s
    q_d, qd_d, qdd_d = cmd
    assert qd_d is cmd.qd
    assert q_d is cmd.q and qdd_d is cmd.qdd
