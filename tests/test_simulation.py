"""The controller in MuJoCo: simulated path errors under stated bounds, reproducible runs, the
simulated point checked against Pinocchio's, and tracker beside pink under sensor noise."""

import numpy as np
import pytest
from problems import paper_chain

import tracker as tk
from tracker.control.controller import Controller, RampedSpeed

pytest.importorskip("mujoco")
from tracker.control.simulation import Simulation, SimulationError, mujoco_urdf

Q0 = np.radians([40.0, 10.0, 70.0])


@pytest.fixture(scope="module")
def setup():
    chain = paper_chain()
    circle = tk.Circle(chain.position(Q0) + np.array([0.0, 0.0, -0.5]), 0.5, normal=(1, 0, 0), start=(0, 0, 1))
    return chain, circle, Simulation(chain, 1e-3)


def _controller(chain, circle):
    return Controller(chain, circle, 3, 0.05, RampedSpeed(0.25, 0.5))


def test_simulated_point_is_pinocchios(setup):
    """MuJoCo's tip body, read from the same URDF, is tracker's P at random poses (≤ 1e-12 m)."""
    chain, _, sim = setup
    rng = np.random.default_rng(1)
    for q in rng.uniform(-2, 2, size=(5, 3)):
        sim.data.qpos[:] = q
        sim.mujoco.mj_forward(sim.model, sim.data)
        assert np.allclose(sim.simulated_point(), chain.position(q), atol=1e-12)


@pytest.mark.lowest
def test_controller_keeps_the_simulated_point_on_the_path(setup):
    """1 s on the circle (ramp to 0.25 m/s in 0.5 s), PD 400/40 plus RNEA: the simulated P stays
    within 2e-5 m of the path without noise and within 1e-4 m with σ = 1e-4 rad of noise
    (measured: 1.0e-5 and 3.1e-5; the PD's stiffness, not the command, sets the first: the exact
    commanded trajectory fed open loop gives the same figure)."""
    chain, circle, sim = setup
    clean = sim.run(Q0, circle, _controller(chain, circle), 1.0)
    noisy = sim.run(Q0, circle, _controller(chain, circle), 1.0, noise=1e-4, seed=3)
    assert clean.message == "" and noisy.message == ""
    assert clean.s[-1] == pytest.approx(RampedSpeed(0.25, 0.5)(1.0), abs=1e-3)  # it did move along the path
    assert clean.max_error < 2e-5
    assert noisy.max_error < 1e-4
    assert noisy.max_torque < 2 * clean.max_torque  # the noise is not amplified into the torques


def test_runs_are_reproducible(setup):
    """The same seed gives the same numbers, bit for bit; another seed gives other noise."""
    chain, circle, sim = setup
    a = sim.run(Q0, circle, _controller(chain, circle), 0.3, noise=1e-4, seed=5)
    b = sim.run(Q0, circle, _controller(chain, circle), 0.3, noise=1e-4, seed=5)
    c = sim.run(Q0, circle, _controller(chain, circle), 0.3, noise=1e-4, seed=6)
    assert np.array_equal(a.errors, b.errors) and np.array_equal(a.torques, b.torques)
    assert not np.array_equal(a.errors, c.errors)


@pytest.mark.lowest
def test_tracker_beats_pink_under_sensor_noise(setup):
    """With σ = 1e-4 rad on the measured joints, pink's differential IK (its velocity command and
    differenced acceleration feed the noise through) leaves the path at least 3× farther than
    tracker's controller in the same loop (measured: 23×)."""
    pytest.importorskip("pink")
    from tracker.control.simulation import PinkPolicy

    chain, circle, sim = setup
    law = RampedSpeed(0.25, 0.5)
    pink = sim.run(Q0, circle, PinkPolicy(chain, circle, law), 0.6, noise=1e-4, seed=3)
    ours = sim.run(Q0, circle, Controller(chain, circle, 3, 0.05, law), 0.6, noise=1e-4, seed=3, velocity=True)
    assert 3 * ours.max_error < pink.max_error


def test_a_lost_path_stops_the_run_with_its_reason(setup):
    """A robot started 1 cm off the path with a 1 mm error limit: the controller refuses, the run
    stops at once and says why."""
    chain, circle, sim = setup
    controller = Controller(chain, circle, 3, 1e-3, RampedSpeed(0.25, 0.5))
    result = sim.run(Q0 + 0.01, circle, controller, 0.1)
    assert "lost the path" in result.message and len(result.times) == 1


def test_bad_input(setup, tmp_path):
    """Bad parameters and robots MuJoCo cannot build raise TrackerError subclasses."""
    chain, circle, sim = setup
    with pytest.raises(tk.InvalidParameterError, match="kp"):
        Simulation(chain, 1e-3, kp=-1.0)
    with pytest.raises(tk.InvalidParameterError, match="duration"):
        sim.run(Q0, circle, _controller(chain, circle), -1.0)
    with pytest.raises(tk.InvalidParameterError, match="noise"):
        sim.run(Q0, circle, _controller(chain, circle), 0.1, noise=-1.0)
    with pytest.raises(tk.InvalidParameterError, match=r"run\(q_start, path, policy, duration\)"):
        sim.run(_controller(chain, circle), circle, Q0, 0.1)  # the order of 0.2: a policy where q_start goes
    bare = tmp_path / "bare.urdf"  # the 3R without its inertias
    bare.write_text(mujoco_urdf(chain.urdf_path).replace("<inertial>", "<!--").replace("</inertial>", "-->"))
    with pytest.raises(SimulationError, match="inertial"):
        Simulation(tk.load_chain(bare), 1e-3)


@pytest.mark.slow
def test_simulate_script_prints_both_peers_and_their_figures(tmp_path):
    """scripts/simulate.py --quick, run from another folder: the cost per cycle of both peers with
    percentiles, tracker and pink side by side with their three figures and the target's verdict,
    the wiring of each, and the Pareto plot."""
    pytest.importorskip("pink")
    import subprocess
    import sys

    from problems import ROOT

    figure = tmp_path / "pareto.png"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "simulate.py"), "--quick", "--plot", str(figure)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert "p99" in out and "pink step" in out and "wiring" in out
    rows = [line for line in out.splitlines() if line.startswith("3R regular")]
    assert len(rows) == 2 and "met" in rows[0] and "pink" in rows[1]
    assert figure.stat().st_size > 10_000


def test_the_robot_brakes_into_a_joint_limit_instead_of_hitting_it(tmp_path):
    """The 3R with joint1 limited to 0.75 rad and a circle that needs it past the limit, at 1 m/s:
    the commands slow the joint as it nears the limit (√(2 a m), the braking envelope), so the
    simulated joint stops within 0.3 mrad of it (an abrupt stop let it pass by 1.2 mrad) and the
    path is kept on the way."""
    chain = paper_chain()
    with open(chain.urdf_path) as f:
        urdf = f.read().replace('lower="-3.14159" upper="3.14159"', 'lower="-1" upper="0.75"', 1)
    (tmp_path / "limited.urdf").write_text(urdf)
    limited = tk.load_chain(tmp_path / "limited.urdf")
    q0 = np.array([0.6, 0.2, 1.2])
    p0 = limited.position(q0)
    circle = tk.Circle(np.array([0.0, 0.0, p0[2]]), float(np.hypot(p0[0], p0[1])), start=[*p0[:2].tolist(), 0.0])
    controller = Controller(limited, circle, 3, 1e-3, RampedSpeed(1.0, 0.1))
    run = Simulation(limited, 1e-3).run(q0, circle, controller, 1.0, velocity=True)
    assert run.message == ""
    assert run.q[:, 0].max() <= 0.75 + 3e-4
    assert run.q[-1, 0] == pytest.approx(0.75, abs=1e-3)  # it got there
    assert run.max_error < 1e-3
